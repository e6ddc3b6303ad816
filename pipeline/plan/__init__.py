"""Planning, pure functions of the study: cells, segments and tasks of the sweep, the census's
tasks, and how far a plan scales.

May import: ``pipeline.study`` and below (the kernel, ``pipeline.errors``, ``pipeline.versions``).
"""
