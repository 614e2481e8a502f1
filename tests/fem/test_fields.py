"""Fields on the growing bud (ngslimb.fem.fields, ngslimb.model.fieldspec): orders fitted on three levels or more
against exact solutions, ∫ c through remeshes, the variable-μ Stokes solve, the coupling, the scenes."""

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")

import ngslimb as nl  # noqa: E402
from ngslimb import ParameterError
from ngslimb.fem.fields import FieldSet, transfer_p1
from ngslimb.mesh.domain import MeshSettings, matched_n_axis, mesh_domain
from ngslimb.model.fieldspec import check_fields
from ngslimb.output.diagnostics import read_diagnostics
from ngslimb.output.writer import RunWriter
from ngslimb.verify.convergence import fitted_order

TOL = 0.2  # |fitted order − expected| on both sides


def _domain(M):
    b = nl.shapes.semicircle(M=M)
    return mesh_domain(b, MeshSettings(n_axis=matched_n_axis(b)))


def _h(dom):
    return np.sqrt(dom.boundary.area / dom.ntri)


def _l2(a, b, mesh):
    return float(np.sqrt(ng.Integrate((a - b) ** 2, mesh)))


# -- the field step ----------------------------------------------------------------------------
def test_diffusion_reaction_has_spatial_order_two():
    # c = (1 + t) u: implicit Euler is exact in time for it, so only the P1 error is left.
    u = "cos(x)*(1+y**2)"
    lap = "(1+t)*(-cos(x)*(1+y**2) + 2*cos(x))"
    P = f"{u} - 0.5*{lap} + (1+t)*{u}"
    hs, errs = [], []
    for M in (8, 16, 32):
        dom = _domain(M)
        fs = FieldSet(check_fields({"c": {"D": 0.5, "decay": 1.0, "production": P, "initial": u,
                                          "gamma1": {"value": f"(1+t)*{u}"}}}))
        fs.start(dom)
        fs.step(0.1, 0.1)
        hs.append(_h(dom))
        errs.append(_l2(fs.values["c"], 1.1 * ng.cos(ng.x) * (1 + ng.y**2), dom.mesh))
    p = fitted_order(hs, errs)
    assert abs(p - 2) <= TOL, f"L2 order {p:.3f}, errors {errs}"


def test_field_step_is_first_order_in_time():
    # On one mesh the spatial error is the same at every Δt: successive differences show the time order.
    dom = _domain(8)
    spec = {"D": 0.5, "decay": 1.0, "production": "(1 + x)*cos(3*t)", "initial": "1 + x*y",
            "gamma1": {"flux": "sin(2*t)*s"}}
    ends, dts = [], [0.1, 0.05, 0.025, 0.0125]
    for dt in dts:
        fs = FieldSet(check_fields({"c": spec}))
        fs.start(dom)
        for n in range(round(0.4 / dt)):
            fs.step(dt, (n + 1) * dt)
        ends.append(fs.values["c"].vec.FV().NumPy().copy())
    diffs = [np.abs(a - b).max() for a, b in zip(ends, ends[1:], strict=False)]
    p = fitted_order(dts[:-1], diffs)
    assert abs(p - 1) <= TOL, f"time order {p:.3f}, differences {diffs}"


def test_a_reaction_between_two_species_is_first_order():
    # a → b at rate k, uniform in space: a = e^{−kt}, b = 1 − e^{−kt}; b reads a (explicit in it).
    dom = _domain(8)
    k, T = 2.0, 0.5
    dts, errs = [0.05, 0.025, 0.0125], []
    for dt in dts:
        fs = FieldSet(check_fields({"a": {"decay": k, "initial": 1.0}, "b": {"production": f"{k}*a"}}))
        fs.start(dom)
        for n in range(round(T / dt)):
            fs.step(dt, (n + 1) * dt)
        b = fs.values["b"].vec.FV().NumPy()
        assert np.ptp(b) < 1e-12  # stays uniform
        errs.append(abs(b[0] - (1 - np.exp(-k * T))))
    p = fitted_order(dts, errs)
    assert abs(p - 1) <= TOL, f"reaction order {p:.3f}, errors {errs}"


def _rotation(X):
    # v = ∇⊥ψ, ψ = (x² + y² − 1) x: divergence free, tangent to the unit circle, v1 = 0 on x = 0.
    return np.c_[2 * X[:, 0] * X[:, 1], -(3 * X[:, 0] ** 2 + X[:, 1] ** 2 - 1)]


