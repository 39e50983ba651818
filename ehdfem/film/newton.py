"""The semismooth Newton driver of the film's complementarity problem.

:func:`solve_film_problem` solves an assembled :class:`~ehdfem.film.reynolds.FilmProblem`
(with optional global unknowns) in two phases on one :class:`_NewtonState`: full
Newton steps on the min-function (a primal-dual active-set iteration) while the
active set changes, with local rounds on a band around the nodes that changed,
then Fischer-Burmeister steps with Armijo backtracking. The model (NCP functions,
the complementarity rows) is :mod:`ehdfem.film.cavitation`; the linear solves are
:class:`~ehdfem.linalg.solvers.LinearSolver`; the tuning is a
:class:`~ehdfem.linalg.settings.SolverSettings`.
"""

from __future__ import annotations

import dataclasses
import logging
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._validation import ConvergenceError
from ..linalg.settings import KrylovSettings, SolverSettings
from ..linalg.solvers import (
    LINEAR_SOLVERS,
    LinearSolver,
    free_order,
    free_position,
    linear_solve,
    low_rank_update_solve,
)
from ..linalg.sparse import (
    ColumnScaled,
    ColumnScaledSum,
    RowScaled,
    col_scaled_csc,
    dense,
    is_zero,
    principal_block,
    rings,
)
from ..linalg.threads import solve_columns
from .cavitation import complementarity, eliminate_complementarity, fischer_burmeister, min_function

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class NewtonHistory:
    """Residual history of a Newton solve.

    Attributes
    ----------
    residuals : tuple of float
        Scaled residual (max norm) before each iteration and after the last.
    steps : tuple of float
        Line-search step lengths.
    converged : bool
    linear_solver : {"direct", "amg"}
        The linear solver the Newton steps used (after resolving "auto").
    krylov_iterations : tuple of int
        With "amg": the Krylov iterations of every Newton step (all right-hand
        sides of the step together); empty with "direct".
    hierarchy_builds, hierarchy_reuses : int
        With "amg": AMG hierarchies built, and Newton steps that reused the
        previous step's hierarchy.
    local_solves : int
        Active-set corrections solved on a band around the nodes that changed
        (``SolverSettings.newton.local_rings`` rings), between the active-set phase's Newton steps; not
        counted in ``steps``.
    factorizations, lu_updates : int
        With "direct": the Newton steps' sparse LU factorisations, and the steps
        solved instead with an earlier step's LU and a low-rank (Woodbury)
        correction of the few columns that changed (at most ``SolverSettings.direct.lu_update_max_rank``).
    band_factorizations : int
        Of the factorisations, those by the band LU of a narrow film
        (``SolverSettings.direct.band_max_width``).
    """

    residuals: tuple
    steps: tuple
    converged: bool
    linear_solver: str = "direct"
    krylov_iterations: tuple = ()
    hierarchy_builds: int = 0
    hierarchy_reuses: int = 0
    local_solves: int = 0
    factorizations: int = 0
    lu_updates: int = 0
    band_factorizations: int = 0

    @property
    def iterations(self) -> int:
        return len(self.steps)


@dataclass(frozen=True)
class FilmProblemSolution:
    """The answer of :func:`solve_film_problem`.

    Attributes
    ----------
    pressure : ndarray, shape (n_dofs,)
        Pressure at the dofs, Pa.
    void_fraction : ndarray, shape (n_dofs,)
        Void fraction s = 1 - theta at the dofs (zero without JFO).
    history : NewtonHistory
    globals : ndarray, shape (m,)
        The coupling's global unknowns q (scaled as the coupling defines them); empty
        without a coupling.
    problem : FilmProblem or None
        With a coupling, the film problem its last iterate assembled, at ``globals`` and
        the pressure before the round-off cleaning of ``pressure`` (values below 1e-12
        of the pressure scale set to 0): the post-processing reads its state instead of
        assembling it again. None without a coupling.
    """

    pressure: np.ndarray
    void_fraction: np.ndarray
    history: NewtonHistory
    globals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    problem: object = None


def free_dofs(prob) -> np.ndarray:
    """The dofs without a prescribed pressure, sorted."""
    fixed = np.zeros(prob.K.shape[0], dtype=bool)
    fixed[prob.dirichlet] = True
    return np.flatnonzero(~fixed)


def prescribed_pressure(prob) -> np.ndarray:
    """The pressure at all dofs with the prescribed values and zero elsewhere, Pa."""
    p = np.zeros(prob.K.shape[0])
    p[prob.dirichlet] = prob.p_dirichlet
    return p


def prescribed_residual(prob, p: np.ndarray | None = None) -> np.ndarray:
    """R(p_prescribed, s = 0) at all dofs, m^3/s: the part of the residual that no free
    unknown carries (``p``: :func:`prescribed_pressure` where the caller has it)."""
    if p is None:
        p = prescribed_pressure(prob)
    return prob.residual(p, np.zeros(p.size))


def linear_pressure(prob, free: np.ndarray, solver: LinearSolver | None = None,
                    rtol: float = 1e-12, Kff: sp.spmatrix | None = None) -> np.ndarray:
    """The linear Reynolds solution (no cavitation, s = 0) at all dofs, Pa: the band LU of
    a narrow film (:meth:`~ehdfem.linalg.solvers.LinearSolver.band_factors` of a direct
    ``solver``), else SuperLU in its symmetric mode (K is symmetric positive definite), or
    ``solver`` when it is iterative (to the relative residual ``rtol``). ``Kff``: the block
    ``K[free][:, free]`` where the caller has it."""
    p = prescribed_pressure(prob)
    rhs = -prescribed_residual(prob, p)[free]
    if Kff is None:
        Kff = prob.K[free][:, free]
    if free.size:
        band = None if solver is None or solver.iterative else solver.band_factors(Kff)
        x = None if band is None else band.solve(rhs)
        if x is not None and np.all(np.isfinite(x)):
            p[free] = x
        elif solver is None or not solver.iterative:  # (a non-finite band solution: SuperLU's)
            p[free] = linear_solve(Kff, rhs, symmetric=True)
        else:
            p[free] = solver.solve(Kff, rhs, rtol=rtol, keep=False)[0]
    return p


@dataclass(frozen=True, eq=False)
class _Film:
    """What stays fixed during one Newton solve: the model, the free dofs and the scales.

    ``P`` is the pressure scale, Pa; ``D`` the residual row scale at all dofs, m^3/s
    (the diagonal of the Jacobian in (p / P, s), so that full-film and cavitated rows
    are both of order one), ``dinv`` its inverse at the free dofs.
    """

    cavitation: str
    coupling: object
    free: np.ndarray
    P: float
    D: np.ndarray
    dinv: np.ndarray
    tol: float
    m: int
    settings: SolverSettings

    @property
    def jfo(self) -> bool:
        return self.cavitation == "jfo"

    @property
    def linear(self) -> bool:
        return self.cavitation == "none"


