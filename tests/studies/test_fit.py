"""Fitting a growth law to observed outlines (ngslimb.studies.fit): known parameters recovered, bad input refused."""

import json

import numpy as np
import pytest

pytest.importorskip("ngsolve")

import ngslimb as nl
from ngslimb.errors import ParameterError
from ngslimb.verify.distance import curve_samples

SPEC = dict(name="bud", shape={"kind": "half-ellipse", "M": 12, "a": 1.3, "b": 1.0},
            physics={"mu": 1.0, "S": "{a}", "gamma": 1.0},
            numerics={"preset": "paper", "dt": 0.01, "t_end": 0.1, "n_axis": 6})


def _observed(S, gamma, seed, noise, times=(0.05, 0.1), spec=SPEC):
    """Outlines made by the tool from known parameters: the run's smooth curve, densely traced, with noise."""
    sc = nl.Scene(**{**spec, "physics": {"mu": 1.0, "S": S, "gamma": gamma}, "output": {"times": list(times)}})
    res = nl.simulate(sc)
    rng = np.random.default_rng(seed)
    out = {}
    for t in times:
        Q = curve_samples(res.boundary_at_time(t), 300)
        out[t] = Q + rng.normal(0.0, noise, Q.shape)
    return out


def test_a_known_growth_rate_is_recovered_within_its_uncertainty(tmp_path):
    f = nl.fit(SPEC, _observed(2.0, 1.0, seed=1, noise=1e-3), {"a": (1.5, 0.5, 4.0)}, cache=tmp_path / "c.json")
    assert f.success and f.names == ["a"] and not f.undetermined
    assert abs(f.values[0] - 2.0) <= 3 * f.stderr[0] and 0 < f.stderr[0] < 0.02
    assert [p["t"] for p in f.per_time] == [0.05, 0.1] and f.rms < 3e-3
    assert f.scene.physics["S"] == pytest.approx(f.values[0]) and f.scene.output["times"] == [0.05, 0.1]
    out = nl.save_fit(f, tmp_path / "fit")
    data = json.loads((out / "fit.json").read_text())
    assert data["values"] == [pytest.approx(f.values[0])] and nl.Scene.from_toml(out / "fitted.toml").name == "bud"
    # Every evaluation is in the cache: the same fit again runs nothing new.
    n = len(json.loads((tmp_path / "c.json").read_text())["evaluations"])
    again = nl.fit(SPEC, _observed(2.0, 1.0, seed=1, noise=1e-3), {"a": (1.5, 0.5, 4.0)}, cache=tmp_path / "c.json")
    assert len(json.loads((tmp_path / "c.json").read_text())["evaluations"]) == n
    assert again.values[0] == pytest.approx(f.values[0])


@pytest.mark.parametrize("unknowns, spec, message", [
    ({"a": (1.5, 0.5, 4.0), "b": (1.0, 0.0, 2.0)}, SPEC, r"unknown 'b' appears in no value of the scene"),
    ({}, SPEC, r"the scene's \{a\} is not among the unknowns"),
    ({"a": (5.0, 0.5, 4.0)}, SPEC, r"unknown a: its start 5 is not inside its bounds \(0.5, 4\)"),
    ({"a": (1.0, 2.0, 1.0)}, SPEC, r"unknown a: a finite start and lo < hi"),
])
def test_bad_unknowns_are_refused_in_one_line(unknowns, spec, message):
    with pytest.raises(ParameterError, match=message):
        nl.fit(spec, {0.1: np.c_[np.zeros(3), np.arange(3.0)]}, unknowns)


def test_no_observed_outline_is_refused():
    with pytest.raises(ParameterError, match="no observed outline"):
        nl.fit(SPEC, {}, {"a": (1.5, 0.5, 4.0)})


@pytest.mark.slow  # 6 fits of two unknowns: about a minute
def test_the_uncertainties_cover_the_truth_over_seeds():
    spec = {**SPEC, "physics": {"mu": 1.0, "S": "{a}", "gamma": "{g}"}}
    inside = []
    for seed in range(6):
        f = nl.fit(spec, _observed(2.0, 1.0, seed=seed, noise=2e-3, spec=spec), {"a": (1.5, 0.5, 4.0),
                                                                                  "g": (0.6, 0.1, 5.0)})
        assert f.success
        inside.append(np.abs(f.values - [2.0, 1.0]) <= 2 * f.stderr)
    inside = np.array(inside)
    # Two standard errors: 95 % if the linearised errors are right; at least 4 of 6 per unknown.
    assert inside.sum(axis=0).min() >= 4, inside


