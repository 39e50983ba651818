"""Benchmark of the steady film solve: time against mesh size, Newton iterations, linear solvers.

Two bearings:

* ``testrig``: the test-rig bearing (D 47.8 mm, B 17.2 mm, c 24 um, a 5 mm supply
  hole at phi = -90 deg with 3 bar), eccentricity ratio 0.8 towards +Y, 3000 rpm,
  8 mPa s;
* ``ld1_groove``: an L/D = 1 bearing (D = B = 47.8 mm, c 24 um) with a 10 deg supply
  groove over 80 % of the width at h_max (phi = -90 deg), 3 bar, same operating point.

For every mesh (about 1e3 to 1e5 dofs) it times the steady JFO solve and the linear
Reynolds solve (``cavitation="none"``) through :func:`ehdfem.solve_film`, split into
gap evaluation, assembly, LU factorisation, the rest of the Newton solve and the
post-processing by wrapping the module-level functions ``solve_film`` calls (the
split therefore follows the package as it is, not a copy of its pipeline). The
fastest of ``--reps`` repetitions is kept. It fits the scaling exponent of time
against dofs, records the Newton iterations against refinement, the JFO / linear
ratio, compares sparse linear solvers (scipy SuperLU orderings, pyamg) on the
Newton matrix extracted from a converged JFO solve and on the linear Reynolds
matrix, and measures end-to-end variants of the solve ("what if") at the largest
mesh.

Run from the repository root::

    PYTHONPATH=. python studies/benchmarks/bench_reynolds.py            # full, ~10 min
    PYTHONPATH=. python studies/benchmarks/bench_reynolds.py --quick    # ~1 min

Writes ``studies/benchmarks/output/bench_reynolds[_quick].json``. Not a test.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import scipy
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import ehdfem as ef
from ehdfem.film import newton as _newton
from ehdfem.linalg import solvers as _solvers

HERE = Path(__file__).resolve().parent
OUTPUT = HERE / "output"
REPO = HERE.parents[1]

RPM = 3000.0
OMEGA = RPM * 2 * np.pi / 60
VISCOSITY = 8e-3
ECC_RATIO = 0.8

FULL_SIZES = {
    "testrig": [
        (60, 16),
        (90, 22),
        (120, 30),
        (180, 40),
        (240, 60),
        (360, 80),
        (480, 110),
        (720, 160),
    ],
    "ld1_groove": [
        (60, 20),
        (90, 30),
        (120, 40),
        (180, 60),
        (240, 80),
        (360, 120),
        (480, 160),
        (600, 200),
    ],
}
QUICK_SIZES = {
    "testrig": [(60, 16), (120, 30), (240, 60)],
    "ld1_groove": [(60, 20), (120, 40), (240, 80)],
}
#: above this many dofs a full run keeps at most 2 repetitions
LARGE = 60_000
#: fits of the scaling exponent use the meshes from this size up (where the direct
#: solver, not fixed Python overhead, sets the time)
FIT_FROM = 10_000


# --------------------------------------------------------------------------------------
# cases
# --------------------------------------------------------------------------------------


def testrig_bearing():
    """The test-rig bearing of studies/testrig/static.toml and its oil."""
    geom = ef.BearingGeometry(
        diameter=47.8e-3,
        width=17.2e-3,
        radial_clearance=24e-6,
        supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)],
    )
    return geom, ef.Lubricant.newtonian(viscosity=VISCOSITY)


def ld1_groove_bearing():
    """L/D = 1 with a supply groove at h_max (phi = -90 deg for a journal displaced to +Y)."""
    D = 47.8e-3
    geom = ef.BearingGeometry(
        diameter=D,
        width=D,
        radial_clearance=24e-6,
        supply=[
            ef.SupplyGroove(
                angle=-np.pi / 2, arc_width=np.radians(10.0), pressure=3e5, axial_length=0.8 * D
            )
        ],
    )
    return geom, ef.Lubricant.newtonian(viscosity=VISCOSITY)


BEARINGS = {"testrig": testrig_bearing, "ld1_groove": ld1_groove_bearing}


# --------------------------------------------------------------------------------------
# shared helpers (bench_load_cycle imports these)
# --------------------------------------------------------------------------------------


class Instrument:
    """Exclusive wall and CPU time and call counts of module-level functions, in a with-block.

    ``targets`` are (label, module, attribute); a missing attribute is skipped (the
    package may have been refactored), several targets may share a label. Nested
    instrumented calls are subtracted from their caller (exclusive time).
    """

    def __init__(self, targets):
        self.targets = [t for t in targets if hasattr(t[1], t[2])]
        self.missing = [f"{t[1].__name__}.{t[2]}" for t in targets if not hasattr(t[1], t[2])]
        self.stats = {}
        self._stack = []
        self._saved = []

    def _wrap(self, label, f):
        stats, stack = self.stats, self._stack
        stats.setdefault(
            label, {"calls": 0, "inclusive": 0.0, "exclusive": 0.0, "exclusive_cpu": 0.0}
        )
        clock, cpu_clock = time.perf_counter, time.process_time

        def wrapper(*args, **kwargs):
            stack.append([0.0, 0.0])
            t0, c0 = clock(), cpu_clock()
            try:
                return f(*args, **kwargs)
            finally:
                dt, dc = clock() - t0, cpu_clock() - c0
                child, child_cpu = stack.pop()
                s = stats[label]
                s["calls"] += 1
                s["inclusive"] += dt
                s["exclusive"] += dt - child
                s["exclusive_cpu"] += dc - child_cpu
                if stack:
                    stack[-1][0] += dt
                    stack[-1][1] += dc

        wrapper.__wrapped__ = f
        return wrapper

    def __enter__(self):
        for label, mod, attr in self.targets:
            orig = getattr(mod, attr)
            self._saved.append((mod, attr, orig))
            setattr(mod, attr, self._wrap(label, orig))
        return self

    def __exit__(self, *exc):
        for mod, attr, orig in reversed(self._saved):
            setattr(mod, attr, orig)
        self._saved.clear()
        return False

    def exclusive(self, label, cpu=False):
        return self.stats.get(label, {}).get("exclusive_cpu" if cpu else "exclusive", 0.0)

    def calls(self, label):
        return self.stats.get(label, {}).get("calls", 0)


def film_targets():
    """Where solve_film / solve_instant spend their time (labels -> module attributes)."""
    from ehdfem.ehd import instant as ehd
    from ehdfem.film import gap as film
    from ehdfem.film import results, reynolds

    return [
        ("gap", ehd, "bearing_gap"),
        ("gap", film, "bearing_gap"),
        ("assembly", ehd, "assemble"),
        ("assembly", reynolds, "assemble"),
        ("newton", ehd, "solve_film_problem"),
        ("newton", reynolds, "solve_film_problem"),
        ("newton", _newton, "solve_film_problem"),
        ("lu_factor", _solvers, "factorize"),
        ("lu_factor", _solvers, "BandLU"),  # the band LU of a narrow film
        ("jacobian_q", ehd, "gap_derivative_vector"),
        ("post", ehd, "film_solution"),
        ("post", results, "film_solution"),
    ]


def _git(*args):
    try:
        return subprocess.run(
            ["git", *args], cwd=REPO, capture_output=True, text=True, timeout=20
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None


def _cpu_model():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def _version(mod):
    try:
        return __import__(mod).__version__
    except Exception:  # noqa: BLE001 - report what is there
        return None


def _blas_info():
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return None
    return [
        {k: d.get(k) for k in ("internal_api", "version", "num_threads", "prefix")}
        for d in threadpool_info()
    ]


@contextlib.contextmanager
def blas_threads(n):
    """Limit the BLAS thread pools to n threads (no-op for None or without threadpoolctl)."""
    if n is None:
        yield None
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        print("threadpoolctl is not installed: --blas-threads ignored", file=sys.stderr)
        yield None
        return
    with threadpool_limits(limits=n, user_api="blas") as lim:
        yield lim


def environment() -> dict:
    """Machine, library versions, load and the state of the working tree."""
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = None
    dirty = _git("status", "--porcelain", "--untracked-files=no", "--", "ehdfem")
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "pyamg": _version("pyamg"),
        "scikit-fem": _version("skfem"),
        "ehdfem": getattr(ef, "__version__", None),
        "platform": platform.platform(),
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "cpus_usable": affinity,
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "threads_env": {
            k: os.environ.get(k)
            for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
        },
        "blas": _blas_info(),
        "git_commit": _git("rev-parse", "HEAD"),
        "ehdfem_modified_files": [ln.split()[-1] for ln in dirty.splitlines()] if dirty else [],
        "time": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def _load1():
    return float(os.getloadavg()[0]) if hasattr(os, "getloadavg") else None


def write_json(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)

    def clean(o):
        if isinstance(o, dict):
            return {str(k): clean(v) for k, v in o.items()}
        if isinstance(o, list | tuple):
            return [clean(v) for v in o]
        if isinstance(o, np.integer | np.bool_):
            return o.item()
        if isinstance(o, float | np.floating):
            return float(o) if np.isfinite(o) else None
        return o

    path.write_text(json.dumps(clean(data), indent=1) + "\n")


def format_table(rows, columns, title=None) -> str:
    """columns: (header, key or callable, format)."""
    cells = []
    for r in rows:
        line = []
        for _, key, fmt in columns:
            v = key(r) if callable(key) else r.get(key)
            line.append("-" if v is None else (fmt.format(v) if fmt else str(v)))
        cells.append(line)
    heads = [c[0] for c in columns]
    widths = [
        max(len(h), *(len(c[i]) for c in cells)) if cells else len(h) for i, h in enumerate(heads)
    ]
    out = [] if title is None else [title]
    out.append("  ".join(h.rjust(w) for h, w in zip(heads, widths, strict=True)))
    out.append("  ".join("-" * w for w in widths))
    out += ["  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in cells]
    return "\n".join(out)


def loglog_fit(x, y):
    """Slope of log y against log x (None with fewer than 2 points)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = (x > 0) & (y > 0)
    if ok.sum() < 2:
        return None
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


