"""ehdfem beside ROSS on the same plain bearing: wall time and the answer (load, attitude angle).

The bearing is the classical finite-bearing table case: L/D = 1 (D = L = 0.1 m),
radial clearance c = 0.1 mm, 10 mPa s, omega = 100 rad/s, eccentricity ratio 0.6,
a full 360 deg film. Raimondi and Boyd (1958) give S = (R/c)^2 eta N / P = 0.121 and
the attitude angle 50.58 deg for it (Swift-Stieber film end; ``tests/test_bearing.py``
checks ehdfem against the same values). ehdfem's bearing has a full-width supply
line of zero gauge pressure at h_max (the tables' set-up); it changes nothing in the
linear problem, whose solution is zero there by symmetry.

Solvers, each at the journal position prescribed (eccentricity ratio 0.6) on the
same node grid: ehdfem's n_circ x n_axial P1 mesh has n_circ x (n_axial + 1)
distinct nodes; ROSS ``FluidFlow(nz=n_axial + 1, ntheta=n_circ + 1)`` has the same
nodes (its first and last column coincide); ROSS ``PlainJournal`` has
n_circ x n_axial finite volumes.

* ``ross_fluidflow``: ``ross.bearings.fluid_flow.FluidFlow`` (isothermal finite
  differences; the linear Reynolds solution with the negative pressures clipped
  to zero afterwards, i.e. half-Sommerfeld/Guembel), built with the eccentricity
  and an attitude angle (it only orients the grid) and solved at construction,
  then ``calculate_oil_film_force(..., force_type="numerical")``. Timed: both.
* ``ross_plainjournal``: ``ross.bearings.plain_journal.PlainJournal`` with its
  thermal model neutralised: a lubricant of the same viscosity at both of its
  reference temperatures (so the viscosity does not depend on temperature) and a
  groove mixing factor 1 (the inflow is always at the reference temperature). It
  has no public call at a prescribed position: the object is built in the setup
  (untimed: numba compilation, its own load equilibrium by Nelder-Mead and the
  dynamic coefficients) and the timed call is its ``_forces([0.6, pi], omega)``,
  the force at the prescribed position (one pad of 360 deg starting at h_max;
  pressures clipped at zero as well).
* ``ehdfem_jfo``: ``film_mesh`` + ``solve_film(cavitation="jfo")``, the
  mass-conserving model. Timed: both (the mesh is built every time, as ROSS
  builds its grid every time).
* ``ehdfem_jfo_kept_mesh``: ``solve_film(cavitation="jfo")`` on a mesh built in the
  setup and kept between the repetitions, as a study that solves one film many times
  keeps it (its P1 operators, patterns, orders and the nested start's coarse level
  stay with it; the warm-up call builds them). Timed: the solve.
* ``ehdfem_swift_stieber``: the same with ``cavitation="reynolds"``.
* ``ehdfem_guembel``: the same with ``cavitation="none"`` and the force
  integrated over the positive part of the pressure: ROSS's model, for a
  like-for-like check of the discretisations.

Per FluidFlow grid the comparison rows also give the cheapest ehdfem JFO grid whose
load and attitude errors are both at most FluidFlow's there, and the CPU time ratio
to it (``ross_over_ehdfem_jfo_as_accurate_cpu``): the speed at an equally good answer.

The reference is ehdfem's grid-converged JFO answer: Richardson extrapolation of
the load and the attitude angle from three meshes (120 x 40, 240 x 80,
480 x 160; ``--quick``: 60 x 20, 120 x 40, 240 x 80) with the observed order; the
finest mesh if the three are not in the asymptotic range (the JSON/CSV say which).

ROSS is a benchmark-only dependency (README.md): install it into
``studies/benchmarks/.venv-ross`` and run this with that interpreter. Without it the
ROSS rows are "skipped" with the reason, the ehdfem rows still run.

    studies/benchmarks/.venv-ross/bin/python studies/benchmarks/bench_ross.py [--quick]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import ehdfem as ef  # noqa: E402
from ehdfem.ehd.instant import force_functionals  # noqa: E402

R, C, L, MU, OMEGA, EPS = 0.05, 1e-4, 0.1, 0.01, 100.0, 0.6
#: Raimondi and Boyd (1958), L/D = 1, eps = 0.6 (three digits in S, 0.01 deg in the angle)
RB_SOMMERFELD, RB_ATTITUDE_DEG = 0.121, 50.58
GRIDS = [(30, 10), (60, 20), (120, 20), (120, 40), (180, 60), (240, 80)]  # 120 x 20: the small-film case
#: FluidFlow's dense N x N system takes 3.3 GB and about 20 s at 240 x 80: fewer repeats there
FLUIDFLOW_BIG = 15_000
GRIDS_QUICK = [(30, 10), (60, 20)]
PJ_GRIDS = [(30, 10), (60, 20), (120, 40)]
PJ_GRIDS_QUICK = [(30, 10), (60, 20)]
REF_GRIDS = [(120, 40), (240, 80), (480, 160)]
REF_GRIDS_QUICK = [(60, 20), (120, 40), (240, 80)]
VENV_PYTHON = HERE / ".venv-ross" / "bin" / "python"


def bearing():
    geom = ef.BearingGeometry(diameter=2 * R, width=L, radial_clearance=C,
                              supply=[ef.SupplyGroove(angle=np.pi, arc_width=1e-3, pressure=0.0)])
    return geom, ef.Lubricant.newtonian(viscosity=MU)


def sommerfeld(load):
    """S = (R/c)^2 eta N / P with N in rev/s and P = W / (L D)."""
    return (R / C) ** 2 * MU * (OMEGA / (2 * np.pi)) / (load / (L * 2 * R))


def rb_load():
    return (R / C) ** 2 * MU * (OMEGA / (2 * np.pi)) * (L * 2 * R) / RB_SOMMERFELD


def answer(force, ecc_dir=(1.0, 0.0)):
    """(load N, attitude deg): |F|, and the angle between the eccentricity and the load -F."""
    f = np.asarray(force, dtype=float)
    w = float(np.hypot(*f))
    cosang = float(-(f @ np.asarray(ecc_dir)) / w)
    return w, float(np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0))))


def ehdfem_solve(n, cavitation, mesh=None):
    """film_mesh + solve_film at eps = 0.6 towards +X (``mesh``: solve on it, kept by the
    caller); (load, attitude, dofs, its)."""
    geom, oil = bearing()
    mesh = ef.film_mesh(geom, *n) if mesh is None else mesh
    model = "none" if cavitation == "guembel" else cavitation
    sol = ef.solve_film(mesh, geom, oil, eccentricity=(EPS * C, 0.0), speed=OMEGA, cavitation=model)
    force = sol.force
    if cavitation == "guembel":
        p = np.asarray(sol.pressure)
        fmat = force_functionals(mesh)
        if not np.allclose(fmat @ p, sol.force, rtol=1e-9, atol=1e-9 * np.abs(sol.force).max()):
            raise RuntimeError("force_functionals @ pressure does not reproduce sol.force")
        force = fmat @ np.maximum(p, 0.0)
    w, att = answer(force)
    return {"load_N": w, "attitude_deg": att, "sommerfeld": sommerfeld(w), "dofs": int(mesh.n_dofs),
            "newton_its": int(sol.history.iterations), "grid": f"{n[0]}x{n[1]}"}


@contextlib.contextmanager
def _quiet():
    """ROSS's dependencies print (REFPROP notices) and warn at import and in curve fits."""
    buf = io.StringIO()
    with warnings.catch_warnings(), contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        warnings.simplefilter("ignore")
        yield


