"""One run: its numerics composed from the registries, the loop, its record and its result, its guards.

:func:`~ngslimb.simulation.loop.simulate_once` runs a scene once; what drives several runs
(error estimates, ``numerics.tol``, sweeps) lives in the layers above and calls it.
"""
