"""Benchmark of the housing compliance: DOFs, factorisation, all right-hand sides, low rank.

Cases (shipped meshes, P2 tetrahedra, film 120 x 30 = 3720 dofs):

* ``ring``: the thick-walled steel ring (R 23.9 mm, R_o 40 mm, B 17.2 mm), free,
  rigid modes removed by inertia relief;
* ``rod``: the test rig's connecting-rod big end (steel rod and shell back, a
  0.3 mm AlSn-like lining E 70 GPa), clamped at the shank end.

For each it reports the housing's DOFs and bore nodes, the assembly (mesh read,
stiffness, mass) time, the SuperLU factorisation, the solve of all right-hand
sides (one per bore node or film dof, whichever is fewer), the checks, the
low-rank forms (eigen-decomposition of the dense C; randomised Nystrom with one
power iteration, which needs no dense C) with their errors and build times,
and for the ring the block-circulant form. It also tabulates the Lame error of
the plane-strain ring at the three refinements, P1 and P2, on a 192 x 32 film.

Run from the repository root::

    PYTHONPATH=. python studies/benchmarks/bench_compliance.py           # ~5-10 min
    PYTHONPATH=. python studies/benchmarks/bench_compliance.py --quick   # coarse meshes only

Writes ``studies/benchmarks/output/bench_compliance[_quick].json``. Not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import scipy
from scipy.sparse.linalg import eigsh

import ehdfem as ef
from ehdfem.structure.compliance import (
    compliance_matrix,
    randomized_low_rank,
    ring_compliance,
)
from ehdfem.structure.housing import STEEL, ElasticMaterial, Support, load_housing

HERE = Path(__file__).resolve().parent
OUTPUT = HERE / "output"
MESHES = HERE.parents[1] / "meshes"

R_I, R_O, WIDTH = 23.9e-3, 40e-3, 17.2e-3
GEOM = ef.BearingGeometry(diameter=2 * R_I, width=WIDTH, radial_clearance=24e-6)
LINING = ElasticMaterial(E=70e9, nu=0.33, density=2800.0)


def housing_of(case: str, mesh: str, order: int = 2):
    if case == "ring":
        return load_housing(MESHES / f"{mesh}.msh", STEEL, order=order)
    mats = {"rod": STEEL, "back": STEEL, "lining": LINING}
    return load_housing(MESHES / f"{mesh}.msh", mats, supports=(Support("shank_end"),),
                        order=order)


def half_cosine(film, p0=1e6, phi0=np.pi / 2):
    return p0 * np.maximum(np.cos(film.phi - phi0), 0.0) * film.lumped_mass()


def bench_case(case: str, mesh: str, film, n_modes: int) -> dict:
    t0 = time.perf_counter()
    h = housing_of(case, mesh)
    t_load = time.perf_counter() - t0
    C = compliance_matrix(h, film, use_cache=False)
    f = half_cosine(film)
    u = C.apply(f)
    t0 = time.perf_counter()
    lr = C.low_rank(n_modes)  # includes the full eigen-decomposition of C
    t_eig = time.perf_counter() - t0
    k1 = C.modes_for(1e-2)
    rl = randomized_low_rank(h, film, n_modes, power_iterations=1, seed=0)
    # spectral norm of the symmetric difference by Lanczos (a dense SVD would dominate)
    D = C.matrix - rl.matrix
    spec_rl = abs(eigsh(D, k=1, which="LM", return_eigenvectors=False)[0]) / C.max_eigenvalue
    t0 = time.perf_counter()
    for _ in range(100):
        C.apply(f)
    t_dense = (time.perf_counter() - t0) / 100
    t0 = time.perf_counter()
    for _ in range(100):
        lr.apply(f)
    t_lr = (time.perf_counter() - t0) / 100
    row = {
        "case": case, "mesh": mesh, "order": h.order, "n_dofs": h.n_dofs,
        "n_bore_nodes": int(h.bore_nodes.size), "n_film_dofs": film.n_dofs,
        "free_rigid_modes": int(h.free_modes.shape[1]),
        "load_assemble_s": t_load, "factorize_s": C.info.factorize_time,
        "route": C.info.route, "n_solves": C.info.n_solves, "solve_all_s": C.info.solve_time,
        "check_s": C.info.check_time, "symmetry_error": C.symmetry_error,
        "min_eigenvalue": C.min_eigenvalue, "max_eigenvalue": C.max_eigenvalue,
        "n_modes": n_modes, "eigh_low_rank_s": t_eig, "eigh_spectral_error": lr.error,
        "eigh_action_error": float(np.linalg.norm(lr.apply(f) - u) / np.linalg.norm(u)),
        "modes_for_1pct": k1,
        "nystrom_s": rl.build_time, "nystrom_solves": 2 * (n_modes + 10) + 4 * 8,
        "nystrom_error_estimate": rl.error, "nystrom_spectral_error": float(spec_rl),
        "nystrom_action_error": float(np.linalg.norm(rl.apply(f) - u) / np.linalg.norm(u)),
        "apply_dense_ms": 1e3 * t_dense, "apply_low_rank_ms": 1e3 * t_lr,
        "mean_u_half_cosine_m": float(film.lumped_mass() @ u / film.lumped_mass().sum()),
    }
    if case == "ring":
        rc = ring_compliance(h, film)
        t0 = time.perf_counter()
        for _ in range(100):
            rc.apply(f)
        row["circulant_build_s"] = rc.build_time
        row["circulant_apply_ms"] = 1e3 * (time.perf_counter() - t0) / 100
        row["circulant_action_error"] = float(np.linalg.norm(rc.apply(f) - u) / np.linalg.norm(u))
    return row


def lame_table(quick: bool) -> list[dict]:
    film = ef.film_mesh(GEOM, 192, 32)
    E, nu, p = 210e9, 0.3, 1e6
    exact = p * R_I * (1 + nu) / E * ((1 - 2 * nu) * R_I**2 + R_O**2) / (R_O**2 - R_I**2)
    sliding = (Support("end_neg", "z"), Support("end_pos", "z"))
    meshes = ["ring_coarse", "ring_medium"] + ([] if quick else ["ring_fine"])
    rows = []
    for order in (1, 2):
        for mesh in meshes:
            h = load_housing(MESHES / f"{mesh}.msh", ElasticMaterial(E, nu), supports=sliding,
                             order=order)
            B = h.sampling_operator(film)
            A = film.lumped_mass()
            ur = B @ h.factorize().solve(B.T @ (p * A))
            rows.append({"mesh": mesh, "order": order, "n_dofs": h.n_dofs,
                         "mean_error": float((A @ ur) / A.sum() / exact - 1.0),
                         "max_pointwise_error": float(np.abs(ur / exact - 1.0).max())})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="coarse meshes only")
    ap.add_argument("--modes", type=int, default=100, help="low-rank modes (default 100)")
    args = ap.parse_args(argv)
    film = ef.film_mesh(GEOM, 120, 30)
    cases = [("ring", "ring_coarse"), ("rod", "rod_coarse")]
    if not args.quick:
        cases += [("ring", "ring_fine"), ("rod", "rod_fine")]
    rows = []
    for case, mesh in cases:
        row = bench_case(case, mesh, film, args.modes)
        rows.append(row)
        print(f"done {case} {mesh}: {row['n_dofs']} dofs", flush=True)
    lame = lame_table(args.quick)

    head = (f"{'case':5} {'mesh':12} {'dofs':>6} {'bore':>5} {'solves':>6} {'load s':>7} "
            f"{'fact s':>7} {'solve s':>8} {'eig s':>6} {'err_k':>8} {'k(1%)':>5} "
            f"{'nys s':>6} {'nys err':>8}")
    print(f"\nfilm 120 x 30 = {film.n_dofs} dofs, P2, {args.modes} modes")
    print(head)
    for r in rows:
        print(f"{r['case']:5} {r['mesh']:12} {r['n_dofs']:6d} {r['n_bore_nodes']:5d} "
              f"{r['n_solves']:6d} {r['load_assemble_s']:7.2f} {r['factorize_s']:7.2f} "
              f"{r['solve_all_s']:8.2f} {r['eigh_low_rank_s']:6.2f} "
              f"{r['eigh_spectral_error']:8.2e} {r['modes_for_1pct']:5d} {r['nystrom_s']:6.2f} "
              f"{r['nystrom_spectral_error']:8.2e}")
    for r in rows:
        extra = ""
        if "circulant_build_s" in r:
            extra = (f"; circulant build {r['circulant_build_s']:.2f} s, apply "
                     f"{r['circulant_apply_ms']:.2f} ms, action error "
                     f"{r['circulant_action_error']:.1e}")
        print(f"{r['case']} {r['mesh']}: asymmetry {r['symmetry_error']:.1e}, eigenvalues "
              f"[{r['min_eigenvalue']:.2e}, {r['max_eigenvalue']:.2e}] m/N, apply dense "
              f"{r['apply_dense_ms']:.2f} ms / low rank {r['apply_low_rank_ms']:.2f} ms, "
              f"action error eig {r['eigh_action_error']:.1e} nystrom "
              f"{r['nystrom_action_error']:.1e}{extra}")
    print("\nLame (plane strain ring, mean bore displacement, film 192 x 32)")
    print(f"{'mesh':12} {'order':>5} {'dofs':>6} {'mean err':>10} {'max err':>9}")
    for r in lame:
        print(f"{r['mesh']:12} {r['order']:5d} {r['n_dofs']:6d} {r['mean_error']:10.2e} "
              f"{r['max_pointwise_error']:9.2e}")

    OUTPUT.mkdir(parents=True, exist_ok=True)
    out = OUTPUT / f"bench_compliance{'_quick' if args.quick else ''}.json"
    meta = {"python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "cpus": os.cpu_count(),
            "machine": platform.machine(), "film": [120, 30]}
    out.write_text(json.dumps({"meta": meta, "cases": rows, "lame": lame}, indent=2))
    print(f"\nwrote {out}")


# --------------------------------------------------------------------------------------
# the run_all.py protocol (harness.py)
# --------------------------------------------------------------------------------------


def _build_case(case, mesh, n_film):
    def setup():
        return ef.film_mesh(GEOM, *n_film)

    def run(film):
        h = housing_of(case, mesh)
        C = compliance_matrix(h, film, use_cache=False)
        return {"housing_dofs": int(h.n_dofs), "film_dofs": int(film.n_dofs),
                "route": C.info.route, "n_solves": int(C.info.n_solves),
                "factorize_s": float(C.info.factorize_time), "solve_all_s": float(C.info.solve_time),
                "max_eigenvalue_m_per_N": float(C.max_eigenvalue)}

    return setup, run


def benchmarks(quick: bool):
    """The housing compliance build from the mesh file, no disk cache (harness.py)."""
    from harness import Benchmark

    n_film = (60, 16) if quick else (120, 30)
    cases = [("ring", "ring_coarse")] if quick else [("ring", "ring_coarse"), ("rod", "rod_coarse")]
    out = []
    for case, mesh in cases:
        setup, run = _build_case(case, mesh, n_film)
        out.append(Benchmark(
            "compliance_build", f"{mesh} P2, film {n_film[0]}x{n_film[1]}", run, setup=setup,
            repeats=3, show=("housing_dofs", "n_solves", "factorize_s"),
            note="load_housing (mesh read, assembly) + compliance_matrix(use_cache=False)"))
    return out


if __name__ == "__main__":
    main()
