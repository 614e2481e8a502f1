"""Command line: ``ngslimb run SCENE [--set SECTION.KEY=VALUE ...] [--out DIR]``, ``sweep``, ``fit``, ``scenes``,
``keys``, ``plot``.

The only module that prints. Exit codes: 0 the run finished, 1 it failed (the
files are written all the same), 2 the input was wrong (a one-line message, the file
named where it came from a file; an output folder that cannot be made or written, found
before anything runs), 130 the user interrupted it (Ctrl-C: the run's
files and checkpoint are written, the figures are not; ``ngslimb run --resume DIR``
goes on). ``ngslimb sweep`` exits 0 when every point finished, 1 when some failed or
were refused (their rows say why), 2 and 130 as ``run``. ``ngslimb fit`` exits 0 when the
fit converged, 1 when it stopped short (its best run is written all the same).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import shutil
import signal
import sys
import tempfile
import textwrap
from pathlib import Path

from ._version import __version__
from .accuracy.driver import simulate
from .accuracy.tol import presets_own, tolerance_of, tolerance_rel
from .errors import NgslimbError, ParameterError
from .output.checkpoint import FILENAME, read_checkpoint
from .output.figures import redraw
from .output.runner import attach
from .output.writer import clear_run
from .scene.builtin import BUILTIN, DESCRIPTIONS, as_scene
from .scene.keys import commented_toml, key_table
from .scene.scene import Scene
from .scene.schema import parse_value
from .studies.fit import fit, observed_outlines, save_fit, scene_spec
from .studies.grid import Grid
from .studies.sweep import resume_sweep, sweep

__all__ = ["main"]

INTERRUPTED = 130  # 128 + SIGINT, the shell's code for a command stopped by Ctrl-C


def _parse_sets(items: list[str]) -> dict:
    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"--set expects SECTION.KEY=VALUE, got {item!r}")
        values[key.strip()] = parse_value(text.strip())
    return values


def _writable_folder(path: Path, option: str, *, exists: bool = False) -> Path:
    """`path` as a folder the command can write into, made if missing (with its parents; with `exists`, it
    must be there already): tried for real, by making it and a file in it, before anything runs."""

    def refuse(problem: str):
        raise ParameterError(f"{option} {path}: {problem}")

    if path.exists() and not path.is_dir():
        refuse("is a file, not a folder")
    if exists and not path.is_dir():
        refuse("no such folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path, prefix=".ngslimb-probe-"):
            pass
    except NotADirectoryError:
        refuse("a part of the path is a file, not a folder")
    except OSError as exc:
        refuse(f"cannot write there ({exc.strerror or exc})")
    return path


def _scene_and_folder(args):
    """(scene, output folder, checkpoint or None) of ``ngslimb run``'s arguments; the folder is writable."""

    if args.resume:
        if args.scene or args.set or args.out or args.observed:
            raise ParameterError("--resume DIR takes no scene, --set, --observed or --out: it goes on with "
                                 "DIR/scene.toml")
        out = _writable_folder(Path(args.resume), "--resume", exists=True)
        return Scene.from_toml(out / "scene.toml"), out, read_checkpoint(out / FILENAME)
    if not args.scene:
        raise ParameterError("run needs a SCENE (a built-in name or a .toml file), or --resume DIR")
    values = _parse_sets(args.set)
    if args.observed:
        values["output.observed"] = str(Path(args.observed).resolve())
    scene = as_scene(args.scene).with_values(values)
    return scene, _writable_folder(Path(args.out if args.out else Path("out") / scene.name), "--out"), None


