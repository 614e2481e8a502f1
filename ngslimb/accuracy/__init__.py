"""Accuracy: error estimates from companion runs, ``numerics.tol``, and ``ngslimb.simulate``, which chooses.

Drivers above the loop of one run (:mod:`ngslimb.simulation.loop`), which they call.
"""