def test_transport_with_a_given_velocity_is_first_order():
    # c = g(ψ) is steady under the flow; every step moves the mesh with v and carries c back to it.
    g = "exp(-(((x*x + y*y - 1)*x + 0.2)/0.15)**2)"
    psi = (ng.x * ng.x + ng.y * ng.y - 1) * ng.x
    dts, errs, drift = [], [], []
    for M, N in ((8, 2), (16, 4), (32, 8)):
        dom = _domain(M)
        fs = FieldSet(check_fields({"c": {"initial": g}}))
        fs.start(dom)
        m0 = fs.totals()["c"]
        V = _rotation(dom.vertex_coordinates())
        for n in range(N):
            fs.step(0.4 / N, (n + 1) * 0.4 / N, V, new_domain=dom)
        dts.append(0.4 / N)
        errs.append(_l2(fs.values["c"], ng.exp(-((psi + 0.2) / 0.15) ** 2), dom.mesh))
        drift.append(abs(fs.totals()["c"] / m0 - 1))
    p = fitted_order(dts, errs)
    assert abs(p - 1) <= TOL, f"transport order {p:.3f} (Δt ~ h), errors {errs}"
    assert max(drift) <= 1e-12, drift  # the carry-over's correction keeps ∫ c


def test_a_material_field_keeps_its_values_along_the_flow():
    # v = a x (the growing semicircle): the fields' mesh moves with it and fits every new mesh, so a
    # material field (D = 0) keeps its vertex values exactly and its amount grows like the area.
    dom = _domain(16)
    fs = FieldSet(check_fields({"m": {"initial": "exp(-((x-0.4)**2 + y**2)/0.05)", "form": "material"},
                                "c": {"initial": "exp(-((x-0.4)**2 + y**2)/0.05)"}}))
    fs.start(dom)
    m0, total0, area0 = fs.values["m"].vec.FV().NumPy().copy(), fs.totals(), dom.boundary.area
    b, a, dt = dom.boundary, 1.0, 0.02
    for n in range(10):
        X = fs.positions()
        b = nl.Boundary(b.points * (1 + a * dt))
        fs.step(dt, (n + 1) * dt, a * X, new_domain=_domain_of(b))
    assert fs.remesh_errors == []  # no carry-over was needed
    assert np.abs(fs.values["m"].vec.FV().NumPy() - m0).max() < 1e-13
    grown = (1 + a * dt) ** 20
    assert abs(fs.totals()["m"] / (total0["m"] * grown) - 1) < 1e-12  # material: the amount grows
    assert abs(fs.totals()["c"] / total0["c"] - 1) < 1e-12  # conservative: the amount is kept
    assert b.area == pytest.approx(area0 * grown, rel=1e-12)


def test_transfer_is_exact_for_linear_functions():
    dom, other = _domain(8), _domain(12)
    X, Z = dom.vertex_coordinates(), other.vertex_coordinates()
    vals, outside = transfer_p1(X, dom.triangles(), 1 + 2 * X[:, 0] - X[:, 1], Z)
    inside = np.ones(len(Z), bool)
    if outside:  # the nearest vertex's value: not exact, so left out
        from matplotlib.tri import Triangulation

        inside = Triangulation(X[:, 0], X[:, 1], dom.triangles()).get_trifinder()(Z[:, 0], Z[:, 1]) >= 0
    assert np.abs(vals - (1 + 2 * Z[:, 0] - Z[:, 1]))[inside].max() < 1e-13