def _cmd_run(args) -> int:
    scene, out, checkpoint = _scene_and_folder(args)
    say = (lambda *a, **k: None) if args.quiet else print
    _warn(scene, args.quiet)  # the folder is made already (_writable_folder)
    if checkpoint is None:
        if clear_run(out):
            say(f"ngslimb: {out}/ held an earlier run: its files are replaced", file=sys.stderr)
        scene.write_toml(out / "scene.toml")
    n = scene.numerics
    start = f", resuming at step {checkpoint.step} (t = {checkpoint.t:.6g})" if checkpoint else ""
    tol = tolerance_of(scene)
    how = f"M = {scene.make_boundary().M}, dt = {n['dt']:g}"
    if tol > 0:
        asked = f"tol = {tol:.3g}" if n["tol"] > 0 else f"tol_rel = {tolerance_rel(scene):g} (tol = {tol:.3g})"
        how = (asked + (": the default; ngslimb chooses M, the element and the steps (numerics.preset = \"paper\": "
                        "the paper's method)" if presets_own(scene) else ""))
    say(f"ngslimb {__version__}: {scene.name}, {how}, t_end = {n['t_end']:g}{start}")
    observers = attach(scene, out, progress=False if args.quiet else True, append=checkpoint is not None)
    with _one_interrupt():
        res = simulate(scene, observers=observers, resume=checkpoint)
    say(f"{res.status}: {res.message}")
    if args.quiet and res.status == "failed":
        print(f"ngslimb: {res.status}: {res.message}", file=sys.stderr)
    _report(json.loads((out / "summary.json").read_text()), res, out, say)
    if res.interrupted:
        return INTERRUPTED
    return 0 if res.success else 1


def _cmd_sweep(args) -> int:
    if args.workers is not None and args.scheduler:
        raise ParameterError("give --workers N or --scheduler ADDRESS, not both")
    engine = {"workers": args.workers, "scheduler": args.scheduler}
    if args.resume:
        if args.scene or args.grid or args.zip or args.points or args.set or args.out:
            raise ParameterError("--resume DIR takes no scene, --grid, --zip, --points, --set or --out")
        out = _writable_folder(Path(args.resume), "--resume", exists=True)
        run = lambda progress: resume_sweep(out, progress=progress, **engine)  # noqa: E731
    else:
        if not args.scene:
            raise ParameterError("sweep needs a SCENE (a built-in name or a .toml file), or --resume DIR")
        grid = Grid.from_specs(args.grid, args.zip, args.points)
        if not grid.points() or grid.points() == [{}]:
            raise ParameterError("sweep needs at least one --grid, --zip or --points")
        scene = as_scene(args.scene).with_values(_parse_sets(args.set))
        out = _writable_folder(Path(args.out if args.out else Path("out") / f"{scene.name}-sweep"), "--out")
        _warn(scene)
        run = lambda progress: sweep(scene, grid, out=out, time_limit=args.time_limit,  # noqa: E731
                                     outputs=args.outputs, progress=progress, **engine)
    say = (lambda *a, **k: None) if args.quiet else print
    with _one_interrupt():
        res = run(not args.quiet)
    c = res.counts()
    say(f"sweep of {len(res.rows)} points ({res.engine}): "
        + ", ".join(f"{n} {k}" for k, n in c.items()) + f", {res.seconds:.1f} s; table {out / 'sweep.csv'}")
    for r in res.rows:
        if r["status"] in ("failed", "refused"):  # problems, shown under --quiet too
            print(f"  {r['id']} {r['status']}: {r['message']}", file=sys.stderr)
        elif r["status"] != "finished":
            say(f"  {r['id']} {r['status']}: {r['message']}", file=sys.stderr)
    if res.interrupted:
        return INTERRUPTED
    return 0 if res.success else 1


def _unknown(text: str) -> tuple[str, tuple]:
    """``--unknown NAME=START,LO,HI[,DIMENSION]`` (or ``NAME=START``) as (name, spec)."""
    name, sep, values = text.partition("=")
    parts = values.split(",")
    dimension = parts.pop() if len(parts) == 4 else None
    try:
        numbers = tuple(float(v) for v in parts)
    except ValueError:
        numbers = ()
    if not sep or not name.strip() or len(numbers) not in (1, 3):
        raise ParameterError(f"--unknown expects NAME=START,LO,HI (or NAME=START), got {text!r}")
    if len(numbers) == 1:
        return name.strip(), numbers[0]
    return name.strip(), numbers + ((dimension.strip(),) if dimension else ())