def ross_available() -> tuple[bool, str]:
    try:
        with _quiet():
            import ross  # noqa: F401
            from ross.bearings.fluid_flow import FluidFlow  # noqa: F401
    except Exception as err:  # noqa: BLE001 - any import failure means "not here"
        hint = (f"run with {VENV_PYTHON}" if VENV_PYTHON.exists() else
                "install it: see studies/benchmarks/README.md (.venv-ross)")
        return False, f"ROSS not importable in {sys.executable} ({type(err).__name__}: {err}); {hint}"
    import ross

    return True, f"ross {ross.__version__}"


def ross_fluidflow(n):
    from ross.bearings.fluid_flow import FluidFlow
    from ross.bearings.fluid_flow_coefficients import calculate_oil_film_force

    with _quiet():
        ff = FluidFlow(n[1] + 1, n[0] + 1, L, OMEGA, 0.0, 0.0, R, R + C, MU, 860.0,
                       attitude_angle=np.radians(RB_ATTITUDE_DEG), eccentricity=EPS * C)
        fr, ft, _, _ = calculate_oil_film_force(ff, force_type="numerical")
    w = float(np.hypot(fr, ft))
    return {"load_N": w, "attitude_deg": float(np.degrees(np.arctan2(ft, fr))),
            "sommerfeld": sommerfeld(w), "dofs": int(n[0] * (n[1] + 1)),
            "grid": f"nz {n[1] + 1} x ntheta {n[0] + 1}"}