def _film(prob, cavitation, coupling, free, p, q, pressure_scale, tol, settings) -> _Film:
    """The scales of the solve from its start ``p``."""
    if pressure_scale is None:
        pressure_scale = max(np.abs(p).max(), np.abs(prob.p_dirichlet).max(initial=0.0), 1.0)
    P = float(pressure_scale)
    D = np.abs(prob.K.diagonal()) * P
    if cavitation == "jfo":
        D = D + np.abs(_void_diagonal(prob))
    D = np.where(D > 0, D, 1.0)
    return _Film(cavitation=cavitation, coupling=coupling, free=free, P=P, D=D, dinv=1.0 / D[free],
                 tol=tol, m=0 if q is None else q.size, settings=settings)


def _void_diagonal(prob) -> np.ndarray:
    """The diagonal of dR/ds (:meth:`~ehdfem.film.reynolds.FilmProblem.jacobian_s`), m^3/s,
    without building the matrix."""
    d = -prob.C_up.diagonal() * prob.gap
    if prob.C_shear is not None:
        d = d - prob.C_shear.diagonal() * prob.shear_gap
    if prob.dt is not None:
        d = d - prob.M * prob.gap / prob.dt
    return d


class _FreeBlocks:
    """The scaled free-free blocks ``diag(scale) A[free][:, free] factor`` of the Newton
    matrices, in CSR, each kept while its owner is the same object (one film problem:
    every direction of an uncoupled solve). The slice is taken from A's data array
    through a map rebuilt only when A's sparsity pattern changes (the coupled trials
    reassemble K on one pattern)."""

    def __init__(self, n: int, free: np.ndarray, workspace: dict | None = None, in_place: bool = True):
        self.n, self.nfree = n, free.size
        self.isfree = np.zeros(n, dtype=bool)
        self.isfree[free] = True
        self.renum = np.cumsum(self.isfree) - 1  # dof -> free index (free is sorted)
        workspace = {} if workspace is None else workspace
        # what stays valid for every solve on the same mesh and free dofs, kept in the workspace:
        # (name, pattern size) -> where the free-free block sits in the data, and the Newton
        # matrices' fixed-pattern sums
        key = ("free_blocks", n, free.size, hash(free.tobytes()))
        shared = workspace.get(key)
        if shared is None or not np.array_equal(shared["free"], free):  # (a hash collision)
            shared = workspace[key] = {"free": free.copy(), "slicing": {}, "sums": []}
        self._slicing, self._sums = shared["slicing"], shared["sums"]
        self.shared = shared  # also the border's kept Schur factors ("schur", _bordered_solve)
        self._blocks = {}  # name -> (owner, block) of the last Newton direction
        self._in_place = in_place  # the Newton matrix's values overwritten at every step
        self._matrix = None  # (sum, its matrix) of this solve

    def newton_matrix(self, Ja: sp.csr_matrix, Da: np.ndarray, Jsd: sp.csr_matrix,
                      Ds: np.ndarray) -> sp.csr_matrix:
        """``Ja diag(Da) + Jsd diag(Ds)`` on the blocks' fixed union pattern (built once per
        pattern pair and kept in the workspace); with ``in_place`` into one matrix of this
        solve (the caller keeps no earlier step's matrix)."""
        for k, cs in enumerate(self._sums):
            if cs.matches(Ja, Jsd):
                if k:
                    self._sums.insert(0, self._sums.pop(k))
                break
        else:
            cs = ColumnScaledSum(Ja, Jsd)
            self._sums.insert(0, cs)
            del self._sums[4:]
        if not self._in_place:  # (AMG) a new matrix, the eliminated unknowns' zeros dropped
            A = cs.fill(Ja, Da, Jsd, Ds)
            A.eliminate_zeros()
            return A
        if self._matrix is None or self._matrix[0] is not cs:
            self._matrix = (cs, cs.new_matrix())
        return cs.fill(Ja, Da, Jsd, Ds, out=self._matrix[1])

    def get(self, name: str, owner, build, scale: np.ndarray, factor: float = 1.0,
            pattern: str | None = None) -> sp.csr_matrix:
        """The block ``name``, built from ``build()`` unless kept for the same ``owner``;
        ``pattern``: the name whose slice map it shares (default ``name``)."""
        hit = self._blocks.get(name)
        if hit is not None and hit[0] is owner:
            return hit[1]
        A = build()
        A = A.tocsr() if sp.issparse(A) else sp.csr_matrix(A)
        _, _, sel, sub_indices, sub_indptr = self._slice_map(name if pattern is None else pattern, A)
        data = A.data[sel] * np.repeat(scale, np.diff(sub_indptr))
        if factor != 1.0:
            data *= factor
        B = sp.csr_matrix((data, sub_indices.copy(), sub_indptr.copy()), shape=(self.nfree, self.nfree))
        self._blocks[name] = (owner, B)
        return B

    def _slice_map(self, name: str, A: sp.csr_matrix) -> tuple:
        key = (name, A.indptr.size, A.indices.size)
        smap = self._slicing.get(key)
        if smap is None or not (np.array_equal(smap[0], A.indptr) and np.array_equal(smap[1], A.indices)):
            rows = np.repeat(np.arange(self.n), np.diff(A.indptr))
            sel = np.flatnonzero(self.isfree[rows] & self.isfree[A.indices])
            counts = np.bincount(self.renum[rows[sel]], minlength=self.nfree)
            indptr = np.concatenate(([0], np.cumsum(counts))).astype(A.indptr.dtype)
            smap = (A.indptr.copy(), A.indices.copy(), sel,
                    self.renum[A.indices[sel]].astype(A.indices.dtype), indptr)
            self._slicing[key] = smap
        return smap


@dataclass(frozen=True, eq=False)
class Iterate:
    """One Newton iterate and its residuals.

    Attributes
    ----------
    prob : FilmProblem
        The film problem at this iterate (it moves with the global unknowns).
    p, s : ndarray, shape (n_dofs,)
        Pressure (Pa) and void fraction.
    q : ndarray or None
        Global unknowns.
    R : ndarray, shape (n_free,)
        Scaled Reynolds residual at the free dofs.
    Q : ndarray, shape (m,)
        The coupling's scaled global residuals.
    fb, da, db : ndarray, shape (n_free,)
        Complementarity rows and their derivatives (:func:`~ehdfem.film.cavitation.complementarity`).
    with_R : bool
        Whether R counts in the norm and merit (JFO and linear; Swift-Stieber has them in fb).
    """

    prob: object
    p: np.ndarray
    s: np.ndarray
    q: np.ndarray | None
    R: np.ndarray
    Q: np.ndarray
    fb: np.ndarray
    da: np.ndarray | None
    db: np.ndarray | None
    with_R: bool

    def norm(self) -> float:
        """Max norm of all scaled residuals."""
        parts = [np.abs(self.fb).max(initial=0.0), np.abs(self.Q).max(initial=0.0)]
        if self.with_R:
            parts.append(np.abs(self.R).max(initial=0.0))
        return float(max(parts))

    def merit(self) -> float:
        """The line search's merit ``0.5 |F|^2``."""
        v = self.fb @ self.fb + self.Q @ self.Q
        if self.with_R:
            v += self.R @ self.R
        return 0.5 * v


