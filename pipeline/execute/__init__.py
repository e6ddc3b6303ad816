"""Execution on dask.distributed: cluster start-up, submitting tasks and chains, following them,
interrupts and runtime faults, the progress display.

May import: ``pipeline.stages`` and below.
"""
