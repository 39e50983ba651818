"""Multi-column solves shared out to threads (ehdfem.linalg.threads).

SuperLU rounds a column by where it sits in the block it is solved with, so the threaded
solve is compared bit for bit with its parts solved one after another, and to round-off
with the whole block in one call.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from threadpoolctl import threadpool_limits

import ehdfem as ef
from ehdfem.linalg.threads import MIN_COLUMNS_PER_THREAD, solve_columns, solve_threads
from ehdfem.structure.compliance import compliance_matrix
from ehdfem.structure.housing import ElasticMaterial, Support, load_housing

MESHES = Path(__file__).resolve().parents[1] / "meshes"


def laplacian(nx, ny):
    a = sp.diags([-1.0, 2.001, -1.0], [-1, 0, 1], shape=(nx, nx))
    b = sp.diags([-1.0, 2.001, -1.0], [-1, 0, 1], shape=(ny, ny))
    return (sp.kron(a, sp.eye(ny)) + sp.kron(sp.eye(nx), b)).tocsc()


def test_threaded_columns_are_the_parts_solved_in_turn():
    lu = splu(laplacian(40, 12))
    X = np.random.default_rng(1).standard_normal((480, 5 * MIN_COLUMNS_PER_THREAD + 3))
    calls = []

    def solve(b):
        calls.append(b.shape[1])
        return lu.solve(b)

    out = solve_columns(solve, X, n_threads=3)
    assert sorted(calls) == [27, 28, 28]  # three contiguous parts of the 83 columns
    # each part as its own call, in turn: the same arithmetic, bit for bit
    in_turn = np.hstack([lu.solve(np.ascontiguousarray(X[:, a:b]))
                         for a, b in ((0, 28), (28, 55), (55, 83))])
    np.testing.assert_array_equal(out, in_turn)
    # SuperLU groups a block's columns by position: the whole block in one call rounds
    # differently (measured 2e-16 relative)
    plain = lu.solve(X)
    np.testing.assert_allclose(out, plain, rtol=0, atol=1e-13 * np.abs(plain).max())
    # a Fortran-ordered X (the border's block) is handed out as views, in the same parts:
    # the same numbers, and the result Fortran-ordered like the parts
    views = []

    def solve_f(b):
        views.append(np.shares_memory(b, XF))
        return lu.solve(b)

    XF = np.asfortranarray(X)
    outF = solve_columns(solve_f, XF, n_threads=3)
    assert views == [True, True, True] and outF.flags.f_contiguous
    np.testing.assert_array_equal(outF, out)


def test_too_few_columns_for_a_thread_each_are_one_call():
    lu = splu(laplacian(10, 4))
    X = np.ones((40, 2 * MIN_COLUMNS_PER_THREAD - 1))
    calls = []

    def solve(b):
        calls.append(b.shape)
        return lu.solve(b)

    out = solve_columns(solve, X, n_threads=2)
    assert calls == [X.shape]
    np.testing.assert_array_equal(out, lu.solve(X))


def test_the_budget_is_the_blas_pool_or_the_given_number():
    with threadpool_limits(limits=1, user_api="blas"):
        assert solve_threads() == 1
    assert solve_threads(3) == 3
    with pytest.raises(ValueError, match="n_threads must be an integer >= 1, got 0"):
        solve_threads(0)


def test_a_thread_budget_sizes_the_solves_not_the_blas_pool():
    """thread_budget(n) sets what solve_threads() gives inside the block (the BLAS pool
    unchanged) and restores the one before it; a bad budget names itself."""
    from threadpoolctl import threadpool_info

    from ehdfem.linalg.threads import thread_budget

    def blas():
        return max((int(d["num_threads"]) for d in threadpool_info() if d["user_api"] == "blas"), default=1)

    with threadpool_limits(limits=1, user_api="blas"):
        with thread_budget(3):
            assert solve_threads() == 3 and blas() == 1
            with thread_budget(2):
                assert solve_threads() == 2
            assert solve_threads() == 3
            with thread_budget(None):  # leaves it
                assert solve_threads() == 3
        assert solve_threads() == 1
    for bad in (0, 1.5, "two"):
        with pytest.raises(ValueError, match="n_threads must be an integer >= 1"), thread_budget(bad):
            pass


def test_compliance_built_on_two_threads_is_the_one_built_on_one():
    ring = load_housing(MESHES / "ring_coarse.msh", ElasticMaterial(210e9, 0.3),
                        supports=(Support("end_neg", "z"), Support("end_pos", "z")))
    film = ef.film_mesh(ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3,
                                           radial_clearance=24e-6), 48, 8)
    # a small block size: several blocks for each thread
    one = compliance_matrix(ring, film, use_cache=False, block_size=32, n_threads=1)
    two = compliance_matrix(ring, film, use_cache=False, block_size=32, n_threads=2)
    assert one.info.n_solves > 4 * 32
    # the threads' blocks are balanced (another block size), and SuperLU's supernodal
    # products round differently for another number of columns: equal to round-off
    # (measured 4e-15 relative), not bit for bit
    scale = np.abs(one.matrix).max()
    np.testing.assert_allclose(two.matrix, one.matrix, rtol=0, atol=1e-13 * scale)