def _cmd_fit(args) -> int:
    if not args.unknown:
        raise ParameterError("fit needs at least one --unknown NAME=START,LO,HI (a {NAME} in the scene's formulas)")
    unknowns = dict(_unknown(u) for u in args.unknown)
    spec = scene_spec(args.scene)  # placeholders and all: read as TOML, not yet a Scene
    if not args.observed and not spec.get("output", {}).get("observed"):
        raise ParameterError(f"fit: no --observed, and {args.scene} sets no output.observed")
    obs = observed_outlines(spec, args.observed, length=args.length, time=args.time, align=not args.no_align)
    out = _writable_folder(Path(args.out if args.out else Path("out") / f"{Path(args.scene).stem}-fit"), "--out")
    say = (lambda *a, **k: None) if args.quiet else print
    for a in obs.alignment:
        if max(a["moved"]) > 0:
            say(f"ngslimb: note: the outline at t = {a['t']:g} aligned to the axis: turned by {a['angle_deg']:.3g}°, "
                f"its ends moved {a['moved'][0]:.3g} and {a['moved'][1]:.3g}", file=sys.stderr)
    n = sum(map(len, obs.outlines.values()))
    say(f"ngslimb {__version__}: fitting {', '.join(unknowns)} of {args.scene} to {n} outlines at t = "
        f"{', '.join(f'{t:g}' for t in obs.times)}")
    res = fit(args.scene, obs, unknowns, workers=args.workers, scheduler=args.scheduler, cache=out / "evaluations.json",
              max_evaluations=args.max_runs, register=args.register)
    save_fit(res, out)
    say(f"{'converged' if res.success else 'stopped'}: {res.message}; {len(res.evaluations)} runs, "
        f"{res.wall_s:.1f} s; rms distance {res.rms:.3g}")
    physical = {p["name"]: p for p in res.physical}
    for name, v, e in zip(res.names, res.values, res.stderr, strict=True):
        p = physical.get(name)
        extra = f" ({p['value']:.4g} ± {_g(p['stderr'])} {p['unit']})" if p and res.units.named else ""
        say(f"  {name} = {v:.6g} ± {e:.2g}{extra}")
    for u in res.undetermined:
        say(f"  not determined by the data: the direction {u['vector']} (relative singular value "
            f"{u['singular_value']:.1e})")
    u = res.units
    tu, lu = (f" {u.label('time')}", f" {u.label('length')}") if u.named else ("", "")
    for r in res.per_time:
        say(f"  t = {u.physical(r['t'], 'time'):g}{tu}: mean distance {u.physical(r['mean'], 'length'):.3g}{lu}, "
            f"max {u.physical(r['max'], 'length'):.3g}{lu} at s = {r['worst_s']:.2f}")
    say(f"  results in {out}/ (fit.json, fitted.toml, evaluations.json)")
    return 0 if res.success else 1


def _warn(scene, quiet: bool = False) -> None:
    """The scene's input warnings (``Scene.warnings``), on stderr: --quiet silences progress, not problems;
    its notes (``Scene.notes``: what was done to the input as asked) unless quiet."""
    for w in scene.warnings:
        print(f"ngslimb: warning: {w}", file=sys.stderr)
    for n in [] if quiet else scene.notes:
        print(f"ngslimb: note: {n}", file=sys.stderr)


@contextlib.contextmanager
def _one_interrupt():
    """The first Ctrl-C stops the run (KeyboardInterrupt); later ones, while it writes its files and
    the command ends, are ignored, so the files are whole and the exit code is 130."""
    seen = []

    def handler(signum, frame):
        if not seen:
            seen.append(signum)
            raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not the main thread: leave Python's own handling
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN if seen else previous)


def _g(value) -> str:
    """A number of a summary in two digits ("n/a" for a null)."""
    return "n/a" if value is None else f"{value:.2g}"