# -- the variable-μ Stokes solve ----------------------------------------------------------------
def test_variable_mu_stokes_against_a_manufactured_solution():
    # v = a (x, y) is normal to the circle (v·τ = 0) and has v1 = 0 on x = 0; p = 1 on the circle = γκ.
    # f is the strong form of (21)–(22) with μ(x) inside, (∂(μω)/∂y, −∂(μω)/∂x) − ∇(μ∇·v) + ∇p,
    # minus the (μ/3)∇S of (24), with S = ∇·v.
    x, y = ng.x, ng.y
    a = 1 + x * x * y
    v = ng.CoefficientFunction((x * a, y * a))
    mu = 2 + ng.sin(x + y)
    p = 1 + (x * x + y * y - 1) * y
    div = v[0].Diff(x) + v[1].Diff(y)
    om = v[1].Diff(x) - v[0].Diff(y)
    f = ng.CoefficientFunction(((mu * om).Diff(y) - (mu * div).Diff(x) + p.Diff(x) - mu / 3 * div.Diff(x),
                                -(mu * om).Diff(x) - (mu * div).Diff(y) + p.Diff(y) - mu / 3 * div.Diff(y)))
    grad_v = ng.CoefficientFunction((v[0].Diff(x), v[0].Diff(y), v[1].Diff(x), v[1].Diff(y)), dims=(2, 2))
    hs, e1, e0 = [], [], []
    for M in (8, 16, 32):
        dom = _domain(M)
        sol = nl.StokesSolver(nl.Physics(mu=mu, S=div, gamma=1.0, f=f)).solve(dom)
        d = ng.Grad(sol.velocity) - grad_v
        hs.append(_h(dom))
        e1.append(float(np.sqrt(ng.Integrate(ng.InnerProduct(d, d), dom.mesh))))
        e0.append(_l2(sol.velocity, v, dom.mesh))
    p1, p0 = fitted_order(hs, e1), fitted_order(hs, e0)
    assert abs(p1 - 1) <= TOL, f"MINI H1 order {p1:.3f}, errors {e1}"
    assert abs(p0 - 2) <= TOL, f"MINI L2 order {p0:.3f}, errors {e0}"


def test_grad_S_follows_the_chain_rule_through_a_field():
    dom = _domain(12)
    gf = ng.GridFunction(ng.H1(dom.mesh, order=1))
    gf.Set(ng.x)  # exact in P1

    class Source:
        def values_on(self, domain):
            return {"c": gf}

    ph = nl.Physics(S="c**2 + y", fields=("c",))
    ph.attach(Source())
    ph.bind(dom)
    g = ph.grad_S()
    assert ng.Integrate((g[0] - 2 * ng.x) ** 2 + (g[1] - 1) ** 2, dom.mesh) < 1e-24


# -- runs ---------------------------------------------------------------------------------------
def _with_fields(scene, fields, **physics):
    d = scene.to_dict()
    d["fields"] = fields
    d["physics"].update(physics)
    return nl.Scene(**d)


def test_an_unread_field_leaves_the_run_bit_for_bit_and_keeps_its_amount(monkeypatch):
    sc = nl.scenes.load("semicircle").replace(M=12, n_axis=6, t_end=0.02, S="1 + x")
    plain = nl.simulate(sc)
    monkeypatch.setattr(FieldSet, "DRIFT", 0.0)  # onto every new mesh: a carry-over per step
    withf = nl.simulate(_with_fields(sc, {"m": {"D": 0.1, "initial": "exp(-((x-0.5)**2 + y**2)/0.1)"}}))
    assert withf.success and plain.success
    assert np.array_equal(plain.boundaries, withf.boundaries)
    assert np.array_equal(plain.area_expected, withf.area_expected)
    assert np.array_equal(plain.mesh_triangles, withf.mesh_triangles)
    total = withf.diagnostics["total_m"]
    assert len(total) == withf.nsteps + 1
    # No sources, zero flux: ∫ c through every new mesh to round-off (the correction).
    assert np.abs(total / total[0] - 1).max() <= 1e-12, total
    assert len(withf.fields["remesh_errors"]) == withf.nsteps


def test_growth_read_from_a_constant_field_is_the_constant_growth():
    # S = "c" with a material field c ≡ 2: the run is the semicircle's with S = 2, whose Euler radius
    # is R0 (1 + S Δt / 2)^N exactly (SPEC §4.3), through the chain rule (∇S = 0) and the interpolation.
    sc = nl.scenes.load("semicircle").replace(M=16, n_axis=8, t_end=0.02)
    res = nl.simulate(_with_fields(sc, {"c": {"initial": 2.0, "form": "material"}}, S="c"))
    assert res.success
    assert np.abs(np.abs(res.final_boundary[[0, -1], 1]) - 1.005**4).max() < 1e-12
    assert np.allclose(res.diagnostics["total_c"], 2 * res.area, rtol=1e-12)


