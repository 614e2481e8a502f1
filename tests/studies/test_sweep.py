"""Sweeps: the grid's points, their rows, failures that stay local, resume, and Dask giving the serial results.

The runs are the semicircle at M = 8 over 4 steps (a few tens of ms each). The Dask
test starts a LocalCluster of 2 processes, kills one of them from inside a run, and
checks that only that point fails and that every other row is bit for bit the
serial loop's.
"""

import json
import os
import signal
import socket
import sys

import numpy as np
import pytest

from ngslimb import ParameterError
from ngslimb.studies.grid import Grid, parse_axis, read_points
from ngslimb.studies.sweep import read_sweep, resume_sweep, sweep

FAST = {"shape.M": 8, "numerics.t_end": 0.02}
NUMBERS = ("steps", "solves", "x0", "y0", "xM", "yM", "area", "area_expected", "vertices", "triangles",
           "max_radial_error", "min_chord", "max_abs_kappa")


def _scene():
    from ngslimb import scenes

    return scenes.load("semicircle").with_values(FAST)


# The grid
def test_axis_values_are_toml_literals_split_at_top_level_commas():
    assert parse_axis("physics.gamma=0.1,1,10") == ("physics.gamma", [0.1, 1, 10])
    assert parse_axis("physics.S = 1, min(1, x)") == ("physics.S", [1, "min(1, x)"])
    assert parse_axis('physics.f=[0, 1],[1, 0]') == ("physics.f", [[0, 1], [1, 0]])
    assert parse_axis('numerics.element="mini",taylor-hood') == ("numerics.element", ["mini", "taylor-hood"])
    for bad in ("physics.gamma", "=1,2", "physics.gamma=1,,2"):
        with pytest.raises(ParameterError):
            parse_axis(bad)


def test_product_zip_and_table_in_loop_order(tmp_path):
    g = Grid({"a.x": [1, 2], "a.y": [3, 4]})
    assert g.points() == [{"a.x": 1, "a.y": 3}, {"a.x": 1, "a.y": 4}, {"a.x": 2, "a.y": 3}, {"a.x": 2, "a.y": 4}]
    z = Grid({"a.x": [1, 2]}, {"b.u": [5, 6, 7], "b.v": [8, 9, 10]})
    assert len(z.points()) == 6 and z.points()[4] == {"a.x": 2, "b.u": 6, "b.v": 9}
    with pytest.raises(ParameterError, match="zipped axes need one length"):
        Grid({}, {"b.u": [1, 2], "b.v": [1]})
    csv = tmp_path / "p.csv"
    csv.write_text("physics.gamma,numerics.dt\n0.5,1e-3\n2,\n")
    assert read_points(csv) == [{"physics.gamma": 0.5, "numerics.dt": 1e-3}, {"physics.gamma": 2}]
    toml = tmp_path / "p.toml"
    toml.write_text('[[points]]\n"physics.gamma" = 0.5\n[[points]]\n"physics.gamma" = 2.0\n')
    assert Grid({"shape.M": [8, 16]}, table=read_points(toml)).points()[1] == {"shape.M": 8, "physics.gamma": 2.0}
    empty = tmp_path / "e.csv"
    empty.write_text("physics.gamma\n")
    with pytest.raises(ParameterError, match="no points"):
        read_points(empty)


# Serial sweeps
def test_rows_refusals_failures_and_files(tmp_path):
    grid = Grid({"physics.gamma": [0.5, 1.0], "numerics.dt": [0.005, -1.0]})
    res = sweep(_scene(), grid, out=tmp_path, workers=0, progress=False)
    assert [r["status"] for r in res.rows] == ["finished", "refused", "finished", "refused"]
    assert "numerics.dt" in res.rows[1]["message"]
    fin = res.where("finished")
    # γ does not change the exact semicircle: both rows end at R0 e^{St/2} (the radial error is tiny).
    assert max(r["max_radial_error"] for r in fin) < 1e-3 and fin[0]["steps"] == 4
    table = (tmp_path / "sweep.csv").read_text().splitlines()
    assert table[0].startswith("id,physics.gamma,numerics.dt,status,message,steps")
    assert len(table) == 5
    state = read_sweep(tmp_path)
    assert [r["id"] for r in state["rows"]] == ["p0000", "p0001", "p0002", "p0003"]
    for pid in ("p0000", "p0002"):
        run = tmp_path / "runs" / pid
        assert {"scene.toml", "summary.json", "boundaries.npz", "row.json"} <= {p.name for p in run.iterdir()}
        assert not (run / "growth.gif").exists() and not (run / "vtk").exists()  # quiet outputs in sweeps
    assert json.loads((tmp_path / "runs" / "p0002" / "summary.json").read_text())["status"] == "finished"
    with pytest.raises(ParameterError, match="holds a sweep already"):
        sweep(_scene(), grid, out=tmp_path, workers=0)