def plainjournal_setup(n):
    ok, why = ross_available()
    if not ok:
        from harness import Skip

        raise Skip(why)
    from ross.bearings.plain_journal import PlainJournal

    oil = {"liquid_viscosity1": MU, "temperature1": 313.15, "liquid_viscosity2": MU,
           "temperature2": 373.15, "liquid_density": 860.0, "liquid_specific_heat": 1950.0,
           "liquid_thermal_conductivity": 0.15}
    with _quiet():
        pj = PlainJournal(n=0, axial_length=L, journal_radius=R, radial_clearance=C,
                          elements_circumferential=n[0], elements_axial=n[1], n_pad=1,
                          pad_arc_length=360, preload=0, geometry="circular",
                          reference_temperature=50.0, frequency=[OMEGA], fxs_load=-rb_load(),
                          fys_load=0.0, groove_factor=[1.0], lubricant=oil,
                          initial_guess=[EPS, np.pi], method="perturbation",
                          operating_type="flooded")
    if abs(pj.reference_viscosity / MU - 1) > 1e-6:
        raise RuntimeError(f"PlainJournal viscosity {pj.reference_viscosity} is not {MU}")
    return pj


def plainjournal_run(pj, n):
    with _quiet():
        fx, fy = pj._forces([EPS, np.pi], OMEGA)
    w, att = answer((fx, fy), ecc_dir=(-1.0, 0.0))  # journal displaced to -X (h_max at theta 0)
    # the force the film exerts on the journal: ROSS's Fhx is + for a journal at -X
    return {"load_N": w, "attitude_deg": att, "sommerfeld": sommerfeld(w),
            "dofs": int(n[0] * n[1]), "grid": f"{n[1]} x {n[0]} volumes"}


def _ross_case(n):
    def setup():
        ok, why = ross_available()
        if not ok:
            from harness import Skip

            raise Skip(why)
        return n

    return setup, ross_fluidflow


def benchmarks(quick: bool):
    """ROSS FluidFlow / PlainJournal and ehdfem on the same bearing and grids (harness.py)."""
    from harness import Benchmark

    out = []
    show = ("grid", "load_N", "attitude_deg")
    for n in GRIDS_QUICK if quick else GRIDS:
        setup, run = _ross_case(n)
        big = (n[0] + 1) * (n[1] + 1) > FLUIDFLOW_BIG
        out.append(Benchmark("ross_fluidflow", f"L/D=1 eps=0.6 {n[0]}x{n[1]}", run, setup=setup,
                             repeats=2 if big else 3, warmup=False if big else None, show=show,
                             note="FluidFlow(...) with the eccentricity (solves at construction) + "
                                  "calculate_oil_film_force(numerical)"))
        for cav in ("jfo", "swift_stieber", "guembel"):
            model = {"swift_stieber": "reynolds"}.get(cav, cav)
            out.append(Benchmark(f"ehdfem_{cav}", f"L/D=1 eps=0.6 {n[0]}x{n[1]}",
                                 (lambda _s, n=n, m=model: ehdfem_solve(n, m)), repeats=5,
                                 show=(*show, "newton_its") if cav != "guembel" else show,
                                 note="film_mesh + solve_film (mesh built in every repetition)"))
        out.append(Benchmark("ehdfem_jfo_kept_mesh", f"L/D=1 eps=0.6 {n[0]}x{n[1]}",
                             (lambda mesh, n=n: ehdfem_solve(n, "jfo", mesh)),
                             setup=(lambda n=n: ef.film_mesh(bearing()[0], *n)), repeats=5,
                             show=(*show, "newton_its"),
                             note="solve_film on a mesh built in the setup and kept"))
    for n in PJ_GRIDS_QUICK if quick else PJ_GRIDS:
        out.append(Benchmark("ross_plainjournal", f"L/D=1 eps=0.6 {n[0]}x{n[1]}",
                             (lambda pj, n=n: plainjournal_run(pj, n)),
                             setup=(lambda n=n: plainjournal_setup(n)), repeats=3, show=show,
                             note="thermal model neutralised; setup builds the object (untimed); "
                                  "timed: _forces at eps 0.6"))
    out[0].note += "; reference grids " + ", ".join(
        f"{a}x{b}" for a, b in (REF_GRIDS_QUICK if quick else REF_GRIDS))
    _QUICK[0] = quick
    return out


_QUICK = [False]  # the mode of the last benchmarks() call, for finalize()


def reference(quick: bool) -> dict:
    """ehdfem's grid-converged JFO load and attitude angle (Richardson, observed order)."""
    grids = REF_GRIDS_QUICK if quick else REF_GRIDS
    sols = [ehdfem_solve(n, "jfo") for n in grids]
    out = {"grids": "/".join(s["grid"] for s in sols)}
    for key in ("load_N", "attitude_deg"):
        f1, f2, f3 = (s[key] for s in sols)
        d12, d23 = f1 - f2, f2 - f3
        order = np.log2(d12 / d23) if d12 * d23 > 0 and d23 != 0 else np.nan
        if np.isfinite(order) and 0.8 <= order <= 3.5:
            out[key] = f3 - d23 / (2.0**order - 1.0)
            out[f"{key}_method"] = "richardson"
        else:
            out[key] = f3
            out[f"{key}_method"] = "finest grid"
        out[f"{key}_order"] = float(order)
        out[f"{key}_finest"] = f3
    out["sommerfeld"] = sommerfeld(out["load_N"])
    return out