def test_a_fit_out_of_runs_ends_with_its_best_run_and_says_so():
    f = nl.fit(SPEC, _observed(2.0, 1.0, seed=1, noise=1e-3), {"a": (1.2, 0.5, 4.0)}, max_evaluations=4)
    assert not f.success and "stopped at max_evaluations = 4: the best run so far" in f.message
    # The best of the runs allowed (the Jacobian at the result, for the uncertainty, comes after them).
    best = min((e for e in f.evaluations[:4] if e["status"] == "finished"), key=lambda e: e["rms"])
    assert f.values[0] == pytest.approx(best["values"][0]) and np.isfinite(f.stderr[0])


def test_each_outlines_place_is_fitted_with_the_unknowns():
    """Outlines traced 3 % of the bud's size off the body wall (and turned by 1°): fitted in place, the rate
    is recovered and the move found; kept where they are, the rate is pulled off by many standard errors."""
    a = np.radians(1.0)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    obs = {t: Q @ R.T + [0.03, 0.0] for t, Q in _observed(2.0, 1.0, seed=2, noise=1e-3, times=(0.05,)).items()}
    rigid = nl.fit(SPEC, obs, {"a": (1.5, 0.5, 4.0)})
    kept = nl.fit(SPEC, obs, {"a": (1.5, 0.5, 4.0)}, register="none")
    assert rigid.registration == "rigid" and abs(rigid.values[0] - 2.0) <= 3 * rigid.stderr[0]
    assert abs(kept.values[0] - 2.0) > 5 * kept.stderr[0]
    for row in rigid.per_time:
        # The motion back: the shift (and the turn about the base's middle, which moves it too) undone.
        assert abs(row["registration"]["angle_deg"] + 1.0) < 0.1 and abs(row["registration"]["dx"] + 0.03) < 5e-3
        assert row["mean"] < 2e-3  # the outline in its fitted place: the noise alone
    with pytest.raises(ParameterError, match="register must be 'rigid' or 'none', got 'affine'"):
        nl.fit(SPEC, obs, {"a": (1.5, 0.5, 4.0)}, register="affine")


def test_an_unknown_of_known_dimension_comes_out_in_the_scenes_units():
    spec = {**SPEC, "units": {"length": 100.0, "length_unit": "µm", "time": 12.0, "time_unit": "h"}}
    unknowns = {"a": (1.5, 0.5, 4.0)}  # the whole of physics.S: a rate, known without being told
    f = nl.fit(spec, {0.05: _observed(2.0, 1.0, seed=1, noise=1e-3)[0.05]}, unknowns)
    (p,) = f.physical
    assert p["unit"] == "1/h" and p["value"] == pytest.approx(f.values[0] / 12)
    assert p["stderr"] == pytest.approx(f.stderr[0] / 12) and f.to_json()["units"]["time_unit"] == "h"
    with pytest.raises(ParameterError, match="unknown a: dimension 'speed' is none of 1, length"):
        nl.fit(spec, {0.05: np.c_[np.zeros(3), np.arange(3.0)]}, {"a": (1.5, 0.5, 4.0, "speed")})


def test_a_fit_whose_start_fails_says_so_and_is_not_a_success():
    spec = {**SPEC, "numerics": {**SPEC["numerics"], "max_chord_change": 1e-4}}  # every step refused
    f = nl.fit(spec, _observed(2.0, 1.0, seed=1, noise=1e-3), {"a": (1.5, 0.5, 4.0)})
    assert not f.success and f.message.startswith("the run at the result failed (") and "start where" in f.message
    assert f.per_time == []


def test_a_fields_diffusivity_or_decay_named_alone_has_its_dimension():
    from ngslimb.studies.fit import Unknown, _template, _with_dimension

    spec = {**SPEC, "physics": {"S": "0.5 + {b}*c"},
            "fields": {"c": {"D": "{D}", "decay": "{k}", "production": "{p}"}}}
    template = _template(spec, ["b", "D", "k", "p"])
    dims = {n: _with_dimension(Unknown(n, 1.0), template).dimension for n in ("b", "D", "k", "p")}
    # b is a part of a formula and p a production (of a concentration in no unit): no dimension known.
    assert dims == {"b": "", "D": "diffusivity", "k": "rate", "p": ""}
