"""pipeline: the packages of the ``rotorpipe`` command, one per stage of the data flow.

study → plan → stages (the computations, as tasks) → execute (dask) → store (zarr) → report,
with commands and cli on top. Each package's ``__init__`` says what it may import; the layers
are drawn in docs/architecture.md and enforced by tests/pipeline/test_import_layers.py.
"""
