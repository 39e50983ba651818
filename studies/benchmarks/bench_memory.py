"""The memory estimate before a solve (``ehdfem.linalg.memory``) against the measured peak.

For the test-rig film (bench_scaling's bearing, eccentricity ratio 0.8, 3000 rpm) at
each mesh, one steady JFO ``solve_film`` (nested start, the default) runs in a fresh
child process with the direct solver (SuperLU) and with AMG. The child imports the
package and solves a 24 x 6 film first (every lazily loaded module in), reads its
resident memory (VmRSS), builds the mesh, takes ``FilmMesh.memory_estimate`` and
solves; the measured peak is the process's high-water mark VmHWM less that resident
memory (the interpreter and the libraries are not part of the estimate; VmHWM and not
``ru_maxrss``, which survives exec and so reports a big parent's peak in its child).
Metrics: nodes, the estimate and the peak (MB), their ratio, and the nonzeros of the
last LU (direct) against the fill model ``memory.lu_nonzeros`` (n (4.2 log2 n - 16.5)).
The housing rows (``memory_housing``) build the main job's housing (its materials and
support) on each rod mesh in a child process, assemble its stiffness, read the resident
memory, and build the compliance on the main job's 128 x 48 film (no cache, trailing
route, one BLAS thread): the estimate the build checks (``compliance_memory`` and
``housing_memory``) against VmHWM less that resident memory, and the nonzeros of the
factors against ``memory.housing_lu_nonzeros``.
``finalize`` adds the estimate of the 1.99e6-node
film of issue 24 (not run: the machine is shared). Suite member
(``run_all.py --only 'memory_*'``); standalone::

    python studies/benchmarks/bench_memory.py [--quick]

writes ``studies/benchmarks/output/bench_memory[_quick].json``. Not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUTPUT = HERE / "output"

#: (n_circumferential, n_axial): 3.7e3 to 4.6e5 nodes (larger ones not on the shared machine)
SIZES = [(120, 30), (240, 60), (480, 110), (960, 220), (1440, 320)]
SIZES_QUICK = [(120, 30), (240, 60), (480, 110)]
SOLVERS = ("direct", "amg")
#: the film of issue 24 (estimated only)
ISSUE_NODES = 1_990_000

CHILD = """
import json, sys
import numpy as np, scipy.sparse.linalg, pyamg
import ehdfem as ef
from ehdfem.linalg import memory, solvers
nc, na, solver = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
geom = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
oil = ef.Lubricant.newtonian(viscosity=8e-3)
ef.solve_film(ef.film_mesh(geom, 24, 6), geom, oil, eccentricity=(0, 1e-5), speed=300.0,
              linear_solver=solver)
nnz = []
orig = solvers.factorize
def spy(A, **kw):
    lu = orig(A, **kw)
    if kw.get("order") is not None:
        nnz.append((A.shape[0], lu.nnz))
    return lu
solvers.factorize = spy
def status(key):
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) * 1024 for l in fh if l.startswith(key + ":"))
base = status("VmRSS")
mesh = ef.film_mesh(geom, nc, na)
est = mesh.memory_estimate(solver)
ef.solve_film(mesh, geom, oil, eccentricity=(0, 0.8 * 24e-6), speed=3000 * 2 * np.pi / 60,
              linear_solver=solver)
peak = status("VmHWM") - base
out = {"nodes": int(mesh.n_dofs), "estimate_MB": est.total / 1e6, "peak_MB": peak / 1e6,
       "ratio": est.total / peak, "baseline_MB": base / 1e6,
       **{f"est_{k}_MB": v / 1e6 for k, v in est.parts.items() if v}}
if nnz:
    n, z = nnz[-1]
    out["lu_nnz"] = int(z)
    out["lu_nnz_over_model"] = z / memory.lu_nonzeros(n)
print(json.dumps(out))
"""


#: rod meshes of the housing rows: 1.7e4 to 9.2e4 free dofs, the main job's rod_edge_060 in both
HOUSING_MESHES = ["rod_coarse", "rod_graded_3", "rod_graded_6", "rod_edge_060", "rod_edge_030",
                  "rod_fine", "rod_edge_015", "rod_graded_12", "rod_graded_6_fine"]
HOUSING_MESHES_QUICK = ["rod_coarse", "rod_graded_3", "rod_edge_060"]

HOUSING_CHILD = """
import dataclasses, json, sys
import numpy as np, scipy.sparse as sp
from threadpoolctl import threadpool_limits
from ehdfem.cases.build import bearing_from_case
from ehdfem.cases.kinds import load_case
from ehdfem.linalg import memory, ordering
from ehdfem.structure import compliance
root, name = sys.argv[1], sys.argv[2]
case = load_case(root + "/studies/testrig/running_in_edge_zone_600.toml")
geom, oil, film = bearing_from_case(case)
housing = dataclasses.replace(case.sections["housing"], mesh="").build(f"{root}/meshes/{name}.msh")
housing.stiffness
free = housing.free_dofs
loaded = np.unique(sp.csr_matrix(housing.radial_operator())[:, free].indices).size
nnz = []
orig = ordering.OrderedLU.__init__
def spy(self, *a, **kw):
    orig(self, *a, **kw)
    nnz.append(int(self.lu.L.nnz + self.lu.U.nnz))
def status(key):
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) * 1024 for l in fh if l.startswith(key + ":"))
base = status("VmRSS")
n_bore = housing.transfer(film).shape[1]
est = (memory.compliance_memory(film.n_dofs, n_bore=n_bore).total
       + memory.housing_memory(free.size, loaded))
