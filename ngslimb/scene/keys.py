"""What every scene key means, in one place: ``ngslimb keys``, the commented scene templates
(``ngslimb scenes NAME``) are read from it (a test checks that every key of every section has
its line here, and that the README's key table holds every key with its default)."""

from __future__ import annotations

from ..curve.shapes import SHAPES
from ..model.fieldspec import FIELD_KEYS
from .builtin import DESCRIPTIONS
from .schema import SECTIONS, shape_schema, toml_value

__all__ = ["MEANING", "SHAPE_MEANING", "FIELD_MEANING", "OUTLINE", "meaning", "key_table", "commented_toml"]

#: ``section.key`` -> what it is (one line).
MEANING = {
    "physics.mu": "viscosity μ > 0: a number or a formula in x, y, t (and the fields)",
    "physics.S": ("growth rate S: a number >= 0 or a formula in x, y, t (and the fields); a formula may be "
                  "negative where tissue is resorbed (a warning says where)"),
    "physics.gamma": ("surface tension γ > 0: a number or a formula in x, y, t, s (arc length along Γ1, 0..1) "
                      "(and the fields)"),
    "physics.f": "body force [fx, fy]: numbers or formulas in x, y, t (and the fields)",
    "physics.body_wall": ("the condition on the body wall Γ2: slip (the paper's (10): v1 = 0, the base spreads "
                          "freely along the wall) or attached (v = (0, r (y − y_m)): the base held, growing at "
                          "physics.base_rate)"),
    "physics.base_rate": "the rate r (1/time) at which an attached base grows about its middle; 0: held fixed",
    "numerics.dt": "time step (for an adaptive integrator: the first try)",
    "numerics.t_end": "final time",
    "numerics.n_axis": "edges on the axis Γ2 (the paper: 20)",
    "numerics.maxh": "interior mesh size; \"auto\": follows the boundary, one mesh edge per chord",
    "numerics.element": ("velocity/pressure element: mini (the paper's P1+bubble/P1), taylor-hood (Pk/Pk−1), "
                         "crouzeix-raviart (P2+bubble/P1 discontinuous) or scott-vogelius (Pk/Pk−1 discontinuous "
                         "on the Alfeld split mesh)"),
    "numerics.order": ("element order: taylor-hood and scott-vogelius 2 or 3 (3 needs curved = true); 0: the "
                       "element's default"),
    "numerics.integrator": ("time integrator: euler (27), heun, ssprk3, rk4, ex2, ex3; adaptive: rk23, rk45, "
                            "ex12, ex23"),
    "numerics.rtol": "relative tolerance of the adaptive integrators on the point positions",
    "numerics.atol": "absolute tolerance of the adaptive integrators on the point positions",
    "numerics.first_step": ("the adaptive integrators' first try: given (numerics.dt) or auto (chosen from the "
                             "velocities at the start, one solve more)"),
    "numerics.curved": "curved Γ1: spline3 per chord, mesh.Curve(k), fitted onto the boundary representation",
    "numerics.curvature": ("boundary representation for κ, ν and a curved Γ1: spline (the paper's, order 2) or "
                           "quintic (order 4)"),
    "numerics.kappa_at": "κ in (24): nodes (the paper's P1 interpolant) or quadrature (at every quadrature point)",
    "numerics.surface_tension": ("explicit (the paper's γκ) or semi-implicit (a linearly implicit Euler step; with "
                                 "euler, ex2, ex3, ex12, ex23)"),
    "numerics.skin": ("the condition on Γ1: paper ((8)–(9): v·τ = 0, p = γκ, the skin does not slide) or "
                      "free-surface (σν = −γκν, no shear stress: capillary Stokes flow)"),
    "numerics.redistribute": "move the points along Γ1 every step: none, arclength, curvature",
    "numerics.motion": ("how the points follow v_h: nodal ((27), the paper's) or flux (the L2 projection of v_h·n, "
                        "so that the polygon's area follows ∫S to round-off)"),
    "numerics.chord_band": "[lo, hi]: when a chord leaves [lo h0, hi h0], re-place M = L/h0 points; []: off",
    "numerics.chord_turning": ("f > 1: while the usual points would turn a chord by more than f x Γ1(0)'s largest "
                               "turning (a notch closing, a tip sharpening), place them by curvature, as many as "
                               "keep every chord within [1/f, f] x that; back to the usual points and M after; 0: off"),
    "numerics.mesh_passes": "Netgen's optimisation passes over a new mesh (0-10; 3, its default, gives the paper's "
                            "meshes; fewer: faster meshing, less regular triangles)",
    "numerics.mesh_size": ("uniform (one interior size: a Γ2 edge, every chord one mesh edge) or estimate (each "
                           "new mesh graded by a recovery estimate of the last solve's velocity gradient; chords "
                           "split where it asks for it)"),
    "numerics.remesh": "every-step (the paper's: every state and stage), when-needed (move the mesh with Γ1, "
                       "remesh when it degrades) or per-step (a new mesh per step, moved for its stages)",
    "numerics.wave_check": "stop when a grid-scale wave of Γ1 grows at every one of 10 steps, 3-fold in all, at "
                           "a steady rate (an explicit step above its stability limit); false: off",
    "numerics.estimate": "none, or companions: estimate the time and spatial error of the boundary positions "
                         "from three companion runs (the run's steps halved; its steps on M/2 and M/4 points), "
                         "written to summary.json and diagnostics.csv (about 2.4 times the run's cost more)",
    "numerics.tol": "wanted accuracy of the boundary positions (a length): runs, each estimated, with M and "
                    "rtol chosen from the last until it is met (3 at most per family): a convex bud first in MINI / "
                    "moving mesh / rk45 while its estimates hold, then curved P2 / quintic / arclength, points "
                    "following the bends (chord_turning 2) / rk23 / one mesh per step, graded by the estimate "
                    "(mesh_size); 0: off",
    "numerics.tol_rel": ("numerics.tol relative to the bud's size (the larger of its height and width); 0: off; "
                         "auto: the preset's (1e-3 under preset = default where the scene sets no method key)"),
    "numerics.preset": ("default (a scene that sets none of element, order, integrator, curved, curvature, kappa_at, "
                        "surface_tension, redistribute, motion, chord_band, chord_turning, mesh_size, remesh and "
                        "has no fields is run to tol_rel = 1e-3 with its error estimate; else as written) or paper "
                        "(the paper's method for every key left at its default, no tolerance)"),
    "numerics.time_limit": ("wall seconds the run may take (numerics.tol: all its runs); a run that reaches it stops "
                            "with what it has, and under tol ends with its best result and says so; 0: no limit"),
    "numerics.max_chord_change": "refuse a step that would change a chord of Γ1 by more than this fraction of its "
                                 "length (a fold starting): a fixed step fails naming the Δt that would do, an "
                                 "adaptive one is shortened to it; 0: off",
    "numerics.min_gap": "stop when two parts of Γ1 come closer than this many chord lengths (a cut forming); 0: off",
    "numerics.inverse": "linear solver: umfpack or superlu (direct), schur-cg (the velocity block factorised, "
                        "CG on the pressure and the multiplier: less memory on large meshes), or amg-gmres "
                        "(GMRES with a multigrid for the velocities: no factorisation but a coarse level's)",
    "output.save_every": "boundaries.npz cadence in steps; 0: every step, thinned to 2000 saved states",
    "output.vtk": "write the ParaView series (solution.pvd, vtk/*.vtu)",
    "output.vtk_every": "steps between .vtu snapshots; 0: about 20 over the run",
    "output.figures": ("figures to draw: boundary, mesh, velocity, area, observed (drawn wherever "
                       "output.observed is set, unless the list is empty)"),
    "output.velocity_times": "times of velocity.png's panels; []: the first and the last state",
    "output.times": ("states at these times, exactly, for any integrator (the step that would pass one is "
                     "shortened to land on it), always saved in boundaries.npz; increasing, in [0, t_end]"),
    "output.observed": ("observed outlines (CSV of t, x, y[, id], in [units]; relative to the scene file), "
                        "aligned to the axis, compared with the run at their times: summary.json, observed.png"),
    "output.animation": "draw growth.gif",
    "units.length": "one model length in units.length_unit (e.g. 100: a bud of size 1 is 100 µm)",
    "units.length_unit": "the name of the length unit (µm); results and observed outlines are given in it",
    "units.time": "one model time in units.time_unit (e.g. 12: t = 1 is 12 h)",
    "units.time_unit": "the name of the time unit (h); S and base_rate come out per it",
}

