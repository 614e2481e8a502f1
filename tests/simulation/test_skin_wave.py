"""The grid-scale wave guard on the skin of a bud in three dimensions (``surface_run.SkinWave``)."""

import numpy as np

import ngslimb as nl
from ngslimb.curve.surface import Surface, revolve
from ngslimb.model.symmetry import SYMMETRIES
from ngslimb.simulation.surface_run import SkinWave


def _skin():
    return revolve(SYMMETRIES["axisymmetric"].symmetrized(nl.shapes.semicircle(M=16)).points)


def _waved(s, eps):
    sign = np.random.default_rng(1).choice([-1.0, 1.0], len(s.vertices)) * s.interior
    return Surface(s.vertices + eps * s.h * sign[:, None] * s.vertex_normals, s.triangles)


def test_a_wave_growing_steadily_from_vertex_to_vertex_stops_the_run():
    s, guard = _skin(), SkinWave()
    said = [guard.check(_waved(s, 3e-3 * 1.4**n)) for n in range(12)]
    assert said[-1] is not None and "grid-scale wave of the skin" in said[-1] and "vertex" in said[-1]
    assert all(m is None for m in said[:10])  # it needs the whole window


def test_a_smooth_skin_and_a_wave_that_settles_pass():
    s, guard = _skin(), SkinWave()
    assert all(guard.check(s) is None for _ in range(12))
    guard = SkinWave()
    assert all(guard.check(_waved(s, 1e-3 * (2 - 0.9**n))) is None for n in range(12))  # growing ever slower
