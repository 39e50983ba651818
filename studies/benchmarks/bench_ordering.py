"""The elimination order of the film's sparse direct solves: COLAMD against the mesh's
nested dissection.

For the test-rig film (bench_scaling's bearing, eps 0.8, 3000 rpm) at each mesh the
setup (untimed) runs one direct JFO solve and keeps the last Newton matrix J and the
Poiseuille block K_ff of the linear start. Timed, each one factorisation:

* ``factor_J``: J with SuperLU's COLAMD and partial pivoting (the order before
  ``ehdfem.linalg.ordering``), and J in the mesh order (``ehdfem.linalg.solvers.factorize(J, order=...)``);
* ``factor_K``: K_ff with the minimum-degree order of K + K^T in symmetric mode (what
  the package uses), and in the mesh order, both with diagonal pivots (the reason
  the package keeps minimum degree for K_ff);
* ``nd_build``: ``ordering.nested_dissection`` of the mesh (once per mesh, cached on it).

Metrics: nonzeros of L + U and the relative residual of one solve. ``finalize`` adds
the speed-ups and fill ratios per mesh. Suite member (``run_all.py --only 'factor_*'
nd_build``); standalone::

    python studies/benchmarks/bench_ordering.py [--quick]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

SIZES = [(120, 30), (240, 60), (480, 110), (960, 220)]
SIZES_QUICK = [(120, 30), (240, 60)]


def capture(n):
    """(J, K_ff, free-dof order, mesh) of a direct JFO solve on the test rig at n."""
    from bench_scaling import ECC_RATIO, OMEGA, testrig

    import ehdfem as ef
    from ehdfem.linalg import solvers

    geom, oil = testrig()
    mesh = ef.film_mesh(geom, *n)
    caps = []
    orig = solvers.factorize

    def spy(A, **kw):
        caps.append((A.copy(), kw))
        return orig(A, **kw)

    solvers.factorize = spy
    try:
        ef.solve_film(mesh, geom, oil, eccentricity=(0.0, ECC_RATIO * geom.radial_clearance), speed=OMEGA,
                      nested=False)
    finally:
        solvers.factorize = orig
    nfree = caps[-1][0].shape[0]
    J, kw = caps[-1]
    K = next(A for A, k in caps if k.get("symmetric") and A.shape[0] == nfree)
    return J, K, kw["order"], mesh


def _factor(A, order, symmetric):
    import scipy.sparse.linalg as spla

    from ehdfem.linalg import solvers
    from ehdfem.linalg.ordering import OrderedLU

    if order is None:
        lu = solvers.factorize(A, symmetric=True) if symmetric else spla.splu(A.tocsc())
        nnz = int(lu.L.nnz + lu.U.nnz)
    elif symmetric:  # what the package does not do: K_ff in the mesh order, diagonal pivots
        lu = OrderedLU(A, order, diag_pivot_thresh=0.0, drop_zeros=True)
        nnz = lu.nnz
    else:
        lu = solvers.factorize(A, order=order)
        nnz = lu.nnz
    b = np.random.default_rng(0).standard_normal(A.shape[0])
    res = float(np.linalg.norm(A @ lu.solve(b) - b) / np.linalg.norm(b))
    return {"lu_nnz": nnz, "residual": res, "dofs": int(A.shape[0])}


def benchmarks(quick: bool):
    from harness import Benchmark

    from ehdfem.linalg.ordering import nested_dissection

    out = []
    cache = {}

    def state(n):
        if n not in cache:
            cache.clear()  # one mesh's matrices at a time
            cache[n] = capture(n)
        return cache[n]

    for n in SIZES_QUICK if quick else SIZES:
        case = f"testrig {n[0]}x{n[1]}"
        reps = 3 if n[0] * n[1] > 50_000 else 5
        groups = (
            ("factor_J", 0, False, ("colamd", "nd"),
             "SuperLU of the last Newton matrix: COLAMD + partial pivoting, or the mesh's "
             "nested dissection + diagonal-preferring pivots (threshold 0.1)"),
            ("factor_K", 1, True, ("mmd", "nd"),
             "SuperLU of K_ff (s.p.d.), zeros dropped, diagonal pivots: MMD on K + K^T, "
             "or the mesh's nested dissection"))
        for name, k, symmetric, variants, note in groups:
            for variant, use_order in zip(variants, (False, True), strict=True):
                out.append(Benchmark(
                    name, f"{case} {variant}",
                    (lambda st, k=k, u=use_order, sym=symmetric: _factor(st[k], st[2] if u else None, sym)),
                    setup=(lambda n=n: state(n)), repeats=reps, show=("dofs", "lu_nnz", "residual"),
                    note=note))

        def nd_run(st):
            mesh = st[3]
            order = nested_dissection(mesh.ops._pattern, np.column_stack([mesh.x, mesh.z]))
            return {"dofs": int(order.size)}

        out.append(Benchmark("nd_build", case, nd_run, setup=(lambda n=n: state(n)), repeats=reps,
                             show=("dofs",), note="nested_dissection of the mesh's P1 pattern"))
    return out


def finalize(results):
    """Speed-up and fill ratio of the mesh order over SuperLU's own, per mesh."""
    from harness import Result

    by = {(r.name, r.case): r for r in results if r.status == "ok"}
    derived = []
    for (name, case), r in by.items():
        ref_variant = {"factor_J": "colamd", "factor_K": "mmd"}.get(name)
        if ref_variant is None or not case.endswith(" nd"):
            continue
        mesh_case = case[:-3]
        ref = by.get((name, f"{mesh_case} {ref_variant}"))
        if ref is None:
            continue
        m = {"dofs": r.metrics["dofs"],
             "speedup_cpu": ref.cpu_median / r.cpu_median,
             "speedup_wall": ref.wall_median / r.wall_median,
             "fill_ratio": r.metrics["lu_nnz"] / ref.metrics["lu_nnz"]}
        build = by.get(("nd_build", mesh_case))
        if build is not None:
            m["nd_build_over_factor"] = build.cpu_median / r.cpu_median
        note = f"{ref_variant} / nd: CPU and wall medians; nd fill / {ref_variant} fill"
        derived.append(Result.derived(f"{name}_summary", mesh_case, m, note=note))
    return derived


def main(argv=None):
    from harness import standalone_main

    return standalone_main(benchmarks, finalize, argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    main()