def _iterate(film: _Film, prob, p, s, q, ncp=fischer_burmeister) -> Iterate:
    free = film.free
    R = prob.residual(p, s)[free] / film.D[free]
    Q = film.coupling.residual(prob, p, s, q) if film.m else np.zeros(0)
    Q = np.asarray(Q, dtype=float)
    fb, da, db = complementarity(film.cavitation, p[free] / film.P, s[free], R, ncp)
    return Iterate(prob=prob, p=p, s=s, q=q, R=R, Q=Q, fb=fb, da=da, db=db,
                   with_R=film.jfo or film.linear)


def _with_ncp(film: _Film, it: Iterate, ncp) -> Iterate:
    """The same iterate under another NCP function: R and Q (the costly part, sparse
    products over the whole film) are shared, not recomputed."""
    fb, da, db = complementarity(film.cavitation, it.p[film.free] / film.P, it.s[film.free], it.R, ncp)
    return dataclasses.replace(it, fb=fb, da=da, db=db)


def _trial(film: _Film, it: Iterate, lam: float, d_a, d_s, dq, ncp=fischer_burmeister) -> Iterate:
    """The iterate ``lam`` along the direction (d_a = dp / P, d_s on the free dofs, dq)."""
    p_t = it.p.copy()
    s_t = it.s.copy()
    p_t[film.free] += lam * film.P * d_a
    s_t[film.free] += lam * d_s
    if film.coupling is not None:
        q_t = it.q + lam * dq if film.m else it.q
        prob_t = film.coupling.problem(q_t, p_t)
    else:
        q_t, prob_t = None, it.prob
    return _iterate(film, prob_t, p_t, s_t, q_t, ncp)


@dataclass(eq=False)
class _NewtonState:
    """The mutable state of one Newton solve, shared by its phases."""

    it: Iterate
    solver: LinearSolver
    blocks: _FreeBlocks
    residuals: list
    steps: list
    n_start: int  # residuals before this solve's first step (a warm start's included)
    krylov: list = field(default_factory=list)  # Krylov iterations of every Newton step (AMG)
    etas: list = field(default_factory=list)  # forcing terms
    local_solves: int = 0
    graph: sp.csr_matrix | None = None  # the local rounds' band graph, built once
    converged: bool = False
    monotone: bool = False  # full active-set steps only where they lower the residual
    failure: str | None = None  # why the phases stopped early (a singular Newton matrix)
    schur_fresh: int = 0  # border Schur complements formed and factorised
    schur_reused: int = 0  # ... solved by GMRES on kept factors instead
    free_columns: dict = field(default_factory=dict)  # id -> (array, its free columns)

    def accept(self, it: Iterate, lam: float, tol: float) -> None:
        """Take the step to ``it`` of length ``lam``."""
        self.it = it
        self.steps.append(lam)
        self.residuals.append(it.norm())
        self.converged = self.residuals[-1] < tol


def _forcing(krylov: KrylovSettings, state: _NewtonState) -> float:
    """Eisenstat-Walker choice 2 with its safeguard, at most ``eta_max``."""
    res, etas = state.residuals, state.etas
    if len(res) <= state.n_start or not etas:
        eta = krylov.eta_max
    else:
        # a diverging iterate (residual ratios beyond 1e100) must not overflow the float:
        # eta is capped at eta_max below anyway
        eta = krylov.ew_gamma * min(res[-1] / max(res[-2], 1e-300), 1e100) ** 2
        guard = krylov.ew_gamma * etas[-1] ** 2
        if guard > 0.1:
            eta = max(eta, guard)
    eta = min(eta, krylov.eta_max)
    etas.append(eta)
    return eta


def _film_system(film: _Film, blocks: _FreeBlocks, it: Iterate, K) -> tuple:
    """The Newton system in the kept unknowns y: (A, rhs, kept-unknown pattern, (Da, ca, Ds,
    cs)) with d_a = Da y + ca and d_s = Ds y + cs."""
    Ja = blocks.get("K", K, lambda: K, film.dinv, film.P)  # D^-1 K_ff P
    nf = film.free.size
    if film.jfo:
        keep_a, Da, ca, Ds, cs = eliminate_complementarity(it.fb, it.da, it.db)
        Jsd = blocks.get("Js", it.prob, it.prob.jacobian_s, film.dinv)  # D^-1 (dR/ds)_ff
        A = blocks.newton_matrix(Ja, Da, Jsd, Ds)
        return A, -it.R - Ja @ ca - Jsd @ cs, keep_a, (Da, ca, Ds, cs)
    elim = (np.ones(nf), np.zeros(nf), np.zeros(nf), np.zeros(nf))
    if film.linear:
        return Ja, -it.R, np.zeros(nf, dtype=bool), elim
    # FB(a, R(a, q)): rows da + db dR/da, and db dR/dq for the border
    A = (sp.diags(it.da) + sp.csr_matrix((Ja.data * np.repeat(it.db, np.diff(Ja.indptr)),
                                          Ja.indices, Ja.indptr), shape=Ja.shape)).tocsr()
    return A, -it.fb, it.db > it.da, elim


def _krylov_tolerance(film: _Film, eta: float, rhs: np.ndarray) -> tuple:
    """(rtol, inf_tol) of a Newton step's Krylov solve: the forcing term, but no tighter
    than needed for a linear residual of tol / 10 (the max norm is below the 2-norm);
    where that floor binds (the step that has to reach tol) the solve also stops once
    the residual's max norm, which Newton checks, is below tol / 10."""
    floor = 0.1 * film.tol / max(float(np.linalg.norm(rhs)), 1e-300)
    rtol = min(film.settings.krylov.eta_max, max(eta, floor, 1e-12))
    return rtol, (0.1 * film.tol if floor >= eta else None)


