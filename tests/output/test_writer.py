"""Run output (ngslimb.output.writer): the CSV, the VTU series, the saved files and the figures of a run."""

import json
import logging
import math
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import ngslimb as nl
from ngslimb.errors import ParameterError
from ngslimb.output import figures
from ngslimb.output.boundaries import merge_boundaries, read_boundaries
from ngslimb.output.diagnostics import read_diagnostics
from ngslimb.output.figures import redraw
from ngslimb.output.vtk import read_pvd
from ngslimb.output.writer import RunWriter, _pvd_from_files
from ngslimb.simulation.observers import COLUMNS, Observer

PNGS = ("boundary.png", "mesh.png", "velocity.png", "area.png")


def tiny_scene():
    # Four Euler steps of a coarse semicircle: states 0..4, a few tens of ms each.
    return nl.scenes.load("semicircle").with_values({"shape.M": 12, "numerics.t_end": 0.02, "numerics.dt": 0.005})


class PvdProbe(Observer):
    """Reads the index after the writer has seen each state: it must parse at any moment."""

    def __init__(self, out):
        self.out, self.counts = out, []

    def frame(self, frame):
        self.counts.append(len(read_pvd(self.out / "solution.pvd")))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    probe = PvdProbe(out)
    res = nl.simulate(tiny_scene(), observers=[RunWriter(out, vtk_every=2), probe])
    return out, res, probe


@pytest.fixture(scope="module")
def failed(failing_run):
    # conftest.failing_run: Δt far too large for the neck between the bumps, Γ1 crosses
    # itself at step 3; written by the CLI's RunWriter with vtk_every = 3.
    return failing_run.out, failing_run.result


def assert_files(out, names, magic):
    for name in names:
        data = (out / name).read_bytes()
        assert data.startswith(magic) and len(data) > 1000, name


def test_csv_has_a_row_per_state_with_finite_values(run):
    out, res, _ = run
    assert res.status == "finished" and res.nsteps == 4
    lines = (out / "diagnostics.csv").read_text().splitlines()
    assert lines[0] == ",".join(COLUMNS)
    d = read_diagnostics(out / "diagnostics.csv")
    assert list(d) == list(COLUMNS)
    np.testing.assert_array_equal(d["step"], np.arange(res.nsteps + 1))
    for name, col in d.items():
        assert np.all(np.isfinite(col)), name
    np.testing.assert_allclose(d["t"], res.t_all, rtol=0, atol=1e-15)
    np.testing.assert_allclose(d["area"], res.area, rtol=1e-15)
    np.testing.assert_allclose(d["area_expected"], res.area_expected, rtol=1e-15)
    np.testing.assert_array_equal(d["vertices"], res.mesh_vertices)
    assert d["dt"][-1] == 0 and np.all(d["dt"][:-1] == 0.005)
    # a semicircle of radius ≈ 1 has |κ| ≈ 1 and 12 equal chords of ≈ π/12
    assert np.all(np.abs(d["max_abs_kappa"] - 1) < 0.02)
    np.testing.assert_allclose(d["min_chord"], d["max_chord"], rtol=1e-12)


def test_vtu_series_and_pvd_index(run):
    out, _, probe = run
    names = sorted(p.name for p in (out / "vtk").iterdir())
    assert names == ["step_000000.vtu", "step_000002.vtu", "step_000004.vtu"]
    root = ET.parse(out / "solution.pvd").getroot()
    entries = [(float(ds.get("timestep")), ds.get("file")) for ds in root.iter("DataSet")]
    assert [f for _, f in entries] == [f"vtk/{n}" for n in names]
    np.testing.assert_allclose([t for t, _ in entries], [0.0, 0.01, 0.02], atol=1e-15)
    for t, f in entries:
        grid = ET.parse(out / f).getroot()
        arrays = {a.get("Name"): a for a in grid.iter("DataArray")}
        assert {"velocity", "pressure", "time"} <= set(arrays)
        assert float(arrays["time"].text) == pytest.approx(t, abs=1e-15)
    assert not list(out.glob("*.tmp"))
    assert probe.counts == [1, 1, 2, 2, 3]


