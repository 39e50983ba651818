"""Weak forms and assembly of the Reynolds equation, and the low-level film solve.

Mass conservation of the film (docs/theory.md, "Reynolds equation with JFO
cavitation"), with the fill fraction
theta and the void fraction s = 1 - theta:

    d(theta gap)/dt + div q = 0,   q = -gap^3/(12 eta) grad p + (U/2) theta gap e_x

The content theta gap is split as gap - r with r = s gap (the void volume per
area). The known part gap is integrated exactly at the quadrature points
(Galerkin, second order in the full film); the unknown r uses nodal values with
algebraic (Kuzmin) upwinding of its Couette transport and a lumped storage, so
the discrete complementarity holds node by node and the cavity transport is
monotone. In the full film r = 0 and the scheme is plain Galerkin, second order.

With dof vectors p and s the residual of every dof i is

    R_i = (K p)_i + G_i - (C_up (s * g))_i + [Mg_i - M_i s_i g_i - content_old_i] / dt

where K is the Poiseuille stiffness, G_i = -int (U/2) gap dphi_i/dx, C_up the
upwinded Couette convection matrix, Mg_i = int phi_i gap, M_i = int phi_i.
A dof's outflow through the boundary is -R_i (its reaction).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .._validation import choice, finite, finite_array, positive
from ..linalg.settings import SolverSettings
from ..linalg.solvers import LINEAR_SOLVERS
from .mesh import FilmMesh
from .newton import solve_film_problem
from .results import film_solution


def gap_derivative_vector(fm: FilmMesh, prob: FilmProblem, p, s, speed: float, eta_q, gap_q,
                          dgap_q, dgap_n, *, dconductance=None, dshear=None) -> np.ndarray:
    """dR/dalpha for a gap variation d gap / d alpha (quadrature points and dofs), m^2/s.

    The viscosity is held fixed (its dependence on the gap through the shear rate is
    left out of this Jacobian column). ``dconductance`` = (dc_x, dc_z), each shape
    (n_elements, n_quad), is the variation of the Poiseuille coefficients
    k_x / (12 eta), k_z / (12 eta) of an averaged film (flow factors), m^3/(Pa s); it
    replaces the smooth film's 3 gap^2 / (12 eta) d gap. ``dshear`` = (U_s, dq, dn) is
    the variation of the shear flow content sigma phi_s at the quadrature points and
    dofs, m, transported with the sliding speed U_s (m/s) by :attr:`FilmProblem.C_shear`.
    """
    pg = fm.ops.gradient(p)
    if dconductance is None:
        v = fm.ops.load_flux(3.0 * gap_q**2 * dgap_q / (12.0 * eta_q), pg[0], pg[1])
    else:
        zero = np.zeros_like(pg[0])
        v = fm.ops.load_flux(dconductance[0], pg[0], zero) + fm.ops.load_flux(dconductance[1], zero, pg[1])
    v = v + couette_vector(fm, speed, dgap_q) - prob.C_up @ (s * dgap_n)
    if dshear is not None:
        us, dq, dn = dshear
        v = v + couette_vector(fm, us, dq) - prob.C_shear @ (s * dn)
    if prob.dt is not None:
        v = v + (gap_mass_vector(fm, dgap_q) - prob.M * s * dgap_n) / prob.dt
    return v


def gap_jacobian_matrix(fm: FilmMesh, prob: FilmProblem, p, s, speed: float, eta_q, gap_q, *,
                        dconductance=None, dshear=None, density=None) -> sp.csr_matrix:
    """dR_i / dgap_j for a nodal (P1) variation of the gap, m^2/s.

    The columns of :func:`gap_derivative_vector` for the hat functions: Poiseuille
    (3 gap^2 / (12 eta)) phi_j grad p . grad phi_i, the Galerkin Couette matrix, the
    upwinded void transport and the storage. The viscosity is held fixed.
    ``dconductance`` = (dc_x, dc_z): d(k / (12 eta)) / d gap of an averaged film at
    the quadrature points, m^2/(Pa s), in place of 3 gap^2 / (12 eta);
    ``dshear`` = (U_s, dq, dn): d(sigma phi_s) / d gap (dimensionless) at the
    quadrature points and dofs, transported with U_s, m/s. ``density``: the relative
    density rho / rho_0 at the quadrature points of a compressible oil (see
    :func:`assemble`), held fixed; ``dconductance`` then includes it.
    """
    ops = fm.ops
    pg = ops.gradient(p)
    rho = np.ones_like(gap_q) if density is None else density
    ones = np.array([np.ones_like(pg[0]), np.zeros_like(pg[0])])
    if dconductance is None:
        J = ops.flux_matrix(3.0 * rho * gap_q**2 / (12.0 * eta_q), pg)
    else:
        zero = np.zeros_like(pg[0])
        J = ops.flux_matrix(dconductance[0], np.array([pg[0], zero])) \
            + ops.flux_matrix(dconductance[1], np.array([zero, pg[1]]))
    couette = (ops.convection_x(float(speed)) if density is None
               else ops.flux_matrix(-0.5 * float(speed) * rho, ones))
    J = J + couette - prob.C_up @ sp.diags(s)
    if dshear is not None:
        us, dq, dn = dshear
        J = J + ops.flux_matrix(-0.5 * float(us) * rho * dq, ones) - prob.C_shear @ sp.diags(s * dn)
    if prob.dt is not None:
        J = J + (ops.mass(rho) - sp.diags(prob.M * s)) / prob.dt
    return J.tocsr()


def poiseuille_matrix(fm: FilmMesh, coefficient) -> sp.csr_matrix:
    """K_ij = int grad phi_i . A grad phi_j on the dofs, A = gap^3/(12 eta) or diag(c_x, c_z).

    Parameters
    ----------
    coefficient : ndarray, shape (n_elements, n_quad), or a pair of them
        gap^3 / (12 eta) at the quadrature points, m^3/(Pa s); or (c_x, c_z), the
        diagonal of an anisotropic coefficient (the averaged film's k_x / (12 eta),
        k_z / (12 eta)).
    """
    if isinstance(coefficient, tuple):
        ops = fm.ops
        wx, wz = (np.sum(np.asarray(c) * ops.dx, axis=1) for c in coefficient)
        g0, g1 = ops.grad
        K = ops.matrix(g0[:, None, :] * g0[None] * wx + g1[:, None, :] * g1[None] * wz)
    else:
        K = fm.ops.stiffness(coefficient)
    # entries across the diagonal of a right-angled cell are exactly zero: dropping
    # them cuts the LU fill (measured 18.6 M -> 7 M nonzeros at 720 x 160)
    K.eliminate_zeros()
    return K


def upwind_convection_matrix(fm: FilmMesh, speed: float) -> sp.csr_matrix:
    """The Couette convection matrix with Kuzmin's discrete upwinding (low-order, monotone).

    ``C_up = C - D`` with ``C_ij = -int (U/2) phi_j dphi_i/dx`` and the symmetric,
    zero-row-sum artificial diffusion ``D_ij = max(0, C_ij, C_ji)`` (i != j).
    On a uniform 1-D grid it is the first-order upwind difference of (U/2) v.
    """
    cached = fm._cache.upwind_convection
    if float(speed) in cached:  # gap-independent: built once per mesh and speed
        return cached[float(speed)]
    ops = fm.ops
    C = ops.convection_x(float(speed))  # on the symmetric P1 pattern: C^T is a permutation of its data
    c = C.data
    d = np.maximum(np.maximum(c, c[ops._transpose]), 0.0)  # max(0, C_ij, C_ji)
    d[ops._diagonal] = 0.0
    rowsum = np.add.reduceat(d, C.indptr[:-1])  # every row has its diagonal: no empty segment
    c_up = c - d
    c_up[ops._diagonal] += rowsum
    out = sp.csr_matrix((c_up, C.indices, C.indptr), shape=C.shape)
    out.eliminate_zeros()
    if len(cached) < 16:
        cached[float(speed)] = out
    return out


def couette_vector(fm: FilmMesh, speed: float, gap_q: np.ndarray) -> np.ndarray:
    """G_i = -int (U/2) gap dphi_i/dx with the gap at the quadrature points, m^3/s."""
    return -0.5 * float(speed) * fm.ops.load_grad(gap_q, 0)


def gap_mass_vector(fm: FilmMesh, gap_q: np.ndarray) -> np.ndarray:
    """Mg_i = int phi_i gap, m^3."""
    return fm.ops.load(gap_q)


@dataclass(frozen=True)
class FilmProblem:
    """The assembled film problem at one instant (everything but the unknowns).

    Attributes
    ----------
    K : sparse (n_dofs, n_dofs)
        Poiseuille stiffness, m^3/(Pa s).
    G : ndarray (n_dofs,)
        Couette vector of the known gap, m^3/s.
    C_up : sparse (n_dofs, n_dofs)
        Upwinded Couette convection of the void volume r = s gap, m^2/s... per unit r.
    gap : ndarray (n_dofs,)
        Nodal gap, m.
    M : ndarray (n_dofs,)
        Lumped mass, m^2.
    Mg : ndarray (n_dofs,)
        int phi_i gap, m^3.
    dirichlet : ndarray of int
        Dofs with prescribed pressure (full film there).
    p_dirichlet : ndarray
        Their pressures, Pa.
    dt : float or None
        Time step, s (None: steady).
    content_old : ndarray or None
        Film content Mg - M s g of the previous step, m^3.
    order : ndarray of int, callable or None
        Elimination order of the dofs for the sparse direct solves, or a function
        that returns it (``assemble`` passes the mesh's nested dissection,
        :attr:`FilmMesh.elimination_order`, built only when a direct solve needs it:
        1.4 s at 1e6 dofs, which an AMG solve would not use); None: SuperLU's COLAMD.
        :meth:`elimination_order` gives the array.
    C_shear : sparse (n_dofs, n_dofs) or None
        Upwinded convection, with the sliding speed U_s, of the void part of the
        shear flow content s sigma phi_s of an averaged film (None: no shear flow).
    shear_gap : ndarray (n_dofs,) or None
        Nodal shear flow content sigma phi_s, m (with ``C_shear``).
    position : tuple or callable, optional
        ``(x, period)``: every dof's coordinate along the sliding direction, m, and the
        film's period along it (None if not periodic), or a function returning them
        (``assemble``: the mesh's). The direct solves of the JFO Newton systems put the
        cavitated unknowns last in this order (:func:`ehdfem.linalg.ordering.cavity_last`);
        None: the order alone.
    workspace : dict, optional
        Where the Newton solves keep what depends only on the sparsity patterns (the
        free-free block maps, the Newton matrices' union pattern, the permuted patterns of
        the LU), for later solves on the same mesh (``assemble``: the mesh's); None: each
        solve builds its own.
    """

    K: sp.csr_matrix
    G: np.ndarray
    C_up: sp.csr_matrix
    gap: np.ndarray
    M: np.ndarray
    Mg: np.ndarray
    dirichlet: np.ndarray
    p_dirichlet: np.ndarray
    dt: float | None = None
    content_old: np.ndarray | None = None
    order: np.ndarray | Callable[[], np.ndarray] | None = field(default=None, repr=False)
    position: tuple | Callable[[], tuple] | None = field(default=None, repr=False)
    C_shear: sp.csr_matrix | None = field(default=None, repr=False)
    shear_gap: np.ndarray | None = field(default=None, repr=False)
    workspace: dict | None = field(default=None, repr=False, compare=False)

    def elimination_order(self) -> np.ndarray | None:
        """The elimination order of the dofs (``order``, evaluated if it is a function)."""
        return self.order() if callable(self.order) else self.order

    def flow_position(self) -> tuple[np.ndarray, float | None] | None:
        """``(x, period)`` of :attr:`position` (evaluated if it is a function), or None."""
        return self.position() if callable(self.position) else self.position

    def residual(self, p: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Unconstrained mass residual R (m^3/s) of every dof."""
        r = self.K @ p + self.G - self.C_up @ (s * self.gap)
        if self.C_shear is not None:
            r = r - self.C_shear @ (s * self.shear_gap)
        if self.dt is not None:
            r = r + (self.Mg - self.M * s * self.gap - self.content_old) / self.dt
        return r

    def content(self, s: np.ndarray) -> np.ndarray:
        """Nodal film content Mg_i - M_i s_i g_i, m^3."""
        return self.Mg - self.M * s * self.gap

    def jacobian_s(self) -> sp.csr_matrix:
        """dR/ds, m^3/s."""
        C = self.C_up.tocsr()  # -C_up diag(gap), by scaling the columns of its data
        J = sp.csr_matrix((C.data * -self.gap[C.indices], C.indices.copy(), C.indptr.copy()), shape=C.shape)
        if self.C_shear is not None:
            J = J - self.C_shear @ sp.diags(self.shear_gap)
        if self.dt is not None:
            J = J - sp.diags(self.M * self.gap / self.dt)
        return J.tocsr()


def evaluate_gap(fm: FilmMesh, gap) -> tuple[np.ndarray, np.ndarray]:
    """Gap at the dofs and at the quadrature points from a nodal array or a callable g(x, z)."""
    if hasattr(gap, "nodal") and hasattr(gap, "quad"):
        gn, gq = np.asarray(gap.nodal, dtype=float), np.asarray(gap.quad, dtype=float)
    elif np.ndim(gap) == 0 and not callable(gap):
        g0 = finite("gap", gap)
        gn = np.full(fm.n_dofs, g0)
        gq = np.full((fm.mesh.t.shape[1], fm.basis.X.shape[1]), g0)
    elif callable(gap):
        xq, zq = fm.quadrature_points()
        gq = np.asarray(gap(xq, zq), dtype=float) * np.ones_like(xq)
        gn = np.asarray(gap(fm.x, fm.z), dtype=float) * np.ones(fm.n_dofs)
    else:
        gn = finite_array("gap", gap)
        if gn.shape != (fm.n_dofs,):
            raise ValueError(f"gap must be a nodal array of shape ({fm.n_dofs},), got {gn.shape}")
        gq = fm.ops.interpolate(gn)
    finite_array("gap", gq)
    if np.min(gn) <= 0.0 or np.min(gq) <= 0.0:
        raise ValueError(f"gap must be positive everywhere, got minimum {min(gn.min(), gq.min())!r} m")
    return gn, gq


def viscosity_at_quadrature(fm: FilmMesh, viscosity) -> np.ndarray:
    """A scalar or per-quadrature-point viscosity as an (n_elements, n_quad) array, Pa s."""
    shape = (fm.mesh.t.shape[1], fm.basis.X.shape[1])
    if np.ndim(viscosity) == 0:
        return np.full(shape, positive("viscosity", viscosity))
    eta = finite_array("viscosity", viscosity)
    if eta.shape != shape:
        raise ValueError(f"viscosity must be a scalar or have shape {shape} (elements, quadrature points), "
                         f"got {eta.shape}")
    if np.min(eta) <= 0:
        raise ValueError(f"viscosity must be positive, got minimum {eta.min()!r} Pa s")
    return eta


def source_vector(fm: FilmMesh, source) -> np.ndarray:
    """int phi_i source for a callable source(x, z) or quadrature-point array, m^3/s."""
    if callable(source):
        xq, zq = fm.quadrature_points()
        f = np.asarray(source(xq, zq), dtype=float) * np.ones_like(xq)
    else:
        f = finite_array("source", source, shape=(fm.mesh.t.shape[1], fm.basis.X.shape[1]))
    finite_array("source", f)
    return fm.ops.load(f)


def assemble(fm: FilmMesh, gap, speed: float, viscosity, pressure_bc: dict | None = None,
             previous=None, dt: float | None = None, source=None, *, C_up=None,
             conductance=None, shear_flow=None, density=None) -> tuple[FilmProblem, np.ndarray, np.ndarray]:
    """Assemble the film problem; returns (problem, eta_q, gap_q).

    ``C_up`` may pass the (gap-independent) upwinded convection matrix of an
    earlier assembly at the same speed, to skip rebuilding it.

    The averaged Reynolds equation of a rough film (docs/theory.md, "Mixed
    lubrication"): ``conductance`` = (k_x, k_z), each shape (n_elements, n_quad), the
    Poiseuille conductances in m^3 in place of gap^3 (the coefficient becomes
    diag(k_x, k_z) / (12 eta)); ``shear_flow`` = (U_s, content_q, content_n), the
    sliding speed (m/s) and the shear flow content sigma phi_s (m) at the quadrature
    points and dofs: (U_s / 2) d(theta sigma phi_s)/dx is added, its known part
    Galerkin and its void part upwinded like the Couette term (mass-conserving with
    the fill fraction). ``gap`` is then the mean gap h_T of the Couette and storage
    terms.

    A compressible oil: ``density`` (shape (n_elements, n_quad)) is the relative
    density rho / rho_0 at the quadrature points (rho_0 at zero gauge pressure). It
    multiplies the Poiseuille coefficient and the known parts of the Couette, shear
    flow and storage terms, so the residual is the mass balance divided by rho_0. The
    void parts need none: the void fraction is positive only where p = 0, where
    rho = rho_0 (docs/lubricant.md, "Compressible oil").
    """
    speed = finite("speed", speed)
    gn, gq = evaluate_gap(fm, gap)
    eta = viscosity_at_quadrature(fm, viscosity)
    rho = 1.0 if density is None else finite_array("density", density, shape=gq.shape)
    if conductance is None:
        K = poiseuille_matrix(fm, rho * gq**3 / (12.0 * eta))
    else:
        K = poiseuille_matrix(fm, (rho * conductance[0] / (12.0 * eta), rho * conductance[1] / (12.0 * eta)))
    G = couette_vector(fm, speed, rho * gq)
    C_shear = shear_gap = None
    if shear_flow is not None:
        us, content_q, content_n = shear_flow
        G = G + couette_vector(fm, us, rho * content_q)
        C_shear = upwind_convection_matrix(fm, us)
        shear_gap = np.asarray(content_n, dtype=float)
    if source is not None:
        G = G + source_vector(fm, source)
    if C_up is None:
        C_up = upwind_convection_matrix(fm, speed)
    M = fm.lumped_mass()
    Mg = gap_mass_vector(fm, rho * gq)
    dofs, vals = [], []
    pressure_bc = {} if pressure_bc is None else dict(pressure_bc)
    for name, value in pressure_bc.items():
        if name not in fm.boundaries:
            raise ValueError(f"pressure_bc: unknown boundary {name!r}; this mesh has {sorted(fm.boundaries)}")
        d = fm.boundaries[name]
        if callable(value):
            v = np.asarray(value(fm.x[d], fm.z[d]), dtype=float) * np.ones(d.size)
        else:
            v = np.full(d.size, finite(f"pressure_bc[{name!r}]", value))
        finite_array(f"pressure_bc[{name!r}]", v)
        dofs.append(d)
        vals.append(v)
    for reg in fm.supply:
        dofs.append(reg.dofs)
        vals.append(np.full(reg.dofs.size, reg.pressure))
    if dofs:
        d = np.concatenate(dofs)
        v = np.concatenate(vals)
        d, idx = np.unique(d[::-1], return_index=True)  # later entries (supply) win on overlaps
        v = v[::-1][idx]
    else:
        d, v = np.zeros(0, dtype=int), np.zeros(0)
    content_old = None
    if (previous is None) != (dt is None):
        raise ValueError("a transient step needs both previous= and dt=; got only one of them")
    if dt is not None:
        dt = positive("dt", dt)
        content_old = np.asarray(previous.film_content_nodal, dtype=float)
        if content_old.shape != (fm.n_dofs,):
            raise ValueError("previous solution does not belong to this mesh")
    prob = FilmProblem(K=K, G=G, C_up=C_up, gap=gn, M=M, Mg=Mg, dirichlet=d, p_dirichlet=v, dt=dt,
                       content_old=content_old, order=functools.partial(getattr, fm, "elimination_order"),
                       position=functools.partial(_flow_position, fm), C_shear=C_shear,
                       shear_gap=shear_gap, workspace=fm._cache.solver_workspace)
    return prob, eta, gq


def _flow_position(fm: FilmMesh) -> tuple[np.ndarray, float | None]:
    """The dofs' x and the period in x of a film mesh (:attr:`FilmProblem.position`)."""
    return fm.x, (float(fm.length) if fm.periodic else None)


CAVITATION_MODELS = ("jfo", "reynolds", "none")


def solve_reynolds(mesh: FilmMesh, gap, speed: float, viscosity, pressure_bc: dict | None = None,
                   cavitation: str = "jfo", previous=None, dt: float | None = None, *,
                   sliding_speed: float | None = None, initial=None, tol: float = 1e-10,
                   max_iter: int = 100, pressure_scale: float | None = None, source=None,
                   linear_solver: str = "direct", solver_settings: SolverSettings | None = None):
    """Solve the Reynolds equation on any film mesh for a given gap field.

    Parameters
    ----------
    mesh : FilmMesh
        From :func:`rectangle_mesh` or :func:`film_mesh`.
    gap : float, ndarray of shape (n_dofs,), or callable
        Film thickness, m: uniform, nodal (interpolated to the quadrature points)
        or a callable ``g(x, z)`` evaluated exactly at the quadrature points.
    speed : float
        Sum of both surfaces' speeds along +x, m/s (Couette term (speed/2) d(theta gap)/dx).
    viscosity : float or ndarray, shape (n_elements, n_quad)
        Pa s.
    pressure_bc : dict
        Boundary name -> pressure (Pa, scalar or callable of (x, z)); boundaries
        not named are no-flux. Mesh supply regions are always prescribed.
    cavitation : {"jfo", "reynolds", "none"}
        Mass-conserving JFO, Swift-Stieber (p >= 0 complementarity) or linear.
    previous : FilmSolution, optional
        The solution at the previous time, for a transient (backward Euler) step.
    dt : float, optional
        Time step, s; ``gap`` is then the gap at the new time.
    sliding_speed : float, optional
        Relative surface speed for the Couette shear, m/s (default: ``speed``,
        one surface moving).
    initial : FilmSolution, optional
        Warm start.
    tol : float
        Newton tolerance on the scaled residuals (pressure-relative).
    source : callable or ndarray, shape (n_elements, n_quad), optional
        A volumetric source ``source(x, z)`` or its values at the quadrature points,
        added to the mass balance, m/s:
        div q + d(theta gap)/dt + source = 0 (manufactured solutions, prescribed
        surface velocities).
    linear_solver : {"direct", "amg", "auto"}
        Solver of the Newton systems: SuperLU, AMG-preconditioned BiCGStab, or AMG
        from ``settings.amg.min_dofs`` free dofs up (see
        :func:`ehdfem.film.newton.solve_film_problem` and docs/linear_solvers.md).
    solver_settings : SolverSettings, optional
        The solvers' tuning (None: the defaults); its ``memory`` group: the memory check
        before the first solve on a mesh.

    Returns
    -------
    FilmSolution

    Raises
    ------
    ehdfem.linalg.memory.InsufficientMemoryError
        Before the first solve on ``mesh`` when its estimated memory exceeds the fraction
        ``solver_settings.memory.fraction`` of the available memory (docs/performance.md).
    """
    choice("cavitation", cavitation, CAVITATION_MODELS)
    choice("linear_solver", linear_solver, LINEAR_SOLVERS)
    mesh.check_memory(linear_solver, (solver_settings or SolverSettings()).memory, "solve_reynolds")
    prob, eta, gq = assemble(mesh, gap, speed, viscosity, pressure_bc, previous, dt, source)
    out = solve_film_problem(prob, cavitation, initial=initial, tol=tol, max_iter=max_iter,
                             pressure_scale=pressure_scale, linear_solver=linear_solver,
                             settings=solver_settings)
    us = float(speed) if sliding_speed is None else finite("sliding_speed", sliding_speed)
    return film_solution(mesh, prob, out.pressure, out.void_fraction, eta, gq, sliding_speed=us,
                         history=out.history,
                         cavitation=cavitation)
