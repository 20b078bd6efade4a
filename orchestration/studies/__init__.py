"""Studies built on the co-simulation: sweeps on Dask (sweep) and the hierarchy comparison (compare)."""