@pytest.mark.parametrize("name", ["aer-outgrowth", "condensation"])
def test_the_field_scenes_run_shortened(name, tmp_path):
    sc = nl.scenes.load(name).replace(M=16, n_axis=8, t_end=0.02, dt=5e-3)
    observers = [RunWriter(tmp_path, vtk_every=4, figures=["boundary"], animation=False)] if name == "aer" \
        "-outgrowth" else []
    res = nl.simulate(sc, observers=observers)
    assert res.success, res.message
    b = nl.Boundary(res.final_boundary)
    assert not b.self_intersections()
    assert b.area > res.area[0]
    for spec in sc.field_specs:
        assert np.all(np.isfinite(res.diagnostics[f"total_{spec.name}"]))
    if observers:
        diag = read_diagnostics(tmp_path / "diagnostics.csv")
        assert np.array_equal(diag["total_fgf"], res.diagnostics["total_fgf"])
        assert diag["total_fgf"][-1] > diag["total_fgf"][0] == 0.0  # fed through the skin
        assert 'Name="fgf"' in (tmp_path / "vtk" / "step_000004.vtu").read_text(errors="replace")
        assert (tmp_path / "fields.png").stat().st_size > 0


def test_a_resumed_run_goes_on_with_its_fields(tmp_path):
    """The checkpoint holds the fields (their mesh, values, totals); a resumed run carries them onto its first
    mesh with ∫ c kept, and ends where the uninterrupted run ends to the carry-over's interpolation error."""
    from ngslimb.output.checkpoint import read_checkpoint, write_checkpoint

    sc = nl.scenes.load("condensation").replace(M=16, n_axis=8, dt=5e-3)
    whole = nl.simulate(sc.replace(t_end=0.04))
    half = nl.simulate(sc.replace(t_end=0.02))
    write_checkpoint(half.checkpoint, tmp_path / "cp.npz")
    cp = read_checkpoint(tmp_path / "cp.npz")
    assert set(cp.fields["values"]) == {"fgf", "cartilage"}
    assert cp.fields["totals"]["fgf"] == pytest.approx(half.diagnostics["total_fgf"][-1], rel=1e-12)
    rest = nl.simulate(sc.replace(t_end=0.04), resume=cp)
    assert rest.success and rest.diagnostics["total_fgf"][0] == pytest.approx(cp.fields["totals"]["fgf"], rel=1e-12)
    for k in ("fgf", "cartilage"):
        assert rest.diagnostics[f"total_{k}"][-1] == pytest.approx(whole.diagnostics[f"total_{k}"][-1], rel=1e-3)
    assert np.abs(rest.final_boundary - whole.final_boundary).max() < 1e-4
    # The growth integral of the first state reads the restored fields, not their initial values.
    assert rest.area_expected[0] == half.area_expected[-1] == whole.area_expected[4]
    steps = lambda r: np.diff(r.area_expected)  # noqa: E731
    np.testing.assert_allclose(steps(rest), steps(whole)[4:], rtol=1e-3)


def test_a_ctrl_c_in_the_field_step_drops_the_step(monkeypatch):
    """Interrupted half way through the field step of step 3, the run ends at state 2: its boundary, fields
    and area_expected together, as the uninterrupted run had them there."""
    sc = nl.scenes.load("aer-outgrowth").replace(M=12, n_axis=6, t_end=0.02)
    whole = nl.simulate(sc)
    real, calls = FieldSet.needs_new_mesh, []

    def interrupted(self, domain):  # called after the step has replaced the values
        calls.append(domain)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(self, domain)

    monkeypatch.setattr(FieldSet, "needs_new_mesh", interrupted)
    part = nl.simulate(sc)
    assert part.interrupted and part.nsteps == 2 and part.message.startswith("interrupted after step 2 ")
    cp = part.checkpoint
    assert cp.step == 2 and np.array_equal(cp.points, whole.boundaries[2])
    assert cp.area_expected == whole.area_expected[2]
    assert cp.fields["totals"]["fgf"] == whole.diagnostics["total_fgf"][2]


def test_fields_round_trip_through_toml_and_set(tmp_path):
    sc = nl.scenes.load("condensation")
    again = nl.Scene.from_toml(sc.write_toml(tmp_path / "s.toml"))
    assert again.to_dict() == sc.to_dict()
    changed = sc.with_values({"fields.fgf.D": 0.5})
    assert changed.fields["fgf"]["D"] == 0.5 and sc.fields["fgf"]["D"] == 0.3


