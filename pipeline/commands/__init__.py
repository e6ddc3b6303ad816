"""What the commands do, below their command line: ``run`` (``run_study``), the whole run's
estimate, and ``rotorpipe cell``.

May import: ``pipeline.report`` and below. Imported by ``pipeline.cli`` and by the ``rotorpipe`` API.
"""
