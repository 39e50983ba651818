"""Benchmark of a periodic load cycle of the rigid test-rig bearing.

The test-rig bearing of ``studies/testrig`` (D 47.8 mm, B 17.2 mm, c 24 um, 5 mm
supply hole at phi = -90 deg with 3 bar, 8 mPa s) under a raised-cosine pulsating
load of 2-20 kN towards +Y at 80 Hz, 3000 rpm, quasi-static journal, JFO film:
:func:`ehdfem.ehd.load_cycle.run_load_cycle` from the static equilibrium at t = 0 until
the cycle is periodic (``periodic_tol``, default 1e-4).

Measured: wall time of the static start and of every cycle, time per step, Newton
iterations per step (every cycle, and the periodic last one), cycles to
periodicity, sub-step retries, and where a step's time goes (assembly, LU
factorisation, the rest of Newton, the journal-position Jacobian columns, gap,
post-processing) from the exclusive times of the module-level functions the step
calls. One run per case: a cycle has hundreds of steps, which averages the noise.

Run from the repository root::

    PYTHONPATH=. python studies/benchmarks/bench_load_cycle.py          # 120 x 30, 180, 360 steps
    PYTHONPATH=. python studies/benchmarks/bench_load_cycle.py --quick  # 60 x 16, 90 steps
    PYTHONPATH=. python studies/benchmarks/bench_load_cycle.py --profile  # + cProfile listing

The running-in rig (``--rig``): one load cycle of ``studies/testrig/running_in.toml``, the
quick case of the README's main job (or the case file given: the main job's is
``studies/testrig/running_in_edge_zone_600.toml``) on the new shell, loaded with ``ehdfem.cases``: the elastic
shaft and connecting rod (their modes global unknowns of the film Newton), Roelands and
Dowson-Higginson oil with Cross thinning, Patir-Cheng flow factors, Greenwood-Tripp
contact. From the coupled static equilibrium at t = 0 (timed apart), one cycle of the
case's steps (``--mesh``/``--steps`` override the case's resolution) at the case's Newton
tolerance (``[running_in] newton_tol``, as the running-in runs them); per step the CPU
time, its Newton iterations and film assemblies, and the split of the steps' CPU time
(exclusive): film state (gap, viscosity, density), contact (Greenwood-Tripp), flow
factors, Reynolds assembly, LU factorisation, linear solves (the m + 1 right-hand sides
of the border), structure (the shaft's and housing's residual rows, gap fields and
contact rows: StructureBlock), the border's Schur complement (dense), the coupling's
Jacobian columns, the rest of Newton, and Python overhead (the rest)::

    PYTHONPATH=. python studies/benchmarks/bench_load_cycle.py --rig                    # 48 x 12, 24
    PYTHONPATH=. python studies/benchmarks/bench_load_cycle.py --rig --mesh 96 24 --steps 48

Writes ``studies/benchmarks/output/bench_load_cycle[_quick|_rig].json``. Not a test.
"""

from __future__ import annotations

import argparse
import copy
import cProfile
import inspect
import io
import os
import pstats
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from bench_reynolds import (  # noqa: E402
    OMEGA,
    OUTPUT,
    Instrument,
    blas_threads,
    environment,
    film_targets,
    format_table,
    testrig_bearing,
    write_json,
)

import ehdfem as ef  # noqa: E402
from ehdfem.ehd import load_cycle as transient  # noqa: E402
from ehdfem.ehd.load_cycle import LoadCycle, run_load_cycle  # noqa: E402

PEAK, MINIMUM, FREQUENCY = 20e3, 2e3, 80.0
PARTS = ("assembly", "lu_factor", "newton", "jacobian_q", "gap", "post")
RIG_CASE = HERE.parent / "testrig" / "running_in.toml"
#: the README's main job's case, at its converged resolution
MAIN_JOB_CASE = HERE.parent / "testrig" / "running_in_edge_zone_600.toml"
RIG_PARTS = ("film_state", "contact", "flow_factors", "viscosity", "assembly", "lu_factor",
             "linear_solve", "structure", "schur", "coupling_jacobian", "newton", "post")


