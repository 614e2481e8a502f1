"""The hybrid Stokes problem (18)–(25) on one mesh: assemble, solve, read off the velocity.

The weak form lives in :meth:`StokesSolver._bilinear` and :meth:`StokesSolver._linear`;
the option axes plug into it: the element (``ngslimb.fem.element``), where κ comes from
(``ngslimb.fem.kappa_at``), how surface tension enters (``ngslimb.fem.surface_tension``) and the direct
solver (``ngslimb.fem.inverse``). The multiplier ω of (20) imposes v·τ = 0 on Γ1 weakly;
it lives on the M chords of the polygon, without dofs at the corners A0, AM, and is
tied to one polynomial per chord where Netgen split chords (SPEC §3,
``elements.constraint_dofs``).
"""

from __future__ import annotations

import logging
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError, SolverError
from ..mesh.domain import MeshedDomain
from ..model.physics import Physics
from ..model.symmetry import symmetry_of
from .body_wall import BODY_WALLS
from .element import ELEMENTS, Spaces, constraint_dofs
from .inverse import Blocks, linear_solver
from .kappa_at import KAPPA
from .skin import SKINS
from .surface_tension import TENSION
from .threads import quiet_profiler, single_blas_thread
from .tied import TiedSystem

__all__ = ["StokesSolver", "StokesSolution", "CompoundSolution"]

log = logging.getLogger(__name__)


class CompoundSolution:
    """The parts of a solution's compound GridFunction ``gfu``: velocity first, then pressure."""

    gfu: object

    @property
    def velocity(self):
        """v_h, a vector GridFunction."""
        return self.gfu.components[0]

    @property
    def pressure(self):
        """p_h."""
        return self.gfu.components[1]


@dataclass(eq=False)
class StokesSolution(CompoundSolution):
    """A solution (v_h, p_h, ω_h) on one mesh.

    Attributes
    ----------
    domain : MeshedDomain
    spaces : Spaces
    gfu : ngsolve.GridFunction
        The compound solution; ``velocity``, ``pressure``, ``omega`` are its parts.
    timings : dict
        Seconds spent in "spaces", "assembly" and "solve".
    """

    domain: MeshedDomain
    spaces: Spaces
    gfu: object
    timings: dict = field(default_factory=dict)

    @property
    def omega(self):
        """ω_h on Γ1, the vorticity ∂v2/∂x − ∂v1/∂y of a strong solution."""
        return self.gfu.components[2]

    def vertex_velocity(self, vertices=None) -> np.ndarray:
        """v_h at mesh vertices, shape (k, 2); default: at A0…AM, shape (M + 1, 2).

        Vertex values are read from the dof vector (the P1 part; bubbles and higher
        hierarchical shape functions vanish at vertices), with no point search. For a body
        of revolution the points of the mirror half get their twin's velocity mirrored.
        """
        mirror = vertices is None and self.domain.first > 0
        if vertices is None:
            vertices = self.domain.vertex_of
        u = self.velocity.vec.FV().NumPy()
        n = self.spaces.V.ndof // 2  # VectorH1 stacks its two scalar components
        V = np.c_[u[vertices], u[n + vertices]]
        if mirror:  # the mirror half of a body of revolution moves as the mirror image of its twin
            V[self.domain.mirrored, 1] *= -1.0
        return V

    def normal_velocity(self, normal: np.ndarray | None = None) -> np.ndarray:
        """v_h(A_i)·ν_i, shape (M + 1,); ν defaults to the normals of the run's representation (27)."""
        if normal is None:
            normal = self.domain.boundary.curve(self.domain.curve).normal
        return np.einsum("ij,ij->i", self.vertex_velocity(), normal)


