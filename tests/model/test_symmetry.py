"""The bodies an outline can be the section of (``shape.symmetry``): geometry without NGSolve."""

import math

import numpy as np
import pytest

import ngslimb as nl
from ngslimb.curve.boundary import Boundary
from ngslimb.curve.placement import redistribute
from ngslimb.errors import ParameterError
from ngslimb.model.symmetry import SYMMETRIES
from ngslimb.verify.convergence import fitted_order

AXI = SYMMETRIES["axisymmetric"]
PLANAR = SYMMETRIES["planar"]


def test_the_planar_measure_is_the_polygons_area():
    b = nl.shapes.three_bumps(M=48)
    assert PLANAR.measure(b.points) == b.area


def test_a_cone_has_a_third_of_its_cylinders_volume():
    """The outline (0, −1), (1, 0), (0, 1) sweeps a cone of radius 1 and height 1: π/3."""
    P = np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    assert AXI.measure(P) == pytest.approx(math.pi / 3, rel=1e-15)


def test_the_hemisphere_polygons_volume_converges_at_order_two():
    levels = np.array([16, 32, 64])
    err = [abs(AXI.measure(nl.shapes.semicircle(M=int(M)).points) - 2 * math.pi / 3) for M in levels]
    assert abs(fitted_order(1 / levels, err) - 2) <= 0.2  # the inscribed polygon misses O(h²)


def test_an_outline_of_revolution_needs_an_even_M_and_symmetry():
    assert AXI.check(nl.shapes.semicircle(M=16).points) is None
    assert "even M" in AXI.check(nl.shapes.semicircle(M=15).points)
    msg = AXI.check(nl.shapes.three_bumps(M=48).points)
    assert "symmetric about the axis" in msg and "mirror image" in msg
    assert PLANAR.check(nl.shapes.three_bumps(M=48).points) is None


def test_symmetrized_makes_exact_mirror_images_and_puts_the_tip_on_the_axis():
    P = nl.shapes.semicircle(M=16).points.copy()
    P[3] += (1e-9, 2e-9)
    P[8, 1] = 1e-12
    b = AXI.symmetrized(Boundary(P))
    np.testing.assert_array_equal(b.points[::-1] * (1, -1), b.points)
    assert b.points[8, 1] == 0.0
    same = AXI.symmetrized(b)
    assert same is b  # nothing to do: the same object (a run's state is not copied each step)


def test_point_management_keeps_the_outline_symmetric_with_an_even_M():
    b = nl.shapes.semicircle(M=16)

    def odd(bd):  # a manager that places 17 chords along the outline
        return redistribute(bd, M=17, mode="arclength", curve="spline"), True

    out, changed = AXI.managed(odd, "spline")(b)
    assert changed and out.M == 18
    np.testing.assert_allclose(out.points[::-1] * (1, -1), out.points, atol=0)
    assert PLANAR.managed(odd, "spline") is odd


def test_the_total_curvature_of_a_sphere_is_two_over_its_radius_up_to_the_tip():
    b = nl.shapes.semicircle(M=16, R0=2.0)
    c = b.curve("quintic")
    k = AXI.kappa(c.kappa, b.points, c.normal)
    np.testing.assert_allclose(k, 1.0, atol=5e-4)  # 1/R + 1/R
    assert k[8] == 2 * c.kappa[8]  # the limit ν_y / y → κ_m at the tip


def test_the_meridian_is_closed_by_the_wall_and_the_axis():
    P = nl.shapes.semicircle(M=16).points
    (n1, wall), (n2, axis) = AXI.closing(P, 20)
    assert (n1, n2) == ("gamma2", "axis")
    np.testing.assert_array_equal(wall[0], P[-1])
    np.testing.assert_array_equal(wall[-1], [0, 0])
    np.testing.assert_array_equal(axis[-1], P[8])
    assert len(wall) - 1 == 10 and len(axis) - 1 == 10
    ((name, line),) = PLANAR.closing(P, 20)
    assert name == "gamma2" and len(line) == 21


def test_a_body_of_revolution_refuses_the_flux_motion_with_the_reason():
    assert "volume of revolution" in AXI.refuses(motion="flux")
    assert PLANAR.refuses(motion="flux") is None
    assert AXI.refuses(tension="semi-implicit") is None


def test_an_unknown_symmetry_is_named():
    with pytest.raises(ParameterError, match="shape.symmetry"):
        SYMMETRIES.lookup("axisymetric")
