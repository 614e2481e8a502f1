"""Starting curves: the half ellipse, outlines read from files, the right-angle check (numpy only)."""

import inspect
import logging
import warnings

import numpy as np
import pytest

from ngslimb import BoundaryError, ParameterError
from ngslimb.curve.shapes import (
    SHAPES,
    align_to_axis,
    half_ellipse,
    points,
    right_angle_defect,
    right_angle_warnings,
    semicircle,
    three_bumps,
)
from ngslimb.scene.scene import Scene

# A quarter-circle-ish outline, bottom end first, ends on the axis, chords leaving the axis flat.
OUTLINE = np.array([[0.0, -1.0], [0.5, -1.0], [1.0, -0.5], [1.0, 0.5], [0.5, 1.0], [0.0, 1.0]])


def _no_warnings(make, *args, **kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = make(*args, **kwargs)
    assert not caught, [str(w.message) for w in caught]
    return result


def _write_csv(path, P, header="x, y", sep=", "):
    lines = ["# traced outline", header] + [f"{float(x)!r}{sep}{float(y)!r}  # point" for x, y in P]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


# -- half ellipse -----------------------------------------------------------------------
def test_half_ellipse_area_converges_to_pi_a_b_over_2():
    a, b = 1.3, 0.7
    errs = [abs(half_ellipse(M=M, a=a, b=b).area - np.pi * a * b / 2) for M in (16, 32, 64)]
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-3
    rate = -np.polyfit(np.log([16, 32, 64]), np.log(errs), 1)[0]
    assert abs(rate - 2) < 0.1, f"area error order {rate:.2f}, errors {errs}"


def test_half_ellipse_with_equal_axes_is_the_semicircle():
    assert np.array_equal(half_ellipse(M=20, a=1.5, b=1.5).points, semicircle(M=20, R0=1.5).points)


@pytest.mark.parametrize("key", ["a", "b"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_half_ellipse_rejects_bad_axes(key, value):
    with pytest.raises(ParameterError, match=f"shape.{key}"):
        half_ellipse(**{key: value})


# -- outlines from files ----------------------------------------------------------------
def test_csv_with_header_and_comments_reads_back(tmp_path):
    b = _no_warnings(points, file=str(_write_csv(tmp_path / "bud.csv", OUTLINE)))
    assert np.array_equal(b.points, OUTLINE)


def test_whitespace_separated_file_reads_back(tmp_path):
    path = _write_csv(tmp_path / "bud.txt", OUTLINE, header="", sep="\t ")
    assert np.array_equal(points(file=str(path)).points, OUTLINE)


def test_npz_points_and_xy_read_back(tmp_path):
    np.savez(tmp_path / "p.npz", points=OUTLINE)
    np.savez(tmp_path / "xy.npz", x=OUTLINE[:, 0], y=OUTLINE[:, 1])
    for name in ("p.npz", "xy.npz"):
        assert np.array_equal(points(file=str(tmp_path / name)).points, OUTLINE)


def test_clockwise_outline_is_reversed(tmp_path, caplog):
    path = _write_csv(tmp_path / "cw.csv", OUTLINE[::-1])
    with caplog.at_level(logging.INFO, logger="ngslimb.curve.shapes"):
        b = points(file=str(path))
    assert np.array_equal(b.points, OUTLINE)
    assert "reversed" in caplog.text


def test_relative_file_is_taken_from_base_dir(tmp_path, monkeypatch):
    (tmp_path / "data").mkdir()
    _write_csv(tmp_path / "data" / "bud.csv", OUTLINE)
    monkeypatch.chdir(tmp_path)  # the current directory must not be what resolves it
    b = points(file="bud.csv", base_dir=str(tmp_path / "data"))
    assert np.array_equal(b.points, OUTLINE)
    with pytest.raises(ParameterError, match="bud.csv"):
        points(file="bud.csv")


def test_ends_near_the_axis_are_snapped(tmp_path):
    P = OUTLINE.copy()
    P[0, 0], P[-1, 0] = 3e-7, -2e-7  # below 1e-6 of the length (≈ 4.8)
    b = points(file=str(_write_csv(tmp_path / "near.csv", P)))
    assert b.points[0, 0] == 0.0 and b.points[-1, 0] == 0.0


def test_resampling_is_equally_spaced_along_the_given_polygon(tmp_path):
    # A rectangle outline of length 4; 16 chords put a point every 0.25, corners included.
    P = np.array([[0.0, -1.0], [1.0, -1.0], [1.0, 1.0], [0.0, 1.0]])
    b = points(file=str(_write_csv(tmp_path / "box.csv", P)), M=16, resample=True)
    assert b.M == 16
    s = np.linspace(0.0, 4.0, 17)
    expected = np.where(
        (s <= 1)[:, None], np.c_[s, -np.ones(17)],
        np.where((s <= 3)[:, None], np.c_[np.ones(17), s - 2], np.c_[4 - s, np.ones(17)]),
    )
    assert np.allclose(b.points, expected, rtol=0, atol=1e-12)
    assert np.array_equal(b.points[[0, -1]], P[[0, -1]])
    assert np.allclose(b.chords, 0.25, rtol=1e-12)


def test_resampling_cuts_corners_but_keeps_arc_spacing(tmp_path):
    # 7 chords on a length-4 outline: points fall off the corners, chords there are shorter.
    P = np.array([[0.0, -1.0], [1.0, -1.0], [1.0, 1.0], [0.0, 1.0]])
    b = points(file=str(_write_csv(tmp_path / "box.csv", P)), M=7, resample=True)
    s = 4.0 * np.arange(8) / 7
    # Arc position of each resampled point along the input polygon.
    x, y = b.points.T
    arc = np.where(y <= -1 + 1e-14, x, np.where(x >= 1 - 1e-14, 2 + y, 4 - x))
    assert np.allclose(arc, s, rtol=0, atol=1e-12)
    straight = np.isclose(b.chords, 4 / 7, rtol=1e-9)
    assert straight.sum() == 5 and np.all(b.chords <= 4 / 7 + 1e-12)


# -- error paths: one line, naming the file ---------------------------------------------
def _raises(exc, path, **kwargs):
    with pytest.raises(exc) as info:
        points(file=str(path), **kwargs)
    msg = str(info.value)
    assert path.name in msg and "\n" not in msg, msg
    return msg


def test_missing_file(tmp_path):
    assert "no such file" in _raises(ParameterError, tmp_path / "nope.csv")


def test_malformed_text(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("x, y\n0, -1\n1, oops\n0.5, 1\n0, 1\n")
    assert "line 3" in _raises(ParameterError, path)


def test_wrong_number_of_columns(tmp_path):
    path = tmp_path / "three.csv"
    path.write_text("0, -1, 0\n1, -1, 0\n1, 1, 0\n0, 1, 0\n")
    assert "two columns" in _raises(ParameterError, path)


def test_npz_wrong_shape_and_keys(tmp_path):
    np.savez(tmp_path / "shape.npz", points=OUTLINE.T)
    assert "(n, 2)" in _raises(ParameterError, tmp_path / "shape.npz")
    np.savez(tmp_path / "keys.npz", xs=OUTLINE[:, 0])
    assert '"points"' in _raises(ParameterError, tmp_path / "keys.npz")


def test_not_really_an_npz(tmp_path):
    path = tmp_path / "fake.npz"
    path.write_bytes(b"this is not a zip file")
    assert "cannot read" in _raises(ParameterError, path)


def test_too_few_points(tmp_path):
    path = _write_csv(tmp_path / "few.csv", OUTLINE[[0, 2, 5]])
    assert "at least 4" in _raises(ParameterError, path)


def test_M_without_resample(tmp_path):
    path = _write_csv(tmp_path / "bud.csv", OUTLINE)
    assert "resample = true" in _raises(ParameterError, path, M=32)
    assert "M >= 3" in _raises(ParameterError, path, resample=True)


def test_end_off_the_axis(tmp_path):
    P = OUTLINE.copy()
    P[-1, 0] = 0.05
    assert "off the axis" in _raises(BoundaryError, _write_csv(tmp_path / "off.csv", P))


def test_file_is_required():
    with pytest.raises(ParameterError, match="shape.file"):
        points()


# -- right angle at the axis (SPEC (13)) --------------------------------------------------
def test_right_angle_defect_values():
    assert right_angle_defect(three_bumps()) == 0.0
    # The end chord is π/64 off; the extrapolated tangent is exact for a circle.
    assert right_angle_defect(semicircle(M=32)) < 1e-10
    assert right_angle_defect(semicircle(M=3)) < 1e-10
    assert right_angle_defect(OUTLINE) == 0.0


def test_warns_for_a_45_degree_outline(tmp_path):
    P = np.array([[0.0, -1.0], [1.0, 0.0], [1.0, 0.5], [0.5, 1.0], [0.0, 1.0]])
    path = _write_csv(tmp_path / "diag.csv", P)
    # End chord 45° off; extrapolated with the next chord, 22.5°: the smaller counts.
    b = _no_warnings(points, file=str(path))  # a shape warns through the scene, not with Python warnings
    assert right_angle_defect(b) == pytest.approx(22.5)
    (w,) = right_angle_warnings(b)
    assert w.startswith("Γ1 meets the axis at 68° at its bottom end, not at a right angle") and "\n" not in w
    (tmp_path / "s.toml").write_text('name = "diag"\n[shape]\nkind = "points"\nfile = "diag.csv"\n')
    assert Scene.from_toml(tmp_path / "s.toml").warnings == [f"scene diag: shape.file diag.csv: {w}"]


def test_warns_for_a_tall_half_ellipse():
    ws = right_angle_warnings(half_ellipse(M=8, a=0.2, b=2.0))
    assert ["bottom end" in w for w in ws] == [True, False] and "top end" in ws[1]
    sc = Scene("tall", shape={"kind": "half-ellipse", "M": 8, "a": 0.2, "b": 2.0})
    assert [w.split(": ", 2)[:2] for w in sc.warnings] == [["scene tall", "shape.kind half-ellipse"]] * 2


@pytest.mark.parametrize("kind", ["semicircle", "three-bumps", "half-ellipse"])
def test_no_warning_for_the_defaults(kind):
    assert right_angle_warnings(_no_warnings(SHAPES[kind])) == []


def test_registry_does_not_warn_for_a_coarse_semicircle():
    # Its first chord is 30° off the horizontal, but the curve meets the axis at 90°.
    assert right_angle_warnings(_no_warnings(SHAPES["semicircle"], M=3)) == []
    assert right_angle_warnings(_no_warnings(semicircle, M=3)) == []


# -- registry / scene schema ------------------------------------------------------------
@pytest.mark.parametrize("kind", sorted(SHAPES))
def test_every_parameter_has_a_typed_default(kind):
    for p in inspect.signature(SHAPES[kind]).parameters.values():
        assert p.default is not inspect.Parameter.empty, (kind, p.name)
        assert type(p.default) in (int, float, str, bool), (kind, p.name, p.default)


def test_registry_names():
    assert set(SHAPES) == {"semicircle", "three-bumps", "half-ellipse", "points", "perturbed-semicircle"}
    assert SHAPES["semicircle"](M=32).points.tolist() == semicircle(M=32).points.tolist()


def test_perturbed_semicircle():
    from ngslimb.curve.shapes import perturbed_semicircle, right_angle_defect

    b = perturbed_semicircle(M=64, amplitude=0.02, mode=8)
    r = np.linalg.norm(b.points, axis=1)
    assert r.max() == pytest.approx(1.02) and r.min() == pytest.approx(0.98, abs=1e-3)
    assert right_angle_defect(b) < 1.0  # the wave leaves the axis at a right angle
    assert np.allclose(np.linalg.norm(perturbed_semicircle(M=16, amplitude=0.0).points, axis=1), 1.0)
    with pytest.raises(ParameterError, match="shape.amplitude"):
        perturbed_semicircle(amplitude=1.5)
    with pytest.raises(ParameterError, match="shape.mode"):
        perturbed_semicircle(mode=-1)


def _tilted_semicircle(angle, shift, M=24):
    """A semicircle of radius 1 turned by `angle` and moved by `shift`: its ends off the axis."""
    th = np.linspace(-np.pi / 2, np.pi / 2, M + 1)
    P = np.c_[np.cos(th), np.sin(th)]
    c, s = np.cos(angle), np.sin(angle)
    return P @ np.array([[c, s], [-s, c]]) + np.asarray(shift)


@pytest.mark.parametrize("angle, reverse", [(0.05, False), (-0.2, False), (0.05, True), (np.pi - 0.1, False)],
                         ids=["tilted", "tilted-back", "from-the-top", "bud-on-the-left"])
def test_align_puts_the_base_chord_on_the_axis_rigidly(angle, reverse):
    P = _tilted_semicircle(angle, (0.01, -0.003))
    P = P[::-1] if reverse else P
    Q, report = align_to_axis(P)
    assert np.all(Q[[0, -1], 0] == 0) and Q[1:-1, 0].min() > 0  # the bud on x > 0
    # Rigid: every distance kept.
    assert np.allclose(np.linalg.norm(Q[:, None] - Q[None], axis=-1), np.linalg.norm(P[:, None] - P[None], axis=-1))
    assert report["base"] == pytest.approx(2.0)
    assert np.allclose(report["moved"], [np.hypot(*(Q[k] - P[k])) for k in (0, -1)])
    assert report["angle_deg"] == pytest.approx(np.degrees(np.angle(np.exp(-1j * angle))))  # the tilt undone


def test_an_outline_off_the_axis_is_refused_with_the_hint_and_aligned_on_request(tmp_path):
    _write_csv(tmp_path / "bud.csv", _tilted_semicircle(0.02, (-0.0888, 0.0)))
    with pytest.raises(BoundaryError, match=r"off the axis.*\(shape.align = true puts the base chord on it\)"):
        points(file=str(tmp_path / "bud.csv"))
    b = points(file=str(tmp_path / "bud.csv"), align=True, M=24, resample=True)
    assert b.points[0, 0] == 0 == b.points[-1, 0] and b.points[0, 1] < b.points[-1, 1]
    (tmp_path / "bud.toml").write_text("[shape]\nkind = 'points'\nfile = 'bud.csv'\nalign = true\n")
    note, = Scene.from_toml(tmp_path / "bud.toml").notes
    assert "aligned to the axis (shape.align): turned by -1.15°" in note and "the first point moved 0.0" in note


def test_align_needs_a_base_chord():
    P = np.c_[np.cos(np.linspace(0, 2 * np.pi, 9)), np.sin(np.linspace(0, 2 * np.pi, 9))]
    P[-1] = P[0]  # a closed curve
    with pytest.raises(ParameterError, match="two ends coincide"):
        align_to_axis(P)
