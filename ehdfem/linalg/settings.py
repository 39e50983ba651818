"""Tuning of the film's solvers: frozen settings grouped by concern, with their defaults.

Every solve takes a :class:`SolverSettings` (None: the defaults below); nothing reads
module-level tuning state. Change one value with a group built from its defaults,
``SolverSettings(newton=NewtonSettings(local_max_rounds=0))``, or with
:func:`dataclasses.replace`. The measurements behind the defaults are in
docs/linear_solvers.md and docs/performance.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class KrylovSettings:
    """The inexact Newton steps' Krylov solves (AMG-preconditioned BiCGStab).

    Attributes
    ----------
    maxiter : int
        200. Krylov iterations allowed per right-hand side.
    ew_gamma : float
        0.9. Eisenstat-Walker choice 2: ``eta = gamma (|F_k| / |F_k-1|)^2``.
    eta_max : float
        1e-2. The largest forcing term: looser steps stall the outer Newton.
    """

    maxiter: int = 200
    ew_gamma: float = 0.9
    eta_max: float = 1e-2


@dataclass(frozen=True)
class AMGSettings:
    """When AMG is taken, how its hierarchy is reused, and its rupture-strip preconditioner.

    Attributes
    ----------
    min_dofs : int
        200 000. "auto" takes AMG from this many free dofs up (film alone): the measured crossover.
    min_dofs_coupled : int
        500 000. ... with global unknowns, whose Schur complement costs m + 1 Krylov solves per step.
    reuse_fraction : float
        0.0. A hierarchy is reused as it is while at most this fraction of the nodes switched
        between p and s (negative: never reused nor refreshed); 0 since a reused hierarchy
        after any switch failed.
    reuse_slack : float
        2.0. A reused hierarchy may take this times the iterations of the fresh solve ...
    rebuild_iterations : float
        3.0. ... and at most this many more (a build's cost in BiCGStab iterations) before it is rebuilt.
    reuse_change : float
        1e-2. ... while the matrix differs from the hierarchy's by at most this fraction of its max entry.
    refresh_fraction : float
        8e-4. Up to this fraction of switched nodes the fine level takes the new matrix and
        a new strip instead of a rebuild (beyond it, refreshed solves failed).
    weak_diag : float
        0.05. A row is weak (rupture-boundary cavity row) when its diagonal is below this
        fraction of its absolute row sum.
    weak_rings : int
        8. The weak rows are widened by up to this many rings into the exactly solved strip.
    weak_max_fraction : float
        0.1. The strip stops growing before it exceeds this fraction of the dofs.
    presmoother_sweep, postsmoother_sweep : str
        "forward", "backward". One Gauss-Seidel sweep each side of the coarse correction:
        0.7 of the time per iteration of pyamg's symmetric sweeps.
    """

    min_dofs: int = 200_000
    min_dofs_coupled: int = 500_000
    reuse_fraction: float = 0.0
    reuse_slack: float = 2.0
    rebuild_iterations: float = 3.0
    reuse_change: float = 1e-2
    refresh_fraction: float = 8e-4
    weak_diag: float = 0.05
    weak_rings: int = 8
    weak_max_fraction: float = 0.1
    presmoother_sweep: str = "forward"
    postsmoother_sweep: str = "backward"

    @property
    def presmoother(self) -> tuple:
        """pyamg's ``presmoother`` argument."""
        return ("gauss_seidel", {"sweep": self.presmoother_sweep})

    @property
    def postsmoother(self) -> tuple:
        """pyamg's ``postsmoother`` argument."""
        return ("gauss_seidel", {"sweep": self.postsmoother_sweep})


@dataclass(frozen=True)
class DirectSettings:
    """The sparse LU of the Newton matrices: its order, pivots and low-rank updates.

    Attributes
    ----------
    ordered_pivot_threshold : float
        0.1. Diagonal pivot threshold in the mesh order (0.1 and 0.01 gave the same fill).
    band_max_width : int
        128. A Newton matrix whose bandwidth kl + ku in the film's ring order
        (:func:`~ehdfem.linalg.band.ring_order`, the strip cut at a supply line or folded) is
        at most this is factorised by LAPACK's band LU instead of SuperLU: on the films'
        Newton matrices 0.14 to 0.75 times SuperLU's factorisation time up to kl + ku = 119,
        2.3 to 2.6 times at 190, and whole solves 0.64 to 0.93 times the time up to 180 x 60
        (docs/dev/small_films.md). 0: never.
    mesh_order_min_dofs : int
        3000. Newton matrices with fewer unknowns, too wide for the band LU, are factorised
        in SuperLU's minimum-degree order of A^T + A (symmetric mode, the same pivot
        threshold) instead of the mesh's nested dissection: below it that order has 12 to
        28 % less fill, factorises as fast (0.92 to 1.07 times the time) and spares the mesh
        order's construction.
    cavity_last : bool
        True. Eliminate the cavitated unknowns last, in the flow order, when predicted to
        have less fill (False: the mesh order always).
    cavity_last_pairs : float
        8.0. ... predicted while the coupled rupture-reformation pairs are at most this
        times sqrt(n) (it pays below about 13).
    lu_update_max_rank : int
        16. A matrix differing from the last factorised one in at most this many columns
        is solved by that LU and a Woodbury correction (0: never).
    lu_update_tol : float
        1e-13. ... accepted when the normwise backward error is below this (SuperLU's own: 1e-16).
    schur_reuse_max_iter : int
        100. The border's m x m Schur complement (a coupled film's global unknowns: journal
        position, shaft, housing modes) is factorised once and kept with the film mesh; a
        later Newton step solves its own Schur system by GMRES right-preconditioned with the
        kept factors, one sparse solve and two products with the n x m border per
        iteration, in at most this many iterations, without restart (else the Schur
        complement is formed and factorised afresh; earlier where GMRES stalls,
        ``ehdfem.film.newton.SCHUR_STALL_*``). 0: always afresh. Measured on the
        edge-resolved running-in rig's load cycle (96 x 48, m = 1248): a fresh Schur
        complement costs about 0.1 m iterations; with 200 allowed the longest solve took
        45.
    schur_refresh : float
        0.3. ... the kept factors are replaced by a fresh S at the next Newton step once
        the GMRES iterations on them add up to more than this times m: they age as the
        load cycle moves on, and the iterations per solve grow (measured on the
        edge-resolved rig, two load cycles of 24 steps: 15.8 iterations per solve and
        1.50 s per step without the refresh, 10.3 and 1.33 s with 0.3). 0: no refresh
        by age.
    schur_reuse_rtol : float
        1e-12. ... accepted when the Schur system's true residual is below this times its
        right-hand side (the fresh factorisation's round-off is about 1e-13 there), or
        below the Newton step's own forcing term where that is looser (next two).
    schur_reuse_forcing, schur_reuse_rtol_max : float
        1e-2, 1e-2. The forcing term of a Newton step on the kept factors: the reused
        Schur solve is accepted at ``min(schur_reuse_rtol_max, schur_reuse_forcing * r)``
        times its right-hand side (at least ``schur_reuse_rtol``), r the scaled residual
        (max norm) of the iterate it starts from. An inexact Newton step whose linear
        residual is eta times its right-hand side lands at C r^2 + O(eta r); with eta =
        1e-2 r the second term stays a hundredth of the first and the steps converge
        quadratically. Measured on the README's main job (8 running-in steps) against
        ``min(1e-6, 1e-3 r)``: 25 % fewer products with S (6 261 against 8 391), 30 fresh
        complements against 36, 2.7 % more Newton steps (726 against 707), the same wall
        time (ratio 1.02, 0.93 to 1.04), the headline numbers within 2e-6 relative; on a
        later step refined by two (256 x 96, 48 steps) 15 % fewer products, 5 fresh
        complements against 6 and 0.92 of the wall time (0.83 to 1.02, 4 pairs). Looser
        (1e-1 r) the steps lose their quadratic convergence (1 193 Newton steps on the
        main job). 0 (either): 1e-12 always.
    """

    ordered_pivot_threshold: float = 0.1
    mesh_order_min_dofs: int = 3000
    band_max_width: int = 128
    cavity_last: bool = True
    cavity_last_pairs: float = 8.0
    lu_update_max_rank: int = 16
    lu_update_tol: float = 1e-13
    schur_reuse_max_iter: int = 100
    schur_refresh: float = 0.3
    schur_reuse_rtol: float = 1e-12
    schur_reuse_forcing: float = 1e-2
    schur_reuse_rtol_max: float = 1e-2

    def __post_init__(self):
        w = self.band_max_width
        if isinstance(w, bool) or not isinstance(w, int) or w < 0:
            raise ValueError(f"DirectSettings.band_max_width must be an integer >= 0, got {w!r}")
        k = self.schur_reuse_max_iter
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise ValueError(f"DirectSettings.schur_reuse_max_iter must be an integer >= 0, got {k!r}")
        f = self.schur_refresh
        if isinstance(f, bool) or not isinstance(f, int | float) or not 0.0 <= f < float("inf"):
            raise ValueError(f"DirectSettings.schur_refresh must be a finite number >= 0, got {f!r}")
        for name in ("schur_reuse_rtol", "schur_reuse_forcing", "schur_reuse_rtol_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 <= v < 1.0:
                raise ValueError(f"DirectSettings.{name} must be a number in [0, 1), got {v!r}")

    def schur_tolerance(self, residual: float) -> float:
        """The relative residual at which a Newton step from an iterate of scaled residual
        ``residual`` accepts its Schur system solved on the kept factors."""
        eta = min(self.schur_reuse_rtol_max, self.schur_reuse_forcing * float(residual))
        return max(self.schur_reuse_rtol, eta)


@dataclass(frozen=True)
class NewtonSettings:
    """The active-set steps of the JFO Newton and its local rounds (film without global
    unknowns).

    Attributes
    ----------
    local_rings : int
        4. The nodes whose active set changed are widened by this many rings into the band solved.
    local_max_rounds : int
        10. Band solves after each active-set step, at most (0: no local rounds).
    local_max_fraction : float
        0.1. ... only while the band has at most this fraction of the free dofs.
    local_rounds_amg : bool
        True. The rounds also between AMG Newton steps (fewer fine steps, less time above 4e5 dofs).
    local_min_dofs : int
        8000. The rounds only on films with at least this many free dofs: below, the Newton
        steps they save cost less than the rounds (measured crossover between 4.9e3 and 9.4e3).
    compact : bool
        True. The active-set steps of a film without global unknowns whose Newton matrices
        fit the band LU (``DirectSettings.band_max_width``) are solved as plain primal-dual
        active-set steps: the kept unknowns of each new active set solved outright, by a band
        factorisation, or by a low-rank update of the last one where the set moved by so few
        nodes that the update's solves cost less than a factorisation; no line-search
        bookkeeping (docs/linear_solvers.md, "Compact active-set steps"). Where the band does
        not take the matrix, the active set cycles, or a step raises the residual beyond
        ``active_set_growth``, the general steps go on from the last iterate. False: the
        general steps only.
    active_set_growth : float
        1e3. A full active-set step is taken while its residual stays below this times the
        solve's first one (at least 1): moving the cavitation boundary may raise the
        residual for a step (measured up to 40-fold on the rig's piezoviscous films, which
        then converge).
    active_set_growth_nonlinear : float
        1.0. Where a film nonlinear in p (a pressure-dependent viscosity or density) does
        not converge, it is solved once more from the same start with full steps taken only
        below this times the last residual: measured on the rig's load cycle with Roelands,
        one full step from a residual of 0.2 went to 171 (film pressures of 20 GPa), from
        where the line search crept for 60 steps; with the monotone steps it converged in 7.
    active_set_growth_step : float
        10. The same bound as ``active_set_growth`` for a time step's solve (a film with a
        storage term, which starts from the step before or its extrapolation, close to the
        solution). Measured on the rig's running-in load cycle (elastic rod and shaft,
        Roelands, 48 x 12 film, 24 steps): at 1e3 the peak-load steps' full steps reached
        residuals of 29, the line search crept from there and the monotone retry followed
        (213 film assemblies in one step, 475 in the cycle); at 10 no step needed the retry
        (236 assemblies in the cycle), at 1 (monotone from the start) 248.
    """

    local_rings: int = 4
    local_max_rounds: int = 10
    local_max_fraction: float = 0.1
    local_rounds_amg: bool = True
    local_min_dofs: int = 8000
    compact: bool = True
    active_set_growth: float = 1e3
    active_set_growth_nonlinear: float = 1.0
    active_set_growth_step: float = 10.0

    def __post_init__(self):
        if not isinstance(self.compact, bool):
            raise TypeError(f"compact must be a bool, got {self.compact!r}")


@dataclass(frozen=True)
class NestedSettings:
    """The nested start (grid sequencing) of a cold steady film solve.

    Attributes
    ----------
    min_dofs : int
        2000. A mesh from this many dofs up gets a coarser level (the coarsest has 500 to 2000).
    auto_dofs : int
        2000. ``nested=None`` takes the nested start from this many dofs up: wherever there is a
        coarser level (0.74 to 0.92 times the cold start's time from 2.4e3 dofs, the mesh built
        in every call; docs/dev/small_films.md).
    coarse_tol : float
        1e-6. The coarse levels' Newton tolerance (at most), far below their interpolation error.
    """

    min_dofs: int = 2000
    auto_dofs: int = 2000
    coarse_tol: float = 1e-6


@dataclass(frozen=True)
class MemorySettings:
    """The check of a solve's memory before it starts (:func:`ehdfem.linalg.memory.check_memory`).

    Attributes
    ----------
    check : bool
        True. Estimate the memory of a film solve, a housing compliance or a case before
        its set-up and refuse it (:class:`ehdfem.linalg.memory.InsufficientMemoryError`)
        when the estimate exceeds ``fraction`` of the available memory; False: never refuse.
    fraction : float
        0.8. The fraction of the available memory a solve may take (the rest for the
        page cache, the other processes and the estimate's error, measured up to 1.3 times
        the peak).
    """

    check: bool = True
    fraction: float = 0.8

    def __post_init__(self):
        if not isinstance(self.check, bool):
            raise TypeError(f"check must be a bool, got {self.check!r}")
        f = self.fraction
        if isinstance(f, bool) or not isinstance(f, int | float) or not (0.0 < f <= 1.0):
            raise ValueError(f"fraction must lie in (0, 1], got {f!r}")


@dataclass(frozen=True)
class SolverSettings:
    """All tuning of the film's solvers, one frozen group per concern.

    Attributes
    ----------
    krylov : KrylovSettings
    amg : AMGSettings
    direct : DirectSettings
    newton : NewtonSettings
    nested : NestedSettings
    memory : MemorySettings
    """

    krylov: KrylovSettings = field(default_factory=KrylovSettings)
    amg: AMGSettings = field(default_factory=AMGSettings)
    direct: DirectSettings = field(default_factory=DirectSettings)
    newton: NewtonSettings = field(default_factory=NewtonSettings)
    nested: NestedSettings = field(default_factory=NestedSettings)
    memory: MemorySettings = field(default_factory=MemorySettings)
