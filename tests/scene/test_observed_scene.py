"""A scene's [units] and output.observed: read with the scene, landed on by the run, compared in summary.json."""

import json

import numpy as np
import pytest

pytest.importorskip("ngsolve")

import ngslimb as nl
from ngslimb.errors import ParameterError
from ngslimb.output.summary import summary

TOML = """name = "bud"
[shape]
kind = "semicircle"
M = 12
[physics]
S = 1.0
[numerics]
preset = "paper"
dt = 0.02
t_end = 0.1
n_axis = 6
[output]
observed = "stages.csv"
figures = []
vtk = false
animation = false
[units]
length = 100.0
length_unit = "µm"
time = 12.0
time_unit = "h"
"""


def _write(tmp_path, hours=(0.48, 1.2), radius_um=None):
    """stages.csv: half circles traced in µm at the given hours (the exact growth of S = 1 by default)."""
    th = np.linspace(-np.pi / 2, np.pi / 2, 200)
    lines = ["t,x,y"]
    for h in hours:
        R = radius_um if radius_um is not None else 100 * np.exp(0.5 * h / 12)
        lines += [f"{h!r},{float(R * np.cos(a))!r},{float(R * np.sin(a))!r}" for a in th]
    (tmp_path / "stages.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / "bud.toml").write_text(TOML)
    return tmp_path / "bud.toml"


def test_the_scene_reads_its_observations_in_its_units_and_lands_on_their_times(tmp_path):
    sc = nl.Scene.from_toml(_write(tmp_path))
    assert sc.make_units().label("rate") == "1/h" and sc.observed().times == [0.04, 0.1]
    assert sc.output_times == [0.04, 0.1]
    # Its file is the scene it ran: [units] and the observed file (made absolute) written back.
    again = nl.Scene.from_toml(sc.write_toml(tmp_path / "again.toml"))
    assert dict(again.units) == dict(sc.units) and again.output["observed"] == str(tmp_path / "stages.csv")
    res = nl.simulate(sc)
    data = summary(res)
    seen = data["observed"]
    assert [r["t"] for r in seen["per_time"]] == [0.04, 0.1] and not seen["not_reached"]
    # Forward Euler's growth against the exact one: about 1e-3 of the radius off, in µm.
    assert all(0.002 < r["mean_phys"] < 0.1 and r["max_phys"] < 0.2 for r in seen["per_time"]), seen
    phys = data["physical"]
    assert phys["t_end"] == pytest.approx(1.2) and phys["S"] == pytest.approx(1 / 12)
    assert phys["base"] == pytest.approx(100 * (data["endpoints"][1][1] - data["endpoints"][0][1]))
    assert phys["unit"] == {"t_end": "h", "endpoints": "µm", "area": "µm²", "base": "µm", "S": "1/h",
                            "base_rate": "1/h", "gamma_over_mu": "µm/h"}
    json.dumps(data)  # all of it JSON


def test_a_run_that_stops_early_says_which_observed_times_it_did_not_reach(tmp_path):
    sc = nl.Scene.from_toml(_write(tmp_path)).with_values({"numerics.time_limit": 1e-9})
    res = nl.simulate(sc)
    assert res.status == "stopped"
    seen = summary(res)["observed"]
    assert seen["not_reached"] == [0.04, 0.1] and seen["per_time"] == []


@pytest.mark.parametrize("change, message", [
    (lambda p: _write(p, hours=(0.48, 2.4)), r"output.observed .*stages.csv: observed at t = 0.2 \(2.4 h\), outside "
                                              r"the run \[0, numerics.t_end = 0.1\]"),
    (lambda p: (_write(p), (p / "stages.csv").write_text("t,x,y\n1.2,0,1\n0.6,1,0\n0.6,0,-1\n")),
     r"output.observed: .*stages.csv, line 3: t = 0.6 comes after t = 1.2"),
    (lambda p: (_write(p), (p / "bud.toml").write_text(TOML.replace("length = 100.0", "length = -1.0"))),
     r"units.length must be a positive number"),
    (lambda p: (_write(p), (p / "bud.toml").write_text(TOML.replace("time_unit", "time_units"))),
     r"unknown key units.time_units \(did you mean 'time_unit'\?\)"),
])
def test_bad_observations_or_units_are_refused_in_one_line(tmp_path, change, message):
    change(tmp_path)
    with pytest.raises(ParameterError, match=message) as exc:
        nl.Scene.from_toml(tmp_path / "bud.toml")
    assert "\n" not in str(exc.value)


def test_units_are_set_like_any_key():
    sc = nl.Scene("s", shape={"kind": "semicircle", "M": 8}).with_values({"units.length": 250.0,
                                                                         "units.length_unit": "µm"})
    assert sc.make_units().physical(1.0, "area") == 250.0 ** 2 and sc.make_units().label("area") == "µm²"