def _direction(film: _Film, state: _NewtonState, it: Iterate, eta: float) -> tuple:
    """The Newton direction (dp / P on the free dofs, ds on the free dofs, dq or None);
    eta: the inexact-Newton forcing term."""
    K = it.prob.K
    if film.coupling is not None:
        Kp = film.coupling.pressure_jacobian(it.prob, it.p, it.s)
        if Kp is not None:
            K = K + Kp
    A, rhs, pattern, (Da, ca, Ds, cs) = _film_system(film, state.blocks, it, K)
    rtol, inf_tol = _krylov_tolerance(film, eta, rhs)
    solver = state.solver
    if film.m:
        y, dq = _bordered_solve(film, state, it, A, rhs, pattern, (Da, ca, Ds, cs), rtol)
    elif solver.iterative:
        y, its = solver.solve(A, rhs, rtol=rtol, pattern=pattern, inf_tol=inf_tol)
        state.krylov.append(its)
        dq = None
    else:
        y, dq = solver.solve(A, rhs)[0], None
    return Da * y + ca, Ds * y + cs, dq


def _bordered_solve(film: _Film, state: _NewtonState, it: Iterate, A, rhs, pattern, elim,
                    rtol: float) -> tuple:
    """The Newton system with the coupling's m global unknowns, by block elimination of
    the border: one factorisation (or hierarchy) of A and the m x m Schur complement
    S = dQ/dq - C A^-1 B (cheaper than factorising the bordered matrix, whose dense
    columns spoil the fill-reducing order). Direct: S's factors are kept with the film
    mesh, and a later step solves its S by GMRES preconditioned with them
    (:func:`_reused_schur`); only where that does not converge is S formed afresh from
    m + 1 solves. With AMG the border's columns go to a fixed 1e-8: at the forcing term's
    1e-2 the Schur complement is too inexact and Newton stalls. Returns (y, dq)."""
    Da, ca, Ds, cs = elim
    free, P, solver = film.free, film.P, state.solver
    # the border's blocks as products (no n x m matrix written unless S is formed afresh):
    # B = diag(w) dR/dq[free], Cq = dQdp_f diag(P Da) + dQds_f diag(Ds), and dQ/dq with its
    # asperity rows as products on the dofs in contact
    dRdq, dQdp, dQds, dQdq = film.coupling.jacobians(it.prob, it.p, it.s, it.q, lazy=True)
    w = 1.0 / film.D[free]
    if not (film.jfo or film.linear):
        w = w * it.db
    B = RowScaled(dRdq, free, w)
    # global rows in y: dQ/dp dp + dQ/ds ds = (dQdp P Da + dQds Ds) y + const
    dQdp_f, dQds_f = _free_columns(state, dQdp, free), _free_columns(state, dQds, free)
    parts = [(dQdp_f, P * Da)]
    rq = -it.Q - dQdp_f @ (P * ca)
    if dQds_f is not None:
        parts.append((dQds_f, Ds))
        rq = rq - dQds_f @ cs
    Cq = ColumnScaled(parts)
    if solver.iterative:
        Y0, its = solver.solve(A, rhs, rtol=rtol, pattern=pattern)
        YB, its_b = solver.solve(A, B.toarray(), rtol=min(rtol, 1e-8), pattern=pattern)
        state.krylov.append(its + its_b)
        S = dense(dQdq) - Cq @ YB
        dq = np.linalg.solve(S, rq - Cq @ Y0)
        return Y0 - YB @ dq, dq
    inv = solver.inverse(A)
    out = _reused_schur(film, state, inv, rhs, B, Cq, dQdq, rq, it.norm())
    if out is not None:
        return out
    # B's columns solved apart from rhs's: a column stacked in front would copy the n x m block
    YB = solve_columns(inv, B.toarray())  # threads: the BLAS pool's size
    y0 = inv(rhs)
    S = dense(dQdq) - Cq @ YB
    with warnings.catch_warnings():  # (its LinAlgWarning on a zero pivot: raised below)
        warnings.simplefilter("ignore", sla.LinAlgWarning)
        lu = sla.lu_factor(S, check_finite=False)
    if not np.all(np.diagonal(lu[0])):  # as numpy's solve: a diverged iterate
        raise np.linalg.LinAlgError("Singular matrix (the border's Schur complement)")
    if film.settings.direct.schur_reuse_max_iter > 0:
        state.blocks.shared["schur"] = lu
        state.blocks.shared["schur_iterations"] = 0  # GMRES iterations on these factors
    state.schur_fresh += 1
    dq = sla.lu_solve(lu, rq - Cq @ y0, check_finite=False)
    return y0 - YB @ dq, dq


def _free_columns(state: _NewtonState, D: np.ndarray, free: np.ndarray) -> np.ndarray | None:
    """``D[:, free]`` of a border row block (None where D is None or zero), kept for the
    solve while the coupling returns the same array (its constant dQ/dp and dQ/ds: a copy
    of m x n values saved in every Newton step)."""
    if D is None:  # a coupling's zero block
        return None
    kept = state.free_columns.get(id(D))
    if kept is None or kept[0] is not D:
        if len(state.free_columns) >= 4:  # a coupling with new arrays at every step
            state.free_columns.pop(next(iter(state.free_columns)))
        kept = state.free_columns[id(D)] = (D, None if is_zero(D) else D[:, free])
    return kept[1]


#: GMRES on the kept Schur factors gives up once its relative residual is still above
#: SCHUR_STALL_RESIDUAL after SCHUR_STALL_ITERATIONS iterations (the kept factors are too far
#: from S): measured on the running-in rig's load cycle (96 x 24, m = 434) the solves that did
#: not converge in 40 iterations stood at 1e-2 to 1 after 8, those that converged below 1e-3
SCHUR_STALL_ITERATIONS = 8
SCHUR_STALL_RESIDUAL = 1e-2


class _SchurStall(Exception):
    """GMRES on the kept Schur factors stalls (SCHUR_STALL_*)."""