@contextlib.contextmanager
def quiet_stdout():
    """Silence C-level prints to stdout (pyamg's relaxation warnings); yields a line counter."""
    counter = {"lines": 0}
    try:
        sys.stdout.flush()
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real file behind stdout (captured)
        yield counter
        return
    saved = os.dup(fd)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), fd)
        try:
            yield counter
        finally:
            sys.stdout.flush()
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            counter["lines"] = tmp.read().count(b"\n")


# --------------------------------------------------------------------------------------
# the film solve against mesh size
# --------------------------------------------------------------------------------------


class _ActiveSetSpy:
    """Records the active set (p kept, full film) of every phase-1 Newton iterate."""

    def __init__(self):
        self.sets = []

    def __enter__(self):
        self.orig = getattr(_newton, "min_function", None)
        if self.orig is not None:

            def spy(a, b):
                out = self.orig(a, b)
                self.sets.append(out[1] > 0.5)
                return out

            _newton.min_function = spy
        return self

    def __exit__(self, *exc):
        if self.orig is not None:
            _newton.min_function = self.orig
        return False

    def changes(self):
        pairs = zip(self.sets[:-1], self.sets[1:], strict=True)
        return [int(np.count_nonzero(a != b)) for a, b in pairs]


def solve_once(mesh, geom, oil, cavitation, ecc):
    """One solve_film, timed and split; returns (record, solution)."""
    with Instrument(film_targets()) as ins, _ActiveSetSpy() as spy:
        c0, t0 = time.process_time(), time.perf_counter()
        sol = ef.solve_film(mesh, geom, oil, eccentricity=ecc, speed=OMEGA, cavitation=cavitation)
        total = time.perf_counter() - t0
        cpu = time.process_time() - c0
    names = ("gap", "assembly", "newton", "lu_factor", "post")
    parts = {k: ins.exclusive(k) for k in names}
    parts_cpu = {k: ins.exclusive(k, cpu=True) for k in names}
    rec = {
        "total": total,
        "cpu": cpu,
        **parts,
        "solve": parts["newton"] + parts["lu_factor"],
        "other": total - sum(parts.values()),
        "cpu_parts": {**parts_cpu, "solve": parts_cpu["newton"] + parts_cpu["lu_factor"]},
        "lu_calls": ins.calls("lu_factor"),
        "iterations": int(sol.history.iterations),
        "final_residual": float(sol.history.residuals[-1]),
        "active_set_changes": spy.changes(),
        "instrument_missing": ins.missing,
    }
    return rec, sol