def load_cycle():
    return LoadCycle.pulsating(peak=PEAK, minimum=MINIMUM, frequency=FREQUENCY, speed=OMEGA)


def _default_scheme():
    par = inspect.signature(run_load_cycle).parameters.get("scheme")
    return None if par is None else par.default


def _diff(after, before):
    out = {}
    for k, v in after.items():
        fields = ("calls", "inclusive", "exclusive", "exclusive_cpu")
        b = before.get(k, dict.fromkeys(fields, 0))
        out[k] = {f: v[f] - b[f] for f in fields}
    return out


def bench_cycle(n, n_steps, *, max_cycles, periodic_tol, scheme=None, profile=None):
    geom, oil = testrig_bearing()
    mesh = ef.film_mesh(geom, *n)
    cyc = load_cycle()
    steps = []  # (seconds, newton iterations) of every step
    snapshot = {}
    targets = film_targets() + [
        ("instant", transient, "solve_instant"),
        ("equilibrium", transient, "static_equilibrium"),
    ]
    orig_advance = transient._advance

    with Instrument(targets) as ins:

        def advance(*args, **kwargs):
            if not steps and "t" not in snapshot:  # the static start is over
                snapshot["t"] = time.perf_counter()
                snapshot["stats"] = copy.deepcopy(ins.stats)
            t0, c0 = time.perf_counter(), time.process_time()
            out = orig_advance(*args, **kwargs)
            steps.append((time.perf_counter() - t0, int(out[2]), time.process_time() - c0))
            return out

        transient._advance = advance
        try:
            if profile is not None:
                profile.enable()
            extra = {} if scheme is None else {"scheme": scheme}
            c0, t0 = time.process_time(), time.perf_counter()
            res = run_load_cycle(
                mesh,
                geom,
                oil,
                cyc,
                n_steps=n_steps,
                max_cycles=max_cycles,
                periodic_tol=periodic_tol,
                **extra,
            )
            total = time.perf_counter() - t0
            cpu_total = time.process_time() - c0
        finally:
            if profile is not None:
                profile.disable()
            transient._advance = orig_advance
    t_start = snapshot["t"] - t0
    cyc_stats = _diff(ins.stats, snapshot["stats"])
    secs = np.array([s[0] for s in steps])
    its = np.array([s[1] for s in steps])
    cpus = np.array([s[2] for s in steps])
    n_cyc = len(steps) // n_steps
    per_cycle = [float(secs[k * n_steps : (k + 1) * n_steps].sum()) for k in range(n_cyc)]
    its_cycle = [float(its[k * n_steps : (k + 1) * n_steps].mean()) for k in range(n_cyc)]
    t_steps = float(secs.sum())
    parts = {k: cyc_stats.get(k, {}).get("exclusive", 0.0) for k in PARTS}
    parts["other"] = t_steps - sum(parts.values())
    c_steps = float(cpus.sum())
    parts_cpu = {k: cyc_stats.get(k, {}).get("exclusive_cpu", 0.0) for k in PARTS}
    parts_cpu["other"] = c_steps - sum(parts_cpu.values())
    lu_calls = cyc_stats.get("lu_factor", {}).get("calls", 0)
    last = np.asarray(res.newton_iterations)[1:]
    return {
        "mesh": f"{n[0]}x{n[1]}",
        "dofs": mesh.n_dofs,
        "n_steps": n_steps,
        "dt": cyc.period / n_steps,
        "periodic_tol": periodic_tol,
        "cycles": int(res.cycles),
        "periodicity_residuals": list(res.periodicity_residuals),
        "mass_balance": float(res.mass_balance),
        "scheme": scheme or _default_scheme(),
        "wall_total": total,
        "cpu_total": cpu_total,
        "t_static_start": t_start,
        "t_cycles": per_cycle,
        "t_per_cycle_mean": float(np.mean(per_cycle)),
        "t_per_step_mean": float(secs.mean()),
        "cpu_per_cycle_mean": c_steps / max(n_cyc, 1),
        "cpu_per_step_mean": float(cpus.mean()),
        "t_per_step_median": float(np.median(secs)),
        "t_per_step_max": float(secs.max()),
        "newton_per_step_mean": float(its.mean()),
        "newton_per_step_max": int(its.max()),
        "newton_per_step_by_cycle": its_cycle,
        "newton_per_step_last_cycle": float(last.mean()),
        "newton_per_step_last_cycle_histogram": {
            int(k): int(v) for k, v in zip(*np.unique(last, return_counts=True), strict=True)
        },
        "t_per_newton_iteration": t_steps / max(int(its.sum()), 1),
        "lu_factorisations": int(lu_calls),
        "t_per_lu": parts["lu_factor"] / max(lu_calls, 1),
        "assemblies": int(cyc_stats.get("assembly", {}).get("calls", 0)),
        "solve_instant_calls": int(cyc_stats.get("instant", {}).get("calls", 0)),
        "extra_solve_instant_calls": int(cyc_stats.get("instant", {}).get("calls", 0)) - len(steps),
        "step_time_parts": parts,
        "step_time_fractions": {k: v / t_steps for k, v in parts.items()},
        "step_cpu_parts": parts_cpu,
        "step_cpu_fractions": {k: v / c_steps for k, v in parts_cpu.items()},
        "cpu_per_lu": parts_cpu["lu_factor"] / max(lu_calls, 1),
        "orbit_max_eccentricity_ratio": float(np.max(res.eccentricity_ratio)),
        "p_max": float(np.max(res.p_max)),
        "gap_min": float(np.min(res.gap_min)),
        "instrument_missing": ins.missing,
    }