def _reused_schur(film: _Film, state: _NewtonState, inv, rhs, B, Cq, dQdq, rq,
                  residual: float) -> tuple | None:
    """The bordered system by the kept Schur factors: GMRES on ``S dq = rq - C A^-1 rhs``,
    ``S v = dQdq v - C A^-1 (B v)`` (one sparse solve per iteration, nothing m x m formed
    but the products), right-preconditioned with the kept factors K of an earlier S
    (GMRES on ``S K^-1 z = b``, ``dq = K^-1 z``: its residual is the true residual of the
    Schur system, so its stopping test is the test the step needs); None where there are
    none, they do not fit, they have served ``schur_refresh`` m iterations already, or the
    residual does not reach the step's tolerance (``DirectSettings.schur_tolerance`` of the
    iterate's scaled ``residual``) in ``schur_reuse_max_iter`` iterations."""
    direct = film.settings.direct
    shared = state.blocks.shared
    kept = shared.get("schur")
    m = dQdq.shape[0]
    if direct.schur_reuse_max_iter <= 0 or kept is None or kept[0].shape != (m, m):
        return None
    if direct.schur_refresh and shared.get("schur_iterations", 0) > direct.schur_refresh * m:
        return None  # aged: a fresh S costs less than the iterations these factors now take
    y0 = inv(rhs)
    b = rq - Cq @ y0
    nb = float(np.linalg.norm(b))
    if nb == 0.0:
        return y0, np.zeros(m)

    def schur(v):
        return dQdq @ v - Cq @ inv(B @ v)

    def kept_solve(v):
        return sla.lu_solve(kept, v, check_finite=False)

    SK = spla.LinearOperator((m, m), matvec=lambda z: schur(kept_solve(z)), dtype=float)
    k = direct.schur_reuse_max_iter
    rtol = direct.schur_tolerance(residual)  # the Newton step's forcing term
    last = [0, np.inf]  # iterations, relative residual

    def stall(pr_norm):  # kept factors too far from S: not worth the remaining iterations
        last[0] += 1
        last[1] = pr_norm
        if last[0] >= SCHUR_STALL_ITERATIONS and pr_norm > SCHUR_STALL_RESIDUAL:
            raise _SchurStall

    try:
        # one cycle of at most k iterations, no restart (a restart discards the Krylov space
        # the kept factors' error needs); half the tolerance: a margin for round-off
        z, info = spla.gmres(SK, b, rtol=0.5 * rtol, atol=0.0, restart=k, maxiter=1,
                             callback=stall, callback_type="pr_norm")
    except _SchurStall:
        info = -1
    shared["schur_iterations"] = shared.get("schur_iterations", 0) + last[0]
    if info < 0:
        return None
    dq = kept_solve(z)
    if not np.all(np.isfinite(dq)):
        return None
    # info 0: GMRES checked the true residual; else it ran out of iterations, and the
    # estimate decides whether the one true residual is worth computing
    if info != 0 and (last[1] > rtol or np.linalg.norm(b - schur(dq)) > rtol * nb):
        return None
    state.schur_reused += 1
    return y0 - inv(B @ dq), dq


def _band_graph(film: _Film, state: _NewtonState) -> sp.csr_matrix:
    """|K| + |dR/ds| on the free dofs, symmetrised (the band's rings), built once."""
    if state.graph is None:
        prob = state.it.prob  # the one film problem of an uncoupled solve
        Ja = state.blocks.get("K", prob.K, lambda: prob.K, film.dinv, film.P)
        Jsd = state.blocks.get("Js", prob, prob.jacobian_s, film.dinv)
        G = abs(Ja) + abs(Jsd)
        G = (G + G.T).tocsr()
        G.eliminate_zeros()  # the rings follow the nonzero couplings only
        state.graph = G
    return state.graph


def _band_direction(film: _Film, blocks: _FreeBlocks, stm: Iterate, idx: np.ndarray) -> tuple:
    """The min-function Newton step restricted to the rows and kept unknowns of the free
    dofs ``idx`` (the rest unchanged): (dp / P, ds) on the free dofs, or (None, None)."""
    Ja = blocks.get("K", stm.prob.K, lambda: stm.prob.K, film.dinv, film.P)
    Jsd = blocks.get("Js", stm.prob, stm.prob.jacobian_s, film.dinv)
    _, Da, ca, Ds, cs = eliminate_complementarity(stm.fb[idx], stm.da[idx], stm.db[idx])
    Ja_b, Jsd_b = principal_block(Ja[idx], idx), principal_block(Jsd[idx], idx)
    A = col_scaled_csc(Ja_b, Da) + col_scaled_csc(Jsd_b, Ds)
    rhs = -stm.R[idx] - Ja_b @ ca - Jsd_b @ cs
    try:
        y = spla.splu(A).solve(rhs)
    except RuntimeError:  # a singular band: leave it to the global steps
        return None, None
    if not np.all(np.isfinite(y)):
        return None, None
    d_a, d_s = np.zeros(film.free.size), np.zeros(film.free.size)
    d_a[idx] = ca + Da * y
    d_s[idx] = cs + Ds * y
    return d_a, d_s


def _local_rounds_apply(film: _Film, state: _NewtonState) -> bool:
    """Whether the active-set phase takes local rounds (JFO without global unknowns)."""
    newton = film.settings.newton
    return film.jfo and film.coupling is None and newton.local_max_rounds > 0 and \
        film.free.size >= newton.local_min_dofs and (newton.local_rounds_amg or not state.solver.iterative)


def _local_rounds(film: _Film, state: _NewtonState, used: np.ndarray) -> Iterate:
    """The active-set corrections on a band around the nodes whose active set (``used``:
    the one of the last step) changed, until it stops changing; returns the new iterate
    (not counted as Newton steps)."""
    newton = film.settings.newton
    graph = _band_graph(film, state)
    it = state.it
    for _ in range(newton.local_max_rounds):
        stm = _with_ncp(film, it, min_function)
        now = stm.da > 0.5
        changed = now != used
        if not np.any(changed):
            break
        idx = rings(graph, changed, newton.local_rings)
        if idx.size > newton.local_max_fraction * film.free.size:
            break
        d_a, d_s = _band_direction(film, state.blocks, stm, idx)
        if d_a is None:
            break
        try:
            st_t = _trial(film, it, 1.0, d_a, d_s, None)
        except ValueError:
            break
        if not np.isfinite(st_t.norm()):
            break
        it, used = st_t, now
        state.local_solves += 1
    return it


def _active_set_phase(film: _Film, state: _NewtonState, max_iter: int, n_active_set: int) -> None:
    """Full semismooth Newton steps on the min-function (a primal-dual active-set
    iteration) while the active set changes: it moves the cavitation boundary many nodes
    per step where the FB line search creeps. With inexact (Krylov) steps an unchanged
    active set gets up to 3 more steps: the linear model is then exact and each step cuts
    the residual by the forcing term."""
    active, repeats = None, 0
    for _ in range(0 if film.linear else min(max_iter, n_active_set)):
        if state.converged:
            break
        stm = _with_ncp(film, state.it, min_function)
        new_active = stm.da > 0.5
        if active is not None and np.array_equal(new_active, active):
            repeats += 1
            if not state.solver.iterative or repeats > 3:
                break
        if active is not None:
            logger.debug("active-set step %d: %d nodes changed, residual %.2e", len(state.steps),
                         int(np.count_nonzero(new_active != active)), state.residuals[-1])
        active = new_active
        d_a, d_s, dq = _direction(film, state, stm, _forcing(film.settings.krylov, state))
        try:
            st_t = _trial(film, state.it, 1.0, d_a, d_s, dq)
        except ValueError:  # e.g. the trial position closes the gap
            break
        if not np.isfinite(st_t.norm()) or st_t.norm() > _active_set_bound(film, state):
            break
        state.accept(st_t, 1.0, film.tol)
        if not state.converged and _local_rounds_apply(film, state):
            state.it = _local_rounds(film, state, active)


