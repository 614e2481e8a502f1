"""Command line: ``ngslimb run SCENE [--set SECTION.KEY=VALUE ...] [--out DIR]``, ``scenes``, ``plot``.

The only module that prints. Exit codes: 0 the run finished, 1 it failed (the
files are written all the same), 2 the input was wrong (a one-line message).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from . import __version__
from .errors import NgslimbError, ParameterError

__all__ = ["main"]


def _parse_sets(items: list[str]) -> dict:
    from .scenes import parse_value

    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"--set expects SECTION.KEY=VALUE, got {item!r}")
        values[key.strip()] = parse_value(text.strip())
    return values


def _load_scene(spec: str):
    """A built-in scene by name, or a scene file (``*.toml``, or any existing path)."""
    from . import scenes
    from .scenes import Scene

    if spec.endswith(".toml") or Path(spec).is_file():
        return Scene.from_toml(spec)
    return scenes.load(spec)


def _observers(scene, out: Path, args, append: bool):
    import math

    from .checkpoint import Checkpointer
    from .output import RunWriter
    from .progress import ProgressBar
    from .numerics import step_count

    o = scene.output
    N, _ = step_count(scene.numerics["t_end"], scene.numerics["dt"])
    vtk_every = 0 if not o["vtk"] else (o["vtk_every"] or max(1, math.ceil(N / 20)))
    obs = [
        RunWriter(out, vtk_every=vtk_every, figures=o["figures"], velocity_times=o["velocity_times"] or None,
                  animation=o["animation"], append=append),
        Checkpointer(out, every=max(1, min(100, N // 10 or 1))),
    ]
    if not args.quiet and sys.stderr.isatty():
        obs.append(ProgressBar(scene.numerics["t_end"]))
    return obs


def _cmd_run(args) -> int:
    from .checkpoint import FILENAME, read_checkpoint
    from .scenes import Scene
    from .simulate import simulate

    checkpoint = None
    if args.resume:
        out = Path(args.resume)
        if args.scene or args.set or args.out:
            raise ParameterError("--resume DIR takes no scene, --set or --out: it goes on with DIR/scene.toml")
        scene = Scene.from_toml(out / "scene.toml")
        checkpoint = read_checkpoint(out / FILENAME)
    else:
        if not args.scene:
            raise ParameterError("run needs a SCENE (a built-in name or a .toml file), or --resume DIR")
        scene = _load_scene(args.scene).with_values(_parse_sets(args.set))
        out = Path(args.out if args.out else Path("out") / scene.name)
    out.mkdir(parents=True, exist_ok=True)
    if checkpoint is None:
        scene.write_toml(out / "scene.toml")
    if not args.quiet:
        n = scene.numerics
        start = f", resuming at step {checkpoint.step} (t = {checkpoint.t:.6g})" if checkpoint else ""
        print(f"ngslimb {__version__}: {scene.name}, M = {len(scene.make_boundary().points) - 1}, "
              f"dt = {n['dt']:g}, t_end = {n['t_end']:g}{start}")
    res = simulate(scene, observers=_observers(scene, out, args, append=checkpoint is not None), resume=checkpoint)
    data = json.loads((out / "summary.json").read_text())
    if not args.quiet:
        print(f"{res.status}: {res.message}")
        (x0, y0), (xM, yM) = data["endpoints"]
        expected = data["area_expected"]
        print(f"  end points ({x0:.6g}, {y0:.7g}), ({xM:.6g}, {yM:.7g}); area {data['area']:.7g}"
              + (f" (expected {expected:.7g})" if expected is not None else ""))
        if "radius_exact" in data:
            print(f"  exact radius {data['radius_exact']:.7g}, max radial error {data['max_radial_error']:.3g}")
        mi, mf = data["mesh"]["initial"], data["mesh"]["final"]
        if mi and mf:
            print(f"  mesh {mi['vertices']}/{mi['triangles']} -> {mf['vertices']}/{mf['triangles']} vertices/triangles")
        print(f"  {data['steps']} steps, {res.nsolves} solves, {data['ms_per_step']:.2f} ms/step, "
              f"{data['wall_time_s']:.2f} s; results in {out}/")
    return 0 if res.success else 1


def _cmd_scenes(args) -> int:
    from . import scenes

    if args.name:
        print(_load_scene(args.name).to_toml(), end="")
        return 0
    width = max(map(len, scenes.BUILTIN))
    for name in sorted(scenes.BUILTIN):
        print(f"{name:<{width}}  {scenes.DESCRIPTIONS.get(name, '')}")
    return 0


def _cmd_plot(args) -> int:
    from .output import redraw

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
    r = sub.add_parser("run", help="run a scene and write its results into a folder")
    r.add_argument("scene", nargs="?", help="a built-in scene (see 'ngslimb scenes') or a scene file .toml")
    r.add_argument("--resume", metavar="DIR", help="go on with a stopped run from DIR/checkpoint.npz")
    r.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="change a scene value, e.g. --set numerics.dt=1e-3 (repeatable)")
    r.add_argument("--out", metavar="DIR", help="output folder (default out/SCENE)")
    r.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    r.add_argument("-v", "--verbose", action="store_true", help="show the library's log")
    r.set_defaults(func=_cmd_run)
    sc = sub.add_parser("scenes", help="list the built-in scenes, or print one as TOML")
    sc.add_argument("name", nargs="?", help="a built-in scene (or a scene file) to print as TOML")
    sc.set_defaults(func=_cmd_scenes, quiet=False)
    pl = sub.add_parser("plot", help="redraw the figures of an output folder")
    pl.add_argument("dir", metavar="DIR")
    pl.add_argument("-q", "--quiet", action="store_true")
    pl.set_defaults(func=_cmd_plot)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ngslimb`` command; returns the exit code."""
    args = _parser().parse_args(argv)
    # The CLI prints its own summary; the library's log shows with -v.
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
