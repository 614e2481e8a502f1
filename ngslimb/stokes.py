"""The hybrid Stokes problem (18)–(25) on one mesh: assemble, solve, read off the velocity.

All of the weak form lives in :meth:`StokesSolver._forms`. The multiplier ω of (20)
imposes v·τ = 0 on Γ1 weakly; it lives on the M chords of the polygon (P1 hats on
A0…AM), without dofs at the corners A0, AM (SPEC §3). If Netgen split chords, the
multiplier's values at the inserted vertices are tied to the chord's end values
(linear along the chord), so the constraint space does not change with the mesh.
"""

from __future__ import annotations

import logging
import time as _time
from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError, SolverError
from .meshing import MeshedDomain
from .boundary_cf import chord_polynomial_cf, chord_polynomials
from .physics import Physics
from .spaces import Spaces, make_spaces
from .threads import single_blas_thread

__all__ = ["StokesSolver", "StokesSolution"]

log = logging.getLogger(__name__)

# Direct solvers that factor the symmetric indefinite system (SPEC §3). NGSolve's
# "sparsecholesky" breaks down on it (NaN) and pardiso is absent from the pip wheels.
_NGSOLVE_INVERSES = ("umfpack",)
INVERSES = _NGSOLVE_INVERSES + ("superlu",)
#: Where the curvature of (24) is taken: the paper's nodal values, or at quadrature points.
KAPPA_AT = ("nodes", "quadrature")
#: How surface tension enters: the paper's explicit γκ, or Bänsch's semi-implicit form.
SURFACE_TENSION = ("explicit", "semi-implicit")


@dataclass(eq=False)
class StokesSolution:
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
    def velocity(self):
        """v_h, a vector GridFunction."""
        return self.gfu.components[0]

    @property
    def pressure(self):
        """p_h."""
        return self.gfu.components[1]

    @property
    def omega(self):
        """ω_h on Γ1, the vorticity ∂v2/∂x − ∂v1/∂y of a strong solution."""
        return self.gfu.components[2]

    def vertex_velocity(self, vertices=None) -> np.ndarray:
        """v_h at mesh vertices, shape (k, 2); default: at A0…AM, shape (M + 1, 2).

        Vertex values are read from the dof vector (the P1 part; bubbles and higher
        hierarchical shape functions vanish at vertices), with no point search.
        """
        if vertices is None:
            vertices = self.domain.vertex_of
        u = self.velocity.vec.FV().NumPy()
        n = self.spaces.V.ndof // 2  # VectorH1 stacks its two scalar components
        return np.c_[u[vertices], u[n + vertices]]

    def normal_velocity(self, normal: np.ndarray | None = None) -> np.ndarray:
        """v_h(A_i)·ν_i, shape (M + 1,); ν defaults to the spline normals (27)."""
        if normal is None:
            normal = self.domain.boundary.spline.normal
        return np.einsum("ij,ij->i", self.vertex_velocity(), normal)


