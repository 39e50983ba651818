"""Multi-column sparse solves shared out to threads.

SuperLU's triangular solves release the GIL, so the columns of one right-hand side
block can be solved by several Python threads at once, each on a one-thread BLAS:
measured 1.98 times faster on two idle cores for two 128-column solves of a
6.4e4-dof factor. Threaded BLAS inside SuperLU gains little there (its supernodes
are small: 1.09 times on the same solves), and beside other work its threads wait
for each other.

The thread budget (:func:`solve_threads`) is the one :func:`thread_budget` sets
(``ehdfem run --threads N`` and :func:`ehdfem.cases.runners.run_case`), else the size of
the BLAS thread pool in effect. The budget does not raise the BLAS pool itself: the
load cycles' products and small dense factorisations run faster on a one-thread BLAS
(the README's main job, 2 cores: 85 s with the budget's two solve threads on a one-thread
BLAS, 123 s on a two-thread one), while the dense decompositions that are large enough
(the compliance's range factorisation and eigenpairs) ask for the budget's BLAS threads
themselves.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

from .._validation import count

__all__ = ["solve_columns", "solve_threads", "thread_budget"]

#: fewer columns per thread than this are solved in one call: a thread's start and
#: the BLAS limit's switch (about a millisecond) would cost more than they save
MIN_COLUMNS_PER_THREAD = 16


#: the budget thread_budget() sets (None: the BLAS pool's size)
_BUDGET: list[int | None] = [None]


@contextlib.contextmanager
def thread_budget(n_threads: int | None) -> Iterator[None]:
    """Within the block, :func:`solve_threads` gives ``n_threads`` (None: leave the budget
    as it is). The BLAS pool is not changed."""
    if n_threads is None:
        yield
        return
    k = count("n_threads", n_threads)
    old = _BUDGET[0]
    _BUDGET[0] = k
    try:
        yield
    finally:
        _BUDGET[0] = old


def solve_threads(n_threads: int | None = None) -> int:
    """The threads for multi-column solves and large dense decompositions: ``n_threads``,
    or (None) the budget of :func:`thread_budget` if one is set, else the size of the BLAS
    thread pool in effect (threadpoolctl), at least 1."""
    if n_threads is not None:
        return count("n_threads", n_threads)
    if _BUDGET[0] is not None:
        return _BUDGET[0]
    pools = [int(p.get("num_threads") or 1) for p in threadpool_info() if p.get("user_api") == "blas"]
    return max(pools, default=1)


def solve_columns(solve: Callable[[np.ndarray], np.ndarray], X: np.ndarray,
                  n_threads: int | None = None) -> np.ndarray:
    """``solve(X)`` for an (n, k) X, its columns split into ``n_threads`` contiguous
    parts solved by as many threads (None: :func:`solve_threads`).

    ``solve`` must be safe to call from several threads at once (a SuperLU ``solve``
    is: it reads its factors only) and must not change the BLAS limits itself. The
    threads run inside a one-thread BLAS limit, entered once around them (threadpoolctl's
    limits are process-wide: one entered and left by each thread would undo another's).
    One thread, or too few columns to share, is one plain call. The threads' parts are
    Fortran-ordered column blocks (views of a Fortran-ordered X, which SuperLU reads
    without reordering), and so is the result they are written into.
    """
    X = np.asarray(X)
    k = X.shape[1] if X.ndim == 2 else 1
    n = min(solve_threads(n_threads), k // MIN_COLUMNS_PER_THREAD)
    if n <= 1:
        return solve(X)
    bounds = np.linspace(0, k, n + 1).round().astype(int)
    spans = list(zip(bounds[:-1], bounds[1:], strict=True))
    # column blocks in Fortran order, as SuperLU reads them: of a Fortran-ordered X a view
    parts = [np.asfortranarray(X[:, a:b]) for a, b in spans]
    with threadpool_limits(limits=1, user_api="blas"), ThreadPoolExecutor(max_workers=n) as pool:
        out = list(pool.map(solve, parts))
    Y = np.empty((out[0].shape[0], k), order="F")
    for (a, b), part in zip(spans, out, strict=True):
        Y[:, a:b] = part
    return Y