def rig_targets():
    """Where a time step of the rig's elastic, mixed-lubrication load cycle spends its time."""
    from ehdfem import contact
    from ehdfem.ehd import instant
    from ehdfem.film import newton
    from ehdfem.linalg import solvers
    from ehdfem.structure.coupling import StructureBlock

    return [
        ("film_state", instant.BearingFilm, "state"),
        ("film_state", instant.BearingFilm, "pressure_jacobian"),
        ("contact", contact.ContactModel, "pressure_and_derivative"),
        ("contact", contact.ContactModel, "film_gap"),
        ("flow_factors", instant, "poiseuille_conductance"),
        ("flow_factors", instant, "shear_flow_factor_pc"),
        ("viscosity", instant.BearingFilm, "viscosity"),
        ("viscosity", instant.BearingFilm, "density"),
        ("viscosity", instant.BearingFilm, "_shear_thinning_slope"),
        ("viscosity", instant.BearingFilm, "_density_slope"),
        ("viscosity", instant.BearingFilm, "_relative_viscosity_slope"),
        ("assembly", instant, "assemble"),
        ("lu_factor", solvers, "factorize"),
        ("lu_factor", solvers, "BandLU"),  # the band LU of a narrow film
        ("linear_solve", solvers.LinearSolver, "solve"),
        ("structure", StructureBlock, "residual"),
        ("structure", StructureBlock, "gap"),
        ("structure", StructureBlock, "contact_jacobian"),
        ("schur", newton, "_bordered_solve"),
        ("coupling_jacobian", instant.FilmCoupling, "jacobians"),
        ("newton", newton, "solve_film_problem"),
        ("post", instant, "film_solution"),
    ]


