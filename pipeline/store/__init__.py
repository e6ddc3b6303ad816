"""The zarr store: layout and identity, every writer, metadata, chunk checksums, verification,
repair and the output lock.

May import: ``pipeline.plan``, ``pipeline.study`` and below.
"""
