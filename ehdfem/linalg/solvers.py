"""The sparse linear solves of the film's Newton steps: SuperLU and AMG-preconditioned BiCGStab.

:class:`LinearSolver` holds one film solve's factorisation or AMG hierarchy across its
Newton steps (setup once, solve many) and decides between them; :func:`factorize`
is the SuperLU factorisation in the mesh's elimination order;
:func:`low_rank_update_solve` reuses an LU for a matrix that changed in few columns.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._validation import ConvergenceError
from .amg import StripPreconditioner, amg_hierarchy, bicgstab
from .band import BandLayout, BandLU, BandTooWide, canonical_csr, ring_order
from .ordering import OrderedLU, PermutedPattern, cavity_coupling_pairs, cavity_last
from .settings import DirectSettings, SolverSettings

logger = logging.getLogger(__name__)

#: the linear solvers of the Newton systems
LINEAR_SOLVERS = ("direct", "amg", "auto")


@dataclass(frozen=True)
class KrylovHistory:
    """Residual history of a failed Krylov solve (the ``history`` of its ConvergenceError).

    Attributes
    ----------
    residuals : tuple of float
        Relative residual norms ``|b - A x| / |b|`` of the iterations (preconditioned BiCGStab's
        recursive residual), the true one last.
    rtol : float
        The relative tolerance asked for.
    reused : bool
        Whether the hierarchy came from an earlier Newton step.
    """

    residuals: tuple
    rtol: float
    reused: bool

    @property
    def iterations(self) -> int:
        return max(len(self.residuals) - 2, 0)


def factorize(A: sp.spmatrix, *, symmetric: bool = False, order: np.ndarray | None = None,
              pivot_threshold: float = DirectSettings.ordered_pivot_threshold,
              pattern: PermutedPattern | None = None, minimum_degree: bool = False):
    """SuperLU factorisation of A.

    ``order`` (the film mesh's nested dissection restricted to A's dofs,
    :func:`free_order`; for the nonsymmetric Newton matrices): A is factorised as
    ``A[order][:, order]`` in that order, with diagonal pivots preferred (threshold
    ``pivot_threshold``, so the order's fill survives); the returned object's
    ``solve`` takes and returns the original numbering: about twice as fast as
    COLAMD on the film's Newton matrices (docs/linear_solvers.md). Without an
    order: COLAMD and partial pivoting.

    ``symmetric=True`` (for the symmetric positive definite Poiseuille block K_ff
    only; ``order`` is not used): stored zeros dropped, the minimum-degree ordering
    of A^T + A and the diagonal pivots (SuperLU's symmetric mode): less than half the
    fill of COLAMD (docs/performance.md). Returns None if that factorisation fails,
    so the caller falls back to the default one.

    ``pattern``: A's pattern permuted in ``order`` beforehand (a CSR A on it), see
    :class:`~ehdfem.linalg.ordering.PermutedPattern`.

    ``minimum_degree=True`` (without an order; the small Newton matrices,
    ``DirectSettings.mesh_order_min_dofs``): SuperLU's minimum-degree order of A^T + A with
    diagonal pivots preferred (threshold ``pivot_threshold``); COLAMD with partial pivoting
    if that fails.
    """
    if symmetric:
        Ac = sp.csc_matrix(A, copy=True)  # a copy: the caller's pattern stays as it is
        Ac.eliminate_zeros()
        try:
            return spla.splu(Ac, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                             options={"SymmetricMode": True})
        except RuntimeError as err:  # an exactly singular diagonal pivot
            logger.debug("symmetric-mode LU failed (%s); COLAMD with partial pivoting instead", err)
            return None
    if order is None and minimum_degree:
        try:
            return spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=pivot_threshold,
                             options={"SymmetricMode": True})
        except RuntimeError as err:  # an exactly singular pivot
            logger.debug("minimum-degree LU failed (%s); COLAMD with partial pivoting instead", err)
    if order is None:
        return spla.splu(A.tocsc())
    try:
        return OrderedLU(A, order, diag_pivot_thresh=pivot_threshold, pattern=pattern)
    except RuntimeError as err:  # an exactly singular pivot
        logger.debug("LU in the mesh order failed (%s); COLAMD with partial pivoting instead", err)
        return spla.splu(A.tocsc())


def free_order(order: np.ndarray | None, free: np.ndarray) -> np.ndarray | None:
    """An elimination order of all dofs restricted to the dofs ``free`` (sorted), as
    positions in ``free``; None stays None."""
    if order is None:
        return None
    order = np.asarray(order)
    rank = np.empty(order.size, dtype=np.int64)
    rank[order] = np.arange(order.size)
    return np.argsort(rank[free], kind="stable")


def free_position(position: tuple | None, free: np.ndarray) -> tuple | None:
    """:attr:`~ehdfem.film.reynolds.FilmProblem.position` ``(x, period)`` restricted to the dofs
    ``free``; None stays None."""
    if position is None:
        return None
    x, period = position
    return np.asarray(x, dtype=float)[free], period



class LinearSolver:
    """The sparse linear solves of one film solve: SuperLU, or AMG-preconditioned BiCGStab.

    Parameters
    ----------
    kind : {"direct", "amg", "auto"}
        "auto" is "amg" from ``settings.amg.min_dofs`` free dofs up (from
        ``settings.amg.min_dofs_coupled`` with a border), else "direct".
    n : int
        Number of free dofs.
    border : int
        Number of global unknowns bordering the systems (0: the film alone).
    maxiter : int, optional
        Krylov iterations per right-hand side (default ``settings.krylov.maxiter``).
    reuse : bool
        Reuse the AMG hierarchy across Newton steps (see :meth:`solve`).
    order : ndarray of int or callable, optional
        Elimination order of the n dofs for SuperLU (see :func:`factorize`), or a
        function returning it, called on the first direct solve.
    position : tuple or callable, optional
        ``(x, period)`` of the n dofs along the sliding direction (see
        :func:`free_position`), or a function returning it. With it and ``order``, a
        Newton matrix with cavitated columns (negative diagonal: the void fractions)
        is factorised in :func:`~ehdfem.linalg.ordering.cavity_last` of ``order``
        (``settings.direct.cavity_last``).
    settings : SolverSettings, optional
        The tuning (None: the defaults).
    workspace : dict, optional
        Where the permuted patterns of the direct solves are kept for later solves on the
        same patterns (a film mesh's, :attr:`~ehdfem.film.reynolds.FilmProblem.workspace`);
        None: this solver's own.

    Notes
    -----
    A Krylov solve that does not reach its tolerance with a fresh hierarchy raises
    :class:`~ehdfem._validation.ConvergenceError` whose ``history`` is a
    :class:`KrylovHistory` when ``linear_solver="amg"`` was asked for; under
    ``"auto"`` it logs a warning and solves that system with SuperLU instead.
    """

    def __init__(self, kind: str, n: int, *, maxiter: int | None = None, reuse: bool = True,
                 order: np.ndarray | None = None, border: int = 0, position=None,
                 settings: SolverSettings | None = None, workspace: dict | None = None):
        if kind not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {list(LINEAR_SOLVERS)}, got {kind!r}")
        self.settings = settings = SolverSettings() if settings is None else settings
        self.requested = kind
        threshold = settings.amg.min_dofs if border == 0 else settings.amg.min_dofs_coupled
        self.kind = kind if kind != "auto" else ("amg" if n >= threshold else "direct")
        self.maxiter = int(settings.krylov.maxiter if maxiter is None else maxiter)
        self.reuse = reuse
        self._order = order
        self._position = position
        self._mesh_order_only = False
        self.ml = None
        self.ml_pattern = None  # the pattern and matrix of the hierarchy's fine level
        self.ml_matrix = None
        self.ml_built = None  # the pattern the hierarchy was built on
        self.refreshes = 0
        self.ml_its = 0
        self.ml_rtol = 0.5
        self.builds = 0
        self.reuses = 0
        self.fallbacks = 0
        self.lu = None  # (SuperLU factors, the CSR matrix they factorise) of the last direct solve
        self._workspace = {} if workspace is None else workspace
        self.factorizations = 0
        self.band_factorizations = 0  # of them, by the band LU
        self.lu_updates = 0
        self._ring_order = None

    @property
    def iterative(self) -> bool:
        return self.kind == "amg"

    @property
    def order(self) -> np.ndarray | None:
        """The elimination order of the direct solves (evaluated on first use)."""
        if callable(self._order):
            self._order = self._order()
        return self._order

    @property
    def position(self) -> tuple | None:
        """``(x, period)`` of the dofs (evaluated on first use), or None."""
        if callable(self._position):
            self._position = self._position()
        return self._position

    def newton_order(self, A: sp.spmatrix) -> np.ndarray | None:
        """The elimination order for the Newton matrix A: :attr:`order`, with A's
        cavitated columns (negative diagonal) last in the flow order when
        ``settings.direct.cavity_last`` and :attr:`position` allow and
        :func:`~ehdfem.linalg.ordering.cavity_coupling_pairs` predicts less fill (at most
        ``settings.direct.cavity_last_pairs`` sqrt(n) pairs). After the first prediction against it
        the solver keeps the mesh order."""
        direct = self.settings.direct
        order = self.order
        if order is None or not direct.cavity_last or self._mesh_order_only:
            return order
        cavity = A.diagonal() < 0.0
        if not cavity.any() or self.position is None:
            return order
        if cavity_coupling_pairs(A, cavity) > direct.cavity_last_pairs * np.sqrt(A.shape[0]):
            # the later Newton matrices of this solve, with nearly the same active set, will
            # not pass either (a supply hole's reformation): spare them the prediction
            self._mesh_order_only = True
            return order
        x, period = self.position
        return cavity_last(order, cavity, x, period)

    def solve(self, A: sp.spmatrix, b: np.ndarray, *, rtol: float = 1e-12, pattern=None,
              keep: bool = True, inf_tol: float | None = None) -> tuple[np.ndarray, int]:
        """Solve A x = b for one or several right-hand sides (columns of b).

        Parameters
        ----------
        A : sparse (n, n)
        b : ndarray, shape (n,) or (n, k)
        rtol : float
            Relative residual ``|b - A x| / |b|`` of every column (AMG only; SuperLU is
            exact to round-off).
        pattern : ndarray of bool, optional
            Which unknown each node kept in the Newton elimination. The hierarchy of an
            earlier call is reused when this changed at no more than
            ``settings.amg.reuse_fraction`` of the nodes (the matrix then changed little); if the
            reused solve needs more than ``settings.amg.reuse_slack`` times the iterations of the
            solve that built it, or fails, the hierarchy is rebuilt.
        keep : bool
            Store the hierarchy for later calls (False: a one-off system).
        inf_tol : float, optional
            AMG only: a column is also solved when its true residual's max norm is at
            most this (the Newton step that has to reach the max-norm tolerance).

        Returns
        -------
        x : ndarray, shape of b
        krylov_iterations : int
            Summed over the columns (0 with SuperLU).
        """
        if A.shape[0] == 0:
            return np.zeros_like(b, dtype=float), 0
        if not self.iterative:
            return self._direct(A, np.asarray(b, dtype=float), keep), 0
        # the cavity's columns (s kept) have a negative diagonal and positive
        # off-diagonals: flipping their sign, y = sign * y', gives classical AMG the
        # M-matrix-like operator its strength measure expects
        sign = np.where(A.diagonal() < 0.0, -1.0, 1.0)
        A = (A @ sp.diags(sign)).tocsr() if np.any(sign < 0) else A.tocsr()
        B = np.asarray(b, dtype=float).reshape(A.shape[0], -1)
        X = np.zeros_like(B)
        ml, reused, refreshed = self._reused_hierarchy(A, pattern) if keep else (None, False, False)
        its = 0
        for k in range(B.shape[1]):
            if not np.any(B[:, k]):
                continue
            X[:, k], ml, reused, col_its, hist = self._krylov_column(A, B[:, k], ml, reused, rtol,
                                                                    inf_tol)
            its += col_its
            if not reused and k == 0:  # the fresh hierarchy's rate: its reduction (the one asked
                # for, or the one reached where the max norm stopped it first) and iterations
                self.ml_its = max(len(hist) - 2 if len(hist) > 1 else 0, 1)
                self.ml_rtol = float(min(max(rtol, hist[-1]) / max(hist[0], 1e-300), 0.5))
            if reused and k == 0:
                self.reuses += 1
        if keep and ml is not None:
            self.ml = ml
            if not reused or refreshed:  # the fine level's matrix and pattern
                self.ml_pattern = None if pattern is None else np.array(pattern, copy=True)
                self.ml_matrix = A
            if not reused:
                self.ml_built = self.ml_pattern
        return (sign[:, None] * X).reshape(np.shape(b)), its

    def _reused_hierarchy(self, A: sp.csr_matrix, pattern) -> tuple:
        """The stored hierarchy for A, as it is or refreshed (its fine level given A), when
        the kept unknowns ``pattern`` and the matrix changed little since it was built:
        (hierarchy or None, reused, refreshed)."""
        amg = self.settings.amg
        if not (self.reuse and self.ml is not None and pattern is not None
                and self.ml_pattern is not None and self.ml_pattern.shape == pattern.shape
                and self.ml_matrix.shape == A.shape):
            return None, False, False
        switched = self.ml_pattern != pattern  # against the fine level's matrix
        if np.count_nonzero(switched) <= amg.reuse_fraction * pattern.size:
            if abs(A - self.ml_matrix).max() <= amg.reuse_change * abs(A).max():
                return self.ml, True, False
        elif amg.reuse_fraction >= 0 and \
                np.count_nonzero(self.ml_built != pattern) <= amg.refresh_fraction * pattern.size:
            # the switched columns differ anyway; elsewhere the matrix must be close
            dA = ((A - self.ml_matrix) @ sp.diags((~switched).astype(float))).tocsr()
            if self.ml.refreshable and abs(dA).max() <= amg.reuse_change * abs(A).max():
                # the fine level's Gauss-Seidel reads its matrix at every call (pyamg's
                # change_solve_matrix would also rebuild both smoothers as forward sweeps)
                self.ml.ml.levels[0].A = A
                self.refreshes += 1
                logger.debug("AMG hierarchy refreshed after %d switched nodes",
                             int(np.count_nonzero(switched)))
                return StripPreconditioner(A, self.ml.ml, self.ml.refreshable, settings=amg), True, True
        return None, False, False

    def _krylov_column(self, A: sp.csr_matrix, b: np.ndarray, ml, reused: bool, rtol: float,
                       inf_tol: float | None) -> tuple:
        """One right-hand side by BiCGStab on ``ml`` (built when None; a reused one that misses
        its limit goes on or is rebuilt from its iterate; SuperLU when a fresh one fails under
        "auto"): (x, hierarchy, reused, iterations of all attempts, last attempt's history)."""
        amg = self.settings.amg
        x0, limit, extended, its = None, None, False, 0
        while True:
            if ml is None:
                ml, reused = amg_hierarchy(A, amg), False
                self.builds += 1
            if limit is None:
                limit = self.maxiter
                if reused:  # iterations grow like log(rtol): scale the fresh solve's count,
                    # and past a build's worth more a fresh hierarchy would have been cheaper
                    need = max(self.ml_its, self._fresh_iterations(rtol))
                    limit = min(self.maxiter, max(int(np.ceil(min(amg.reuse_slack * need,
                                                                  need + amg.rebuild_iterations))), 4))
            x, hist, ok = bicgstab(A, b, ml, rtol, limit, x0=x0, inf_tol=inf_tol)
            n_its = len(hist) - 2 if len(hist) > 1 else 0
            its += n_its
            if ok:
                return x, ml, reused, its, hist
            if reused:  # the old hierarchy missed its limit: go on, or rebuild
                limit = self._extension(hist, rtol, n_its) if not extended else None
                if hist[-1] < hist[0]:  # progress: keep the iterate
                    x0 = x
                if limit is not None:
                    extended = True
                    logger.debug("reused AMG hierarchy at residual %.1e after %d its: %d more",
                                 hist[-1], n_its, limit)
                    continue
                logger.debug("reused AMG hierarchy failed (residual %.1e after %d its); rebuilding",
                             hist[-1], n_its)
                ml = None
                continue
            return self._krylov_failed(A, b, rtol, hist), ml, reused, its, hist

    def _krylov_failed(self, A: sp.csr_matrix, b: np.ndarray, rtol: float, hist) -> np.ndarray:
        """A fresh hierarchy's failed solve: raise under "amg", SuperLU (logged) under "auto"."""
        history = KrylovHistory(residuals=tuple(hist), rtol=float(rtol), reused=False)
        msg = (f"AMG-preconditioned BiCGStab did not reach rtol={rtol:.1e} in {self.maxiter} "
               f"iterations on a {A.shape[0]}-dof film system: relative residuals "
               f"{', '.join(f'{r:.2e}' for r in hist[-6:])} (last 6)")
        if self.requested == "amg":
            raise ConvergenceError(msg + "; use linear_solver='direct' or 'auto'", history=history)
        logger.warning("%s; solving this system with SuperLU instead", msg)
        self.fallbacks += 1
        return factorize(A, order=self.order,
                         pivot_threshold=self.settings.direct.ordered_pivot_threshold).solve(b)

    def _fresh_iterations(self, reduction: float) -> float:
        """Iterations a fresh hierarchy needs to cut the residual by ``reduction``, at the
        rate of the last fresh solve (``ml_rtol`` in ``ml_its`` iterations)."""
        return np.log(reduction) / np.log(min(self.ml_rtol, 0.5)) * max(self.ml_its, 1)

    def _extension(self, hist, rtol: float, n_its: int) -> int | None:
        """More iterations for a reused hierarchy that missed its limit (``hist``: the
        attempt's relative residuals, from its start to the true one), or None: rebuild.
        It goes on while the iterations it still needs at its own rate are at most
        ``settings.amg.rebuild_iterations`` plus those of a fresh hierarchy at the rate that the
        last fresh one had."""
        start, now = hist[0], hist[-1]
        if not (np.isfinite(now) and 0.0 < now < start) or n_its < 1:
            return None
        rate = (now / start) ** (1.0 / n_its)
        need = np.log(rtol / now) / np.log(rate)
        if need > self.settings.amg.rebuild_iterations + self._fresh_iterations(rtol / now):
            return None
        return max(2, int(np.ceil(1.5 * need - 1e-9)))

    def _direct(self, A: sp.spmatrix, B: np.ndarray, keep: bool) -> np.ndarray:
        """SuperLU (in :meth:`newton_order`, or below ``settings.direct.mesh_order_min_dofs``
        unknowns in SuperLU's minimum-degree order); a matrix close to the last factorised
        one (in at most ``settings.direct.lu_update_max_rank`` columns) by that LU and a
        Woodbury correction."""
        direct = self.settings.direct
        if keep and self.lu is not None and direct.lu_update_max_rank > 0:
            x = low_rank_update_solve(*self.lu, A, B, direct.lu_update_max_rank, direct.lu_update_tol)
            if x is not None:
                self.lu_updates += 1
                return x
        return self._factors(A, keep).solve(B)

    def band_factors(self, A: sp.spmatrix) -> BandLU | None:
        """The band LU of A in a ring order of :attr:`position`
        (:func:`~ehdfem.linalg.band.ring_order`) when its bandwidth kl + ku there is at most
        ``settings.direct.band_max_width``; None when it is wider, there is no position, or
        the band LU meets an exactly singular pivot (the caller then uses SuperLU). On a
        periodic film the first matrix at a position compares the strip cut at its widest
        gap with the folded strip and keeps the narrower order; the order and the band
        layout of each pattern (:class:`~ehdfem.linalg.band.BandLayout`) are kept in the
        workspace for the later matrices and solves on the same film."""
        limit = self.settings.direct.band_max_width
        if limit <= 0 or A.shape[0] == 0 or self.position is None:
            return None
        if not (sp.isspmatrix_csr(A) and A.has_canonical_format):  # once, for the layout and LU
            A = canonical_csr(A)
        layout = self._band_layout(A, limit)
        if layout is None:
            return None
        try:
            return BandLU(A, layout.order, max_width=limit, layout=layout)
        except BandTooWide:
            return None
        except RuntimeError as err:  # SuperLU's pivoting may still get through
            logger.debug("band LU failed (%s); SuperLU instead", err)
            return None

    def _band_layout(self, A: sp.spmatrix, limit: int) -> BandLayout | None:
        """The band layout of A's pattern (canonical CSR) in the ring order of :attr:`position`, from the
        workspace when it has it (built and kept there when not, at most ``_MAX_PATTERNS``
        per position, the oldest dropped); None for a film whose first matrix was wider
        than ``limit`` in its order (the Newton matrices' fixed pattern holds the first
        matrix's, so they are as wide or wider: no layout is built or kept for them)."""
        x, period = self.position
        if self._ring_order is None:
            kept_orders = self._workspace.setdefault("band_orders", [])
            self._ring_order = _kept(
                kept_orders, lambda e: e["period"] == period and np.array_equal(e["x"], x),
                lambda: self._new_ring_order(A, x, period, limit))
        entry = self._ring_order
        if entry["width"] > limit:
            return None
        return _kept(entry["layouts"], lambda lay: lay.matches(A), lambda: BandLayout(A, entry["order"]))

    @staticmethod
    def _new_ring_order(A: sp.spmatrix, x: np.ndarray, period, limit: int) -> dict:
        """The workspace entry of a film position: the ring order (the strip cut at its widest
        gap, or folded where that is narrower on A), the first matrix's width kl + ku in it,
        and the band layouts kept for it (the first matrix's already, where it is no wider
        than ``limit``)."""
        cut = BandLayout(A, ring_order(x, period, cut=True))
        best = cut
        if period is not None and period > 0:
            folded = BandLayout(A, ring_order(x, period, cut=False))
            if folded.kl + folded.ku < cut.kl + cut.ku:
                best = folded
        keep = best.kl + best.ku <= limit
        return {"x": np.array(x, copy=True), "period": period, "order": best.order,
                "width": best.kl + best.ku, "layouts": [best] if keep else []}

    def _factors(self, A: sp.spmatrix, keep: bool):
        """The factors of A (kept for later calls with ``keep``): the band LU of a narrow
        film (:meth:`band_factors`), else SuperLU's."""
        direct = self.settings.direct
        # the band LU takes A on its fixed pattern (the layout kept for it; the band of the
        # mesh's couplings is the same with the stored zeros); a fixed-pattern Newton matrix
        # stores the eliminated unknowns' columns as zeros, which SuperLU and the cavity-last
        # predictor would take for entries (more fill)
        lu = self.band_factors(A)
        band = lu is not None
        Af = None if band else _without_zeros(A)
        if not band and A.shape[0] < direct.mesh_order_min_dofs:  # a small film: SuperLU's own order
            lu = factorize(Af, pivot_threshold=direct.ordered_pivot_threshold, minimum_degree=True)
        elif not band:
            order = self.newton_order(Af)
            pattern = self._permuted_pattern(Af, order)
            lu = factorize(Af, order=order, pivot_threshold=direct.ordered_pivot_threshold, pattern=pattern)
        if keep:
            self.factorizations += 1
            self.band_factorizations += band
            self.lu = (lu, sp.csr_matrix(A, copy=True))
        return lu

    def inverse(self, A: sp.spmatrix):
        """``A^-1`` as a function of right-hand sides (an ndarray of one or several
        columns), for several solves with one matrix in turn (SuperLU only): the kept
        factors where A is the matrix they belong to, else A's own (kept)."""
        if self.iterative:
            raise ValueError(f"inverse() needs the direct solver, not {self.kind!r}")
        if A.shape[0] == 0:
            return lambda b: np.zeros_like(b, dtype=float)
        if self.lu is not None:
            A0 = self.lu[1]
            Ac = sp.csr_matrix(A)
            if A0.shape == Ac.shape and _same_pattern(Ac, A0) and np.array_equal(Ac.data, A0.data):
                return self.lu[0].solve
        return self._factors(A, True).solve

    def _permuted_pattern(self, A: sp.spmatrix, order: np.ndarray | None) -> PermutedPattern | None:
        """A's CSR pattern permuted in ``order``, from the workspace when it has it (built and
        kept there when not: at most ``_MAX_PATTERNS``, the oldest dropped); None without an
        order or for a matrix not in CSR."""
        if order is None or not sp.isspmatrix_csr(A):
            return None
        kept = self._workspace.setdefault("permuted_patterns", [])
        return _kept(kept, lambda pp: pp.matches(A, order), lambda: PermutedPattern(A, order))


def _kept(kept: list, matches, build):
    """The first item of ``kept`` that ``matches``, moved to the front; else ``build()``,
    put in front, the list cut to ``_MAX_PATTERNS`` (the least recently used dropped)."""
    for k, item in enumerate(kept):
        if matches(item):
            if k:
                kept.insert(0, kept.pop(k))  # most recent first
            return item
    item = build()
    kept.insert(0, item)
    del kept[_MAX_PATTERNS:]
    return item


#: permuted patterns a workspace keeps: the Newton steps of a JFO solve use the mesh
#: order and a few cavity-last orders
_MAX_PATTERNS = 6


def low_rank_update_solve(lu, A0: sp.spmatrix, A: sp.spmatrix, B: np.ndarray, max_rank: int,
                          tol: float = DirectSettings.lu_update_tol) -> np.ndarray | None:
    """x = A^-1 B from the factors ``lu`` of A0, when A differs from A0 in few columns.

    With J the k columns where A - A0 is nonzero, U = (A - A0)[:, J] and E_J the
    identity's columns J, A = A0 + U E_J^T and (Sherman-Morrison-Woodbury)

        A^-1 B = Y - W (I_k + W[J])^-1 Y[J],   Y = A0^-1 B,  W = A0^-1 U,

    k + 1 solves with the old factors (one for all of B's columns together) and one
    k x k dense system. Returns None when A's shape differs, k exceeds ``max_rank``,
    the k x k system is singular, or x's normwise backward error
    ``|B - A x|_inf / (|A|_inf |x|_inf + |B|_inf)`` exceeds ``tol`` (the caller then
    factorises A). k = 0 (A equal to A0) is one plain solve.
    """
    if A.shape != A0.shape:
        return None
    A = sp.csr_matrix(A)
    if _same_pattern(A, A0):  # the Newton matrices of one film: the values differ, not the pattern
        changed = np.flatnonzero(A.data != A0.data)
        cols = np.unique(A.indices[changed])
        if cols.size > max_rank:
            return None
        U = np.zeros((A.shape[0], cols.size))
        rows = np.searchsorted(A.indptr, changed, side="right") - 1
        np.add.at(U, (rows, np.searchsorted(cols, A.indices[changed])), A.data[changed] - A0.data[changed])
    else:
        dA = A - A0
        cols = np.unique(dA.indices[dA.data != 0.0])
        if cols.size > max_rank:
            return None
        U = dA[:, cols].toarray()
    Y = lu.solve(B)
    if cols.size:
        W = lu.solve(U)
        cap = np.eye(cols.size) + W[cols]
        try:
            Y = Y - W @ np.linalg.solve(cap, Y[cols])
        except np.linalg.LinAlgError:
            return None
    if not np.all(np.isfinite(Y)):
        return None
    row_sums = np.bincount(np.repeat(np.arange(A.shape[0]), np.diff(A.indptr)), weights=np.abs(A.data),
                           minlength=A.shape[0])
    scale = float(row_sums.max(initial=0.0)) * float(np.abs(Y).max(initial=0.0)) + \
        float(np.abs(B).max(initial=0.0))
    err = float(np.abs(B - A @ Y).max(initial=0.0))
    if err > tol * scale:
        logger.debug("low-rank LU update of %d columns rejected: backward error %.1e", cols.size,
                     err / max(scale, 1e-300))
        return None
    return Y


def _without_zeros(A: sp.spmatrix) -> sp.spmatrix:
    """A without its stored zeros (a copy if it has any; A itself if not)."""
    if not sp.issparse(A) or np.all(A.data != 0.0):
        return A
    A = A.copy()
    A.eliminate_zeros()
    return A


def _same_pattern(A: sp.csr_matrix, A0: sp.csr_matrix) -> bool:
    """Whether two CSR matrices store the same entries (their index arrays are equal)."""
    return A.indices.size == A0.indices.size and np.array_equal(A.indptr, A0.indptr) and \
        np.array_equal(A.indices, A0.indices)


def linear_solve(A: sp.spmatrix, b: np.ndarray, *, symmetric: bool = False,
                  order: np.ndarray | None = None) -> np.ndarray:
    """x = A^-1 b with SuperLU (in ``order``, see :func:`factorize`); ``symmetric``: try
    the symmetric-mode factorisation first and fall back to COLAMD if it fails or x is
    not finite."""
    if symmetric:
        lu = factorize(A, symmetric=True)
        if lu is not None:
            with np.errstate(all="ignore"):
                x = lu.solve(b)
            if np.all(np.isfinite(x)):
                return x
            logger.debug("symmetric-mode LU gave a non-finite solution; COLAMD instead")
    return factorize(A, order=order).solve(b)