def cheapest_as_accurate(target: dict, candidates: list[dict]) -> dict | None:
    """The candidate of least ``cpu`` whose load and attitude errors (``load_err``,
    ``att_err``) are both at most the target's in magnitude; None if there is none.
    The speed of a solver at an answer as good as another's: FluidFlow's answer is
    held against every ehdfem JFO grid."""
    ok = [c for c in candidates
          if abs(c["load_err"]) <= abs(target["load_err"]) and abs(c["att_err"]) <= abs(target["att_err"])]
    return min(ok, key=lambda c: c["cpu"]) if ok else None


def finalize(results):
    """Errors against the reference and Raimondi-Boyd; ROSS / ehdfem time ratios per grid."""
    from harness import Result

    mine = [r for r in results if r.status == "ok" and
            (r.name.startswith("ross_") or r.name.startswith("ehdfem_"))]
    if not mine:
        return []
    ref = reference(_QUICK[0])
    w_rb = rb_load()
    for r in mine:
        m = r.metrics
        m["load_err_vs_ref"] = m["load_N"] / ref["load_N"] - 1.0
        m["attitude_err_vs_ref_deg"] = m["attitude_deg"] - ref["attitude_deg"]
        m["load_err_vs_rb"] = m["load_N"] / w_rb - 1.0
        r.show = (*r.show, "load_err_vs_ref", "attitude_err_vs_ref_deg")
    rows = [Result.derived("ross_reference", "ehdfem JFO grid-converged", ref,
                           show=("load_N", "load_N_method", "attitude_deg", "sommerfeld", "grids")),
            Result.derived("ross_reference", "Raimondi-Boyd 1958", {
                "load_N": w_rb, "attitude_deg": RB_ATTITUDE_DEG, "sommerfeld": RB_SOMMERFELD,
                "load_err_vs_ref": w_rb / ref["load_N"] - 1.0,
                "attitude_err_vs_ref_deg": RB_ATTITUDE_DEG - ref["attitude_deg"]},
                show=("load_N", "attitude_deg", "load_err_vs_ref", "attitude_err_vs_ref_deg"))]
    by = {(r.name, r.case): r for r in mine}
    jfo_rows = [{"grid": j.metrics["grid"], "cpu": j.cpu_median, "load_err": j.metrics["load_err_vs_ref"],
                 "att_err": j.metrics["attitude_err_vs_ref_deg"]} for j in mine if j.name == "ehdfem_jfo"]
    for (name, case), r in by.items():
        if name != "ross_fluidflow" or ("ehdfem_jfo", case) not in by:
            continue
        j = by[("ehdfem_jfo", case)]
        g = by.get(("ehdfem_guembel", case))
        m = {"ross_over_ehdfem_jfo_wall": r.wall_median / j.wall_median,
             "ross_over_ehdfem_jfo_cpu": r.cpu_median / j.cpu_median,
             "ross_load_err_vs_ref": r.metrics["load_err_vs_ref"],
             "ehdfem_jfo_load_err_vs_ref": j.metrics["load_err_vs_ref"]}
        # the cheapest ehdfem JFO grid whose answer is at least as good as this FluidFlow one
        best = cheapest_as_accurate({"load_err": r.metrics["load_err_vs_ref"],
                                     "att_err": r.metrics["attitude_err_vs_ref_deg"]}, jfo_rows)
        if best is not None:
            m["ehdfem_jfo_as_accurate_grid"] = best["grid"]
            m["ross_over_ehdfem_jfo_as_accurate_cpu"] = r.cpu_median / best["cpu"]
        kept = by.get(("ehdfem_jfo_kept_mesh", case))
        if kept is not None:
            m["ross_over_ehdfem_jfo_kept_mesh_cpu"] = r.cpu_median / kept.cpu_median
        if g is not None:
            m["ross_vs_ehdfem_guembel_load"] = r.metrics["load_N"] / g.metrics["load_N"] - 1.0
        rows.append(Result.derived("ross_comparison", case, m))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="grids 30x10 and 60x20, coarser reference")
    ap.add_argument("--repeats", type=int, default=None)
    args = ap.parse_args(argv)
    import run_all

    return run_all.main([*(["--quick"] if args.quick else []), "--only", "ross_*", "ehdfem_*",
                         *(["--repeats", str(args.repeats)] if args.repeats else []),
                         "--csv", str(HERE / "output" / "bench_ross.csv")])


if __name__ == "__main__":
    main()
