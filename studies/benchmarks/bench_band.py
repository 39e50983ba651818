"""The band LU of narrow films against SuperLU, on the films' own Newton matrices.

For each film (the ROSS comparison's bearing, L/D = 1, eps 0.6, its groove cutting the
strip; the test rig, eps 0.8, 3000 rpm, its supply hole leaving the strip uncut, so that
it is folded) the setup (untimed) runs one cold JFO solve and keeps its second Newton
matrix (the active-set phase's) with the ring order and band layout the solver chose.
Timed, each a block of ``INNER`` calls:

* ``band_factor``: the band LU (``ehdfem.linalg.band.BandLU`` with the kept layout: the
  scatter into band storage and LAPACK's ``dgbtrf``), and SuperLU as the solver makes it
  with the band LU switched off (``band_max_width = 0``: minimum degree below 3000
  unknowns, the mesh's nested dissection above), on that solve's matrix of the same
  Newton step (its stored zeros dropped);
* ``band_solve``: the triangular solves of those factors for 1, 17 (a low-rank update's)
  and 434 (a fresh Schur complement of the quick case's border) right-hand sides. Where
  the band LU interchanged no rows (``BandLU.interchanges``; measured none on these films)
  it solves by two triangular band solves (``dtbsv``, ``dtbtrs``); the ``dgbtrs`` variant
  solves the same factors through LAPACK's general band solve, for comparison.

Metrics: the unknowns, kl + ku, the interchanges, and the normwise backward error of the
solve. Suite member (``run_all.py --only 'band_*'``); standalone::

    python studies/benchmarks/bench_band.py [--quick]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

#: calls per timed repetition (one factorisation of a 2 000-unknown band takes about 0.5 ms)
INNER = 20
FILMS = [("ross", (120, 20)), ("ross", (120, 40)), ("rig", (48, 12)), ("rig", (96, 24)),
         ("rig", (120, 30))]
FILMS_QUICK = [("ross", (120, 20)), ("rig", (96, 24))]
RHS = (1, 17, 434)


def _film(kind):
    """(geometry, oil, solve_film keywords) of a film kind."""
    import ehdfem as ef

    if kind == "ross":
        geom = ef.BearingGeometry(diameter=0.1, width=0.1, radial_clearance=1e-4,
                                  supply=[ef.SupplyGroove(angle=np.pi, arc_width=1e-3, pressure=0.0)])
        return geom, ef.Lubricant.newtonian(viscosity=0.01), dict(eccentricity=(0.6e-4, 0.0), speed=100.0)
    from bench_scaling import ECC_RATIO, OMEGA, testrig

    geom, oil = testrig()
    return geom, oil, dict(eccentricity=(0.0, ECC_RATIO * geom.radial_clearance), speed=OMEGA)


def capture(kind, n):
    """The second Newton matrix of a cold JFO solve (the first is the linear start's) with
    the ring order and band layout the solver chose, and the same step's matrix with the
    band LU switched off and the keywords of the SuperLU factorisation the solver made of it."""
    import ehdfem as ef
    from ehdfem.linalg import band, solvers
    from ehdfem.linalg.settings import DirectSettings, SolverSettings

    geom, oil, kw = _film(kind)
    mesh = ef.film_mesh(geom, *n)
    caps, slu_caps = [], []
    orig, orig_factorize = band.BandLU.__init__, solvers.factorize

    def spy(self, A, order=None, **k):
        orig(self, A, order, **k)
        caps.append((A.copy(), k.get("layout")))

    def spy_factorize(A, **k):
        slu_caps.append((A.copy(), k))
        return orig_factorize(A, **k)

    band.BandLU.__init__ = spy
    solvers.factorize = spy_factorize
    # the low-rank updates off: every Newton step of either solve is factorised
    every = DirectSettings(lu_update_max_rank=0)
    try:
        ef.solve_film(mesh, geom, oil, nested=False, solver_settings=SolverSettings(direct=every), **kw)
        ef.solve_film(mesh, geom, oil, nested=False, solver_settings=SolverSettings(
            direct=DirectSettings(band_max_width=0, lu_update_max_rank=0)), **kw)
    finally:
        band.BandLU.__init__ = orig
        solvers.factorize = orig_factorize
    # the second Newton step's matrices (the band LU's first is the linear start's K_ff, and
    # SuperLU's symmetric one too)
    A, layout = caps[2]
    A_slu, slu_kw = [c for c in slu_caps if not c[1].get("symmetric")][1]
    rng = np.random.default_rng(0)
    return {"A": A, "layout": layout, "A_slu": A_slu, "slu_kw": slu_kw,
            "b": {k: rng.standard_normal(A.shape[0]) if k == 1 else rng.standard_normal((A.shape[0], k))
                  for k in RHS}}


def _metrics(st, lu, x, b, A):
    err = np.abs(A @ x - b).max() / (abs(A).sum(axis=1).max() * np.abs(x).max() + np.abs(b).max())
    return {"dofs": int(A.shape[0]), "kl_ku": int(st["layout"].kl + st["layout"].ku),
            "interchanges": int(getattr(lu, "interchanges", -1)), "backward_error": float(err)}


def _factor(st, variant):
    from ehdfem.linalg.band import BandLU
    from ehdfem.linalg.solvers import factorize

    for _ in range(INNER):
        if variant == "band":
            lu = BandLU(st["A"], layout=st["layout"])
        else:
            lu = factorize(st["A_slu"], **st["slu_kw"])
    b = st["b"][1]
    return _metrics(st, lu, lu.solve(b), b, st["A"] if variant == "band" else st["A_slu"])


def _solver(st, variant):
    """The factors and their solve function of a variant (built once per state)."""
    from scipy.linalg import lapack

    from ehdfem.linalg.band import BandLU

    key = f"solve_{variant}"
    if key not in st:
        from ehdfem.linalg.solvers import factorize

        A = st["A"]
        if variant == "superlu":
            lu = factorize(st["A_slu"], **st["slu_kw"])
            st[key] = (lu, lu.solve)
        elif variant == "band":
            lu = BandLU(A, layout=st["layout"])
            st[key] = (lu, lu.solve)
        else:  # the same band factors through dgbtrs
            layout = st["layout"]
            ab = layout.band_storage(A)
            lub, piv, info = lapack.dgbtrf(ab, layout.kl, layout.ku, overwrite_ab=1)
            assert info == 0

            def solve(b):
                y, _ = lapack.dgbtrs(lub, layout.kl, layout.ku, b[layout.order], piv)
                x = np.empty_like(y)
                x[layout.order] = y
                return x

            st[key] = (BandLU(A, layout=layout), solve)
    return st[key]


def _solve(st, variant, k):
    lu, solve = _solver(st, variant)
    b = st["b"][k]
    inner = max(1, INNER // max(1, k // 17))
    for _ in range(inner):
        x = solve(b)
    m = _metrics(st, lu, x, b, st["A_slu"] if variant == "superlu" else st["A"])
    m["calls"] = inner
    return m


def benchmarks(quick: bool):
    from harness import Benchmark

    out = []
    cache = {}

    def state(kind, n):
        if (kind, n) not in cache:
            cache.clear()  # one film's matrices at a time
            cache[(kind, n)] = capture(kind, n)
        return cache[(kind, n)]

    for kind, n in FILMS_QUICK if quick else FILMS:
        case = f"{kind} {n[0]}x{n[1]}"
        for variant in ("band", "superlu"):
            out.append(Benchmark(
                "band_factor", f"{case} {variant}", (lambda st, v=variant: _factor(st, v)),
                setup=(lambda kind=kind, n=n: state(kind, n)), repeats=5,
                show=("dofs", "kl_ku", "interchanges", "backward_error"),
                note=f"{INNER} factorisations of the second Newton matrix of a cold JFO solve"))
        for k in RHS:
            for variant in ("band", "dgbtrs", "superlu"):
                out.append(Benchmark(
                    "band_solve", f"{case} {k} rhs {variant}", (lambda st, v=variant, k=k: _solve(st, v, k)),
                    setup=(lambda kind=kind, n=n: state(kind, n)), repeats=5,
                    show=("calls", "kl_ku", "interchanges", "backward_error"),
                    note="triangular solves of the factors (the calls column: per repetition)"))
    return out


def finalize(results):
    """Per film: band / SuperLU factorisation time, and per right-hand-side count the band
    solve's time over SuperLU's and over dgbtrs's."""
    from harness import Result

    cpu = {(r.name, r.case): r.cpu_median for r in results if r.status == "ok" and r.cpu}
    rows = []
    for kind, n in FILMS:
        case = f"{kind} {n[0]}x{n[1]}"
        band, slu = cpu.get(("band_factor", f"{case} band")), cpu.get(("band_factor", f"{case} superlu"))
        if band is None or slu is None:
            continue
        m = {"factor_band_over_superlu": band / slu}
        for k in RHS:
            b, d, s = (cpu.get(("band_solve", f"{case} {k} rhs {v}")) for v in ("band", "dgbtrs", "superlu"))
            if None not in (b, d, s):
                m[f"solve{k}_band_over_superlu"] = b / s
                m[f"solve{k}_band_over_dgbtrs"] = b / d
        rows.append(Result.derived("band_summary", case, m))
    return rows


def main(argv=None):
    from harness import standalone_main

    return standalone_main(benchmarks, finalize, argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    main()
