"""The physics section checked without NGSolve (ngslimb.model.physics): S < 0 is resorption."""

import numpy as np
import pytest

import ngslimb as nl
from ngslimb.errors import ParameterError
from ngslimb.model.physics import check_physics, resorption

HALF_DISC = np.c_[np.cos(np.linspace(-np.pi / 2, np.pi / 2, 33)), np.sin(np.linspace(-np.pi / 2, np.pi / 2, 33))]


def test_a_constant_negative_S_is_refused_naming_resorption():
    with pytest.raises(ParameterError, match=r"physics.S must be >= 0, got -1.0 \(a constant S < 0 resorbs"):
        check_physics(1.0, -1.0, 1.0, (0.0, 0.0))


def test_a_formula_negative_in_the_bud_says_how_negative_and_where():
    line = resorption("2 - 3*exp(-((x-1)**2 + y**2)/0.05)", HALF_DISC, (0.0, 0.5))
    assert line.startswith("physics.S is negative in Ω (down to -1 at (1, 0), t = 0)")
    # Negative only later: found at t_end.
    assert "t = 1" in resorption("1 - 2*t", HALF_DISC, (0.0, 1.0))


@pytest.mark.parametrize("S", [2.0, "2 + x", "x*x", "1 - t", "0.5 + fgf", "sqrt(x - 10)"])
def test_growth_alone_or_what_cannot_be_sampled_says_nothing(S):
    assert resorption(S, HALF_DISC, (0.0, 0.4), fields=("fgf",)) is None


def test_outside_the_bud_does_not_count():
    # Negative only for x > 1: beyond the half disc's rim (its points sit at x <= 1).
    assert resorption("1.05 - x", HALF_DISC, (0.0,)) is None


def test_a_scene_warns_of_resorption():
    sc = nl.scenes.load("semicircle").with_values({"physics.S": "2 - 3*exp(-((x-1)**2 + y**2)/0.05)"})
    assert any("physics.S is negative in Ω" in w for w in sc.warnings)
    assert not nl.scenes.load("tip-growth").warnings
