"""The computations: what each needs from the store, its tasks (plain functions that run on a
worker) and their writes, for the sweep and its chains, the census (coast-down and ensembles),
the detail trajectories, the classification and the convergence audit.

May import: ``pipeline.store``, ``pipeline.plan``, ``pipeline.study`` and below; never dask's
cluster or the report.
"""