def test_a_growing_pvd_index_is_what_write_pvd_writes_at_once(tmp_path):
    from ngslimb.output.vtk import PVDIndex, write_pvd

    entries = [(0.0, "vtk/step_000000.vtu"), (0.015000000000000001, "vtk/a&b.vtu")]
    index = PVDIndex(tmp_path / "grown.pvd")
    for t, f in entries:
        index.add(t, f)
        assert not list(tmp_path.glob("*.tmp"))  # replaced atomically
    write_pvd(tmp_path / "ref.pvd", entries)
    assert read_pvd(tmp_path / "grown.pvd") == read_pvd(tmp_path / "ref.pvd") == entries
    assert (tmp_path / "grown.pvd").read_text() == (tmp_path / "ref.pvd").read_text()


def test_summary_boundaries_and_figures(run):
    out, res, _ = run
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "finished" and s["steps"] == 4
    b = read_boundaries(out / "boundaries.npz")
    np.testing.assert_array_equal(b["step"], res.steps)
    np.testing.assert_array_equal(b["points"], res.boundaries)
    assert_files(out, PNGS, b"\x89PNG\r\n\x1a\n")
    assert_files(out, ["growth.gif"], b"GIF89a")
    from PIL import Image

    with Image.open(out / "growth.gif") as gif:
        assert gif.n_frames == len(res.t)


def test_failed_run_keeps_everything_it_reached(failed):
    out, res = failed
    assert res.status == "failed" and "step 3" in res.message
    d = read_diagnostics(out / "diagnostics.csv")
    np.testing.assert_array_equal(d["step"], [0, 1, 2])
    assert np.all(np.isfinite(np.array([d[c] for c in COLUMNS])))
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and s["message"] == res.message
    np.testing.assert_array_equal(read_boundaries(out / "boundaries.npz")["step"], [0, 1, 2])
    # the last state is due in the VTU series even though it is not a multiple of vtk_every (3)
    assert res.scene.output["vtk_every"] == 3
    assert [f for _, f in read_pvd(out / "solution.pvd")] == ["vtk/step_000000.vtu", "vtk/step_000002.vtu"]
    assert sorted(p.name for p in (out / "vtk").iterdir()) == ["step_000000.vtu", "step_000002.vtu"]
    assert_files(out, PNGS, b"\x89PNG\r\n\x1a\n")
    assert_files(out, ["growth.gif"], b"GIF89a")


