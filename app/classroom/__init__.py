"""Classroom mode: the lecturer's token (``tokens``), where students connect (``lan``), the hub
that knows every tab's role and streams "follow me" (``hub``), the lesson steps it keeps in step
and counts (``lesson_sync``), and what the server prints at start-up (``startup``). The patches to
viser's transport that bound each tab's work are in ``app.viser_compat``."""