def _report(data: dict, res, out: Path, say) -> None:
    """The few numbers of a run worth a glance, from its summary.json."""
    (x0, y0), (xM, yM) = data["endpoints"]
    m = "volume" if "volume" in data else "area"  # a bud of revolution reports its volume
    expected = data[f"{m}_expected"]
    est = data.get("error_estimate")
    error = "" if not est or est["total"] is None else f" ± {est['total']:.2g}"
    say(f"  end points ({x0:.6g}, {y0:.7g}), ({xM:.6g}, {yM:.7g}){error}; {m} {data[m]:.7g}"
        + (f" (expected {expected:.7g})" if expected is not None else ""))
    if "radius_exact" in data:
        say(f"  exact radius {data['radius_exact']:.7g}, max radial error {data['max_radial_error']:.3g}")
    phys = data.get("physical")
    if phys:
        (_, p0), (_, pM) = phys["endpoints"]
        u = phys["unit"]
        say(f"  in {u['endpoints']} and {u['t_end']}: t = {phys['t_end']:.6g} {u['t_end']}, end points y = "
            f"{p0:.6g}, {pM:.6g} {u['endpoints']}, base {phys['base']:.5g} {u['base']}, {m} {phys[m]:.6g} "
            f"{u[m]}")
    _report_observed(data, say)
    if est:
        say(f"  estimated error at t = {data['t_end']:.6g}: {_g(est['total'])} (time {_g(est['time'])}, "
            f"space {_g(est['space'])}); companions {est['cost_s']:.2f} s")
        for note in est["notes"]:
            say(f"  note: {note}")
    for advice in data.get("advice", ()):
        say(f"  note: {advice}")
    mi, mf = data["mesh"]["initial"], data["mesh"]["final"]
    if mi and mf:
        say(f"  mesh {mi['vertices']}/{mi['triangles']} -> {mf['vertices']}/{mf['triangles']} vertices/triangles")
    first = data.get("resumed_from_step")
    if not first:
        say(f"  {data['steps']} steps, {data['solves']} solves, {data['ms_per_step']:.2f} ms/step, "
            f"{data['wall_time_s']:.2f} s; results in {out}/" + (f"; error{error}" if error else ""))
        return
    # Resumed: this run's steps and their cost, then every step from 0 (if the earlier cost is known).
    say(f"  this run: steps {first + 1}-{data['steps']} ({data['steps'] - first} steps), {data['solves']} solves, "
        f"{data['ms_per_step']:.2f} ms/step, {data['wall_time_s']:.2f} s")
    whole = data.get("whole_run")
    cost = ("the earlier steps' cost is not known" if whole is None else
            f"{whole['solves']} solves, {whole['ms_per_step']:.2f} ms/step, {whole['wall_time_s']:.2f} s")
    say(f"  in all: {data['steps']} steps, {cost}; results in {out}/")


def _report_observed(data: dict, say) -> None:
    """One line per observed outline (output.observed): the run's mean and largest distance from it."""
    seen = data.get("observed")
    if not seen:
        return
    phys = data.get("physical")
    tu, lu = (f" {phys['unit']['t_end']}", f" {phys['unit']['endpoints']}") if phys else ("", "")
    for row in seen["per_time"]:
        t, mean, mx = ((row["t_phys"], row["mean_phys"], row["max_phys"]) if phys else
                       (row["t"], row["mean"], row["max"]))
        say(f"  observed at t = {t:.4g}{tu}: the run is {mean:.3g}{lu} off on average, {mx:.3g}{lu} at most "
            f"(worst at s = {row['worst_s']:.2f} along the outline)")
    if seen["not_reached"]:
        say(f"  observed at t = {', '.join(f'{t:.4g}' for t in seen['not_reached'])}: not reached")


def _cmd_scenes(args) -> int:
    if args.name:
        print(commented_toml(as_scene(args.name)), end="")
        return 0
    width = max(map(len, BUILTIN))
    for name in sorted(BUILTIN):
        print(f"{name:<{width}}  {DESCRIPTIONS.get(name, '')}")
    return 0