@pytest.mark.slow  # the default suite's CPU budget
def test_redraw_rewrites_figures_from_files(run, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(run[0], out)
    for name in PNGS + ("growth.gif",):
        (out / name).unlink()
    written = redraw(out, tiny_scene())
    assert sorted(p.name for p in written) == sorted(PNGS + ("growth.gif",))
    assert_files(out, PNGS, b"\x89PNG\r\n\x1a\n")


def test_redraw_reads_scene_toml(run, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(run[0], out)
    tiny_scene().write_toml(out / "scene.toml")
    (out / "mesh.png").unlink()
    written = redraw(out, figures=("mesh",), animation=False)
    assert [p.name for p in written] == ["mesh.png"]
    assert_files(out, ["mesh.png"], b"\x89PNG\r\n\x1a\n")


def test_redraw_without_scene_skips_what_needs_solving(run, tmp_path, caplog):
    out = tmp_path / "copy"
    shutil.copytree(run[0], out)
    (out / "scene.toml").unlink()  # the writer leaves the scene it ran
    with caplog.at_level(logging.INFO, logger="ngslimb.output"):
        written = redraw(out, animation=False)
    assert sorted(p.name for p in written) == ["area.png", "boundary.png"]
    assert "scene.toml" in caplog.text and "mesh.png not drawn" in caplog.text


def test_redraw_needs_boundaries(tmp_path):
    with pytest.raises(ParameterError, match="boundaries.npz"):
        redraw(tmp_path)


def test_figure_errors_are_logged_not_raised(tmp_path, monkeypatch, caplog):
    def broken(*args, **kwargs):
        raise RuntimeError("no ink")

    monkeypatch.setattr(figures, "plot_boundaries", broken)
    scene = tiny_scene().with_values({"numerics.t_end": 0.005})
    with caplog.at_level(logging.WARNING, logger="ngslimb.output"):
        nl.simulate(scene, observers=[RunWriter(tmp_path, figures=("boundary", "area"), animation=False)])
    assert "boundary.png not written: RuntimeError: no ink" in caplog.text
    assert (tmp_path / "summary.json").exists() and (tmp_path / "area.png").exists()
    assert not (tmp_path / "boundary.png").exists()


def test_merge_boundaries_drops_duplicate_steps():
    P = np.zeros((6, 5, 2)) + np.arange(6)[:, None, None]
    old = {"t": np.array([0.0, 0.1, 0.2]), "step": np.array([0, 1, 2]), "points": P[:3]}
    Pn = P[2:].copy()
    Pn[0] += 0.5  # the resumed run's copy of step 2, told apart from the earlier run's
    new = {"t": np.array([0.2, 0.3, 0.4, 0.5]), "step": np.array([2, 3, 4, 5]), "points": Pn}
    m = merge_boundaries(old, new)
    np.testing.assert_array_equal(m["step"], [0, 1, 2, 3, 4, 5])
    np.testing.assert_array_equal(m["t"], [0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    # the checkpoint state is the earlier run's; the rest follow in order
    np.testing.assert_array_equal(m["points"][:, 0, 0], [0, 1, 2.0, 3, 4, 5])
    assert m["points"].shape == (6, 5, 2)
    # Point management may change M: the narrower histories are padded with NaN rows.
    m = merge_boundaries(old, {"t": [0.3], "step": [3], "points": np.ones((1, 7, 2))})
    assert m["points"].shape == (4, 7, 2) and list(m["npoints"]) == [5, 5, 5, 7]
    assert np.isnan(m["points"][0, 5:]).all() and np.isfinite(m["points"][3]).all()
    with pytest.raises(ParameterError):
        merge_boundaries(old, {"t": [0.3], "step": [3], "points": np.zeros((1, 7, 3))})


def test_resumed_run_appends(tmp_path):
    scene = tiny_scene()
    first = nl.simulate(scene, observers=[RunWriter(tmp_path, vtk_every=2, figures=(), animation=False)],
                        callback=lambda stepper: stepper.nsteps < 2)
    assert first.status == "stopped" and first.nsteps == 2
    initial_mesh = json.loads((tmp_path / "summary.json").read_text())["mesh"]["initial"]
    res = nl.simulate(scene, resume=first.checkpoint,
                      observers=[RunWriter(tmp_path, vtk_every=2, append=True, figures=("boundary", "mesh"),
                                           animation=False)])
    assert res.status == "finished" and res.nsteps == 4
    lines = (tmp_path / "diagnostics.csv").read_text().splitlines()
    assert lines.count(",".join(COLUMNS)) == 1 and lines[0] == ",".join(COLUMNS)
    d = read_diagnostics(tmp_path / "diagnostics.csv")
    np.testing.assert_array_equal(d["step"], [0, 1, 2, 3, 4])
    b = read_boundaries(tmp_path / "boundaries.npz")
    np.testing.assert_array_equal(b["step"], [0, 1, 2, 3, 4])
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["steps"] == 4 and s["mesh"]["initial"] == initial_mesh and s["resumed_from_step"] == 2
    assert [f for _, f in read_pvd(tmp_path / "solution.pvd")] == [
        "vtk/step_000000.vtu", "vtk/step_000002.vtu", "vtk/step_000004.vtu"]
    # The figures of the resumed run are drawn from the whole history, the first run drew none.
    assert_files(tmp_path, ["boundary.png", "mesh.png"], b"\x89PNG\r\n\x1a\n")
    assert not (tmp_path / "velocity.png").exists()


def test_append_drops_a_half_written_row(tmp_path):
    path = tmp_path / "diagnostics.csv"
    header = ",".join(COLUMNS)
    row = "0," + ",".join(["1.0"] * (len(COLUMNS) - 1))
    path.write_text(f"{header}\n{row}\n1,0.005,0.0")
    assert len(read_diagnostics(path)["step"]) == 1  # a short row is ignored on reading
    w = RunWriter(tmp_path, append=True)
    w.start(tiny_scene(), None)
    w._csv.close()
    assert path.read_text() == f"{header}\n{row}\n"


def test_append_refuses_other_columns(tmp_path):
    (tmp_path / "diagnostics.csv").write_text("step,t\n0,0.0\n")
    with pytest.raises(ParameterError, match="columns"):
        RunWriter(tmp_path, append=True).start(tiny_scene(), None)


def test_pvd_rebuilt_from_vtu_files_when_missing(run, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(run[0], out)
    (out / "solution.pvd").unlink()
    entries = _pvd_from_files(out)
    assert [f for _, f in entries] == ["vtk/step_000000.vtu", "vtk/step_000002.vtu", "vtk/step_000004.vtu"]
    assert all(math.isclose(t, s, abs_tol=1e-15) for (t, _), s in zip(entries, [0.0, 0.01, 0.02], strict=False))


@pytest.mark.parametrize("kwargs", [{"vtk_every": -1}, {"vtk_every": 1.5}, {"figures": ["boundary", "nope"]}])
def test_bad_arguments(tmp_path, kwargs):
    with pytest.raises(ParameterError):
        RunWriter(tmp_path, **kwargs)


def test_write_csv_and_fitted_order(tmp_path):
    from ngslimb.output.tables import write_csv
    from ngslimb.verify.convergence import fitted_order

    h = np.array([0.1, 0.05, 0.025])
    assert fitted_order(h, 3 * h**2) == pytest.approx(2.0, abs=1e-12)
    assert fitted_order(1 / h, 3 * h**4) == pytest.approx(-4.0, abs=1e-12)
    write_csv(tmp_path / "a.csv", [{"x": 1, "y": 2, "z": 3}], ["x", "y"])
    write_csv(tmp_path / "b.csv", [{"x": 1, "y": 2}])
    assert (tmp_path / "a.csv").read_text().splitlines() == ["x,y", "1,2"]
    assert (tmp_path / "b.csv").read_text().splitlines() == ["x,y", "1,2"]


def test_append_keeps_the_rows_before_the_checkpoint_and_a_run_s_field_columns(tmp_path):
    # The resumed run writes the checkpoint's row again (with its step size and mesh: the earlier run's
    # last row, the end of that run, has dt = 0); a run with fields has its total_NAME columns.
    from ngslimb.output.diagnostics import prepare_append

    path = tmp_path / "diagnostics.csv"
    header = ",".join(COLUMNS + ("total_fgf",))
    rows = [f"{k},{0.005 * k!r}," + ",".join(["1.0"] * (len(COLUMNS) - 2)) + ",0.5\n" for k in range(4)]
    path.write_text(header + "\n" + "".join(rows) + "4,0.02,0.0")
    assert prepare_append(path, ("total_fgf",), from_step=2) == {0, 1}
    assert path.read_text() == header + "\n" + "".join(rows[:2])
    with pytest.raises(ParameterError, match="columns"):
        prepare_append(path, (), from_step=2)  # a run without that field


def test_a_result_that_is_not_the_last_run_streamed_gets_its_own_table_and_scene(tmp_path):
    # numerics.tol's best run at its time limit: the writer saw a later run's states, the result is another's.
    best = nl.simulate(tiny_scene())
    writer = RunWriter(tmp_path, vtk_every=1, figures=(), animation=False)
    later = tiny_scene().with_values({"numerics.dt": 0.0025})
    nl.simulate(later, observers=[_Unfinished(writer)])
    assert (tmp_path / "solution.pvd").exists() and len(read_diagnostics(tmp_path / "diagnostics.csv")["t"]) > 3
    writer.finish(best)
    diag = read_diagnostics(tmp_path / "diagnostics.csv")
    assert np.array_equal(diag["t"], best.diagnostics["t"])
    assert not (tmp_path / "solution.pvd").exists() and not list((tmp_path / "vtk").glob("*.vtu"))
    assert nl.Scene.from_toml(tmp_path / "scene.toml").numerics["dt"] == best.scene.numerics["dt"]


class _Unfinished(Observer):
    def __init__(self, observer):
        self.observer = observer

    def start(self, scene, checkpoint):
        self.observer.start(scene, checkpoint)

    def frame(self, frame):
        self.observer.frame(frame)