def _rig_setup(case_path, n, n_steps):
    """The rig case's bearing, structure and operating point (the case's resolution
    unless ``n``/``n_steps`` are given)."""
    from dataclasses import replace

    from ehdfem.cases.build import bearing_from_case, contact_from_case, elastic_from_case
    from ehdfem.cases.kinds import load_case
    from ehdfem.ehd.options import FilmOptions

    case = load_case(case_path)
    if n is not None:
        mesh_sec = replace(case.mesh, n_circumferential=int(n[0]), n_axial=int(n[1]))
        case = replace(case, sections={**case.sections, "mesh": mesh_sec})
    geom, oil, mesh = bearing_from_case(case)
    elastic, _info = elastic_from_case(case, mesh)
    op = case.operating
    point = case.programme.build(op.temperature_C)[0]
    film = FilmOptions(temperature=op.temperature_C, ambient_pressure=op.ambient_pressure,
                       contact=contact_from_case(case), profile=np.zeros(mesh.n_dofs))
    ri = case.running_in
    return case, geom, oil, mesh, elastic, point, film, n_steps or ri.n_steps


def bench_rig_cycle(case_path=RIG_CASE, n=None, n_steps=None, *, predictor=True, profile=None,
                    cycles=1):
    """Load cycles of the running-in rig on the new shell (``cycles`` of them, the first from
    the static start), their steps timed and split; per cycle the CPU per step and the
    Newton iterations per step (a later cycle starts its steps from the cycle before)."""
    from ehdfem.ehd.instant import FilmCoupling, ehd_equilibrium
    from ehdfem.structure.coupling import StructureBlock

    case, geom, oil, mesh, elastic, point, film, n_steps = _rig_setup(case_path, n, n_steps)
    ri = case.running_in
    c0 = time.process_time()
    eq = ehd_equilibrium(mesh, geom, oil, point.cycle.load(0.0), point.cycle.speed(0.0), elastic,
                         cavitation=case.operating.cavitation, options=film)
    cpu_start = time.process_time() - c0
    steps, counts = [], {"assemblies": 0}
    orig_advance, orig_problem = transient._advance, FilmCoupling.problem

    def problem(self, *args, **kwargs):
        counts["assemblies"] += 1
        return orig_problem(self, *args, **kwargs)

    def advance(*args, **kwargs):
        a0, t0, c0 = counts["assemblies"], time.perf_counter(), time.process_time()
        out = orig_advance(*args, **kwargs)
        steps.append((time.perf_counter() - t0, time.process_time() - c0, int(out[2]),
                      counts["assemblies"] - a0))
        return out

    with Instrument(rig_targets()) as ins:
        transient._advance, FilmCoupling.problem = advance, problem
        try:
            if profile is not None:
                profile.enable()
            # periodic_tol as small as the Newton tolerance allows: every cycle asked for runs
            res = run_load_cycle(mesh, geom, oil, point.cycle, n_steps=n_steps,
                                 initial=eq.solution, elastic=elastic, max_cycles=cycles,
                                 require_periodic=False,
                                 periodic_tol=ri.periodic_tol if cycles == 1 else 1e-12,
                                 periodic_norm=ri.periodic_norm,
                                 step_refinement=ri.step_refinement,
                                 scheme=ri.scheme, cavitation=case.operating.cavitation,
                                 options=film, tol=ri.newton_tol,
                                 **({} if predictor else {"predictor": False}))
        finally:
            if profile is not None:
                profile.disable()
            transient._advance, FilmCoupling.problem = orig_advance, orig_problem
    secs, cpus, its, asm = (np.array([s[k] for s in steps]) for k in range(4))
    c_steps = float(cpus.sum())
    # per cycle (a sub-stepped step is one _advance call: the chunks are the cycles' steps)
    per_cycle = [{"cpu_per_step": float(cpus[k:k + n_steps].mean()),
                  "newton_per_step": float(its[k:k + n_steps].mean())}
                 for k in range(0, len(cpus), n_steps)]
    parts = {k: ins.exclusive(k, cpu=True) for k in RIG_PARTS}
    parts["python_other"] = c_steps - sum(parts.values())
    summary = res.summary()
    return {
        "case": str(case_path),
        "mesh": f"{case.mesh.n_circumferential}x{case.mesh.n_axial}",
        "dofs": int(mesh.n_dofs),
        "structural_unknowns": int(StructureBlock.cached(mesh, elastic, geom.radial_clearance).m),
        "n_steps": int(n_steps),
        "predictor": predictor,
        "cpu_static_start": cpu_start,
        "cpu_per_step_mean": float(cpus.mean()),
        "wall_per_step_mean": float(secs.mean()),
        "cpu_cycle": c_steps,
        "cycles": int(res.cycles),
        "periodicity_residuals": list(res.periodicity_residuals),
        "per_cycle": per_cycle,
        "newton_per_step": its.tolist(),
        "newton_per_step_mean": float(its.mean()),
        "assemblies_per_step_mean": float(asm.mean()),
        "lu_factorisations": int(ins.calls("lu_factor")),
        "cpu_per_lu": parts["lu_factor"] / max(ins.calls("lu_factor"), 1),
        "step_cpu_parts": parts,
        "step_cpu_fractions": {k: v / c_steps for k, v in parts.items()},
        "p_max": float(np.max(res.p_max)),
        "gap_min": float(np.min(res.gap_min)),
        "peak_asperity_pressure": float(np.max(res.peak_asperity_pressure)),
        "friction_power": float(summary["friction_power"]),
        "instrument_missing": ins.missing,
    }