def bench_size(geom, oil, n, reps):
    ecc = (0.0, ECC_RATIO * geom.radial_clearance)
    t0 = time.perf_counter()
    mesh = ef.film_mesh(geom, *n)
    t_mesh = time.perf_counter() - t0
    t0 = time.perf_counter()
    _ = mesh.ops
    mesh.quadrature_points()
    t_setup = time.perf_counter() - t0
    row = {
        "n_circumferential": n[0],
        "n_axial": n[1],
        "dofs": mesh.n_dofs,
        "elements": int(mesh.mesh.t.shape[1]),
        "t_mesh": t_mesh,
        "t_operator_setup": t_setup,
        "load_average_1min": _load1(),
    }
    for model in ("jfo", "none"):
        recs, sol = [], None
        for _ in range(reps):
            rec, sol = solve_once(mesh, geom, oil, model, ecc)
            recs.append(rec)
        best = min(recs, key=lambda r: r["total"])
        best["all_totals"] = [r["total"] for r in recs]
        best["p_max"] = float(sol.p_max)
        best["cavitated_fraction"] = float(np.mean(np.asarray(sol.fill_fraction) < 1.0 - 1e-9))
        row[model] = best
    j, lin = row["jfo"], row["none"]
    row["ratio_total"] = j["total"] / lin["total"]
    row["ratio_solve"] = j["solve"] / lin["solve"] if lin["solve"] > 0 else None
    # one factorisation of K in the linear solve; in JFO one of K (the start) and one
    # Newton matrix per iteration
    row["t_lu_K"] = lin["lu_factor"] / max(lin["lu_calls"], 1)
    n_j = j["lu_calls"] - 1
    row["t_lu_J"] = (j["lu_factor"] - row["t_lu_K"]) / n_j if n_j > 0 else None
    row["t_per_newton_iteration"] = j["solve"] / max(j["iterations"], 1)
    row["ratio_cpu"] = j["cpu"] / lin["cpu"] if lin["cpu"] > 0 else None
    row["cpu_lu_K"] = lin["cpu_parts"]["lu_factor"] / max(lin["lu_calls"], 1)
    row["cpu_lu_J"] = (j["cpu_parts"]["lu_factor"] - row["cpu_lu_K"]) / n_j if n_j > 0 else None
    return row, mesh


