"""Scene files: round trips, every error path, formulas, outlines, resume."""

import json

import numpy as np
import pytest

import ngslimb as nl
from ngslimb import ParameterError, Scene, scenes
from ngslimb.cli import main
from ngslimb.simulation.observers import Observer


@pytest.mark.parametrize("name", sorted(scenes.BUILTIN))
def test_builtin_scenes_round_trip_through_toml(tmp_path, name):
    sc = scenes.load(name)
    path = sc.write_toml(tmp_path / "s.toml")
    again = Scene.from_toml(path)
    assert again.to_dict() == sc.to_dict()
    assert again.to_toml() == sc.to_toml()


def test_formulas_and_lists_round_trip(tmp_path):
    sc = scenes.load("three-bumps").with_values(
        {"physics.S": "2*(1+x)*exp(-y**2)", "physics.f": [0, "0.1*sin(t)"], "output.velocity_times": [0, 0.1]}
    )
    again = Scene.from_toml(sc.write_toml(tmp_path / "s.toml"))
    assert again.physics["S"] == "2*(1+x)*exp(-y**2)" and again.physics["f"] == [0.0, "0.1*sin(t)"]
    assert again.output["velocity_times"] == [0.0, 0.1]


# -- bad values: one table for the Python API, the command line and scene files -----------
# (values changed in the semicircle scene, words the one-line error must contain, when it
# is found at the latest: "scene" by the Scene itself, so with_values and Scene.from_toml
# raise; "run" when the run is set up, before its first step — the shape's own checks and
# the mesh-size estimate; a Scene that checks these itself is fine too).
BAD_VALUES = [
    ({"numerics.dt": 0.0}, "numerics.dt", "scene"),
    ({"numerics.dt": -1e-3}, "numerics.dt", "scene"),
    ({"numerics.dt": "fast"}, "numerics.dt", "scene"),
    ({"numerics.t_end": 0}, "numerics.t_end", "scene"),
    ({"numerics.bogus": 1}, "numerics.bogus", "scene"),
    ({"numerics.element": "p7"}, "numerics.element", "scene"),
    ({"numerics.element": "taylor-hood", "numerics.order": 3}, "numerics.curved", "scene"),
    ({"numerics.integrator": "rk7"}, "numerics.integrator", "scene"),
    ({"numerics.rtol": 0.0}, "numerics.rtol", "scene"),
    ({"numerics.atol": -1.0}, "numerics.atol", "scene"),
    ({"numerics.min_gap": -0.1}, "numerics.min_gap", "scene"),
    ({"numerics.max_chord_change": -0.5}, "numerics.max_chord_change", "scene"),
    ({"numerics.max_chord_change": float("nan")}, "numerics.max_chord_change", "scene"),
    ({"numerics.curvature": "bezier"}, "numerics.curvature", "scene"),
    ({"numerics.kappa_at": "edges"}, "numerics.kappa_at", "scene"),
    ({"numerics.surface_tension": "implicit"}, "numerics.surface_tension", "scene"),
    ({"numerics.surface_tension": "semi-implicit", "numerics.integrator": "rk4"}, "euler", "scene"),
    ({"numerics.maxh": 1e-5}, "would make about", "run"),
    ({"physics.mu": 0}, "physics.mu", "scene"),
    ({"physics.mu": -1}, "physics.mu", "scene"),
    ({"physics.gamma": -1.0}, "physics.gamma", "scene"),
    ({"physics.gamma": 0.0}, "physics.gamma", "scene"),
    ({"physics.gamma": '__import__("os")'}, "physics.gamma", "scene"),
    ({"physics.S": -1.0}, "physics.S", "scene"),
    ({"physics.S": "2*z"}, "unknown name 'z'", "scene"),
    ({"output.figures": ["movie"]}, "output.figures", "scene"),
    ({"shape.kind": "hexagon"}, "shape.kind", "scene"),
    ({"shape.R1": 2}, "shape.R1", "scene"),
    ({"shape.numerics": 3}, "shape.numerics", "scene"),
    ({"shape.M": 3.5}, "shape.M", "scene"),
    ({"shape.M": 2}, "shape.M", "run"),
    ({"shape.R0": 0.0}, "shape.R0", "run"),
    ({"dt": 1}, "unknown key", "scene"),  # no section: not a key a scene file can hold
]
_VIAS = ("api", "cli", "toml")