RIG_COLUMNS = [
    ("mesh", "mesh", None),
    ("dofs", "dofs", "{:d}"),
    ("struct.", "structural_unknowns", "{:d}"),
    ("steps", "n_steps", "{:d}"),
    ("cpu ms/step", lambda r: 1e3 * r["cpu_per_step_mean"], "{:.0f}"),
    ("its/step", "newton_per_step_mean", "{:.2f}"),
    ("assemblies/step", "assemblies_per_step_mean", "{:.1f}"),
    ("ms/LU", lambda r: 1e3 * r["cpu_per_lu"], "{:.2f}"),
    ("p_max Pa", "p_max", "{:.9e}"),
    ("gap_min m", "gap_min", "{:.9e}"),
    ("p_c max Pa", "peak_asperity_pressure", "{:.9e}"),
    ("friction W", "friction_power", "{:.9e}"),
]


def _run_rig(args):
    """The ``--rig`` runs: one cycle per step count."""
    n = tuple(args.mesh) if args.mesh else None
    out_path = args.out or OUTPUT / "bench_load_cycle_rig.json"
    result = {"benchmark": "bench_load_cycle --rig", "environment": environment(),
              "settings": {"case": str(args.rig), "mesh": n, "steps": args.steps,
                           "predictor": not args.no_predictor, "blas_threads": args.blas_threads,
                           "allocator": args.allocator},
              "runs": []}
    for ns in args.steps or [None]:
        prof = cProfile.Profile() if args.profile else None
        r = bench_rig_cycle(args.rig, n, ns, predictor=not args.no_predictor, profile=prof,
                            cycles=args.cycles)
        result["runs"].append(r)
        if prof is not None:
            buf = io.StringIO()
            pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(30)
            ppath = out_path.with_name(f"{out_path.stem}_{r['mesh']}_profile.txt")
            ppath.parent.mkdir(parents=True, exist_ok=True)
            ppath.write_text(buf.getvalue())
        write_json(out_path, result)
    runs = result["runs"]
    print(format_table(runs, RIG_COLUMNS, title="\none load cycle of the running-in rig, new shell"))
    print(format_table(
        runs, [("steps", "n_steps", "{:d}")]
        + [(k, (lambda r, k=k: 100 * r["step_cpu_fractions"][k]), "{:.0f}%")
           for k in (*RIG_PARTS, "python_other")],
        title="\nwhere a step's CPU time goes (exclusive)"))
    for r in runs:
        if len(r["per_cycle"]) > 1:
            per_lu = max(r["cpu_per_lu"], 1e-300)
            print(f"\nper cycle ({r['n_steps']} steps; the first from the static start):")
            for k, c in enumerate(r["per_cycle"]):
                print(f"  cycle {k + 1}: {1e3 * c['cpu_per_step']:.0f} ms CPU per step, "
                      f"{c['newton_per_step']:.2f} Newton its per step, about "
                      f"{c['cpu_per_step'] / per_lu:.0f} LU-equivalents; periodicity residual "
                      f"{r['periodicity_residuals'][k]:.1e}")
    result["environment"]["load_average_end"] = list(os.getloadavg())
    write_json(out_path, result)
    print(f"\nwrote {out_path}")
    return result


