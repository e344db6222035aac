"""Batch sweeps: grids of presets x parameters x seeds, run on a local process
pool or a Dask cluster, every finished run kept in a SQLite store. No web code."""