def _compact_applies(film: _Film, state: _NewtonState) -> bool:
    """Whether the compact active-set steps are tried (NewtonSettings.compact): JFO without
    global unknowns, solved by the direct solver, on a film below the local rounds' size
    (``NewtonSettings.local_min_dofs``; from there the rounds save more than the compact
    steps would)."""
    return film.jfo and film.coupling is None and film.settings.newton.compact and \
        not state.solver.iterative and film.free.size > 0 and not _local_rounds_apply(film, state)


def _compact_phase(film: _Film, state: _NewtonState, max_iter: int, n_active_set: int) -> None:
    """Primal-dual active-set steps on the band LU (docs/linear_solvers.md, "Compact
    active-set steps").

    With the active set fixed the film's equations are linear in the kept unknowns (p / P
    where the film is full, s in the cavity): the step solves them outright instead of for
    an increment, ``A(active) y = -D^-1 R(p_dirichlet, 0)`` with the fixed-pattern Newton
    matrix of :class:`_FreeBlocks`, and the next active set is read from the signs of y
    (a full node with p < 0 cavitates, a cavitated one with s < 0 fills; a tie fills, as
    :func:`~ehdfem.film.cavitation.min_function`). An unchanged set is the solution.
    These are the iterates of the general active-set steps to round-off. A step whose set
    differs from the factorised one in at most :func:`_band_update_rank` nodes is solved by
    the factorisation and a low-rank (Woodbury) correction of those columns; any other step
    factorises afresh (on a narrow band a factorisation costs as much as the 7 to 21 solves
    of an update of that many columns, where the general steps update up to 16). They leave
    out the per-step bookkeeping of the line search. They stop, leaving the iterate to the
    general phases, where the band LU does not take the matrix, a step would raise the
    residual beyond :func:`_active_set_bound`, or the set has not settled in
    ``n_active_set`` steps."""
    blocks, solver, free, P = state.blocks, state.solver, film.free, film.P
    prob = state.it.prob
    Ja = blocks.get("K", prob.K, lambda: prob.K, film.dinv, film.P)  # D^-1 K_ff P
    Jsd = blocks.get("Js", prob, prob.jacobian_s, film.dinv)  # D^-1 (dR/ds)_ff
    rhs = -prescribed_residual(prob)[free] * film.dinv
    cavity = _with_ncp(film, state.it, min_function).da > 0.5
    direct = film.settings.direct
    # (band LU, the values of the matrix it factorises, its active set, the in-place matrix)
    factored = None
    for _ in range(min(max_iter, n_active_set)):
        if state.converged:
            return
        kept_s = cavity.astype(float)
        A = blocks.newton_matrix(Ja, 1.0 - kept_s, Jsd, kept_s)
        y = None
        if factored is not None:
            # a set a few nodes away from the factorised one: the earlier LU and a Woodbury
            # correction of its k columns, where k + 1 solves cost less than a factorisation
            lu, data0, set0, A_f = factored
            rank = min(direct.lu_update_max_rank, _band_update_rank(lu))
            if A is A_f and 0 < np.count_nonzero(cavity != set0) <= rank:
                # (A's pattern is fixed: the factorised matrix is A's pattern with those values)
                A0 = sp.csr_matrix((data0, A.indices, A.indptr), shape=A.shape)
                y = low_rank_update_solve(lu, A0, A, rhs, rank, direct.lu_update_tol)
                solver.lu_updates += y is not None
        if y is None:
            factored = None  # (one band factorisation alive at a time)
            lu = solver.band_factors(A)
            if lu is None:  # too wide for the band, or a zero pivot: the general steps
                return
            solver.factorizations += 1
            solver.band_factorizations += 1
            factored = (lu, A.data.copy(), cavity, A)
            y = lu.solve(rhs)
        if not np.all(np.isfinite(y)):
            return
        p, s = state.it.p.copy(), state.it.s.copy()
        p[free] = np.where(cavity, 0.0, P * y)
        s[free] = np.where(cavity, y, 0.0)
        it = _iterate(film, prob, p, s, None)
        if not np.isfinite(it.norm()) or it.norm() > _active_set_bound(film, state):
            return
        state.accept(it, 1.0, film.tol)
        new_cavity = np.where(cavity, y > 0.0, y < 0.0)
        if np.array_equal(new_cavity, cavity):
            return  # the set's solution: converged, or round-off left for the line search
        logger.debug("compact active-set step %d: %d nodes changed, residual %.2e", len(state.steps),
                     int(np.count_nonzero(new_cavity != cavity)), state.residuals[-1])
        cavity = new_cavity


#: single right-hand-side band solves one band factorisation costs, per unit of kl + ku:
#: measured 7 to 21 solves on the films' bands at kl + ku = 39 to 118 (docs/dev/small_films.md)
BAND_LU_SOLVES_PER_WIDTH = 1.0 / 5.5


def _band_update_rank(lu) -> int:
    """The most columns a low-rank update of the band LU ``lu`` may correct in a compact step:
    its k solves for the columns and one for the right-hand side below the cost of a
    factorisation."""
    return max(int(BAND_LU_SOLVES_PER_WIDTH * (lu.kl + lu.ku)) - 1, 0)


def _active_set_bound(film: _Film, state: _NewtonState) -> float:
    """The largest residual a full active-set step may reach (NewtonSettings.active_set_growth*):
    ``active_set_growth`` times the first residual (at least 1), ``active_set_growth_step``
    times it in a time step (a film problem with a storage term, ``dt``); on the monotone
    retry of a film nonlinear in p ``active_set_growth_nonlinear`` times the last one."""
    newton = film.settings.newton
    if state.monotone:
        return newton.active_set_growth_nonlinear * state.residuals[-1]
    it = getattr(state, "it", None)
    step = it is not None and getattr(it.prob, "dt", None) is not None
    growth = newton.active_set_growth_step if step else newton.active_set_growth
    return growth * max(state.residuals[0], 1.0)


def _line_search(film: _Film, it: Iterate, direction: tuple) -> tuple:
    """Armijo backtracking on the merit along ``direction``: (trial iterate or None, step)."""
    m0 = it.merit()
    lam = 1.0
    while True:
        try:
            st_t = _trial(film, it, lam, *direction)
            ok = st_t.merit() <= (1 - 1e-4 * lam) * m0
        except ValueError:
            st_t, ok = None, False
        if ok or (lam < 1e-4 and st_t is not None):
            break
        if lam < 1e-6:
            break
        lam *= 0.5
    return st_t, lam


def _stalled(film: _Film, state: _NewtonState) -> bool:
    """A first attempt at a film nonlinear in p that creeps: its last 8 steps all shorter
    than 1e-2 and the residual down by less than 10 % over them (the monotone retry
    follows; measured: 60 creeping steps at the rig's peak load before the retry)."""
    if state.monotone or not getattr(film.coupling, "pressure_dependent", False):
        return False
    steps, res = state.steps, state.residuals
    return (len(steps) - (state.n_start - 1) >= 8 and max(steps[-8:]) < 1e-2
            and res[-1] > 0.9 * res[-9])