with threadpool_limits(1, user_api="blas"):
    C = compliance.compliance_matrix(housing, film, use_cache=False)
peak = status("VmHWM") - base
ordering.OrderedLU.__init__ = spy  # the factors' size, after the peak was read
compliance.compliance_matrix(housing, film, use_cache=False)
print(json.dumps({"free_dofs": int(free.size), "loaded_dofs": int(loaded), "route": C.info.elimination,
                  "estimate_MB": est / 1e6, "peak_MB": peak / 1e6, "ratio": est / peak,
                  "lu_nnz": nnz[-1],
                  "lu_nnz_over_model": nnz[-1] / memory.housing_lu_nonzeros(free.size, loaded),
                  "baseline_MB": base / 1e6}))
"""


def measure_housing(name: str) -> dict:
    """One housing compliance build in a child process: its metrics (module docstring)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", HOUSING_CHILD, str(ROOT), name],
                          capture_output=True, text=True, env=env, timeout=1800)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def measure(n_c: int, n_a: int, solver: str) -> dict:
    """Run one solve in a child process: its metrics (see the module docstring)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", CHILD, str(n_c), str(n_a), solver],
                          capture_output=True, text=True, env=env, timeout=1800)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def issue_estimate() -> dict:
    """The estimate of the issue's 1.99e6-node film, direct and AMG, MB."""
    from ehdfem.linalg.memory import estimate_memory

    out = {}
    for solver in SOLVERS:
        e = estimate_memory(ISSUE_NODES, linear_solver=solver)
        out[f"{solver}_MB"] = e.total / 1e6
        out.update({f"{solver}_{k}_MB": v / 1e6 for k, v in e.parts.items() if v})
    return out


def benchmarks(quick: bool):
    """One case per (mesh, solver): a child process each, run once (no warm-up)."""
    from harness import Benchmark

    out = []
    for n_c, n_a in SIZES_QUICK if quick else SIZES:
        for solver in SOLVERS:
            out.append(Benchmark(
                f"memory_{solver}", f"testrig {n_c}x{n_a}",
                (lambda _state, n_c=n_c, n_a=n_a, s=solver: measure(n_c, n_a, s)),
                warmup=False, repeats=1, show=("nodes", "estimate_MB", "peak_MB", "ratio"),
                note="estimate before the solve against the peak RSS above the baseline "
                     "(child process; the time includes its start)"))
    for name in HOUSING_MESHES_QUICK if quick else HOUSING_MESHES:
        out.append(Benchmark(
            "memory_housing", name, (lambda _state, name=name: measure_housing(name)),
            warmup=False, repeats=1,
            show=("free_dofs", "estimate_MB", "peak_MB", "ratio", "lu_nnz_over_model"),
            note="compliance build's estimate against its peak RSS above the assembled housing "
                 "(child process; the time includes its start)"))
    return out


def finalize(results):
    """The ratio's range per solver and the issue's film (estimate only)."""
    from harness import Result

    rows = []
    for solver in (*SOLVERS, "housing"):
        r = [x.metrics["ratio"] for x in results if x.name == f"memory_{solver}" and x.status == "ok"]
        if r:
            rows.append(Result.derived(f"memory_{solver}_summary",
                                       "rod meshes" if solver == "housing" else "testrig",
                                       {"ratio_min": min(r), "ratio_max": max(r)}))
    rows.append(Result.derived("memory_issue_film", f"{ISSUE_NODES} nodes", issue_estimate(),
                               show=("direct_MB", "amg_MB")))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="meshes up to 5.3e4 nodes")
    args = ap.parse_args(argv)
    rows = []
    print(f"{'nodes':>8s} {'solver':>6s} {'estimate MB':>12s} {'peak MB':>9s} {'ratio':>6s} "
          f"{'LU nnz / model':>15s}")
    for n_c, n_a in SIZES_QUICK if args.quick else SIZES:
        for solver in SOLVERS:
            r = {"n_circumferential": n_c, "n_axial": n_a, "solver": solver, **measure(n_c, n_a, solver)}
            rows.append(r)
            fill = r.get("lu_nnz_over_model")
            print(f"{r['nodes']:>8d} {solver:>6s} {r['estimate_MB']:>12.1f} {r['peak_MB']:>9.1f} "
                  f"{r['ratio']:>6.2f} {'-' if fill is None else f'{fill:.2f}':>15s}", flush=True)
    housing = []
    print(f"\n{'housing':>14s} {'free dofs':>9s} {'loaded':>6s} {'estimate MB':>12s} {'peak MB':>9s} "
          f"{'ratio':>6s} {'LU nnz / model':>15s}")
    for name in HOUSING_MESHES_QUICK if args.quick else HOUSING_MESHES:
        r = {"mesh": name, **measure_housing(name)}
        housing.append(r)
        print(f"{name:>14s} {r['free_dofs']:>9d} {r['loaded_dofs']:>6d} {r['estimate_MB']:>12.1f} "
              f"{r['peak_MB']:>9.1f} {r['ratio']:>6.2f} {r['lu_nnz_over_model']:>15.2f}", flush=True)
    issue = issue_estimate()
    print(f"{ISSUE_NODES} nodes (estimate only): direct {issue['direct_MB'] / 1e3:.2f} GB, "
          f"AMG {issue['amg_MB'] / 1e3:.2f} GB")
    sys.path.insert(0, str(HERE))
    from bench_reynolds import environment, write_json

    write_json(OUTPUT / f"bench_memory{'_quick' if args.quick else ''}.json",
               {"environment": environment(), "rows": rows, "housing": housing,
                "issue_film": issue})
    return rows


if __name__ == "__main__":
    main()