COLUMNS = [
    ("mesh", "mesh", None),
    ("dofs", "dofs", "{:d}"),
    ("steps", "n_steps", "{:d}"),
    ("cycles", "cycles", "{:d}"),
    ("start s", "t_static_start", "{:.2f}"),
    ("s/cycle", "t_per_cycle_mean", "{:.2f}"),
    ("cpu s/cycle", "cpu_per_cycle_mean", "{:.2f}"),
    ("ms/step", lambda r: 1e3 * r["t_per_step_mean"], "{:.1f}"),
    ("cpu ms/step", lambda r: 1e3 * r["cpu_per_step_mean"], "{:.1f}"),
    ("its/step", "newton_per_step_mean", "{:.2f}"),
    ("its/step last", "newton_per_step_last_cycle", "{:.2f}"),
    ("ms/it", lambda r: 1e3 * r["t_per_newton_iteration"], "{:.1f}"),
    ("ms/LU", lambda r: 1e3 * r["t_per_lu"], "{:.2f}"),
    ("retries", "extra_solve_instant_calls", "{:d}"),
    ("total s", "wall_total", "{:.1f}"),
    ("last resid.", lambda r: r["periodicity_residuals"][-1], "{:.1e}"),
    ("mass bal.", "mass_balance", "{:.1e}"),
]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="60 x 16 film, 90 steps")
    ap.add_argument(
        "--mesh",
        type=int,
        nargs=2,
        metavar=("N_CIRC", "N_AXIAL"),
        default=None,
        help="film mesh (default 120 30, quick 60 16)",
    )
    ap.add_argument(
        "--steps",
        type=int,
        nargs="+",
        default=None,
        help="steps per cycle, one run each (default 180 360, quick 90)",
    )
    ap.add_argument("--max-cycles", type=int, default=10)
    ap.add_argument("--periodic-tol", type=float, default=1e-4)
    ap.add_argument(
        "--scheme", default=None, help="time scheme passed to run_load_cycle (default: its own)"
    )
    ap.add_argument(
        "--profile",
        action="store_true",
        help="cProfile the first run; listing written next to the JSON",
    )
    ap.add_argument(
        "--blas-threads",
        type=int,
        default=1,
        help="the BLAS thread pools' size (threadpoolctl; 0: leave them as they are); default 1, "
             "as `ehdfem run` has it: an idle BLAS thread spinning beside the film's solves "
             "is counted in the CPU times",
    )
    ap.add_argument("--out", type=Path, default=None, help="JSON output file")
    ap.add_argument("--rig", type=Path, nargs="?", const=RIG_CASE, default=None,
                    help="one load cycle of the running-in rig's case file (default "
                         "studies/testrig/running_in.toml) on the new shell, its steps' CPU split")
    ap.add_argument("--cycles", type=int, default=1,
                    help="--rig: load cycles to run (the first from the static start, each later "
                         "one from the cycle before); default 1")
    ap.add_argument("--no-predictor", action="store_true",
                    help="--rig: start each step from the last one (run_load_cycle predictor=False)")
    ap.add_argument("--allocator", choices=("tuned", "system"), default="system",
                    help="tuned: ehdfem.linalg.memory.tune_allocator() first, as `ehdfem run` "
                         "does; system: glibc's defaults (default)")
    args = ap.parse_args(argv)
    if args.allocator == "tuned":
        from ehdfem.linalg.memory import tune_allocator

        tune_allocator()
    with blas_threads(args.blas_threads or None):
        return _run_rig(args) if args.rig is not None else _run(args)


