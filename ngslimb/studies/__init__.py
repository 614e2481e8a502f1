"""Studies of many runs: grids of scene keys, sweeps on this machine's cores or Dask, stability searches.
"""