def _line_search_phase(film: _Film, state: _NewtonState, max_iter: int) -> None:
    """Fischer-Burmeister semismooth Newton with Armijo backtracking, up to ``max_iter`` steps
    (fewer where a film nonlinear in p stalls, :func:`_stalled`)."""
    n0 = len(state.steps)
    while not state.converged and len(state.steps) - n0 < max_iter:
        direction = _direction(film, state, state.it, _forcing(film.settings.krylov, state))
        st_t, lam = _line_search(film, state.it, direction)
        if st_t is None:
            break
        state.accept(st_t, lam, film.tol)
        if _stalled(film, state):
            break


def _linear_solution(prob, free: np.ndarray, solver: LinearSolver, tol: float) -> FilmProblemSolution:
    """The linear Reynolds equation alone ("none" without a coupling), solved to a relative
    residual of tol (AMG)."""
    n = prob.K.shape[0]
    p = linear_pressure(prob, free, solver, rtol=min(tol, 1e-6))
    s = np.zeros(n)
    res = np.abs(prob.residual(p, s)[free])
    scale = np.abs(prob.K.diagonal()[free]) * max(np.abs(p).max(), 1e-300)
    r = float(np.max(res / scale)) if free.size else 0.0
    hist = NewtonHistory(residuals=(r,), steps=(), converged=True, linear_solver=solver.kind,
                         hierarchy_builds=solver.builds)
    return FilmProblemSolution(pressure=p, void_fraction=s, history=hist)


def _start(prob, cavitation: str, free: np.ndarray, solver: LinearSolver, initial, q, coupling,
           jfo_kw: dict, blocks: _FreeBlocks) -> tuple:
    """The Newton start: (p, s, q, prob, warm history or None). From ``initial``; for
    "reynolds" from the mass-conserving solution, which the active-set phase reaches in a
    few steps at any resolution (from the clipped linear solution the Swift-Stieber active
    set moves one node per iteration); else the clipped linear solution, whose sign
    pattern starts the JFO void fraction."""
    n = prob.K.shape[0]
    s, warm = np.zeros(n), None
    if initial is not None:
        p = np.array(initial.pressure, dtype=float)
        s = np.array(1.0 - initial.fill_fraction, dtype=float)
        if p.shape != (n,):
            raise ValueError("initial solution does not belong to this mesh")
        if cavitation != "jfo":
            s[:] = 0.0
    elif cavitation == "reynolds":
        try:
            out = solve_film_problem(prob, "jfo", coupling=coupling, **jfo_kw)
            p, warm = out.pressure, out.history
            if coupling is not None:
                q = out.globals
                prob = coupling.problem(q, p)
        except ConvergenceError as err:
            if not isinstance(err.history, NewtonHistory):
                raise
            p, warm = np.maximum(linear_pressure(prob, free, solver, rtol=1e-6), 0.0), err.history
    else:
        # the start needs only its sign pattern and rough values: rtol 1e-6
        Kff = blocks.get("K_start", prob.K, lambda: prob.K, np.ones(free.size), pattern="K")
        p_lin = linear_pressure(prob, free, solver, rtol=1e-6, Kff=Kff)
        p = np.maximum(p_lin, 0.0) if cavitation != "none" else p_lin
        if cavitation == "jfo":
            s = np.where(p_lin > 0, 0.0, 0.5)
    p[prob.dirichlet] = prob.p_dirichlet
    s[prob.dirichlet] = 0.0
    return p, s, q, prob, warm


def _history(state: _NewtonState, warm: NewtonHistory | None) -> NewtonHistory:
    """The solve's history, a warm start's steps and linear solves counted as its own."""
    solver, w = state.solver, warm
    kry, builds, reuses = list(state.krylov), solver.builds, solver.reuses
    factorizations, lu_updates, band = solver.factorizations, solver.lu_updates, solver.band_factorizations
    if w is not None and solver.iterative:
        kry = list(w.krylov_iterations) + kry
        builds, reuses = builds + w.hierarchy_builds, reuses + w.hierarchy_reuses
    if w is not None and not solver.iterative:
        factorizations, lu_updates = factorizations + w.factorizations, lu_updates + w.lu_updates
        band += w.band_factorizations
    return NewtonHistory(residuals=tuple(state.residuals), steps=tuple(state.steps),
                         converged=state.converged, linear_solver=solver.kind,
                         krylov_iterations=tuple(kry), hierarchy_builds=builds,
                         hierarchy_reuses=reuses, local_solves=state.local_solves,
                         factorizations=factorizations, lu_updates=lu_updates,
                         band_factorizations=band)


def _solution(film: _Film, it: Iterate, hist: NewtonHistory) -> FilmProblemSolution:
    """The converged iterate, the complementarity's round-off cleaned."""
    p, s = it.p, it.s
    if film.jfo:
        s = np.where(s < 0, 0.0, s)
    if not film.linear:
        p = np.where(np.abs(p) < 1e-12 * film.P, 0.0, p)
    q = np.zeros(0) if film.coupling is None else it.q
    prob = None if film.coupling is None else it.prob
    return FilmProblemSolution(pressure=p, void_fraction=s, history=hist, globals=q, problem=prob)


def _run_phases(film: _Film, state: _NewtonState, max_iter: int, n_active_set: int) -> _NewtonState:
    """The active-set and the line-search phases on ``state``; an exactly singular Newton
    matrix (a diverged iterate) ends them with ``state.failure`` set."""
    try:
        if _compact_applies(film, state):
            _compact_phase(film, state, max_iter, n_active_set)
        _active_set_phase(film, state, max_iter, n_active_set)
        _line_search_phase(film, state, max_iter)
    except (RuntimeError, np.linalg.LinAlgError) as err:
        # SuperLU's "Factor is exactly singular"; numpy's "Singular matrix" (the border's
        # Schur complement)
        if "singular" not in str(err).lower():
            raise
        state.failure = str(err)
        state.converged = False
    return state