def _run(args):
    n = tuple(args.mesh) if args.mesh else ((60, 16) if args.quick else (120, 30))
    step_counts = args.steps or ([90] if args.quick else [180, 360])
    out_path = args.out or OUTPUT / (
        "bench_load_cycle_quick.json" if args.quick else "bench_load_cycle.json"
    )
    result = {
        "benchmark": "bench_load_cycle",
        "quick": args.quick,
        "environment": environment(),
        "settings": {
            "load": f"pulsating {MINIMUM:g}-{PEAK:g} N towards +Y at {FREQUENCY:g} Hz",
            "speed_rad_s": OMEGA,
            "mesh": list(n),
            "steps": step_counts,
            "max_cycles": args.max_cycles,
            "periodic_tol": args.periodic_tol,
            "blas_threads": args.blas_threads,
        },
        "runs": [],
    }
    for ns in step_counts:
        print(f"load cycle {n[0]}x{n[1]}, {ns} steps ...", flush=True)
        r = bench_cycle(
            n,
            ns,
            max_cycles=args.max_cycles,
            periodic_tol=args.periodic_tol,
            scheme=args.scheme,
        )
        result["runs"].append(r)
        print(
            f"  {r['cycles']} cycles, {r['t_per_cycle_mean']:.2f} s per cycle, "
            f"{1e3 * r['t_per_step_mean']:.1f} ms per step, {r['newton_per_step_mean']:.2f} Newton "
            f"its per step",
            flush=True,
        )
        write_json(out_path, result)
    if args.profile:
        # a separate, untimed run: cProfile's overhead would distort the timed ones
        ns = step_counts[0]
        print(f"profiling one more run ({ns} steps) ...", flush=True)
        prof = cProfile.Profile()
        bench_cycle(
            n,
            ns,
            max_cycles=args.max_cycles,
            periodic_tol=args.periodic_tol,
            scheme=args.scheme,
            profile=prof,
        )
        buf = io.StringIO()
        st = pstats.Stats(prof, stream=buf)
        st.sort_stats("tottime").print_stats(30)
        st.sort_stats("cumulative").print_stats(40)
        ppath = out_path.with_name(out_path.stem + "_profile.txt")
        ppath.parent.mkdir(parents=True, exist_ok=True)
        ppath.write_text(buf.getvalue())
        result["profile_listing"] = str(ppath)
        print(f"  profile listing in {ppath}")
    runs = result["runs"]
    print(
        format_table(
            runs, COLUMNS, title="\nperiodic load cycle, rigid test-rig bearing (JFO, quasi-static)"
        )
    )
    print(
        format_table(
            runs,
            [("steps", "n_steps", "{:d}")]
            + [
                (k, (lambda r, k=k: 100 * r["step_cpu_fractions"][k]), "{:.0f}%")
                for k in (*PARTS, "other")
            ],
            title="\nwhere a step's CPU time goes (exclusive; newton = Newton minus LU and "
            "assembly)",
        )
    )
    for r in runs:
        print(
            f"  {r['n_steps']} steps: periodicity residual per cycle "
            + ", ".join(f"{v:.1e}" for v in r["periodicity_residuals"])
            + "; Newton its/step per cycle "
            + ", ".join(f"{v:.2f}" for v in r["newton_per_step_by_cycle"])
        )
    result["environment"]["load_average_end"] = (
        list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    )
    write_json(out_path, result)
    print(f"\nwrote {out_path}")
    return result


# --------------------------------------------------------------------------------------
# the run_all.py protocol (harness.py)
# --------------------------------------------------------------------------------------


