"""The volume mesh of a 3D bud (ngslimb.mesh.volume): of the surface it was made from, its boundaries named,
the surface's vertices first; a bad surface is refused before Netgen sees it."""

import numpy as np
import pytest

from ngslimb.curve.surface import Surface
from ngslimb.errors import BoundaryError
from ngslimb.mesh.volume import mesh_volume, wall_disc


def test_the_mesh_fills_the_surface_exactly():
    import ngsolve as ng

    s = Surface.hemisphere(level=4)
    vm = mesh_volume(s)
    assert set(vm.mesh.GetBoundaries()) == {"gamma1", "gamma2"}
    # Flat faces: the tetrahedra fill exactly the volume under Γ1.
    assert ng.Integrate(1, vm.mesh) == pytest.approx(s.volume, rel=1e-12)
    assert ng.Integrate(1, vm.mesh, definedon=vm.mesh.Boundaries("gamma1")) == pytest.approx(s.area, rel=1e-12)
    assert np.array_equal(vm.coordinates[vm.vertex_of], s.vertices)
    assert vm.timings["meshing"] > 0


def test_the_wall_disc_is_outward_and_keeps_the_rim():
    phi = 2 * np.pi * np.arange(24) / 24
    pts, tri = wall_disc(np.c_[np.cos(phi), np.sin(phi)])
    a, b, c = pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    assert np.all(cross < 0)  # normal −e_x, out of the bud
    assert 0.5 * np.abs(cross).sum() == pytest.approx(24 / 2 * np.sin(2 * np.pi / 24), rel=1e-12)


def test_a_moved_mesh_keeps_its_tetrahedra():
    import ngsolve as ng

    vm = mesh_volume(Surface.hemisphere(level=3))
    moved = vm.with_vertices(2.0 * vm.coordinates)
    assert ng.Integrate(1, moved.mesh) == pytest.approx(8 * ng.Integrate(1, vm.mesh), rel=1e-12)
    assert np.array_equal(moved.tets, vm.tets)


def test_a_bad_surface_is_refused_before_meshing():
    s = Surface.hemisphere(level=3)
    X = np.array(s.vertices)
    X[s.rim[0], 0] = 0.1
    with pytest.raises(BoundaryError, match="rim is off the wall"):
        mesh_volume(Surface(X, s.triangles, validate=False))
