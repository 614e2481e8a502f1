"""The 3D skin Γ1 (ngslimb.curve.surface): the hemisphere's volume and area converge at second order,
revolve() has the axisymmetric volume of its outline, and a bad surface is refused naming its problem."""

import numpy as np
import pytest

from ngslimb.curve.shapes import semicircle
from ngslimb.curve.surface import Surface, revolve
from ngslimb.errors import BoundaryError
from ngslimb.model.symmetry import SYMMETRIES


def _order(h, err):
    return np.polyfit(np.log(h), np.log(err), 1)[0]


def test_hemisphere_volume_and_area_converge_at_second_order():
    # Inscribed flat triangles: the sagitta h²κ/8 of every chord, so |Γ1| and |Ω| are O(h²) short.
    levels = [4, 8, 16]
    S = [Surface.hemisphere(level=n) for n in levels]
    h = [s.h for s in S]
    ev = [abs(s.volume - 2 * np.pi / 3) for s in S]
    ea = [abs(s.area - 2 * np.pi) for s in S]
    for name, err in (("volume", ev), ("area", ea)):
        p = _order(h, err)
        assert abs(p - 2) <= 0.2, (name, p, err)
    assert ev[-1] < 0.02 and min(s.quality().min() for s in S) > 0.8


def test_hemisphere_rim_on_the_wall_and_normals_outward():
    s = Surface.hemisphere(R=2.0, level=5)
    assert len(s.rim) == 20 and np.all(s.vertices[s.rim, 0] == 0)
    cos = np.einsum("ij,ij->i", s.vertex_normals, s.vertices / 2.0)
    assert cos.min() > 0.99
    assert np.all(s.vertex_normals[s.rim, 0] == 0)  # the mirror image's normals: in the wall plane


@pytest.mark.parametrize("M", [16, 32])
def test_revolve_has_the_axisymmetric_volume_of_its_outline(M):
    b = semicircle(M=M)
    s = revolve(b)
    exact = SYMMETRIES["axisymmetric"].measure(b.points)  # the volume of revolution of the polygon
    # The rings are polygons inscribed in circles of n_i ≈ 2πρ/chord sides: their own O(h²) shortfall.
    rel = abs(s.volume - exact) / exact
    assert rel < 0.6 / M, rel
    assert s.quality().min() > 0.7
    assert np.all(s.vertices[s.rim, 0] == 0)


def test_revolve_refuses_an_outline_that_is_not_symmetric():
    P = semicircle(M=8).points.copy()
    P[2, 1] += 0.05
    with pytest.raises(BoundaryError, match="not symmetric"):
        revolve(P)


def test_moved_keeps_the_rim_on_the_wall_and_smoothing_keeps_the_shape():
    s = Surface.hemisphere(level=6)
    D = np.random.default_rng(0).normal(scale=0.01, size=s.vertices.shape)
    m = s.moved(D)
    assert np.all(m.vertices[m.rim, 0] == 0)
    sm = Surface.hemisphere(level=6).smoothed(iterations=5)
    r = np.linalg.norm(sm.vertices, axis=1)
    assert np.abs(r - 1).max() < 0.01 and sm.quality().min() >= 0.8


def _bad(kind):
    s = Surface.hemisphere(level=4)
    X, T = np.array(s.vertices), np.array(s.triangles)
    if kind == "rim off the wall":
        X[s.rim[0], 0] = 0.05
    elif kind == "not finite":
        X[3, 1] = np.nan
    elif kind == "degenerate":
        a, b, c = T[10]
        X[c] = 0.5 * (X[a] + X[b]) + 1e-9
    elif kind == "inward":
        T = T[:, ::-1]
    elif kind == "intersects":
        k = int(np.argmin(np.linalg.norm(X - [0.5, 0.8, 0.0], axis=1)))
        X[k] = [0.5, -1.2, 0.0]  # a vertex pulled through the bud and out of its other side
    return X, T


@pytest.mark.parametrize("kind, match", [
    ("rim off the wall", "rim is off the wall"),
    ("not finite", "not finite"),
    ("degenerate", "degenerate"),
    ("inward", "oriented inward"),
    ("intersects", "inverted|intersects itself"),
])
def test_bad_surfaces_are_refused_naming_the_problem(kind, match):
    X, T = _bad(kind)
    with pytest.raises(BoundaryError, match=match):
        Surface(X, T)


def test_a_self_intersection_is_found():
    # Two hemispheres' worth of triangles: one surface that passes through another copy of itself.
    s = Surface.hemisphere(level=4)
    X, T = np.array(s.vertices), np.array(s.triangles)
    from ngslimb.curve.surface import triangle_intersections

    Y = X * 0.9 + [0.3, 0.0, 0.0]
    both = np.vstack([X, Y])
    assert triangle_intersections(both, np.vstack([T, T + len(X)]))
    assert not triangle_intersections(X, T)


def test_refined_splits_the_long_edges_on_the_surface_through_the_normals():
    s = Surface.hemisphere(level=4)
    fine = s.refined(0.0)  # every edge split: level 8's vertices, placed on Hermite curves
    assert len(fine.triangles) == 4 * len(s.triangles) and len(fine.rim) == 2 * len(s.rim)
    assert np.abs(fine.vertices[fine.rim, 0]).max() == 0.0
    # The new vertices lie near the sphere (the midpoints' sagitta), far nearer than the chords' midpoints.
    r = np.linalg.norm(fine.vertices, axis=1)
    assert np.abs(r - 1).max() < 0.02 < np.abs(np.linalg.norm(0.5 * (s.vertices[s.edges[:, 0]]
                                                                   + s.vertices[s.edges[:, 1]]), axis=1) - 1).max()
    assert abs(fine.volume - 2 * np.pi / 3) < 0.35 * abs(s.volume - 2 * np.pi / 3)
    L = np.linalg.norm(np.diff(s.vertices[s.edges], axis=1)[:, 0], axis=1)
    some = s.refined(0.99 * L.max())
    assert len(s.vertices) < len(some.vertices) < len(fine.vertices)
    assert s.refined(2 * L.max()) is s  # nothing that long: the same surface
