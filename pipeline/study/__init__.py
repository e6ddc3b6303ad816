"""The study: its schema (frozen pydantic sections), checks across sections, defaults picked from
the grid, reading the study file, grid helpers, and the published table a study may name.

May import: the kernel, ``pipeline.errors`` and ``pipeline.versions``.
"""
