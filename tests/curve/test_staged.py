"""Staged outlines as traced (ngslimb.curve.staged): units, alignment, one table or one file per time."""

import numpy as np
import pytest

import ngslimb as nl
from ngslimb.errors import ParameterError


def _half_circle(R, M=24, dx=0.0):
    th = np.linspace(-np.pi / 2, np.pi / 2, M + 1)
    return np.c_[R * np.cos(th) + dx, R * np.sin(th)]


def _table(path, outlines, header="t,id,x,y"):
    lines = ["# traced mean outlines, micrometres and hours", header]
    for t, ident, P in outlines:
        lines += [f"{t},{ident},{float(x)!r},{float(y)!r}" for x, y in P]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_table_in_micrometres_and_hours_comes_out_in_model_units_aligned(tmp_path):
    # Two embryos at 0 h (one traced 3 µm off the body wall), one at 12 h; 100 µm and 12 h the model's units.
    path = _table(tmp_path / "stages.csv", [(0, "a", _half_circle(100.0)), (0, "b", _half_circle(104.0, dx=3.0)),
                                            (12, "a", _half_circle(130.0)[::-1])])  # the last from its top end
    obs = nl.read_outlines(path, length=100.0, time=12.0)
    assert obs.times == [0.0, 1.0] and [len(obs.outlines[t]) for t in obs.times] == [2, 1]
    a, b = obs.outlines[0.0]
    assert np.allclose(a, _half_circle(1.0)) and obs.first() is a  # on the axis already: not moved
    assert b[0, 0] == 0 == b[-1, 0] and b[0, 1] < b[-1, 1]
    assert obs.alignment[1]["moved"] == pytest.approx([0.03, 0.03]) and obs.alignment[1]["angle_deg"] == 0
    late = obs.outlines[1.0][0]
    assert late[0, 1] < late[-1, 1] and np.allclose(np.linalg.norm(late, axis=1), 1.3)  # bottom end first


def test_one_file_per_time(tmp_path):
    files = {}
    for t, R in ((0.0, 1.0), (0.5, 1.2)):
        files[t] = tmp_path / f"stage_{t}.csv"
        np.savetxt(files[t], _half_circle(R), delimiter=",", header="x,y")
    obs = nl.read_outlines(files, align=False)
    assert obs.times == [0.0, 0.5] and obs.alignment == []
    assert np.allclose(np.linalg.norm(obs.outlines[0.5][0], axis=1), 1.2)


@pytest.mark.parametrize("rows, header, message", [
    ([(12, "a", _half_circle(1.0)), (0, "a", _half_circle(1.0))], "t,id,x,y", r"t = 0 comes after t = 12"),
    ([(0, "a", _half_circle(1.0))], "time,id,x,y", r"no column t in its header"),
    ([(0, "a", _half_circle(1.0, M=2))], "t,id,x,y", r"at least 4 points, got 3 at t = 0"),
])
def test_a_bad_table_is_one_line_naming_the_file(tmp_path, rows, header, message):
    path = _table(tmp_path / "bad.csv", rows, header)
    with pytest.raises(ParameterError, match=message) as exc:
        nl.read_outlines(path)
    assert str(path) in str(exc.value)


def test_bad_units_and_an_outline_that_cannot_be_aligned(tmp_path):
    with pytest.raises(ParameterError, match="length must be a positive number"):
        nl.read_outlines(tmp_path / "x.csv", length=0)
    ring = np.c_[np.cos(np.linspace(0, 2 * np.pi, 9)), np.sin(np.linspace(0, 2 * np.pi, 9))]
    ring[-1] = ring[0]
    with pytest.raises(ParameterError, match=r"t = 0: shape.align: the outline's two ends coincide"):
        nl.read_outlines(_table(tmp_path / "ring.csv", [(0, "a", ring)]))


def test_a_line_that_is_not_numbers_is_named_by_its_number(tmp_path):
    path = _table(tmp_path / "bad.csv", [(0, "a", _half_circle(1.0))])
    text = path.read_text().splitlines()
    text[4] = "0,a,1.0,oops"
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(ParameterError, match=r"bad.csv, line 5: expected numbers t, x, y"):
        nl.read_outlines(path)
