"""The skin of a 3D bud bent through its vertex normals (``ngslimb.mesh.volume.curve_skin``)."""

import numpy as np
import pytest

from ngslimb.curve.surface import Surface
from ngslimb.fem.stokes3d import Stokes3D
from ngslimb.mesh.volume import mesh_volume
from ngslimb.model.physics3d import Physics3D
from ngslimb.verify.convergence import fitted_order

ng = pytest.importorskip("ngsolve")


def _error(level, element, curved):
    """The area-weighted L² error of v·ν at the skin's vertices, uniform growth of the unit hemisphere (S = 2)."""
    s = Surface.hemisphere(level=level)
    vm = mesh_volume(s, curved=curved)
    vn = Stokes3D(Physics3D(mu=1, S=2, gamma=1), element=element, skin="free-surface").solve(vm).normal_velocity(
        s.vertex_normals)
    A = s.vertex_areas
    return float(np.sqrt(np.sum(A * (vn - 2 / 3) ** 2) / A.sum()))


@pytest.mark.slow
def test_the_bent_skin_is_the_circle_through_its_vertices_to_second_order():
    s = Surface.hemisphere(level=6)
    vm = mesh_volume(s, curved=True)
    # The skin's area on the curved mesh, against the flat facets': the sphere's 2π from below, far closer.
    curved = ng.Integrate(1, vm.mesh, definedon=vm.mesh.Boundaries("gamma1"))
    assert abs(curved - 2 * np.pi) < 0.1 * abs(s.area - 2 * np.pi)


def test_taylor_hood_on_the_bent_skin_converges_at_order_two_and_a_half():
    """Between the normals' h² and the P2 geometry's h³: measured 2.58 and 2.51 (levels 4–8, 8–12)."""
    levels = np.array([4, 8, 12])
    err = [_error(int(k), "taylor-hood", True) for k in levels]
    assert abs(fitted_order(1 / levels, err) - 2.5) <= 0.3
    assert err[1] < 0.1 * _error(8, "taylor-hood", False)  # the flat skin's is 0.075
