"""Exports for lecture notes: vector figures, LaTeX, simulation plots, state files, figure packs.

Pure Python and matplotlib (Agg); nothing here imports viser, and this package imports none of its
modules eagerly, so ``import app.export`` costs nothing at app start-up. The modules:

- ``app.export.latex``: D, C, g and τ as LaTeX ``bmatrix`` (symbolic as the seed prints them, and
  numeric at a state), with the seed's equation numbers.
- ``app.export.figures``: the arm as a vector figure, the simulation plot, the live-plot image.
- ``app.export.pack``: every export of one state as files (``export_files``) or one zip.
- ``app.export.cli``: ``rpr-lab export [--state STATE.json] --out DIR``.
"""