def _cmd_keys(args) -> int:
    """Each key and its default on a line, its meaning below, indented and wrapped to the terminal; a blank
    line between sections."""

    rows = key_table()
    columns = max(40, shutil.get_terminal_size((100, 24)).columns)
    width = max(len(k) for k, _, _ in rows)
    section = None
    for key, default, meaning in rows:
        if section is not None and key.split(".")[0] != section:
            print()
        section = key.split(".")[0]
        line = f"{key:<{width}}  {default}".rstrip()
        print(line if len(line) <= columns else f"{key}  {default}")  # a long default: not aligned
        # "x = 0" stays on one line (textwrap breaks at ASCII spaces only).
        text = textwrap.fill(meaning.replace(" = ", "\u00a0=\u00a0"), columns, initial_indent="    ",
                             subsequent_indent="    ", break_on_hyphens=False)
        print(text.replace("\u00a0", " "))
    return 0


def _cmd_plot(args) -> int:
    out = Path(args.dir)
    if not (out / "boundaries.npz").is_file():
        raise ParameterError(f"{out}: no boundaries.npz here (not an ngslimb output folder)")
    paths = redraw(out)
    if not args.quiet:
        for p in paths:
            print(p)
    return 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ngslimb", description="Free-boundary Stokes growth of a 2D limb bud.")
    p.add_argument("--version", action="version", version=f"ngslimb {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for add in (_add_run, _add_sweep, _add_fit, _add_others):
        add(sub)
    return p


def _add_run(sub) -> None:
    """The ``run`` command's arguments."""
    r = sub.add_parser("run", help="run a scene and write its results into a folder",
                       epilog="Every key, its default and meaning: ngslimb keys. A template: ngslimb scenes NAME.")
    r.add_argument("scene", nargs="?", help="a built-in scene (see 'ngslimb scenes') or a scene file .toml")
    r.add_argument("--resume", metavar="DIR", help="go on with a stopped run from DIR/checkpoint.npz")
    r.add_argument("--observed", metavar="FILE",
                   help="observed outlines (CSV of t, x, y in the scene's [units]) to compare the run with "
                        "(output.observed): summary.json's \"observed\", observed.png")
    r.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="change a scene value, e.g. --set numerics.dt=1e-3 (repeatable; see 'ngslimb keys')")
    r.add_argument("--out", metavar="DIR",
                   help="output folder (default out/SCENE); an earlier run's files there are replaced")
    r.add_argument("-q", "--quiet", action="store_true",
                   help="no progress and no report: print only warnings and errors (on stderr)")
    r.add_argument("-v", "--verbose", action="store_true", help="show the library's log")
    r.set_defaults(func=_cmd_run)


def _add_sweep(sub) -> None:
    """The ``sweep`` command's arguments."""
    sw = sub.add_parser("sweep", help="run a scene at every point of a grid of key values, on this machine or Dask",
                        epilog="One folder per point in DIR/runs/, the table DIR/sweep.csv (and sweep.json). "
                               "Dask is an extra: pip install 'ngslimb[sweep]'.")
    sw.add_argument("scene", nargs="?", help="a built-in scene or a scene file .toml")
    sw.add_argument("--grid", action="append", default=[], metavar="SECTION.KEY=V1,V2,...",
                    help="an axis of the grid (repeatable): every combination of the axes is a point")
    sw.add_argument("--zip", action="append", default=[], metavar="SECTION.KEY=V1,V2,...",
                    help="axes of one length taken together (repeatable), one axis of the product")
    sw.add_argument("--points", metavar="FILE", help="a table of points: CSV with a header of keys, or TOML [[points]]")
    sw.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="change the base scene, as for run")
    sw.add_argument("--out", metavar="DIR", help="the sweep's folder (default out/SCENE-sweep)")
    sw.add_argument("--workers", type=int, metavar="N",
                    help="N worker processes on this machine (default: one per core; 0: one after another here)")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler, e.g. tcp://host:8786")
    sw.add_argument("--time-limit", type=float, metavar="SECONDS", help="wall-time limit of one run")
    sw.add_argument("--outputs", action="store_true", help="let each run write its figures, VTU and animation")
    sw.add_argument("--resume", metavar="DIR", help="go on with the sweep in DIR: rerun what did not finish")
    sw.add_argument("-q", "--quiet", action="store_true",
                    help="no progress and no table: print only warnings, errors and the points that failed")
    sw.add_argument("-v", "--verbose", action="store_true", help="show the library's log")
    sw.set_defaults(func=_cmd_sweep)