def test_a_time_limit_and_a_bad_key(tmp_path):
    res = sweep(_scene(), {"physics.gamma": [1.0]}, workers=0, time_limit=1e-4, progress=False)
    assert res.rows[0]["status"] == "failed" and "time limit of 0.0001 s" in res.rows[0]["message"]
    assert res.rows[0]["steps"] == 1  # what it computed is kept
    with pytest.raises(ParameterError, match="did you mean 'gamma'"):
        sweep(_scene(), {"physics.gama": [1.0]}, workers=0)
    with pytest.raises(ParameterError, match="time_limit"):
        sweep(_scene(), {"physics.gamma": [1.0]}, workers=0, time_limit=0)


def test_resume_runs_only_what_did_not_finish(tmp_path):
    grid = {"physics.gamma": [0.5, 1.0, 2.0]}
    first = sweep(_scene(), grid, out=tmp_path, workers=0, progress=False)
    # As if the sweep had been killed before the last point's run ended: its row.json is gone.
    (tmp_path / "runs" / "p0002" / "row.json").unlink()
    again = resume_sweep(tmp_path, workers=0, progress=False)
    assert again.ran == 1 and again.success
    for a, b in zip(first.rows, again.rows, strict=True):
        assert all(a[k] == b[k] for k in NUMBERS)
    with pytest.raises(ParameterError, match="another sweep"):
        sweep(_scene(), {"physics.gamma": [3.0]}, out=tmp_path, workers=0, resume=True)


def test_cli_sweep(tmp_path, capsys):
    from ngslimb.cli import main

    out = tmp_path / "s"
    code = main(["sweep", "semicircle", "--set", "shape.M=8", "--set", "numerics.t_end=0.02", "--grid",
                 "physics.gamma=0.5,1", "--zip", "numerics.dt=0.005,0.01", "--zip", "output.save_every=1,2",
                 "--workers", "0", "--out", str(out), "-q"])
    assert code == 0
    rows = read_sweep(out)["rows"]
    assert [(r["physics.gamma"], r["numerics.dt"], r["steps"]) for r in rows] == [
        (0.5, 0.005, 4), (0.5, 0.01, 2), (1, 0.005, 4), (1, 0.01, 2)]
    assert main(["sweep", "semicircle", "--grid", "physics.gama=1", "--out", str(tmp_path / "t")]) == 2
    assert "did you mean 'gamma'" in capsys.readouterr().err


# Dask
def _kill_the_gamma_07_worker(res):
    """collect: the process that ran γ = 0.7 dies (as a segfault or the OOM killer would end it)."""
    if res.scene.physics["gamma"] == 0.7:
        os.kill(os.getpid(), signal.SIGKILL)
    return {"final_boundary": res.final_boundary}


@pytest.mark.slow  # a sweep on a 2-process cluster (3 s); the engine's logic is tested here in-process
def test_dask_local_cluster_gives_the_serial_rows_and_survives_a_dead_worker(tmp_path):
    pytest.importorskip("distributed")
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers do not import the tests
    grid = {"physics.gamma": [0.5, 0.7, 1.0, 2.0, 4.0]}
    par = sweep(_scene(), grid, out=tmp_path / "dask", workers=2, collect=_kill_the_gamma_07_worker,
                progress=False)
    assert [r["status"] for r in par.rows] == ["finished", "failed", "finished", "finished", "finished"]
    assert "worker process running it died" in par.rows[1]["message"]
    here = f"{socket.gethostname()}:{os.getpid()}"
    assert all(r["worker"] != here for r in par.where("finished"))  # the workers ran them
    serial = sweep(_scene(), {"physics.gamma": [0.5, 1.0, 2.0, 4.0]}, workers=0, progress=False,
                   collect=lambda res: {"final_boundary": res.final_boundary})
    for a, b in zip(par.where("finished"), serial.rows, strict=True):
        assert all(a[k] == b[k] for k in NUMBERS)
        assert np.array_equal(a["final_boundary"], b["final_boundary"])  # bit for bit
    # The dead worker's point runs again on resume (without the collect that killed it).
    again = resume_sweep(tmp_path / "dask", workers=0, progress=False)
    assert again.ran == 1 and again.success


def test_map_jobs_keeps_the_order_and_reports_each_result():
    from ngslimb.studies.engines import map_jobs

    seen = []
    squares = map_jobs(lambda x: x * x, range(5), workers=0, on_result=lambda i, r: seen.append((i, r)))
    assert squares == [0, 1, 4, 9, 16]
    assert seen == [(i, i * i) for i in range(5)]