def fits(rows):
    """Scaling exponents of the times against dofs (all meshes, and from FIT_FROM dofs up)."""
    out = {}
    keys = {
        "jfo_total": lambda r: r["jfo"]["total"],
        "jfo_solve": lambda r: r["jfo"]["solve"],
        "jfo_assembly": lambda r: r["jfo"]["assembly"],
        "jfo_lu_factor": lambda r: r["jfo"]["lu_factor"],
        "jfo_cpu": lambda r: r["jfo"]["cpu"],
        "jfo_lu_factor_cpu": lambda r: r["jfo"]["cpu_parts"]["lu_factor"],
        "none_total": lambda r: r["none"]["total"],
        "none_cpu": lambda r: r["none"]["cpu"],
        "lu_factor_K": lambda r: r["t_lu_K"],
        "lu_factor_J": lambda r: r["t_lu_J"],
        "per_newton_iteration": lambda r: r["t_per_newton_iteration"],
        "mesh_build": lambda r: r["t_mesh"],
    }
    big = [r for r in rows if r["dofs"] >= FIT_FROM]
    for name, f in keys.items():
        out[name] = {
            "all": loglog_fit([r["dofs"] for r in rows], [f(r) or 0 for r in rows]),
            f">={FIT_FROM}": loglog_fit([r["dofs"] for r in big], [f(r) or 0 for r in big])
            if len(big) >= 3
            else None,
        }
    d = np.log2([r["dofs"] for r in rows])
    its = [r["jfo"]["iterations"] for r in rows]
    out["iterations_per_doubling_of_dofs"] = (
        float(np.polyfit(d, its, 1)[0]) if len(rows) > 1 else None
    )
    return out


# --------------------------------------------------------------------------------------
# linear solvers on the Newton matrix and on K
# --------------------------------------------------------------------------------------


class _RecordingLU:
    def __init__(self, lu, A, log):
        self._lu, self._A, self._log = lu, A, log

    def solve(self, b):
        self._log.append((self._A, np.array(b, copy=True)))
        return self._lu.solve(b)

    def __getattr__(self, name):
        return getattr(self._lu, name)


def capture_systems(mesh, geom, oil):
    """(K_ff, b) of the linear start and (J, b) of the last Newton step of a converged JFO solve."""
    log = []
    orig = _solvers.factorize

    def spy(A):
        return _RecordingLU(orig(A), A.copy(), log)

    _solvers.factorize = spy
    try:
        sol = ef.solve_film(
            mesh,
            geom,
            oil,
            eccentricity=(0.0, ECC_RATIO * geom.radial_clearance),
            speed=OMEGA,
            cavitation="jfo",
        )
    finally:
        _solvers.factorize = orig
    if len(log) < 2:
        raise RuntimeError("could not capture the Newton systems (package internals changed?)")
    (K, bK), (J, bJ) = log[0], log[-1]
    return {"K": (sp.csr_matrix(K), bK), "J": (sp.csr_matrix(J), bJ)}, sol


def _splu(permc, drop_zeros=False, symmetric=False):
    def setup(A):
        M = A.tocsc(copy=True)
        if drop_zeros:
            M.eliminate_zeros()
        kw = {"diag_pivot_thresh": 0.0, "options": {"SymmetricMode": True}} if symmetric else {}
        lu = spla.splu(M, permc_spec=permc, **kw)
        return lu, {"nnz_LU": int(lu.L.nnz + lu.U.nnz)}

    return setup, lambda lu, b: (lu.solve(b), 0)


def _amg(kind, accel, maxiter=200, **kw):
    import pyamg

    def setup(A):
        A = A.tocsr()
        if kind == "rs":
            ml = pyamg.ruge_stuben_solver(A, **kw)
        elif kind == "sa":
            ml = pyamg.smoothed_aggregation_solver(A, **kw)
        else:
            ml = pyamg.air_solver(A, **kw)
        return ml, {
            "levels": len(ml.levels),
            "operator_complexity": float(ml.operator_complexity()),
        }

    def solve(ml, b):
        res = []
        x = ml.solve(b, tol=1e-10, accel=accel, maxiter=maxiter, residuals=res)
        return x, len(res) - 1

    return setup, solve


def solver_table(symmetric):
    """(name, setup, solve); the symmetric (K) and non-symmetric (J) sets differ a little."""
    rows = [
        ("splu COLAMD (current)", *_splu("COLAMD")),
        ("splu MMD_AT_PLUS_A", *_splu("MMD_AT_PLUS_A")),
        ("splu MMD_AT_PLUS_A symmetric mode", *_splu("MMD_AT_PLUS_A", symmetric=True)),
    ]
    if symmetric:
        rows += [
            ("splu COLAMD, stored zeros dropped", *_splu("COLAMD", drop_zeros=True)),
            ("splu MMD_AT_PLUS_A sym., zeros dropped", *_splu("MMD_AT_PLUS_A", True, True)),
            ("pyamg RS + CG", *_amg("rs", "cg")),
            ("pyamg RS + BiCGStab", *_amg("rs", "bicgstab")),
            ("pyamg SA + CG", *_amg("sa", "cg")),
        ]
    else:
        rows += [
            ("pyamg RS + BiCGStab", *_amg("rs", "bicgstab")),
            ("pyamg RS + GMRES", *_amg("rs", "gmres")),
            ("pyamg SA + GMRES", *_amg("sa", "gmres", maxiter=60)),
            ("pyamg AIR + BiCGStab", *_amg("air", "bicgstab")),
            ("pyamg AIR + GMRES", *_amg("air", "gmres")),
        ]
    return rows


