"""Many runs: sweep files and their grids, the SQLite result store, executors (a local process pool
or Dask) and the heatmaps."""
