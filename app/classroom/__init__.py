"""Classroom mode: the lecturer's token (``tokens``), where students connect (``lan``), the hub
that knows every tab's role and streams "follow me" (``hub``), and what the server prints at
start-up (``startup``). The viser transport patches that bound each tab's work live in
``app.viser_compat``."""