class StokesSolver:
    """Solver of (18)–(25) for given physics and options.

    Parameters
    ----------
    physics : Physics
    element : str
        Key of ``elements.ELEMENTS``: "mini" (default, the paper's) or "taylor-hood".
    order : int or None
        Velocity order (Taylor–Hood: 2 or 3); None or 0 for the element's default.
    inverse : str, LinearSolver or callable
        Linear solver: a key of ``linsolve.SOLVERS`` ("umfpack", default; "superlu",
        "schur-cg", "amg-gmres"), an entry such as ``AmgGmres(rtol=1e-10)``, or a
        callable ``solver(K, b) -> x`` on scipy matrices.
    kappa_at : str
        Key of ``kappa.KAPPA``: "nodes" (default, the paper's P1 interpolant of κ_i
        along the chords) or "quadrature" (the representation's κ at every quadrature
        point).
    surface_tension : str
        Key of ``tension.TENSION``: "explicit" (default, the paper's γκ) or
        "semi-implicit" (Bänsch: needs the step size, ``solve(..., dt=)``).
    skin : str
        Key of ``skins.SKINS``: "paper" (default, (8)–(9)) or "free-surface" (σν = −γκν).
    symmetry : str
        Key of ``ngslimb.model.symmetry.SYMMETRIES``: "planar" (default, the paper's) or
        "axisymmetric" (a body of revolution: every integral weighted by r = y, v2 = 0 on
        the axis, κ the total curvature; the domain's mesh is its meridian half).
    condense : bool or None
        Eliminate the element-interior dofs (MINI's bubbles) before the factorisation
        (static condensation); the same solution to round-off. None (default): the
        element's choice (``Element.condense``, where it was measured to pay).

    Examples
    --------
    >>> b = ngslimb.shapes.semicircle(M=32)
    >>> sol = StokesSolver(Physics(mu=1, S=2, gamma=1)).solve(mesh_domain(b))
    >>> sol.normal_velocity()                      # ≈ S R / 2 = 1 at every A_i
    """

    def __init__(self, physics: Physics, element: str = "mini", order: int | None = None, inverse="umfpack",
                 kappa_at: str = "nodes", surface_tension: str = "explicit", condense: bool | None = None,
                 skin: str = "paper", symmetry: str = "planar"):
        if not isinstance(physics, Physics):
            raise ParameterError(f"physics must be a Physics, got {type(physics).__name__}")
        self.physics = physics
        self.element = ELEMENTS.lookup(element)
        self.order = self.element.order_of(order)
        self.linear_solver = linear_solver(inverse)
        self.kappa = KAPPA.lookup(kappa_at)
        self.tension = TENSION.lookup(surface_tension)
        self.skin = SKINS.lookup(skin)
        self.wall = BODY_WALLS.lookup(physics.body_wall)
        self.symmetry = symmetry_of(symmetry)
        reason = self.symmetry.refuses(tension=self.tension.name)
        if reason:
            raise ParameterError(reason)
        reason = self.wall.refuses(physics.base_rate)
        if reason:
            raise ParameterError(reason)
        if self.tension.implicit and physics.gamma_uses_s:
            raise ParameterError(self.tension.refuses(None, True))
        self.condense = self.element.condense if condense is None else bool(condense)
        quiet_profiler()
        import ngsolve as ng

        self._dt = ng.Parameter(1.0)  # Δt of an implicit surface tension, set per solve
        self._cache = None
        self.iterations = 0  # of the last solve by an iterative solver (``"schur-cg"``, ``"amg-gmres"``)

    @property
    def inverse(self) -> str:
        """Name of the direct solver."""
        return self.linear_solver.name

    # -- the weak form -------------------------------------------------------------
    def _bilinear(self, sp: Spaces, condense: bool = False):
        """The bilinear form of (18)–(23), plus the surface-tension treatment's terms.

        A variable μ(x, t) (a formula, possibly of the fields) stays inside the
        integrals of (21) and (23). The curl–div form is then no longer the weak form of
        −∇·(2μ ε(v)): its Euler–Lagrange equation is −μΔv + ∇p + ω (∂μ/∂y, −∂μ/∂x) − (∇·v)∇μ
        = f + (μ/3)∇S with ω = ∂v2/∂x − ∂v1/∂y (the strong form of (21) integrated by
        parts: (∂(μω)/∂y, −∂(μω)/∂x) − ∇(μ ∇·v) + ∇p), so the two
        extra terms are where a stiffer region pushes on its neighbours; where μ is constant
        they vanish and (6) is recovered. On Γ1 the natural condition keeps (9), p = γκ,
        because (24) carries μ S (w·ν) with the same pointwise μ.
        """
        import ngsolve as ng

        mu = self.physics.mu_cf()
        (v, p, om), (w, q, lam) = sp.X.TnT()
        nu = ng.specialcf.normal(2)  # the chord normal of the polygon (SPEC §3)

        def cross(u):  # u × ν = u1 ν2 − u2 ν1, so c(w, λ) = μ ∫ (w × ν) λ  (23)
            return u[0] * nu[1] - u[1] * nu[0]

        sym = self.symmetry  # the weight r = y and the divergence of a body of revolution
        a = ng.BilinearForm(sp.X, symmetric=False, condense=condense)
        # (21) in curl–div form, which makes p = γκ natural on Γ1 (or the skin's own form,
        # ngslimb.fem.skin); (22) twice for symmetry.
        a += sym.weigh(self.skin.volume(mu, v, w, sym) - sym.div(w) * p - sym.div(v) * q) * ng.dx
        if self.skin.multiplier:
            a += sym.weigh(mu * (cross(w) * om + cross(v) * lam)) * ng.ds("gamma1")
        self.tension.bilinear(a, sp, self.physics, self._dt, sym)
        return a

    def _linear(self, sp: Spaces, kappa_cf, s_gf=None):
        """The right-hand side (24)–(25); s_gf is the arc length on Γ1."""
        import ngsolve as ng

        ph = self.physics
        mu = ph.mu_cf()
        w, q = sp.X.TestFunction()[:2]
        nu = ng.specialcf.normal(2)
        S = ph.S if ph.S_is_constant else ph.S_cf()
        L = ng.LinearForm(sp.X)
        body = ph.f_cf()
        growth = self.skin.body(mu, ph.grad_S())
        if growth is not None:
            body = growth if body is None else body + growth
        sym = self.symmetry
        if body is not None:
            L += sym.weigh(body * w) * ng.dx  # (24), volume part
        skin = self.tension.normal_pressure(ph, kappa_cf, s_gf)
        # (24) on Γ1: the growth term and the skin's pressure γκ in one integrand.
        g = self.skin.boundary_growth(mu, S)
        if g is not None or skin is not None:
            L += sym.weigh((-skin if g is None else g if skin is None else g - skin) * (w * nu)) * ng.ds("gamma1")
        self.skin.volume_growth(L, w, mu, S, sym)
        self.tension.linear(L, sp, ph, kappa_cf, s_gf, sym)  # (24), the rest of a surface-tension treatment
        L += sym.weigh(-S * q) * ng.dx  # (25)
        return L

    # -- one solve -------------------------------------------------------------------
    def solve(self, domain: MeshedDomain, t: float = 0.0, kappa: np.ndarray | None = None, curve=None,
              dt: float | None = None) -> StokesSolution:
        """Assemble and solve (18)–(25) on `domain` at time `t`.

        Parameters
        ----------
        domain : MeshedDomain
        t : float
            Time, for data that depend on it (sets ``physics.time``).
        kappa : ndarray, shape (M + 1,), optional
            Curvature at A0…AM, taken at the nodes whatever ``kappa_at`` says;
            default the curvature of `curve`.
        curve : Curve, optional
            The boundary representation; default the run's (``domain.curve``).
        dt : float, optional
            The step the solution will be used for; required by an implicit surface
            tension (ignored otherwise).

        Returns
        -------
        StokesSolution

        Raises
        ------
        SolverError
            If the factorisation fails or the solution is not finite.
        """
        import ngsolve as ng

        t0 = _time.perf_counter()
        self.physics.time.Set(t)
        reads_fields = bool(self.physics.fields_read)
        if reads_fields:
            self.physics.bind(domain)  # the fields on this mesh (frozen during a step's stages)
        if self.tension.implicit:
            if dt is None or not np.isfinite(dt) or dt <= 0:
                raise ParameterError(f"semi-implicit surface tension needs the step size dt > 0, got {dt!r}")
            self._dt.Set(dt)
        # The spaces, the bilinear form and the factorisation's pattern belong to the
        # mesh: a moved mesh (``ngslimb.mesh.moving``) keeps them, a new mesh builds them.
        c = self._cache
        if c is None or c["mesh"] is not domain.mesh:
            c = self._cache = self._setup(domain)
        elif reads_fields and not self.physics.mu_is_constant and self.physics._reads(self.physics.mu):
            c["a"] = self._bilinear(c["sp"], self.condense)  # μ reads this state's field values
            c["inv"] = None
        if curve is None:
            curve = domain.boundary.curve(domain.curve)
        kappa_cf = (self.kappa.cf(domain, curve, c["kappa"], kappa, self.symmetry) if self.tension.needs_kappa
                    else None)
        t1 = _time.perf_counter()
        s_gf = self._arc_length(c, domain)
        # The linear form is kept with the mesh while its data are the same objects (κ's
        # nodal GridFunction of this mesh, s, the bound fields): only re-assembled.
        key = (kappa_cf, s_gf, self.physics.data_version)
        kept = c.get("L")
        if kept is None or kept[0] is not key[0] or kept[1] is not key[1] or kept[2] != key[2]:
            kept = c["L"] = (*key, self._linear(c["sp"], kappa_cf, s_gf))
        L = kept[3]
        c["a"].Assemble()
        L.Assemble()
        t2 = _time.perf_counter()
        gfu = ng.GridFunction(c["sp"].X)  # a new one per solve: earlier solutions stay valid
        try:
            with single_blas_thread():
                self._factor_and_solve(c, c["a"], L, gfu, self._lifting(c, domain))
        except Exception as exc:
            c["inv"] = None
            c.pop("tied", None)  # its factorisation too: the next solve starts afresh
            raise SolverError(f"the direct solver ({self.inverse}) failed: {exc}") from None
        if not np.all(np.isfinite(gfu.vec.FV().NumPy())):
            c["inv"] = None
            raise SolverError("the Stokes solution is not finite (NaN or inf)")
        timings = {"spaces": t1 - t0, "assembly": t2 - t1, "solve": _time.perf_counter() - t2}
        return StokesSolution(domain, c["sp"], gfu, timings)

    def _arc_length(self, c: dict, domain: MeshedDomain):
        """The normalised arc length s on Γ1 (exact as the chord interpolant), if γ uses it."""
        if not self.physics.gamma_uses_s:
            return None
        arc = np.concatenate([[0.0], np.cumsum(domain.boundary.chords)])
        c["s"].vec.FV().NumPy()[:] = domain.chord_interpolant(arc / arc[-1])
        return c["s"]

    def _setup(self, domain: MeshedDomain) -> dict:
        """Spaces, bilinear form, free dofs, ties and data GridFunctions for `domain`'s mesh."""
        import ngsolve as ng

        reason = self.element.refuses(self.order, domain.curved)
        if reason:
            raise ParameterError(reason)
        mesh = domain.mesh
        sp = self.element.spaces(mesh, self.order, fixed=self.wall.fixed, axis=self.symmetry.weighted)
        # Static condensation of the element-interior dofs (MINI's bubbles, the
        # interior dofs of P3): the same solution to round-off, a smaller factorisation.
        a = self._bilinear(sp, self.condense)
        free, ties = constraint_dofs(sp, domain)
        if not self.skin.multiplier:  # no ω: its dofs fixed to zero
            for d in sp.X.Range(2):
                free.Clear(int(d))
            ties = None
            # Without v·τ = 0 a slide along the axis (v = (0, c)) is free: v2 = 0 at the
            # middle of Γ2, where the bud meets the body, fixes it (a body of revolution
            # has v2 = 0 on its axis already).
            if not self.symmetry.weighted:
                free.Clear(int(sp.V.ndof // 2 + self.skin.anchor(domain)))
        if self.condense:
            free &= sp.X.FreeDofs(coupling=True)
        K = ng.H1(mesh, order=1, definedon=mesh.Boundaries("gamma1"))
        return dict(mesh=mesh, sp=sp, a=a, free=free, ties=ties, inv=None, solves=0, kappa=ng.GridFunction(K),
                    s=ng.GridFunction(K))

    def _lifting(self, c: dict, domain):
        """The body wall's velocity on Γ2 as a vector of X (zero elsewhere), or None where it is zero."""
        import ngsolve as ng

        cf = self.wall.lifting(domain, self.physics.base_rate)
        if cf is None:
            return None
        uD = ng.GridFunction(c["sp"].X)
        # A linear function: interpolated exactly, no interior dofs (so the static condensation is untouched).
        uD.components[0].Set(cf, ng.BND, definedon=c["mesh"].Boundaries("gamma2"))
        return uD.vec

    def _factor_and_solve(self, c: dict, a, L, gfu, uD=None) -> None:
        """Factorise (or refactorise) and solve into gfu; `uD`: the Dirichlet values on Γ2 (a lifting), or None.

        With a lifting the system is solved for v_h − u_D: the right-hand side loses K u_D
        (the condensed K with condensation: u_D has no interior dofs), the fixed dofs keep u_D.
        """
        F = L.vec
        if self.condense:
            F.data += a.harmonic_extension_trans * F
        G = F
        if uD is not None:
            G = F.CreateVector()
            G.data = F - a.mat * uD
        c["solves"] += 1
        if c["ties"] is None and self.linear_solver.ngsolve:
            if c["inv"] is None:
                c["inv"] = self.linear_solver.factor(a.mat, c["free"])
            else:
                c["inv"].Update()  # same pattern, new values
            gfu.vec.data = c["inv"] * G
        elif c["ties"] is None and self.linear_solver.blocks:
            x, self.iterations = self.linear_solver.solve_blocks(self._csr(a), G.FV().NumPy(), self._blocks(c))
            log.debug("%s: %d iterations", self.linear_solver.name, self.iterations)
            gfu.vec.FV().NumPy()[:] = x
        else:
            gfu.vec.FV().NumPy()[:] = self._scipy_solve(a, G, c)
        if uD is not None:
            gfu.vec.data += uD
        if self.condense:
            gfu.vec.data += a.harmonic_extension * gfu.vec
            gfu.vec.data += a.inner_solve * F

    @staticmethod
    def _csr(a):
        """The assembled (condensed) matrix of `a` as scipy CSR."""
        import scipy.sparse as sps

        vals, cols, indptr = a.mat.CSR()
        n = a.mat.height
        return sps.csr_matrix((np.array(vals), np.array(cols), np.array(indptr)), shape=(n, n))

    def _blocks(self, c: dict):
        """The system's `linsolve.Blocks` on this mesh (kept with it; rebuilt when μ's data change)."""
        import ngsolve as ng


        version = self.physics.data_version
        kept = c.get("blocks")
        if kept is not None and kept[0] == version:
            return kept[1]
        sp, free = c["sp"], np.array(list(c["free"]), dtype=bool)
        rows = []
        for i in range(3):
            r = sp.X.Range(i)
            rows.append(r.start + np.flatnonzero(free[r.start:r.stop]))
        p, q = sp.Q.TnT()
        mass = ng.BilinearForm(sp.Q)
        mass += self.symmetry.weigh(1 / self.physics.mu_cf() * p * q) * ng.dx
        mass.Assemble()
        Mp = self._csr(mass)
        local = rows[1] - sp.X.Range(1).start
        node, modes = self._velocity_modes(sp, rows[0])
        blocks = Blocks(u=rows[0], p=rows[1], lam=rows[2], mass=Mp[local][:, local].tocsc(), node=node, modes=modes)
        c["blocks"] = (version, blocks)
        return blocks

    @staticmethod
    def _velocity_modes(sp: Spaces, rows: np.ndarray):
        """The node of each velocity row of X and the near-kernel modes there (`linsolve.Blocks`).

        VectorH1 stacks its two scalar components, so row i of V is component i // (V.ndof/2)
        of the scalar dof i % (V.ndof/2). NGSolve's H1 numbers the vertex dofs first and its
        higher-order functions (edge modes, bubbles) vanish at the vertices, so a linear field
        is its vertex values and zero elsewhere: the modes need no interpolation (``Set`` of
        the four fields took 1 s at M = 256).
        """
        local = rows - sp.X.Range(0).start
        half = sp.V.ndof // 2
        scalar, comp = local % half, local // half
        node = np.unique(scalar, return_inverse=True)[1]
        X = np.asarray(sp.V.mesh.ngmesh.Coordinates(), dtype=float)[:sp.V.mesh.nv, :2]
        vertex = scalar < len(X)
        x, y = np.zeros(len(rows)), np.zeros(len(rows))
        x[vertex], y[vertex] = X[scalar[vertex], 0], X[scalar[vertex], 1]
        one = vertex.astype(float)
        # (1, 0), (0, 1), the rotation (−y, x) and the dilation (x, y), component by component
        modes = np.where((comp == 0)[:, None], np.c_[one, 0 * one, -y, x], np.c_[0 * one, one, x, y])
        return node, modes

    def _scipy_solve(self, a, F, c: dict) -> np.ndarray:
        """Solve Eᵀ K E y = Eᵀ F, u = E y: E keeps the free dofs and writes the tied ones through masters.

        The first solve on a mesh forms Eᵀ K E and factorises it once (a mesh solved once, a new
        mesh every step of a one-stage integrator, pays nothing more). From the second on (the
        stages of a step on the moved mesh) the map to Eᵀ K E and its factorisation are kept
        with the mesh and refactorised in place (``ngslimb.fem.tied``).
        """

        E = c.get("E")
        if E is None:
            E = c["E"] = self._embedding(a.mat.height, c["free"], c["ties"])
        K = self._csr(a)
        if c["solves"] == 1:
            return E @ self.linear_solver.solve_csc((E.T @ K @ E).tocsc(), E.T @ F.FV().NumPy())
        tied = c.get("tied")
        if tied is None or not tied.fits(K.indptr, K.indices):
            tied = c["tied"] = TiedSystem(K.indptr, K.indices, E, self.linear_solver)
        return tied.solve(K.data, F.FV().NumPy())

    @staticmethod
    def _embedding(n: int, free, ties):
        """E (n × width, scipy CSR): the identity on the free dofs, the tied ones through their masters."""
        import scipy.sparse as sps

        keep = np.flatnonzero(np.array(list(free), dtype=bool))
        col_of = np.full(n, -1)
        col_of[keep] = np.arange(len(keep))
        rows, cs, ws = [keep], [np.arange(len(keep))], [np.ones(len(keep))]
        width = len(keep)
        if ties is not None:
            extra = len(keep) + ties.cols - ties.ndof  # the chords' interior modes, after the kept dofs
            master = np.where(ties.cols < ties.ndof, col_of[np.minimum(ties.cols, n - 1)], extra)
            rows.append(ties.rows), cs.append(master), ws.append(ties.weights)
            width += ties.nextra
        return sps.csr_matrix((np.concatenate(ws), (np.concatenate(rows), np.concatenate(cs))), shape=(n, width))