def solve_film_problem(prob, cavitation: str = "jfo", *, initial=None, tol: float = 1e-10,
                       max_iter: int = 100, pressure_scale: float | None = None,
                       n_active_set: int = 30, coupling=None, linear_solver: str = "direct",
                       krylov_maxiter: int | None = None,
                       settings: SolverSettings | None = None) -> FilmProblemSolution:
    """Solve an assembled :class:`~ehdfem.film.reynolds.FilmProblem`.

    Parameters
    ----------
    prob : FilmProblem
    cavitation : {"jfo", "reynolds", "none"}
    initial : FilmSolution, optional
        Warm start (pressure and fill fraction).
    tol : float
        On the max norm of the scaled residuals (film rows, FB rows and the
        coupling's global rows).
    max_iter : int
        Newton iterations of each phase, at most.
    pressure_scale : float, optional
        The pressure scale P of the complementarity rows, Pa (default: the start's
        largest pressure).
    n_active_set : int
        Active-set (min-function) steps, at most.
    coupling : object, optional
        Global unknowns q solved together with the film (the journal position at
        one instant, the structure). It provides ``q0`` (initial q, may be empty),
        ``problem(q, p)`` (the FilmProblem at q; p matters for a pressure-dependent
        viscosity), ``pressure_jacobian(prob, p, s)`` (an extra sparse dR/dp, or None),
        ``residual(prob, p, s, q)`` (its m scaled global residuals) and
        ``jacobians(prob, p, s, q)`` returning ``(dR_dq (n, m), dQ_dp (m, n),
        dQ_ds (m, n) or None where it is zero, dQ_dq (m, m))``. Then ``prob`` may be
        None. A ``dQ_dp`` or ``dQ_ds`` returned again as the same array object is taken
        as unchanged (its free columns are kept for the solve).
    linear_solver : {"direct", "amg", "auto"}
        The Newton systems' solver (:class:`~ehdfem.linalg.solvers.LinearSolver`):
        SuperLU; Ruge-Stuben AMG with the rupture-boundary strip solved exactly,
        preconditioning BiCGStab, with Eisenstat-Walker (inexact Newton) tolerances and
        the hierarchy reused across steps while the matrix changes little; or "amg"
        from ``settings.amg.min_dofs`` free dofs up (``min_dofs_coupled`` with a
        coupling) and "direct" below. With global unknowns the Schur complement costs
        m + 1 Krylov solves per Newton step, on one hierarchy.
    krylov_maxiter : int, optional
        Krylov iterations per right-hand side (AMG only; default ``settings.krylov.maxiter``).
    settings : SolverSettings, optional
        The solvers' tuning (None: the defaults).

    Returns
    -------
    FilmProblemSolution
        Pressure (Pa), void fraction, history and the global unknowns (empty without a
        coupling).

    Raises
    ------
    ConvergenceError
        When Newton does not reach ``tol`` in ``max_iter`` iterations; its
        ``history`` holds the residuals. With ``linear_solver="amg"`` also when a
        Krylov solve does not converge (``history`` a
        :class:`~ehdfem.linalg.solvers.KrylovHistory`).
    """
    settings = SolverSettings() if settings is None else settings
    if linear_solver not in LINEAR_SOLVERS:
        raise ValueError(f"linear_solver must be one of {list(LINEAR_SOLVERS)}, got {linear_solver!r}")
    krylov_maxiter = settings.krylov.maxiter if krylov_maxiter is None else krylov_maxiter
    if int(krylov_maxiter) < 1:
        raise ValueError(f"krylov_maxiter must be a positive integer, got {krylov_maxiter!r}")
    q, p_warm = None, None
    if coupling is not None:
        q = np.array(coupling.q0, dtype=float)
        if initial is not None and getattr(coupling, "pressure_dependent", False):
            # a film whose coefficients depend on p: assembled at the warm start's pressure
            # once, not at p = 0 first (the start below keeps it unless it changes p)
            p_warm = np.array(initial.pressure, dtype=float)
            if p_warm.shape != (coupling.film.mesh.n_dofs,):
                raise ValueError("initial solution does not belong to this mesh")
        prob = coupling.problem(q, p_warm)
    free = free_dofs(prob)
    # the patterns are kept with the mesh below the AMG crossover, where the per-call cost
    # matters; a large film's maps (hundreds of MB at 1e6 dofs) live only for this solve
    workspace = prob.workspace if free.size < settings.amg.min_dofs else None
    solver = LinearSolver(linear_solver, free.size, maxiter=krylov_maxiter,
                          order=lambda: free_order(prob.elimination_order(), free),
                          position=lambda: free_position(prob.flow_position(), free),
                          border=0 if q is None else q.size, settings=settings, workspace=workspace)
    if cavitation == "none" and coupling is None:
        return _linear_solution(prob, free, solver, tol)
    jfo_kw = dict(tol=tol, max_iter=max_iter, pressure_scale=pressure_scale, linear_solver=linear_solver,
                  krylov_maxiter=krylov_maxiter, settings=settings)
    blocks = _FreeBlocks(prob.K.shape[0], free, workspace, in_place=not solver.iterative)
    p, s, q, prob, warm = _start(prob, cavitation, free, solver, initial, q, coupling, jfo_kw, blocks)
    if p_warm is not None and not np.array_equal(p, p_warm):
        # the film's coefficients (viscosity, density, ...) at the start's pressure (the
        # warm start's with its prescribed values reset): else the first Newton step
        # linearises another problem
        prob = coupling.problem(q, p)
    film = _film(prob, cavitation, coupling, free, p, q, pressure_scale, tol, settings)
    it = _iterate(film, prob, p, s, q)
    residuals, steps = [it.norm()], []
    if warm is not None:  # count the warm start's iterations as this solve's
        residuals, steps = list(warm.residuals[:-1]) + residuals, list(warm.steps)
    state = _run_phases(film, _NewtonState(it=it, solver=solver, blocks=blocks, residuals=list(residuals),
                                           steps=list(steps), n_start=len(residuals),
                                           converged=residuals[-1] < tol),
                        max_iter, n_active_set)
    if not state.converged and getattr(coupling, "pressure_dependent", False):
        # a film nonlinear in p: the full active-set steps that raised the residual may have
        # thrown the iterate where the line search cannot recover; once more, from the same
        # start, with steps that must lower it (NewtonSettings.active_set_growth_nonlinear)
        logger.debug("%s film (nonlinear in p) did not converge (%s); again with monotone "
                     "active-set steps", cavitation, state.failure)
        # the start's film problem afresh: the coupling keeps only its latest states
        it = _iterate(film, coupling.problem(it.q, it.p), it.p, it.s, it.q)
        again = _run_phases(film, _NewtonState(it=it, solver=solver, blocks=blocks,
                                               residuals=list(residuals), steps=list(steps),
                                               n_start=len(residuals), converged=False,
                                               monotone=True),
                            max_iter, n_active_set)
        if again.converged:
            state = again
    hist = _history(state, warm)
    if not state.converged:
        residuals, steps = state.residuals, state.steps
        what = (f": the Newton matrix became singular ({state.failure}) after {len(steps)} iterations"
                if state.failure else f" did not converge in {len(steps)} Newton iterations")
        raise ConvergenceError(
            f"{cavitation} complementarity{what}: residuals "
            f"{', '.join(f'{r:.2e}' for r in residuals[-8:])} (last 8); tol={tol:g}", history=hist)
    residuals, steps = state.residuals, state.steps
    logger.debug("%s film solved in %d Newton iterations (residual %.2e)", cavitation, len(steps),
                 residuals[-1])
    return _solution(film, state.it, hist)