class StokesSolver:
    """Solver of (18)–(25) for given physics and element.

    Parameters
    ----------
    physics : Physics
    element : str
        Key of ``spaces.ELEMENTS``: "mini" (default, the paper's) or "taylor-hood".
    order : int or None
        Velocity order for Taylor–Hood (2 or 3); None for the element's default.
    inverse : str
        Direct solver: "umfpack" (NGSolve's, default) or "superlu" (scipy's).
    kappa_at : str
        Where the curvature in (24) comes from: "nodes" (default, the paper's: the
        P1 interpolant of κ_i along the chords) or "quadrature" (the boundary
        representation's κ at every quadrature point, see ``boundary_cf``).
    surface_tension : str
        "explicit" (default, the paper's (24): γκ of the current boundary) or
        "semi-implicit": the curvature term of (24) written weakly as the surface
        tension of the boundary at the new position x = xⁿ + Δt v (Bänsch 2001),

            ∫Γ1 γ κ (w·ν) ds = ∫Γ1 γ ∇Γx : ∇Γw ds + ∫Γ1 w·∇Γγ ds − [γ τ·w]_{A0}^{AM},

        whose first term at xⁿ + Δt v adds γ Δt ∫Γ1 ∇Γv : ∇Γw ds to the matrix. The
        corner terms vanish for this geometry: at A0 and AM w1 = 0 (w ∈ W) and the
        tangent is horizontal (Γ1 meets the axis at a right angle, (13)); dropping
        them imposes (13) weakly on the polygon. Then ∇Γx = I − ν⊗ν and
        ∇Γx : ∇Γw = divΓ w. It needs the step size (``solve(..., dt=)``) and a γ
        that does not depend on s. The curvature comes from the (curved) mesh
        itself, so ``kappa_at`` and the curve's κ do not enter.
    condense : bool
        Eliminate the element-interior dofs (MINI's bubbles) before the factorisation
        (static condensation); the same solution to round-off.

    Examples
    --------
    >>> b = ngslimb.shapes.semicircle(M=32)
    >>> sol = StokesSolver(Physics(mu=1, S=2, gamma=1)).solve(mesh_domain(b))
    >>> sol.normal_velocity()                      # ≈ S R / 2 = 1 at every A_i
    """

    def __init__(self, physics: Physics, element: str = "mini", order: int | None = None, inverse: str = "umfpack",
                 kappa_at: str = "nodes", surface_tension: str = "explicit", condense: bool = True):
        if not isinstance(physics, Physics):
            raise ParameterError(f"physics must be a Physics, got {type(physics).__name__}")
        if inverse not in INVERSES:
            raise ParameterError(f"numerics.inverse must be one of {list(INVERSES)}, got {inverse!r}")
        if kappa_at not in KAPPA_AT:
            raise ParameterError(f"numerics.kappa_at must be one of {list(KAPPA_AT)}, got {kappa_at!r}")
        self.physics = physics
        self.element = element
        self.order = order
        self.inverse = inverse
        self.kappa_at = kappa_at
        if surface_tension not in SURFACE_TENSION:
            raise ParameterError(
                f"numerics.surface_tension must be one of {list(SURFACE_TENSION)}, got {surface_tension!r}"
            )
        if surface_tension == "semi-implicit" and physics.gamma_uses_s:
            raise ParameterError("numerics.surface_tension = \"semi-implicit\" needs a γ that does not depend on s")
        self.surface_tension = surface_tension
        self.condense = bool(condense)
        import ngsolve as ng

        self._dt = ng.Parameter(1.0)  # Δt of semi-implicit surface tension, set per solve
        self._cache = None

    # -- the weak form -------------------------------------------------------------
    def _bilinear(self, sp: Spaces, condense: bool = False):
        """The bilinear form of (18)–(23); with semi-implicit surface tension also γΔt ∫ ∇Γv : ∇Γw."""
        import ngsolve as ng

        mu = self.physics.mu
        (v, p, om), (w, q, lam) = sp.X.TnT()
        nu = ng.specialcf.normal(2)  # the chord normal of the polygon (SPEC §3)

        def curl(u):
            return ng.Grad(u)[1, 0] - ng.Grad(u)[0, 1]

        def cross(u):  # u × ν = u1 ν2 − u2 ν1, so c(w, λ) = μ ∫ (w × ν) λ  (23)
            return u[0] * nu[1] - u[1] * nu[0]

        a = ng.BilinearForm(sp.X, symmetric=False, condense=condense)
        # (21) in curl–div form, which makes p = γκ natural on Γ1; (22) twice for symmetry.
        a += (mu * curl(v) * curl(w) + mu * ng.div(v) * ng.div(w) - ng.div(w) * p - ng.div(v) * q) * ng.dx
        a += mu * (cross(w) * om + cross(v) * lam) * ng.ds("gamma1")
        if self.surface_tension == "semi-implicit":
            gamma = self.physics.gamma_cf()
            a += gamma * self._dt * ng.InnerProduct(ng.Grad(v).Trace(), ng.Grad(w).Trace()) * ng.ds("gamma1")
        return a

    def _linear(self, sp: Spaces, kappa_cf, s_gf=None, semi: bool = False):
        """The right-hand side (24)–(25); s_gf is the arc length on Γ1.

        With `semi` (semi-implicit surface tension) the curvature term is Bänsch's
        weak form at xⁿ: −∫ γ divΓ w − ∫ w·∇Γγ.
        """
        import ngsolve as ng

        ph = self.physics
        mu = ph.mu
        w, q = sp.X.TestFunction()[:2]
        nu = ng.specialcf.normal(2)
        S = ph.S if ph.S_is_constant else ph.S_cf()
        L = ng.LinearForm(sp.X)
        body = ph.f_cf()
        gradS = ph.grad_S()
        if gradS is not None:
            body = mu / 3 * gradS if body is None else body + mu / 3 * gradS
        if body is not None:
            L += body * w * ng.dx  # (24), volume part
        if not semi:
            L += (mu * S - ph.gamma_cf(s_gf) * kappa_cf) * (w * nu) * ng.ds("gamma1")  # (24), Γ1 part
        else:
            gamma = ph.gamma_cf()
            L += mu * S * (w * nu) * ng.ds("gamma1")
            L += -gamma * ng.Trace(ng.Grad(w).Trace()) * ng.ds("gamma1")  # −∫ γ ∇Γxⁿ : ∇Γw = −∫ γ divΓ w
            if not isinstance(gamma, (int, float)):
                gcf = ng.CoefficientFunction(gamma)
                grad_g = ng.CoefficientFunction((gcf.Diff(ng.x), gcf.Diff(ng.y)))
                # −∫ w·∇Γγ; the tangential projection of ∇γ
                L += -(w * grad_g - (w * nu) * (grad_g * nu)) * ng.ds("gamma1")
        L += -S * q * ng.dx  # (25)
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
            Curvature at A0…AM for ``kappa_at = "nodes"``; default the nodal curvature
            of `curve`. Its P1 interpolant along the chords enters (24).
        curve : Curve, optional
            The boundary representation (``ngslimb.curves``); default the paper's
            spline. With ``kappa_at = "quadrature"`` its curvature is taken at the
            quadrature points of (24).
        dt : float, optional
            The step the solution will be used for; required for semi-implicit
            surface tension (ignored otherwise).

        Returns
        -------
        StokesSolution

        Raises
        ------
        SolverError
            If the factorisation fails or the solution is not finite.
        """
        import ngsolve as ng

        timings = {}
        t0 = _time.perf_counter()
        self.physics.time.Set(t)
        mesh = domain.mesh
        semi = self.surface_tension == "semi-implicit"
        if semi:
            if dt is None or not np.isfinite(dt) or dt <= 0:
                raise ParameterError(f"semi-implicit surface tension needs the step size dt > 0, got {dt!r}")
        # The spaces, the bilinear form and the factorisation's pattern belong to the
        # mesh: a moved mesh (``ngslimb.moving``) keeps them, a new mesh builds them.
        c = self._cache
        if c is None or c["mesh"] is not mesh:
            c = self._cache = self._setup(domain)
        sp = c["sp"]
        if curve is None:
            curve = domain.boundary.curve("spline")  # the paper's, with κ anywhere on a chord
        if semi:
            self._dt.Set(dt)
            kappa_cf = None  # the curvature comes from the mesh (Bänsch's form)
        elif self.kappa_at == "quadrature" and kappa is None:
            kappa_cf = chord_polynomial_cf(domain, chord_polynomials(domain.boundary.points, curve))
        else:
            kappa_cf = c["kappa"]
            kappa_cf.vec.FV().NumPy()[:] = domain.chord_interpolant(curve.kappa if kappa is None else kappa)
        s_gf = None
        if self.physics.gamma_uses_s:
            # Normalised arc length along the polygon: exact as the chord interpolant.
            arc = np.concatenate([[0.0], np.cumsum(domain.boundary.chords)])
            s_gf = c["s"]
            s_gf.vec.FV().NumPy()[:] = domain.chord_interpolant(arc / arc[-1])
        t1 = _time.perf_counter()
        timings["spaces"] = t1 - t0

        a = c["a"]
        L = self._linear(sp, kappa_cf, s_gf, semi)
        a.Assemble()
        L.Assemble()
        t2 = _time.perf_counter()
        timings["assembly"] = t2 - t1

        gfu = ng.GridFunction(sp.X)  # a new one per solve: earlier solutions stay valid
        try:
            with single_blas_thread():
                self._factor_and_solve(c, a, L, gfu)
        except SolverError:
            raise
        except Exception as exc:
            c["inv"] = None
            raise SolverError(f"the direct solver ({self.inverse}) failed: {exc}") from None
        u = gfu.vec.FV().NumPy()
        if not np.all(np.isfinite(u)):
            c["inv"] = None
            raise SolverError("the Stokes solution is not finite (NaN or inf)")
        timings["solve"] = _time.perf_counter() - t2
        return StokesSolution(domain, sp, gfu, timings)

    def _factor_and_solve(self, c: dict, a, L, gfu) -> None:
        """Factorise (or refactorise) and solve into gfu."""
        free, tied = c["free"], c["tied"]
        if c["condense"]:
            F = L.vec
            F.data += a.harmonic_extension_trans * F
            if tied is None and self.inverse in _NGSOLVE_INVERSES:
                inv = self._inverse(c, a.mat, free)
                gfu.vec.data = inv * F
            else:  # scipy on the condensed system (tied multiplier dofs eliminated)
                gfu.vec.FV().NumPy()[:] = self._scipy_solve(a, F, free, tied)
            gfu.vec.data += a.harmonic_extension * gfu.vec
            gfu.vec.data += a.inner_solve * F
        elif tied is None and self.inverse in _NGSOLVE_INVERSES:
            inv = self._inverse(c, a.mat, free)
            gfu.vec.data = inv * L.vec
        else:
            gfu.vec.FV().NumPy()[:] = self._scipy_solve(a, L, free, tied)

    def _setup(self, domain: MeshedDomain) -> dict:
        """Spaces, bilinear form, free dofs and data GridFunctions for `domain`'s mesh."""
        import ngsolve as ng

        mesh = domain.mesh
        sp = make_spaces(mesh, self.element, self.order, curved=domain.curved)
        if len(domain.inserted) and sp.multiplier_order > 1:
            raise ParameterError(
                f"the mesh splits {len(set(domain.inserted_chord.tolist()))} chords of Γ1 (numerics.maxh, or "
                "Γ2 edges much shorter than the chords: lower numerics.n_axis); a multiplier on split chords is "
                "implemented for the MINI element only"
            )
        # Static condensation of the element-interior dofs (MINI's bubbles, the
        # interior dofs of P3): the same solution to round-off, a smaller factorisation.
        condense = self.condense
        K = ng.H1(mesh, order=1, definedon=mesh.Boundaries("gamma1"))
        a = self._bilinear(sp, condense)
        free, tied = self._free_dofs(sp, domain)
        if condense:
            free &= sp.X.FreeDofs(coupling=True)
        return dict(mesh=mesh, sp=sp, a=a, free=free, tied=tied, condense=condense, inv=None,
                    kappa=ng.GridFunction(K), s=ng.GridFunction(K))

    def _inverse(self, c: dict, mat, free):
        """The factorisation of `mat`: the cached one refactored (same pattern), or a new one."""
        if c["inv"] is None:
            c["inv"] = mat.Inverse(free, inverse=self.inverse)
        else:
            c["inv"].Update()
        return c["inv"]

    def _free_dofs(self, sp: Spaces, domain: MeshedDomain):
        """Free dofs of X without the corner multipliers, and the tied multiplier dofs.

        Returns
        -------
        free : ngsolve.BitArray
        tied : tuple (dofs, left, right, s) or None
            Multiplier dofs at vertices Netgen inserted inside a chord, with the
            dofs at the chord's ends (−1 at a corner, where the multiplier is 0) and
            the position s: λ = (1 − s) λ_left + s λ_right.
        """
        import ngsolve as ng

        free = ng.BitArray(sp.X.FreeDofs())
        off = sp.V.ndof + sp.Q.ndof
        M = domain.boundary.M

        def mult_dof(vertex):
            return off + sp.L.GetDofNrs(ng.NodeId(ng.VERTEX, int(vertex)))[0]

        corners = (domain.vertex_of[0], domain.vertex_of[M])
        for vtx in corners:
            free.Clear(mult_dof(vtx))
        if not len(domain.inserted):
            return free, None
        dofs = np.array([mult_dof(v) for v in domain.inserted])
        vtx = domain.vertex_of
        ends = np.array([[mult_dof(vtx[i]), mult_dof(vtx[i + 1])] for i in domain.inserted_chord])
        corner_dofs = [mult_dof(c) for c in corners]
        ends[np.isin(ends, corner_dofs)] = -1
        for d in dofs:
            free.Clear(int(d))
        return free, (dofs, ends[:, 0], ends[:, 1], domain.inserted_s)

    def _scipy_solve(self, a, L, free, tied) -> np.ndarray:
        """Solve Eᵀ K E y = Eᵀ F, u = E y, E mapping the kept dofs (and tied ones) into X.

        `L` is the LinearForm or its (condensed) vector.
        """
        import scipy.sparse as sps
        import scipy.sparse.linalg as spla

        vals, cols, indptr = a.mat.CSR()
        n = a.mat.height
        K = sps.csr_matrix((np.array(vals), np.array(cols), np.array(indptr)), shape=(n, n))
        F = (L.vec if hasattr(L, "vec") else L).FV().NumPy()
        keep = np.flatnonzero(np.array(list(free), dtype=bool))
        col_of = np.full(n, -1)
        col_of[keep] = np.arange(len(keep))
        rows, cs, ws = [keep], [np.arange(len(keep))], [np.ones(len(keep))]
        if tied is not None:
            dofs, left, right, s = tied
            for end, weight in ((left, 1 - s), (right, s)):
                ok = end >= 0
                rows.append(dofs[ok])
                cs.append(col_of[end[ok]])
                ws.append(weight[ok])
        E = sps.csr_matrix((np.concatenate(ws), (np.concatenate(rows), np.concatenate(cs))), shape=(n, len(keep)))
        Kr = (E.T @ K @ E).tocsc()
        y = spla.splu(Kr).solve(E.T @ F)
        return E @ y
