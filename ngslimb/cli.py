"""Command line: ``ngslimb run SCENE [--set SECTION.KEY=VALUE ...] [--out DIR]``.

The only module that prints. Exit codes: 0 the run finished, 1 it failed (the
files are written all the same), 2 the input was wrong (a one-line message).
"""

from __future__ import annotations

import argparse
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


def _cmd_run(args) -> int:
    from . import io, scenes
    from .simulate import simulate

    scene = scenes.load(args.scene).with_values(_parse_sets(args.set))
    out = Path(args.out if args.out else Path("out") / scene.name)
    if not args.quiet:
        n = scene.numerics
        print(f"ngslimb {__version__}: {scene.name}, M = {scene.shape['M']}, dt = {n['dt']:g}, t_end = {n['t_end']:g}")
    res = simulate(scene)
    data = io.save(res, out)
    if not args.quiet:
        print(f"{res.status}: {res.message}")
        (x0, y0), (xM, yM) = data["endpoints"]
        print(f"  end points ({x0:.6g}, {y0:.7g}), ({xM:.6g}, {yM:.7g}); area {data['area']:.7g} "
              f"(expected {data['area_expected']:.7g})")
        if "radius_exact" in data:
            print(f"  exact radius {data['radius_exact']:.7g}, max radial error {data['max_radial_error']:.3g}")
        mi, mf = data["mesh"]["initial"], data["mesh"]["final"]
        if mi and mf:
            print(f"  mesh {mi['vertices']}/{mi['triangles']} -> {mf['vertices']}/{mf['triangles']} vertices/triangles")
        print(f"  {res.nsteps} steps, {res.nsolves} solves, {data['ms_per_step']:.2f} ms/step, "
              f"{data['wall_time_s']:.2f} s; results in {out}/")
    return 0 if res.success else 1


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ngslimb", description="Free-boundary Stokes growth of a 2D limb bud.")
    p.add_argument("--version", action="version", version=f"ngslimb {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scene and write summary.json and boundaries.npz")
    r.add_argument("scene", help="a built-in scene: semicircle, three-bumps")
    r.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="change a scene value, e.g. --set numerics.dt=1e-3 (repeatable)")
    r.add_argument("--out", metavar="DIR", help="output folder (default out/SCENE)")
    r.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    r.add_argument("-v", "--verbose", action="store_true", help="show the library's log")
    r.set_defaults(func=_cmd_run)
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
