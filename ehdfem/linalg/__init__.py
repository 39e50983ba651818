"""Sparse linear algebra of the film and the structures.

==================  ============================================================
module              responsibility
==================  ============================================================
``settings``        the solvers' tuning: frozen settings grouped by concern
``ordering``        nested-dissection and cavity-last elimination orders, ordered LU
``band``            ring orders of narrow films and their band LU (LAPACK)
``sparse``          graph rings, row gathers and principal blocks of CSR matrices
``amg``             Ruge-Stuben hierarchy, rupture-strip preconditioner, BiCGStab
``solvers``         the Newton steps' linear solver (SuperLU or AMG), LU updates
``memory``          a solve's memory estimated before it starts, and the refusal
``threads``         multi-column sparse solves shared out to threads
==================  ============================================================
"""

from .memory import InsufficientMemoryError, MemoryEstimate, available_memory, estimate_memory
from .ordering import OrderedLU, nested_dissection
from .settings import (
    AMGSettings,
    DirectSettings,
    KrylovSettings,
    MemorySettings,
    NestedSettings,
    NewtonSettings,
    SolverSettings,
)
from .solvers import LINEAR_SOLVERS, KrylovHistory, LinearSolver, low_rank_update_solve

__all__ = [
    "LINEAR_SOLVERS",
    "AMGSettings",
    "DirectSettings",
    "KrylovHistory",
    "InsufficientMemoryError",
    "KrylovSettings",
    "LinearSolver",
    "MemoryEstimate",
    "MemorySettings",
    "NestedSettings",
    "NewtonSettings",
    "OrderedLU",
    "SolverSettings",
    "available_memory",
    "estimate_memory",
    "low_rank_update_solve",
    "nested_dissection",
]
