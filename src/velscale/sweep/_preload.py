"""Imported once by the server that forks the workers of `velscale.sweep.executors.ProcessPool` (and
by each Dask worker at start-up): loads the compiled kernels of a sweep from Numba's on-disk cache, so
that a worker starts with them in memory instead of loading them itself."""

from velscale.sweep.run import warm_up

warm_up()