def compare_solvers(A, b, symmetric):
    lu = spla.splu(A.tocsc())
    x_ref = lu.solve(b)
    out = []
    for name, setup, solve in solver_table(symmetric):
        best = None
        for _ in range(2):
            with quiet_stdout() as printed:
                c0, t0 = time.process_time(), time.perf_counter()
                obj, info = setup(A)
                t1 = time.perf_counter()
                x, its = solve(obj, b)
                t2 = time.perf_counter()
                cpu = time.process_time() - c0
            rec = {
                "solver": name,
                "setup": t1 - t0,
                "solve": t2 - t1,
                "total": t2 - t0,
                "cpu": cpu,
                "iterations": its,
                **info,
                "relative_residual": float(np.linalg.norm(A @ x - b) / np.linalg.norm(b)),
                "relative_error": float(np.linalg.norm(x - x_ref) / np.linalg.norm(x_ref)),
                "c_level_warnings": printed["lines"],
            }
            if best is None or rec["total"] < best["total"]:
                best = rec
            if rec["total"] > 3.0:  # slow ones once
                break
        best["converged"] = bool(
            np.isfinite(best["relative_residual"]) and best["relative_residual"] < 1e-8
        )
        out.append(best)
    return out


def matrix_info(A):
    A = A.tocsr()
    n = A.shape[0]
    asym = abs(A - A.T).max() / abs(A).max()
    return {
        "n": n,
        "nnz": int(A.nnz),
        "stored_zeros": int(np.count_nonzero(A.data == 0)),
        "relative_asymmetry": float(asym),
    }


# --------------------------------------------------------------------------------------
# end-to-end variants at the largest mesh
# --------------------------------------------------------------------------------------


class _AMGLinear:
    """A drop-in for the SuperLU object: RS AMG + BiCGStab per right-hand side, LU fallback."""

    def __init__(self, A):
        import pyamg

        self.A = A.tocsr()
        with quiet_stdout():
            self.ml = pyamg.ruge_stuben_solver(self.A)
        self.fallbacks = 0

    def solve(self, b):
        b = np.asarray(b, dtype=float)
        cols = b.reshape(b.shape[0], -1)
        X = np.empty_like(cols)
        for k in range(cols.shape[1]):
            with quiet_stdout():
                x = self.ml.solve(cols[:, k], tol=1e-10, accel="bicgstab", maxiter=200)
            nb = np.linalg.norm(cols[:, k])
            if not np.isfinite(x).all() or np.linalg.norm(self.A @ x - cols[:, k]) > 1e-8 * max(
                nb, 1e-300
            ):
                self.fallbacks += 1
                x = spla.splu(self.A.tocsc()).solve(cols[:, k])
            X[:, k] = x
        return X.reshape(b.shape)


def _symmetry_aware(A):
    """K (symmetric): zeros dropped, MMD_AT_PLUS_A, symmetric mode; Newton matrices: COLAMD."""
    A = A.tocsc()
    if abs(A - A.T).max() <= 1e-12 * abs(A).max():
        M = A.copy()
        M.eliminate_zeros()
        return spla.splu(
            M, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
        )
    return spla.splu(A, permc_spec="COLAMD")


def _interpolate_solution(coarse, sol, fine):
    """P1 interpolation of a coarse film solution onto the dofs of a finer mesh."""
    import matplotlib.tri as mtri

    pts = coarse.mesh.p
    tri = mtri.Triangulation(pts[0], pts[1], coarse.mesh.t.T)
    vals = []
    for f in (sol.pressure, sol.fill_fraction):
        v = mtri.LinearTriInterpolator(tri, coarse.to_nodes(np.asarray(f)))(fine.x, fine.z)
        vals.append(np.asarray(np.ma.filled(v, np.nan), dtype=float))
    p, theta = vals
    bad = ~np.isfinite(p) | ~np.isfinite(theta)
    p[bad], theta[bad] = 0.0, 1.0
    return SimpleNamespace(pressure=np.maximum(p, 0.0), fill_fraction=np.clip(theta, 0.0, 1.0))