#: Keys of a ``[fields.NAME]`` table (``ngslimb.model.fieldspec``) -> what they are.
FIELD_MEANING = {
    "D": "diffusivity D ≥ 0: a number or a formula in x, y, t and the fields",
    "decay": "decay rate λ of −λc: a number or a formula in x, y, t and the fields",
    "production": "production P: a number or a formula in x, y, t and the fields",
    "initial": "c at t = 0: a number or a formula in x, y",
    "form": "conservative (∂c/∂t + ∇·(cv) = ..., an amount) or material (dc/dt along v, a property of the tissue)",
    "gamma1": "on the skin Γ1: {flux = ...} (influx D ∂c/∂ν) or {value = ...}, a formula in x, y, t, s",
    "gamma2": "on the axis Γ2: {flux = ...} (default {flux = 0}) or {value = ...}, a formula in x, y, t, s",
}

#: Shape parameters (of the functions in ``shapes.SHAPES``) -> what they are.
SHAPE_MEANING = {
    "kind": "starting curve: semicircle, half-ellipse, three-bumps, perturbed-semicircle, points",
    "M": "number of chords of Γ1 (points: 0 keeps the file's)",
    "symmetry": ("the body the outline is a section of: planar (the paper's) or axisymmetric (a body of "
                 "revolution about the axis y = 0: the outline symmetric, M even, volumes for areas)"),
    "R0": "radius",
    "a": "semi-axis along x",
    "b": "semi-axis along y",
    "reading": "three-bumps arcs: out-in-out (the documented reading) or out-out-out",
    "amplitude": "relative amplitude ε of the radial wave",
    "mode": "number of half-waves along Γ1 (legendre: the degree k of P_k)",
    "profile": "the radial wave: cosine, cos(k(θ + π/2)), or legendre, P_k(cos θ) (a sphere's shape mode)",
    "file": "traced outline (CSV x, y per line, or NPZ), bottom end first, both ends on x = 0",
    "resample": "resample the outline to M chords of equal arc length",
    "align": ("move the outline rigidly so that its base chord (first point to last) lies on the axis x = 0, the "
              "bud on x > 0 (a traced outline whose ends sit off the body wall); a note says by how much"),
    "base_dir": "folder a relative file is read from (the scene file's)",
}