@pytest.mark.parametrize("fields, physics, words", [
    ({"fgf": {"D": -1.0}}, {}, "fields.fgf.D must be >= 0"),
    ({"fgf": {"D": 0.1}}, {"S": "1 + fgg"}, "physics.S"),
    ({"fgf": {"production": "2*shh"}}, {}, "fields.fgf.production"),
    ({"x": {"D": 0.1}}, {}, "fields.x"),
    ({"s": {}}, {}, "fields.s"),
    ({"fgf": {"diffusion": 0.1}}, {}, "unknown key fields.fgf.diffusion"),
    ({"fgf": {"gamma1": {"neumann": 1.0}}}, {}, "fields.fgf.gamma1"),
    ({"fgf": {"form": "lagrangian"}}, {}, "fields.fgf.form"),
])
def test_bad_field_input_is_a_parameter_error_naming_the_key(fields, physics, words):
    d = nl.scenes.load("semicircle").to_dict()
    d["fields"] = fields
    d["physics"].update(physics)
    with pytest.raises(ParameterError, match=words.replace(".", r"\.")):
        nl.Scene(**d)


# -- measurements (opt-in) ---------------------------------------------------------------------
@pytest.mark.slow
def test_paper_semicircle_with_an_unread_field_is_the_exact_euler_radius():
    sc = _with_fields(nl.scenes.load("semicircle"), {"m": {"D": 0.1, "initial": "x"}})
    res = nl.simulate(sc)
    assert np.allclose(res.final_boundary[[0, -1], 1], [-1.6466685, 1.6466685], atol=1e-6)


@pytest.mark.slow
def test_the_splitting_is_first_order_in_time():
    # Successive differences of the end points show the time order of the split boundary/field step.
    # (wave_check off: at M = 16 the guard stops this run at step 11, also with a smooth formula for S.)
    sc = nl.scenes.load("aer-outgrowth").replace(M=16, n_axis=8, t_end=0.4, wave_check=False)
    dts = [0.04, 0.02, 0.01, 0.005, 0.0025]
    ends = [nl.simulate(sc, dt=dt).final_boundary for dt in dts]
    diffs = [np.abs(a - b).max() for a, b in zip(ends, ends[1:], strict=False)]
    p = fitted_order(dts[:-1], diffs)
    assert abs(p - 1) <= TOL, f"splitting order {p:.3f}, differences {diffs}"


@pytest.mark.slow
def test_aer_elongates_the_bud_against_uniform_growth_of_the_same_total():
    sc = nl.scenes.load("aer-outgrowth")
    aer = nl.simulate(sc)
    S_uniform = np.log(aer.area[-1] / aer.area[0]) / sc.numerics["t_end"]
    uni = nl.simulate(sc.with_values({"physics.S": float(S_uniform)}))
    assert abs(uni.area[-1] / aer.area[-1] - 1) < 0.01

    def ratio(P):
        return P[:, 0].max() / np.ptp(P[:, 1])

    assert ratio(aer.final_boundary) > ratio(uni.final_boundary) + 0.1


# -- the skin condition (ngslimb.fem.skin) --------------------------------------------------------
@pytest.mark.parametrize("skin, shift", [("paper", 1), ("free-surface", 0)])
def test_a_perturbed_circle_decays_at_the_closed_form_rate_of_its_skin(skin, shift):
    # r = R(1 + ε cos nφ), S = 0: v_r(R) = −λ_n R ε cos nφ with λ_n = (n − 1)γ/(2μR) for the paper's
    # v·τ = 0, p = γκ and nγ/(2μR) for the free surface σν = −γκν (skins module docstring).
    eps, M = 1e-3, 64
    theta = -np.pi / 2 + np.pi * np.arange(M + 1) / M
    for n in (2, 3, 4):
        dom = _domain_of(nl.shapes.perturbed_semicircle(M=M, amplitude=eps, mode=n))
        sol = nl.StokesSolver(nl.Physics(mu=1.0, S=0.0, gamma=1.0), skin=skin).solve(dom)
        mode = np.cos(n * (theta + np.pi / 2))
        lam = -sol.normal_velocity() @ mode / (mode @ mode) / eps
        exact = (n - shift) / 2
        assert abs(lam / exact - 1) < 5e-3, f"{skin}, n = {n}: rate {lam:.5f}, closed form {exact}"


def test_the_free_surface_keeps_the_exact_semicircle():
    # v = S x/2 has no shear: it solves the free-surface problem too (p = γ/R + μS/3).
    sc = nl.scenes.load("semicircle").replace(M=16, n_axis=8, t_end=0.02, skin="free-surface")
    res = nl.simulate(sc)
    assert np.abs(res.final_boundary[[0, -1], 1] - [-1.005**4, 1.005**4]).max() < 1e-13
    assert "free-surface skin" in res.numerics


def _domain_of(b):
    return mesh_domain(b, MeshSettings(n_axis=matched_n_axis(b)))
