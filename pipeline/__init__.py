"""pipeline: study files, task plans, dask execution, zarr store, classification and reports."""