def _cycle_run(n, n_steps):
    def setup():
        geom, oil = testrig_bearing()
        return ef.film_mesh(geom, *n), geom, oil

    def run(state):
        mesh, geom, oil = state
        res = run_load_cycle(mesh, geom, oil, load_cycle(), n_steps=n_steps, max_cycles=10,
                             periodic_tol=1e-4)
        its = np.asarray(res.newton_iterations)
        return {"dofs": int(mesh.n_dofs), "steps_per_cycle": n_steps, "cycles": int(res.cycles),
                "newton_its_per_step": float(its.mean()),
                "max_eccentricity_ratio": float(np.max(res.eccentricity_ratio)),
                "mass_balance": float(res.mass_balance)}

    return setup, run


def benchmarks(quick: bool):
    """One periodic load cycle of the rigid test-rig bearing, from the static start (harness.py)."""
    from harness import Benchmark

    n, steps = ((60, 16), 90) if quick else ((120, 30), 180)
    setup, run = _cycle_run(n, steps)
    wsetup, wrun = _cycle_run((60, 16), 90)
    note = (f"run_load_cycle: {MINIMUM / 1e3:g}-{PEAK / 1e3:g} kN at {FREQUENCY:g} Hz, 3000 rpm, "
            "static start + cycles until periodic to 1e-4 (all timed)")
    if not quick:
        note += "; warm-up: the 60x16, 90-step cycle"
    rig_n = (48, 12) if quick else None  # None: the case's own resolution
    rig_label = "48x12, 24 steps" if quick else "the case's resolution"

    def rig_run(case_file):
        r = bench_rig_cycle(case_file, rig_n)
        return {"mesh": r["mesh"], "n_steps": r["n_steps"],
                "structural_unknowns": r["structural_unknowns"],
                "cpu_per_step_ms": 1e3 * r["cpu_per_step_mean"],
                "newton_per_step": r["newton_per_step_mean"],
                "assemblies_per_step": r["assemblies_per_step_mean"],
                "lu_per_step": r["lu_factorisations"] / r["n_steps"],
                "cpu_per_lu_ms": 1e3 * r["cpu_per_lu"],
                "cpu_static_start_s": r["cpu_static_start"],
                "step_cpu_fractions": r["step_cpu_fractions"]}

    out = [Benchmark("load_cycle", f"testrig {n[0]}x{n[1]}, {steps} steps", run, setup=setup,
                     warmup=None if quick else (lambda _state: wrun(wsetup())), repeats=3,
                     show=("cycles", "newton_its_per_step"), note=note)]
    # the README's main job's case and its quick case (the quick suite: the quick case at 48 x 12)
    rigs = [(RIG_CASE, "the README main job's quick case")]
    if not quick:
        rigs.insert(0, (MAIN_JOB_CASE, "the README main job's case"))
    for case_file, what in rigs:
        out.append(Benchmark(
            "load_cycle_rig", f"studies/testrig/{case_file.name}, {rig_label}", rig_run,
            setup=lambda f=case_file: f, warmup=False, repeats=1,
            show=("mesh", "cpu_per_step_ms", "newton_per_step", "structural_unknowns"),
            note=f"one load cycle of {what} on the new shell (shaft, rod modes, Roelands, flow "
                 "factors, contact) from its static start; timed: case set-up (compliance from "
                 "the cache), static start and cycle; cpu_per_step_ms is the steps' own CPU"))
    return out


def finalize(results):
    """Time per cycle and per step (the timed run includes the static start)."""
    for r in results:
        if r.name == "load_cycle" and r.status == "ok":
            steps = r.metrics["cycles"] * r.metrics["steps_per_cycle"]
            r.metrics["cpu_per_step_s"] = r.cpu_median / steps
            r.metrics["wall_per_step_s"] = r.wall_median / steps
            r.show = (*r.show, "cpu_per_step_s")
    return []


if __name__ == "__main__":
    main()