def _add_fit(sub) -> None:
    """The ``fit`` command's arguments."""
    ft = sub.add_parser("fit", help="fit named unknowns of a scene's formulas to observed outlines",
                        epilog="The scene's formulas hold {NAME} for each unknown (physics.S = \"{a} + {b}*x\"); "
                               "the outlines: a CSV of t, x, y (and id) per line.")
    ft.add_argument("scene", help="a scene file .toml whose values hold {NAME} placeholders")
    ft.add_argument("--observed", metavar="FILE",
                    help="the staged outlines: CSV of t, x, y (, id) in the scene's [units] (default: its "
                         "output.observed)")
    ft.add_argument("--unknown", action="append", default=[], metavar="NAME=START,LO,HI[,DIMENSION]",
                    help="an unknown, its start value and bounds, and optionally its dimension (rate, velocity, "
                         "diffusivity, length, time: its value in the scene's [units]) (repeatable)")
    ft.add_argument("--length", type=float, help="the model's length unit in the file's (e.g. 100 µm; default: "
                                                  "the scene's units.length)")
    ft.add_argument("--time", type=float, help="the model's time unit in the file's (e.g. 12 h; default: the scene's "
                                               "units.time)")
    ft.add_argument("--register", default="rigid", choices=["rigid", "none"],
                    help="rigid (default): fit each outline's place too (a shift and a turn); none: keep it")
    ft.add_argument("--no-align", action="store_true", help="take the outlines as they are (their ends on x = 0)")
    ft.add_argument("--out", metavar="DIR", help="the fit's folder (default out/SCENE-fit); evaluations.json resumes")
    ft.add_argument("--workers", type=int, default=0, metavar="N", help="N Dask worker processes (0: here)")
    ft.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler")
    ft.add_argument("--max-runs", type=int, default=100, metavar="N", help="runs at most")
    ft.add_argument("-q", "--quiet", action="store_true")
    ft.add_argument("-v", "--verbose", action="store_true", help="show the library's log")
    ft.set_defaults(func=_cmd_fit)


def _add_others(sub) -> None:
    """The ``scenes``, ``keys`` and ``plot`` commands' arguments."""
    sc = sub.add_parser("scenes", help="list the built-in scenes, or print one as a commented TOML template")
    sc.add_argument("name", nargs="?", help="a built-in scene (or a scene file) to print as TOML")
    sc.set_defaults(func=_cmd_scenes, quiet=False)
    k = sub.add_parser("keys", help="list every scene key with its default and meaning")
    k.set_defaults(func=_cmd_keys, quiet=False)
    pl = sub.add_parser("plot", help="redraw the figures of an output folder")
    pl.add_argument("dir", metavar="DIR")
    pl.add_argument("-q", "--quiet", action="store_true")
    pl.set_defaults(func=_cmd_plot)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ngslimb`` command; returns the exit code."""
    args = _parser().parse_args(argv)
    # The CLI prints its own summary and warnings; the library's log shows with -v.
    level = logging.INFO if getattr(args, "verbose", False) else logging.ERROR
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except ParameterError as exc:
        print(f"ngslimb: error: {exc}", file=sys.stderr)
        return 2
    except NgslimbError as exc:
        print(f"ngslimb: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        # A second Ctrl-C while the run writes its files: the checkpoint is written first.
        print("ngslimb: interrupted", file=sys.stderr)
        return INTERRUPTED
    except BrokenPipeError:
        # The reader went away (ngslimb keys | head): nothing more to say, and nothing on exit either.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