def _toml(v) -> str:
    """A TOML literal (what ``--set`` parses and scene files hold)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return "[" + ", ".join(_toml(c) for c in v) + "]"


def _bad_value_cases():
    for values, words, when in BAD_VALUES:
        for via in _VIAS:
            if via == "toml" and any("." not in k for k in values):
                continue
            yield pytest.param(via, values, words, when, id=f"{via}-{'-'.join(f'{k}={v}' for k, v in values.items())}")


class _StartProbe(Observer):
    """Records whether the run got as far as starting its observers."""

    started = False

    def start(self, scene, resume):
        self.started = True


def _raises_before_the_run(scene):
    probe = _StartProbe()
    with pytest.raises(ParameterError) as err:
        nl.simulate(scene, t_end=0.005, observers=[probe])
    assert not probe.started
    return str(err.value)


@pytest.mark.parametrize("via, values, words, when", list(_bad_value_cases()))
def test_bad_value_is_a_one_line_error(tmp_path, capsys, via, values, words, when):
    if via == "cli":
        # As typed: strings bare (a value that is not a TOML literal is a string), the rest as TOML.
        sets = [a for k, v in values.items() for a in ("--set", f"{k}={v if isinstance(v, str) else _toml(v)}")]
        assert main(["run", "semicircle", *sets, "--out", str(tmp_path), "--quiet"]) == 2
        msg = capsys.readouterr().err.strip()
        assert not (tmp_path / "summary.json").exists()
    else:
        if via == "api":
            path, make = None, lambda: scenes.load("semicircle").with_values(values)
        else:
            sections = {"shape": {"kind": "semicircle"}}
            for k, v in values.items():
                section, key = k.split(".")
                sections.setdefault(section, {})[key] = v
            path = tmp_path / "bad.toml"
            path.write_text("".join(f"[{sec}]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in kv.items())
                                    for sec, kv in sections.items()))
            make = lambda: Scene.from_toml(path)  # noqa: E731
        try:
            scene = make()
        except ParameterError as err:
            msg = str(err)
            assert path is None or str(path) in msg, msg  # a scene file's error names the file
        else:
            assert when == "run", f"the Scene accepted {values}"
            msg = _raises_before_the_run(scene)
    assert words in msg and "\n" not in msg, msg


@pytest.mark.parametrize(
    "text, words",
    [
        ("[shape]\nkind = 'semicircle'\n[bogus]\nx = 1\n", "unknown section [bogus]"),
        ("[physics]\nmu = 1\n", "missing section [shape]"),
        ("[shape]\nM = 4\n", "shape.kind is required"),
        ("[shape\nkind = 'semicircle'\n", "not valid TOML"),
        ("[shape]\nkind = 'points'\nfile = 'missing.csv'\n", "missing.csv"),
        ("name = 3\n[shape]\nkind = 'semicircle'\n", "name"),
    ],
)
def test_scene_file_errors_name_the_file_and_key(tmp_path, text, words):
    # The file's structure; bad values in a well-formed file are BAD_VALUES above.
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as err:
        Scene.from_toml(path)
    msg = str(err.value)
    assert str(path) in msg and words in msg and "\n" not in msg, msg


def test_cli_reports_scene_file_errors_with_exit_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[shape]\nkind = 'semicircle'\n[numerics]\ndt = -1\n")
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.toml" in err and "numerics.dt" in err and len(err.splitlines()) == 1


def test_constant_formula_equals_constant(three_bumps_short):
    # Three steps with the constants as formulas against the shared run's state 3.
    r1 = three_bumps_short
    base = r1.scene.with_values({"numerics.t_end": 0.003})
    r2 = nl.simulate(base.with_values({"physics.S": "2 + 0*x*t", "physics.gamma": "0.5 + 0*s"}))
    assert r2.success and r2.nsteps == 3 and r1.steps[3] == 3
    assert np.abs(r1.boundaries[3] - r2.boundaries[-1]).max() < 1e-12
    assert r2.area_expected[-1] == pytest.approx(r1.area_expected[3], rel=1e-10)


def test_time_dependent_growth_law():
    # S = 2t: |Ω| grows as |Ω0| e^{t²}; S = 0 at t = 0, so the first step does not move.
    sc = scenes.load("semicircle").with_values(
        {"shape.M": 16, "physics.S": "2*t", "numerics.dt": 0.01, "numerics.t_end": 0.1}
    )
    res = nl.simulate(sc)
    assert res.success
    assert np.abs(res.boundaries[1] - res.boundaries[0]).max() < 1e-12
    law = res.area[0] * np.exp(res.t_all**2)
    assert np.abs(res.area / law - 1).max() < 2e-3
    assert np.abs(res.area_expected / law - 1).max() < 1e-3


def test_csv_outline_scene(tmp_path):
    th = np.linspace(-np.pi / 2, np.pi / 2, 41)
    P = np.c_[1.2 * np.cos(th), 0.8 * np.sin(th)]
    P[[0, -1], 0] = 0
    np.savetxt(tmp_path / "outline.csv", P, delimiter=",", header="x,y")
    (tmp_path / "bud.toml").write_text(
        "[shape]\nkind = 'points'\nfile = 'outline.csv'\nM = 24\nresample = true\n"
        "[numerics]\npreset = 'paper'\ndt = 0.005\nt_end = 0.01\n"
    )
    sc = Scene.from_toml(tmp_path / "bud.toml")
    res = nl.simulate(sc)
    assert res.success and res.boundaries.shape == (3, 25, 2)
    ch = np.linalg.norm(np.diff(res.boundaries[0], axis=0), axis=1)
    assert ch.max() / ch.min() < 1.02  # resampled to equal arc length


def test_run_writes_scene_that_reproduces_it(semicircle_cli_run, tmp_path):
    # The shared CLI run set physics.S = 1.5; its scene.toml, run again, gives the same run.
    out1, out2 = semicircle_cli_run.out, tmp_path / "b"
    assert semicircle_cli_run.code == 0
    assert main(["run", str(out1 / "scene.toml"), "--out", str(out2), "-q"]) == 0
    with np.load(out1 / "boundaries.npz") as a, np.load(out2 / "boundaries.npz") as b:
        assert len(a["points"]) == 11 and np.array_equal(a["points"], b["points"])
    assert Scene.from_toml(out2 / "scene.toml").physics["S"] == 1.5


def test_resume_equals_uninterrupted(three_bumps_short):
    full = three_bumps_short
    sc = full.scene
    part = nl.simulate(sc, callback=lambda st: st.nsteps < 5)
    assert part.status == "stopped" and part.nsteps == 5
    rest = nl.simulate(sc, resume=part.checkpoint)
    assert rest.success and rest.nsteps == full.nsteps == 20
    assert np.array_equal(rest.boundaries[-1], full.boundaries[-1])
    assert rest.area_expected[-1] == pytest.approx(full.area_expected[-1], rel=1e-14)


def test_cli_resume_continues_a_stopped_run(semicircle_cli_run, tmp_path):
    full = semicircle_cli_run.out  # the uninterrupted run: 10 steps
    out = tmp_path / "run"
    # A run stopped after 4 steps: the same scene with t_end cut short leaves its checkpoint.
    from ngslimb.output.checkpoint import Checkpointer
    from ngslimb.output.writer import RunWriter

    sc = Scene.from_toml(full / "scene.toml")
    out.mkdir()
    sc.write_toml(out / "scene.toml")
    o = sc.output
    nl.simulate(sc, callback=lambda st: st.nsteps < 4,
                observers=[RunWriter(out, figures=o["figures"], animation=o["animation"]), Checkpointer(out)])
    assert main(["run", "--resume", str(out), "-q"]) == 0
    s_full = json.loads((full / "summary.json").read_text())
    s_res = json.loads((out / "summary.json").read_text())
    assert s_res["status"] == "finished" and s_res["steps"] == s_full["steps"] == 10
    assert s_res["endpoints"] == s_full["endpoints"]
    with np.load(out / "boundaries.npz") as a, np.load(full / "boundaries.npz") as b:
        assert np.array_equal(a["step"], b["step"]) and np.array_equal(a["points"], b["points"])
    rows = (out / "diagnostics.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 11  # header and states 0..10, none twice


def test_scenes_command_lists_and_prints(capsys):
    assert main(["scenes"]) == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in scenes.BUILTIN)
    assert main(["scenes", "tip-growth"]) == 0
    text = capsys.readouterr().out
    assert "[physics]" in text and "exp(" in text