def _nested_solve(geom, oil, n, ecc):
    """Solve on n/4 and n/2 first; each level warm-starts the next. Returns (sol, iterations)."""
    levels = [(max(n[0] // 4, 12), max(n[1] // 4, 4)), (n[0] // 2, n[1] // 2), n]
    sol, mesh, its = None, None, []
    for lv in levels:
        m = ef.film_mesh(geom, *lv)
        init = None if sol is None else _interpolate_solution(mesh, sol, m)
        sol = ef.solve_film(m, geom, oil, eccentricity=ecc, speed=OMEGA, initial=init)
        its.append(int(sol.history.iterations))
        mesh = m
    return sol, its


def what_if(geom, oil, n, reps):
    """End-to-end JFO solve time with other linear solvers and with nested iteration.

    The variants run in turn, their order rotated every repetition, so that a change of
    the machine's load hits all of them alike; the fastest repetition of each is kept.
    """
    ecc = (0.0, ECC_RATIO * geom.radial_clearance)
    mesh = ef.film_mesh(geom, *n)
    _ = mesh.ops

    def direct(factorize):
        def run():
            orig = _solvers.factorize
            if factorize is not None:
                _solvers.factorize = factorize
            try:
                sol = ef.solve_film(mesh, geom, oil, eccentricity=ecc, speed=OMEGA)
            finally:
                _solvers.factorize = orig
            return sol, [int(sol.history.iterations)]

        return run

    variants = [
        ("current (splu COLAMD)", direct(None)),
        ("K: MMD_AT_PLUS_A sym., zeros dropped", direct(_symmetry_aware)),
        ("pyamg RS + BiCGStab everywhere", direct(_AMGLinear)),
        ("nested iteration (n/4 -> n/2 -> n)", lambda: _nested_solve(geom, oil, n, ecc)),
    ]
    recs = {
        name: {"variant": name, "time": None, "cpu": None, "all_times": []} for name, _ in variants
    }
    sols = {}
    for k in range(reps):
        order = variants[k % len(variants) :] + variants[: k % len(variants)]
        for name, run in order:
            c0, t0 = time.process_time(), time.perf_counter()
            sol, its = run()
            t, c = time.perf_counter() - t0, time.process_time() - c0
            r = recs[name]
            r["all_times"].append(t)
            if r["time"] is None or t < r["time"]:
                r["time"], r["iterations"] = t, its
            r["cpu"] = c if r["cpu"] is None else min(r["cpu"], c)
            sols[name] = sol
    out = [recs[name] for name, _ in variants]
    ref = sols[variants[0][0]]
    for r in out:
        r["max_pressure_difference"] = float(
            np.abs(sols[r["variant"]].pressure - ref.pressure).max() / ref.p_max
        )
        r["speedup"] = out[0]["time"] / r["time"]
        r["speedup_cpu"] = out[0]["cpu"] / r["cpu"]
    return out


# --------------------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------------------

SIZE_COLUMNS = [
    ("mesh", lambda r: f"{r['n_circumferential']}x{r['n_axial']}", None),
    ("dofs", "dofs", "{:d}"),
    ("its", lambda r: r["jfo"]["iterations"], "{:d}"),
    ("JFO s", lambda r: r["jfo"]["total"], "{:.3f}"),
    ("JFO cpu", lambda r: r["jfo"]["cpu"], "{:.3f}"),
    ("asm s", lambda r: r["jfo"]["assembly"], "{:.4f}"),
    ("solve s", lambda r: r["jfo"]["solve"], "{:.3f}"),
    ("LU s", lambda r: r["jfo"]["lu_factor"], "{:.3f}"),
    ("#LU", lambda r: r["jfo"]["lu_calls"], "{:d}"),
    ("post s", lambda r: r["jfo"]["post"], "{:.4f}"),
    ("s/it", "t_per_newton_iteration", "{:.4f}"),
    ("none s", lambda r: r["none"]["total"], "{:.4f}"),
    ("none cpu", lambda r: r["none"]["cpu"], "{:.4f}"),
    ("none asm", lambda r: r["none"]["assembly"], "{:.4f}"),
    ("none solve", lambda r: r["none"]["solve"], "{:.4f}"),
    ("JFO/none", "ratio_total", "{:.1f}"),
    ("cpu ratio", "ratio_cpu", "{:.1f}"),
    ("mesh s", "t_mesh", "{:.3f}"),
    ("load", "load_average_1min", "{:.1f}"),
]

SOLVER_COLUMNS = [
    ("matrix", "matrix", None),
    ("dofs", "n", "{:d}"),
    ("solver", "solver", None),
    ("setup s", "setup", "{:.3f}"),
    ("solve s", "solve", "{:.3f}"),
    ("total s", "total", "{:.3f}"),
    ("cpu s", "cpu", "{:.3f}"),
    ("its", "iterations", "{:d}"),
    ("rel.res", "relative_residual", "{:.1e}"),
    ("rel.err", "relative_error", "{:.1e}"),
]


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--quick", action="store_true", help="small meshes (up to ~2e4 dofs), 2 repetitions"
    )
    ap.add_argument(
        "--reps",
        type=int,
        default=None,
        help="repetitions per mesh (default 3, quick 2; "
        f"at most 2 above {LARGE} dofs in a full run)",
    )
    ap.add_argument("--bearings", nargs="+", choices=sorted(BEARINGS), default=list(BEARINGS))
    ap.add_argument("--max-dofs", type=int, default=None, help="skip meshes above this many dofs")
    ap.add_argument(
        "--solver-sizes",
        type=int,
        default=None,
        help="compare linear solvers on this many of the largest meshes (default 2, quick 1)",
    )
    ap.add_argument("--no-solvers", action="store_true", help="skip the linear-solver comparison")
    ap.add_argument("--no-what-if", action="store_true", help="skip the end-to-end variants")
    ap.add_argument(
        "--blas-threads",
        type=int,
        default=None,
        help="limit the BLAS thread pools (threadpoolctl); default: leave them as they are",
    )
    ap.add_argument("--out", type=Path, default=None, help="JSON output file")
    args = ap.parse_args(argv)
    with blas_threads(args.blas_threads):
        return _run(args)


def _run(args):

    reps = args.reps or (2 if args.quick else 3)
    sizes = QUICK_SIZES if args.quick else FULL_SIZES
    n_solver = args.solver_sizes if args.solver_sizes is not None else (1 if args.quick else 2)
    out_path = args.out or OUTPUT / (
        "bench_reynolds_quick.json" if args.quick else "bench_reynolds.json"
    )
    result = {
        "benchmark": "bench_reynolds",
        "quick": args.quick,
        "environment": environment(),
        "settings": {
            "speed_rpm": RPM,
            "eccentricity_ratio": ECC_RATIO,
            "viscosity": VISCOSITY,
            "reps": reps,
            "fit_from_dofs": FIT_FROM,
            "blas_threads": args.blas_threads,
            "timing": "wall clock, fastest repetition; parts are exclusive times of "
            "the functions solve_film calls",
        },
        "bearings": {},
    }
    t_start = time.perf_counter()
    for name in args.bearings:
        geom, oil = BEARINGS[name]()
        rows, meshes = [], {}
        print(f"\n== {name}: steady JFO and linear solves, fastest of {reps} ==", flush=True)
        for n in sizes[name]:
            est = (n[0]) * (n[1] + 1)
            if args.max_dofs and est > args.max_dofs:
                continue
            r = reps if (args.quick or est <= LARGE) else min(reps, 2)
            row, mesh = bench_size(geom, oil, n, r)
            rows.append(row)
            meshes[n] = mesh
            print(
                f"  {n[0]}x{n[1]}: {row['dofs']} dofs, JFO {row['jfo']['total']:.3f} s in "
                f"{row['jfo']['iterations']} its, none {row['none']['total']:.3f} s",
                flush=True,
            )
        bres = {"sizes": rows, "fits": fits(rows)}
        print(format_table(rows, SIZE_COLUMNS, title=f"\n{name} (times in s)"))
        f = bres["fits"]
        print(f"\nscaling exponents t ~ dofs^k ({name}), all meshes / from {FIT_FROM} dofs:")
        for k, v in f.items():
            if isinstance(v, dict):
                a, b = v["all"], v[f">={FIT_FROM}"]
                print(
                    f"  {k:22s} {a if a is None else f'{a:.2f}'} / {b if b is None else f'{b:.2f}'}"
                )
        print(
            f"  Newton iterations per doubling of dofs: {f['iterations_per_doubling_of_dofs']:.2f}"
        )
        print(
            "  active-set changes per phase-1 iteration at the largest mesh:",
            rows[-1]["jfo"]["active_set_changes"],
        )

        if not args.no_solvers and n_solver > 0:
            comp = []
            for n in sorted(meshes, key=lambda k: meshes[k].n_dofs)[-n_solver:]:
                systems, _ = capture_systems(meshes[n], geom, oil)
                for label, (A, b) in systems.items():
                    info = matrix_info(A)
                    recs = compare_solvers(A, b, symmetric=(label == "K"))
                    for rec in recs:
                        rec.update(
                            matrix="K (linear)" if label == "K" else "J (Newton)",
                            n=info["n"],
                            mesh=f"{n[0]}x{n[1]}",
                        )
                    comp.append(
                        {"mesh": f"{n[0]}x{n[1]}", "matrix": label, "info": info, "results": recs}
                    )
                    print(f"  solvers on {label} at {n[0]}x{n[1]} done", flush=True)
            bres["solvers"] = comp
            flat = [r for c in comp for r in c["results"]]
            print(
                format_table(flat, SOLVER_COLUMNS, title=f"\nlinear solvers, {name} (rtol 1e-10)")
            )
            for c in comp:
                i = c["info"]
                print(
                    f"  {c['matrix']} {c['mesh']}: n {i['n']}, nnz {i['nnz']}, stored zeros "
                    f"{i['stored_zeros']}, relative asymmetry {i['relative_asymmetry']:.2e}"
                )

        if not args.no_what_if and rows:
            big = max(meshes, key=lambda k: meshes[k].n_dofs)
            wi = what_if(geom, oil, big, reps=3)
            bres["what_if"] = {
                "mesh": f"{big[0]}x{big[1]}",
                "dofs": meshes[big].n_dofs,
                "results": wi,
            }
            print(
                format_table(
                    wi,
                    [
                        ("variant", "variant", None),
                        ("time s", "time", "{:.3f}"),
                        ("speedup", "speedup", "{:.2f}"),
                        ("cpu s", "cpu", "{:.3f}"),
                        ("speedup cpu", "speedup_cpu", "{:.2f}"),
                        ("Newton its", lambda r: "/".join(map(str, r["iterations"])), None),
                        ("max|dp|/p_max", "max_pressure_difference", "{:.1e}"),
                    ],
                    title=f"\nend-to-end JFO solve at {big[0]}x{big[1]}, {name}",
                )
            )
        result["bearings"][name] = bres
        write_json(out_path, result)

    result["environment"]["load_average_end"] = (
        list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    )
    result["wall_time"] = time.perf_counter() - t_start
    write_json(out_path, result)
    print(f"\nwrote {out_path} ({result['wall_time']:.0f} s)")
    return result


# --------------------------------------------------------------------------------------
# the run_all.py protocol (harness.py)
# --------------------------------------------------------------------------------------

#: meshes of the suite (run_all.py): a subset of FULL_SIZES, about 1e3 to 1e5 dofs
SUITE_SIZES = {
    "testrig": [(60, 16), (120, 30), (240, 60), (480, 110), (720, 160)],
    "ld1_groove": [(60, 20), (120, 40), (240, 80), (480, 160)],
}
SUITE_SIZES_QUICK = {"testrig": [(60, 16), (120, 30)], "ld1_groove": [(60, 20)]}


def _steady_case(bearing, n, cavitation, nested=None):
    def setup():
        geom, oil = BEARINGS[bearing]()
        mesh = ef.film_mesh(geom, *n)
        _ = mesh.ops
        mesh.quadrature_points()
        return mesh, geom, oil

    def run(state):
        mesh, geom, oil = state
        sol = ef.solve_film(mesh, geom, oil, eccentricity=(0.0, ECC_RATIO * geom.radial_clearance),
                            speed=OMEGA, cavitation=cavitation, nested=nested)
        return {"bearing": bearing, "mesh": f"{n[0]}x{n[1]}", "dofs": int(mesh.n_dofs),
                "newton_its": int(sol.history.iterations),
                "coarse_its": int(sol.extras.get("coarse_newton_iterations", 0)),
                "coarse_work": float(sol.extras.get("coarse_work", 0.0)),
                "load_N": float(np.linalg.norm(sol.force)), "p_max_Pa": float(sol.p_max)}

    return setup, run


def benchmarks(quick: bool):
    """Steady JFO and linear (``cavitation="none"``) solves against mesh size (harness.py)."""
    from harness import Benchmark

    out = []
    sizes = SUITE_SIZES_QUICK if quick else SUITE_SIZES
    for bearing, ns in sizes.items():
        for n in ns:
            big = n[0] * (n[1] + 1) > LARGE
            # steady_jfo: the default start (nested from NestedSettings.auto_dofs; the coarse meshes
            # are built in the first repetition and cached on the mesh); steady_jfo_cold:
            # from the linear solution (nested=False)
            for name, cav, nested in (("steady_jfo", "jfo", None), ("steady_jfo_cold", "jfo", False),
                                      ("steady_linear", "none", None)):
                setup, run = _steady_case(bearing, n, cav, nested)
                out.append(Benchmark(
                    name, f"{bearing} {n[0]}x{n[1]}", run, setup=setup,
                    repeats=3 if (quick or big) else 5,
                    show=("dofs", "newton_its", "coarse_its") if cav == "jfo" else ("dofs",),
                    note=f"solve_film(nested={nested}) at eccentricity ratio {ECC_RATIO} towards +Y, "
                         f"{RPM:g} rpm, {VISCOSITY * 1e3:g} mPa s, tol 1e-10; mesh built in setup"))
    return out


def finalize(results):
    """JFO / linear time ratios per mesh, and Newton iterations against mesh size."""
    from harness import Result

    by = {(r.name, r.case): r for r in results if r.status == "ok"}
    derived = []
    per_bearing = {}
    for (name, case), r in by.items():
        if name != "steady_jfo" or ("steady_linear", case) not in by:
            continue
        lin = by[("steady_linear", case)]
        r.metrics["jfo_over_linear_wall"] = r.wall_median / lin.wall_median
        r.metrics["jfo_over_linear_cpu"] = r.cpu_median / lin.cpu_median
        r.show = (*r.show, "jfo_over_linear_cpu")
        per_bearing.setdefault(r.metrics["bearing"], []).append(r)
    for bearing, rows in per_bearing.items():
        rows.sort(key=lambda r: r.metrics["dofs"])
        dofs = [r.metrics["dofs"] for r in rows]
        its = [r.metrics["newton_its"] for r in rows]
        m = {"dofs": "/".join(map(str, dofs)), "newton_its": "/".join(map(str, its)),
             "coarse_work": "/".join(f"{r.metrics.get('coarse_work', 0.0):.2f}" for r in rows),
             "jfo_over_linear_cpu_max": max(r.metrics["jfo_over_linear_cpu"] for r in rows),
             "jfo_over_linear_wall_max": max(r.metrics["jfo_over_linear_wall"] for r in rows)}
        if len(rows) > 1:
            m["newton_its_per_doubling"] = float(np.polyfit(np.log2(dofs), its, 1)[0])
            m["jfo_cpu_exponent"] = loglog_fit(dofs, [r.cpu_median for r in rows])
        cold = sorted((by[("steady_jfo_cold", r.case)] for r in rows if ("steady_jfo_cold", r.case) in by),
                      key=lambda r: r.metrics["dofs"])
        if cold:
            m["cold_newton_its"] = "/".join(str(r.metrics["newton_its"]) for r in cold)
            m["nested_speedup_cpu"] = "/".join(
                f"{r.cpu_median / by[('steady_jfo', r.case)].cpu_median:.2f}" for r in cold)
            if len(cold) > 1:
                x = np.log2([r.metrics["dofs"] for r in cold])
                m["cold_newton_its_per_doubling"] = float(
                    np.polyfit(x, [r.metrics["newton_its"] for r in cold], 1)[0])
        derived.append(Result.derived("steady_summary", bearing, m, note="from the steady_jfo(_cold) and "
                                      "steady_linear rows: medians' ratios, log2-fit of iterations"))
    return derived


if __name__ == "__main__":
    main()
