"""[units]: what one model length and time are; results, observed outlines and rates in them."""

import math

import numpy as np
import pytest

from ngslimb.curve.staged import read_outlines
from ngslimb.errors import ParameterError
from ngslimb.model.units import DIMENSIONS, Units

UM_H = Units(length=100.0, length_unit="µm", time=12.0, time_unit="h")


@pytest.mark.parametrize("dimension, factor, label", [
    ("1", 1.0, ""), ("length", 100.0, "µm"), ("area", 1e4, "µm²"), ("time", 12.0, "h"),
    ("rate", 1 / 12, "1/h"), ("velocity", 100 / 12, "µm/h"), ("diffusivity", 1e4 / 12, "µm²/h"),
    ("volume", 1e6, "µm³"),
])
def test_each_dimension_converts_and_is_named(dimension, factor, label):
    assert UM_H.factor(dimension) == pytest.approx(factor, rel=1e-15)
    assert UM_H.label(dimension) == label
    assert UM_H.physical(3.0, dimension) == pytest.approx(3.0 * factor, rel=1e-15)
    assert set(DIMENSIONS) == {"1", "length", "area", "volume", "time", "rate", "velocity",
                               "diffusivity"}


def test_the_models_own_units_are_not_named():
    assert not Units().named and Units(length_unit="µm").named and Units(time=2.0).named
    assert Units().label("rate") == "1/model time" and Units().label("length") == "model length"


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, True, "100"])
def test_a_scale_that_is_not_a_positive_number_is_refused(bad):
    with pytest.raises(ParameterError, match=r"units.length must be a positive number"):
        Units(length=bad)


def test_an_unknown_dimension_is_refused():
    with pytest.raises(ParameterError, match=r"unknown dimension 'speed' \(known: 1, length"):
        UM_H.factor("speed")


def test_outlines_in_micrometres_and_hours_round_trip_through_the_model_units(tmp_path):
    """µm and h in, model units in between, µm and h out: the same numbers, the stages at exact model times."""
    th = np.linspace(-np.pi / 2, np.pi / 2, 41)
    traced = {12.0 * k: np.c_[np.cos(th), np.sin(th)] * (100 + 7 * k) for k in (1, 2, 3)}  # radius in µm
    lines = ["t,x,y"] + [f"{t!r},{float(x)!r},{float(y)!r}" for t, Q in traced.items() for x, y in Q]
    (tmp_path / "s.csv").write_text("\n".join(lines) + "\n")
    obs = read_outlines(tmp_path / "s.csv", length=UM_H.length, time=UM_H.time, align=False)
    assert obs.times == [1.0, 2.0, 3.0]  # 36 h / 12 h is 3 exactly
    for k, t in enumerate(obs.times, start=1):
        back = obs.outlines[t][0] * UM_H.factor("length")
        assert np.abs(back - traced[UM_H.physical(t, "time")]).max() < 1e-12
        assert UM_H.physical(t, "time") == 12.0 * k


def test_an_outline_moved_off_the_wall_is_put_back_and_the_move_reported_in_model_units(tmp_path):
    th = np.linspace(-np.pi / 2, np.pi / 2, 61)
    Q = np.c_[np.cos(th), 0.8 * np.sin(th)]
    a = np.radians(4.0)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    moved = (Q @ R.T + [0.05, -0.02]) * 100  # turned by 4°, shifted by (5, −2) µm
    lines = ["t,x,y"] + [f"12.0,{float(x)!r},{float(y)!r}" for x, y in moved]
    (tmp_path / "s.csv").write_text("\n".join(lines) + "\n")
    obs = read_outlines(tmp_path / "s.csv", length=100.0, time=12.0)
    (report,) = obs.alignment
    assert abs(abs(report["angle_deg"]) - 4.0) < 1e-9
    back = obs.outlines[1.0][0]
    assert np.abs(back[[0, -1], 0]).max() < 1e-12  # both ends on the wall
    # The rigid motion back: the same outline up to a shift along the wall (the alignment keeps the base's middle).
    shift = back.mean(axis=0) - Q.mean(axis=0)
    assert abs(shift[0]) < 1e-12 and np.abs(back - shift - Q).max() < 1e-12