#: The traced outline of a template's commented alternative [shape] keys: the checkout's bud, relative to a
#: scene file in the checkout's top folder (``ngslimb scenes tip-growth > my_bud.toml`` there).
OUTLINE = "examples/outlines/bud.csv"


def meaning(dotted: str) -> str:
    """The one-line meaning of ``section.key`` (``fields.NAME.KEY`` for a field's key)."""
    section, _, key = dotted.partition(".")
    if section == "fields":
        return FIELD_MEANING[key.rpartition(".")[2]]
    return SHAPE_MEANING[key] if section == "shape" else MEANING[dotted]


def key_table(scene=None) -> list[tuple[str, str, str]]:
    """(key, default, meaning) of every key; shape keys of `scene`'s kind (all kinds without one)."""

    rows = [("shape.kind", "", SHAPE_MEANING["kind"])]
    kinds = [scene.shape["kind"]] if scene is not None else list(SHAPES)
    seen = set()
    for kind in kinds:
        for key, (_, default) in shape_schema(kind).items():
            if key not in seen:
                seen.add(key)
                rows.append((f"shape.{key}", _show(default), SHAPE_MEANING[key]))
    for section, schema in SECTIONS.items():
        rows += [(f"{section}.{key}", _show(default), MEANING[f"{section}.{key}"])
                 for key, (_, default) in schema.items()]

    rows += [(f"fields.NAME.{key}", _show(default), FIELD_MEANING[key]) for key, default in FIELD_KEYS.items()]
    return rows


def _show(v) -> str:
    return toml_value(v)


def _other_shape(shape: dict) -> list[str]:
    """The [shape] keys of the other way to start, commented out: a traced outline for a starting curve, the
    semicircle for a traced outline; with how to switch."""

    M = shape.get("M") or 64
    if shape["kind"] == "points":
        head = ["# A starting curve instead: replace the keys above by these (ngslimb keys lists the keys of "
                "every kind).", ("kind", "semicircle"), ("M", M), ("R0", 1.0)]
    else:
        head = ["# A traced outline instead: replace the keys above by these. A relative file is read from this "
                "file's folder:",
                f"# {OUTLINE} is the traced bud of ngslimb's checkout, for a scene file in its top folder.",
                ("kind", "points"), ("file", OUTLINE), ("M", 64), ("resample", True),  # examples/my_bud.toml's M
                ("align", False)]
    return [item if isinstance(item, str) else f"# {item[0]} = {toml_value(item[1])}  # {SHAPE_MEANING[item[0]]}"
            for item in head]


def commented_toml(scene) -> str:
    """The scene as TOML with every key, each after a comment saying what it is; in [shape], the keys of a
    traced outline (of a starting curve, for a scene that has an outline) commented out, to switch to."""

    d = scene.to_dict()
    lines = [f"# {scene.name}: {DESCRIPTIONS[scene.name]}" if scene.name in DESCRIPTIONS else f"# {scene.name}",
             "# Run it with  ngslimb run FILE.toml ;  ngslimb keys  lists every key with its default.",
             f"name = {toml_value(d.pop('name'))}  # the scene's name: ngslimb run writes into out/NAME"]
    for section in ("shape", "physics", "numerics", "output", "units"):
        lines += ["", f"[{section}]"]
        for k, v in d[section].items():
            lines.append(f"{k} = {toml_value(v)}  # {meaning(f'{section}.{k}')}")
        if section == "shape":
            lines += _other_shape(d["shape"])
    for name, table in d.get("fields", {}).items():
        lines += ["", f"[fields.{name}]"]
        lines += [f"{k} = {toml_value(v)}  # {FIELD_MEANING[k]}" for k, v in table.items()]
    return "\n".join(lines) + "\n"
