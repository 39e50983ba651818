"""The runners of the case kinds: solve a validated case, write its files, return its results.

:data:`RUNNERS` maps a kind to ``runner(case, out_dir, *, progress=False)`` returning
``(results, files)``: the results (SI, keys as in
:data:`ehdfem.cases.summary.RESULT_UNITS`) and the written files (label -> path);
``progress`` asks for a tqdm bar on stderr, and a runner without that keyword is
called as ``runner(case, out_dir)``. A new kind registers its sections with
:func:`ehdfem.cases.kinds.register_case_kind` and its runner here.
:func:`run_case` runs a case and writes its summary.json. The runners log; they
never print. Without matplotlib (the ``plot`` extra) a run writes its data,
summary.json and VTU files but no PNG figures, and says so in the log.
"""

from __future__ import annotations

import importlib.util
import inspect
import json
import logging
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm.auto import tqdm

from .. import nondim
from .. import plot as _plot
from .._validation import ConvergenceError
from ..ehd.instant import ehd_equilibrium, static_equilibrium
from ..ehd.load_cycle import CycleSettings, cycle_time_grid, metric_keys, run_load_cycle
from ..ehd.options import FilmOptions
from ..film.results import film_metrics
from ..io import (
    file_digest,
    fingerprint,
    save_solution,
    write_json,
    write_solution_series,
    write_vtu,
    write_vtu_series,
)
from ..linalg.threads import thread_budget
from ..running_in.checkpoint import CHECKPOINT_CASE_NAME, CheckpointMismatchError, open_case_checkpoint
from ..running_in.loop import running_in, save_profile
from ..running_in.summary import WORN_ZONE_THRESHOLD, step_history, summarize
from ..thermal import HeatBalanceResult, solve_heat_balance
from .build import (
    SolveError,
    bearing_from_case,
    contact_from_case,
    elastic_from_case,
    film_options_from_case,
    profile_from_case,
)
from .kinds import Case, case_path
from .schema import CaseError
from .summary import summary_dict

__all__ = [
    "RUNNERS",
    "SolveError",
    "run_case",
    "run_ehd",
    "run_load_cycle_case",
    "run_running_in_case",
    "run_static",
]

logger = logging.getLogger(__name__)

#: whether the PNG figures can be drawn (matplotlib is the optional 'plot' extra)
HAVE_MATPLOTLIB = importlib.util.find_spec("matplotlib") is not None


class _NoFile(tuple):
    """What a figure returns when matplotlib is missing: no file (and, iterated, no files)."""


class _Figures:
    """The drawing functions of :mod:`ehdfem.plot`, or, without matplotlib, stand-ins
    that draw nothing and return :class:`_NoFile` (left out of the ``files`` of a run)."""

    def __getattr__(self, name: str):
        fn = getattr(_plot, name)
        if HAVE_MATPLOTLIB:
            return fn
        return lambda *args, **kwargs: _NoFile()


plot = _Figures()


def _wrap_angle(a: float) -> float:
    """rad in [0, 2 pi)."""
    return float(np.mod(a, 2 * np.pi))


def run_static(case: Case, out_dir: Path, *, progress: bool = False) -> tuple[dict, dict]:
    """Static equilibrium of the rigid bearing at one operating point.

    With a ``[contact]`` section the asperities share the load (mixed lubrication).
    With ``[thermal] enabled = true`` the film runs at the effective temperature of the
    heat balance (:mod:`ehdfem.thermal`; one equilibrium per trial temperature, each
    started from the previous one). ``progress`` is accepted for the runner protocol
    (the static solve shows none).

    Returns
    -------
    results : dict
        Scalar (and small-vector) results, SI, keys as in :data:`ehdfem.cases.summary.RESULT_UNITS`.
    files : dict
        Label -> written path.
    """
    geom, oil, mesh = bearing_from_case(case)
    op = case.operating
    load = np.asarray(op.load, dtype=float)
    contact = contact_from_case(case)
    opts = film_options_from_case(case, mesh, contact)

    def solve(options, previous):
        start = None if previous is None else previous.eccentricity
        return static_equilibrium(mesh, geom, oil, load=load, speed=op.speed,
                                  cavitation=op.cavitation, initial_eccentricity=start,
                                  options=options)

    try:
        eq, heat = _solve_point(case, oil, opts, solve)
    except (ConvergenceError, ValueError) as err:
        raise SolveError(f"static equilibrium failed: {err}") from err
    sol = eq.solution
    results = eq.summary()
    results["equilibrium_iterations"] = len(eq.history) - 1
    results.update(_film_point_results(sol, mesh, geom, oil, op, load, _temperature_of(op, heat)))
    results.update(_thermal_results(heat))
    files = {}
    for path in plot.plot_film_maps(sol, out_dir, title=case.name):
        files[path.stem + "_map"] = path
    fields = ("pressure", "fill_fraction", "gap") + (
        () if contact is None else ("asperity_pressure",)
    )
    files["fields_vtu"] = write_vtu(out_dir / "film.vtu", sol, {n: getattr(sol, n) for n in fields})
    files["fields_npz"] = save_solution(out_dir / "film.npz", sol)
    return results, files


def _film_point_results(sol, mesh, geom, oil, op, load, temperature=None) -> dict:
    """Results of a film at one operating point beyond ``sol.summary()`` (as kind "static");
    ``temperature`` (degC): the film's, default ``op.temperature_C``."""
    temperature = op.temperature_C if temperature is None else temperature
    W = float(np.linalg.norm(load))
    k = int(np.argmax(sol.pressure))
    return {
        "applied_load": [float(v) for v in load],
        "speed": op.speed,
        "viscosity": float(oil.viscosity(temperature=temperature)),
        "specific_load": nondim.specific_load(geom, W),
        "sommerfeld_number": nondim.sommerfeld_number(
            geom, oil, speed=op.speed, load=W, temperature=temperature
        ),
        "friction_coefficient": sol.friction_force / W,
        "gap_min_phi": _wrap_angle(sol.gap_min_location[0] / geom.radius),
        "p_max_phi": _wrap_angle(mesh.phi[k]),
        "p_max_z": float(mesh.z[k]),
        "side_flow_per_edge": dict(sol.side_flow_per_edge),
    }


def run_ehd(case: Case, out_dir: Path, *, progress: bool = False) -> tuple[dict, dict]:
    """The elastic bearing at one operating point (:func:`ehdfem.ehd.instant.ehd_equilibrium`).

    Pressure, fill fraction, journal position, the shaft's bending ([shaft]) and the
    housing's deformation ([housing]) in one Newton, from the rigid equilibrium at a
    tenth of the load by continuation. With ``[contact]`` the asperities share the
    load; with ``[thermal] enabled = true`` the film runs at the effective temperature
    of the heat balance (one coupled solve per trial temperature, each started from
    the previous one). ``progress`` is accepted for the runner protocol (the solve
    shows none).

    Returns
    -------
    results : dict
        The static kind's results, the shaft deflection and housing displacement, SI.
    files : dict
        Label -> written path.
    """
    geom, oil, mesh = bearing_from_case(case)
    op = case.operating
    load = np.asarray(op.load, dtype=float)
    contact = contact_from_case(case)
    elastic, info = elastic_from_case(case, mesh)
    opts = film_options_from_case(case, mesh, contact)
    profile = opts.profile

    def solve(options, previous):
        return ehd_equilibrium(mesh, geom, oil, load, op.speed, elastic, cavitation=op.cavitation,
                               initial=previous, options=options)

    try:
        r, heat = _solve_point(case, oil, opts, solve)
    except (ConvergenceError, ValueError) as err:
        raise SolveError(f"EHD equilibrium failed: {err}") from err
    sol = r.solution
    W = float(np.linalg.norm(load))
    results = r.summary()
    results.update(
        {
            "attitude_angle": nondim.attitude_angle(load, r.eccentricity),
            "equilibrium_residual": float(np.linalg.norm(np.asarray(sol.force) + load) / W),
            **_film_point_results(sol, mesh, geom, oil, op, load, _temperature_of(op, heat)),
            "continuation": [[str(kind), float(v)] for kind, v in r.continuation],
            **_thermal_results(heat),
        }
    )
    if r.deflection is not None:
        results["shaft_deflection"] = {
            "z_stations": [float(v) for v in r.z_stations],
            "deflection_x": [float(v) for v in r.deflection[0]],
            "deflection_y": [float(v) for v in r.deflection[1]],
        }
    results.update(info)

    files = {}
    for path in plot.plot_film_maps(sol, out_dir, title=case.name, asperity=contact is not None):
        files[path.stem + "_map"] = path
    if r.deflection is not None:
        files["shaft_deflection_plot"] = plot.plot_shaft_deflection(
            r.z_stations,
            r.deflection,
            out_dir / "shaft_deflection.png",
            width=geom.width,
            title=f"{case.name}: shaft deflection at {W * 1e-3:.4g} kN",
        )
    fields = {n: getattr(sol, n) for n in ("pressure", "fill_fraction", "gap")}
    if contact is not None:
        fields["asperity_pressure"] = sol.asperity_pressure
    if r.displacement is not None:
        fields["housing_displacement"] = r.displacement
    if profile is not None:
        fields["profile"] = profile
    files["fields_vtu"] = write_vtu(out_dir / "film.vtu", sol, fields)
    files["fields_npz"] = save_solution(out_dir / "film.npz", sol)
    return results, files


# ---------------------------------------------------------------------------------------------
# the heat balance ([thermal])


def _heat_balance(case: Case, oil):
    """The case's :class:`ehdfem.thermal.HeatBalance`, or None ([thermal] absent or off)."""
    sec = case.sections.get("thermal")
    if sec is None or not sec.enabled:
        return None
    return sec.build(float(oil.density))


def _first_guess(case: Case, balance) -> float:
    """The first temperature of the iteration: ``operating.temperature_C`` (T_in + 10 K without)."""
    t = case.operating.temperature_C
    return balance.supply_temperature + 10.0 if t is None else float(t)


class _LastSolve:
    """``evaluate(T)`` of :func:`ehdfem.thermal.solve_heat_balance` for one operating point: the
    film solved at T (warm-started from the previous temperature's), kept as ``self.last``."""

    def __init__(self, options: FilmOptions, solve):
        self.options, self.solve, self.last = options, solve, None

    def __call__(self, temperature: float) -> tuple:
        options = replace(self.options, temperature=temperature)
        try:
            r = self.solve(options, self.last)
        except ConvergenceError:
            if self.last is None:
                raise
            logger.info("the warm-started solve at %.3f degC failed; solving from the start",
                        temperature)
            r = self.solve(options, None)
        self.last = r
        s = r.solution
        return s.friction_power, s.side_flow, s.supply_flow


def _solve_point(case: Case, oil, options: FilmOptions, solve):
    """``(result, heat)``: ``solve(options, previous)`` at the case's temperature
    (``heat`` None), or with [thermal] on at the effective temperature of the heat
    balance, each evaluation a full solve (``heat`` the HeatBalanceResult).

    Raises ConvergenceError (the temperatures and residuals in its message and
    ``history``) when the balance does not converge."""
    balance = _heat_balance(case, oil)
    if balance is None:
        return solve(options, None), None
    evaluate = _LastSolve(options, solve)
    try:
        heat = solve_heat_balance(balance, evaluate, _first_guess(case, balance))
    except ConvergenceError as err:
        raise ConvergenceError(f"heat balance: {err}", history=err.history) from err
    logger.info("heat balance: T_eff %.2f degC, T_out %.2f degC after %d film solves",
                heat.effective_temperature, heat.outlet_temperature, heat.iterations)
    return evaluate.last, heat


def _temperature_of(op, heat: HeatBalanceResult | None):
    """The film's temperature, degC: T_eff of the balance, else ``op.temperature_C``."""
    return op.temperature_C if heat is None else heat.effective_temperature


def _thermal_results(heat: HeatBalanceResult | None) -> dict:
    """The heat balance's results (none without [thermal])."""
    return {} if heat is None else heat.summary()


# ---------------------------------------------------------------------------------------------
# load cycles


# per-step arrays a CycleResult may carry beyond the ones of its summary() (a later
# transient.py may record them; picked up here when present)
_OPTIONAL_CYCLE_SERIES = (
    "peak_asperity_pressure",
    "asperity_load_share",
    "friction_torque_asperity",
)


def _cycle_mean(values, t) -> float:
    """Time average over the cycle (trapezoidal rule, as CycleResult.summary)."""
    v = np.asarray(values, dtype=float)
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def _snapshot_entry(sol, fraction, step, t, load, clearance, mesh) -> dict:
    e = np.asarray(sol.extras["eccentricity"], dtype=float)
    return {
        "fraction": float(fraction),
        "step": int(step),
        "time": float(t),
        "load": [float(v) for v in load],
        "eccentricity": [float(v) for v in e],
        "eccentricity_ratio": float(np.linalg.norm(e) / clearance),
        "p_max": float(sol.p_max),
        "p_max_phi": _wrap_angle(mesh.phi[int(np.argmax(sol.pressure))]),
        "gap_min": float(sol.gap_min),
        "gap_min_phi": _wrap_angle(sol.gap_min_location[0] / mesh.radius),
        "gap_min_z": float(sol.gap_min_z),
        "friction_torque": float(sol.friction_torque),
        "friction_power": float(sol.friction_power),
        "supply_flow": float(sol.supply_flow),
        "side_flow": float(sol.side_flow),
        "cavity_volume": float(sol.cavity_volume),
        "peak_asperity_pressure": float(sol.peak_asperity_pressure),
        "asperity_load_share": float(sol.asperity_load_share),
        **film_metrics(sol),
    }


# the kinds of the load-cycle results without a kind suffix (beside CycleResult.summary's)
_CYCLE_RESULT_KINDS = {
    "periodicity_residual": "run",
    "period": "input",
    "n_steps": "input",
    "time_step": "input",
    "speed": "input",
    "viscosity": "input",
    "load_max": "cycle_max",
    "load_min": "cycle_min",
    "eccentricity_ratio_min": "cycle_min",
    "gap_min_time": "cycle_min",
    "p_max_time": "cycle_max",
    "friction_torque_max": "cycle_max",
    "friction_power_max": "cycle_max",
    "cavity_volume": "cycle_mean",
    "mass_balance_residual": "cycle_integral",
    "newton_iterations_max": "cycle_max",
    # the runner writes the largest of the _OPTIONAL_CYCLE_SERIES (CycleResult.summary the mean)
    "friction_torque_asperity": "cycle_max",
}


@dataclass(frozen=True)
class _CycleRun:
    """A solved load-cycle case: the bearing, the cycle result and the snapshot instants."""

    case: Case
    geom: object
    oil: object
    mesh: object
    contact: object
    result: object
    period: float
    n: int
    dt: float
    snaps: list  # (fraction of the period, step, film solution)


def _solve_load_cycle(case: Case, progress: bool, temperature: float | None = None) -> _CycleRun:
    """Set up and run the load cycles of a case until they repeat (the film at
    ``temperature``, degC, default ``operating.temperature_C``)."""
    geom, oil, mesh = bearing_from_case(case)
    op = case.operating
    lc = case.load_cycle
    cycle = lc.build(op)
    contact = contact_from_case(case)
    period = float(cycle.period)
    n = lc.n_steps
    dt = period / n
    steps = lc.snapshot_steps
    # run_load_cycle keeps the film after steps 1..n; step 0 is step n of the periodic cycle
    requested = [(k if k > 0 else n) * dt for k in steps]
    if lc.step_refinement != 1.0:  # graded steps: the nearest of the graded levels
        try:
            times = cycle_time_grid(cycle, n, lc.step_refinement)
        except ValueError as err:
            raise SolveError(f"load_cycle.step_refinement: {err}") from err
        steps = tuple(int(np.argmin(np.abs(times[:-1] - f * period))) for f in lc.snapshot_fractions)
        if len(set(steps)) < len(steps):
            raise SolveError(f"load_cycle.snapshot_fractions {list(lc.snapshot_fractions)} fall on "
                             f"the graded time steps {list(steps)} (step_refinement="
                             f"{lc.step_refinement:g}): two on one step")
        requested = [float(times[k if k > 0 else n]) for k in steps]
    temperature = op.temperature_C if temperature is None else temperature
    film = FilmOptions(temperature=temperature, ambient_pressure=op.ambient_pressure,
                       contact=contact, profile=profile_from_case(case, mesh))
    try:
        res = run_load_cycle(
            mesh,
            geom,
            oil,
            cycle,
            n,
            max_cycles=lc.max_cycles,
            periodic_tol=lc.periodic_tol,
            periodic_norm=lc.periodic_norm,
            step_refinement=lc.step_refinement,
            mass=lc.journal_mass,
            cavitation=op.cavitation,
            snapshot_times=requested,
            progress=progress,
            scheme=lc.scheme,
            options=film,
        )
    except (ConvergenceError, ValueError) as err:
        raise SolveError(f"load cycle failed: {err}") from err
    snaps = []
    for frac, k, ts in zip(lc.snapshot_fractions, steps, requested, strict=True):
        sol = res.snapshots.get(float(ts))
        if sol is None:  # pragma: no cover - run_load_cycle keeps every requested step
            raise SolveError(f"load cycle: no film kept at t = {ts:g} s")
        snaps.append((frac, k, sol))
    return _CycleRun(case, geom, oil, mesh, contact, res, period, n, dt, snaps)


def _load_cycle_results(run: _CycleRun) -> dict:
    """The cycle scalars, the snapshot entries and the per-step history, SI."""
    res, op = run.result, run.case.operating
    summ = res.summary()
    history = summ.pop("history")
    for name in _OPTIONAL_CYCLE_SERIES:
        series = getattr(res, name, None)
        if series is not None:
            history[name] = np.asarray(series, dtype=float).tolist()
    t = np.asarray(res.time, dtype=float)
    W = np.linalg.norm(np.asarray(res.load, dtype=float), axis=1)
    results = {
        "cycles": int(res.cycles),
        "periodicity_residual": float(res.periodicity_residuals[-1]),
        "periodicity_residuals": [float(v) for v in res.periodicity_residuals],
        "period": run.period,
        "n_steps": run.n,
        "time_step": run.dt,
        "speed": op.speed,
        "viscosity": float(run.oil.viscosity(temperature=op.temperature_C)),
        "load_max": float(W.max()),
        "load_min": float(W.min()),
        "eccentricity_ratio": float(np.max(res.eccentricity_ratio)),
        "eccentricity_ratio_min": float(np.min(res.eccentricity_ratio)),
        "gap_min": summ["gap_min"],
        "gap_min_time": float(t[int(np.argmin(res.gap_min))]),
        "p_max": summ["p_max"],
        "p_max_time": float(t[int(np.argmax(res.p_max))]),
        "friction_torque": summ["friction_torque"],
        "friction_torque_max": float(np.max(res.friction_torque)),
        "friction_power": summ["friction_power"],
        "friction_power_max": float(np.max(res.friction_power)),
        "supply_flow": summ["supply_flow"],
        "side_flow": summ["side_flow"],
        "cavity_volume": _cycle_mean(res.cavity_volume, t),
        "mass_balance_residual": float(res.mass_balance),
        "newton_iterations_per_step": summ["newton_iterations_per_step"],
        "newton_iterations_max": int(np.max(res.newton_iterations)),
    }
    for name in _OPTIONAL_CYCLE_SERIES:
        if name in history:
            results[name] = float(np.max(history[name]))
    known = set(metric_keys())
    results.update({k: v for k, v in summ.items() if k in known})
    results["kinds"] = {k: v for k, v in {**summ["kinds"], **_CYCLE_RESULT_KINDS}.items()
                        if k in results}
    c = run.geom.radial_clearance
    results["snapshots"] = [
        _snapshot_entry(sol, frac, k, float(res.time[k]), res.load[k], c, run.mesh)
        for frac, k, sol in run.snaps
    ]
    results["history"] = history
    return results


def _series_files(index: Path, count: int) -> dict:
    """The files of a time series written by :func:`ehdfem.io.write_vtu_series` (label -> path)."""
    files = {}
    if index.suffix == ".pvd":
        for j in range(count):
            files[f"series_{j:04d}"] = index.with_name(f"{index.stem}_{j:04d}.vtu")
    elif index.with_suffix(".h5").is_file():
        files["series_h5"] = index.with_suffix(".h5")
    return files


def _write_snapshot_files(run: _CycleRun, out_dir: Path) -> dict:
    """Maps of the film at each snapshot instant, on common colour limits, and their series."""
    snaps, name = run.snaps, run.case.name
    files = {}
    limits = {
        "pressure": (0.0, max(float(sol.p_max) for *_, sol in snaps)),
        "gap": (
            min(float(sol.gap.min()) for *_, sol in snaps),
            max(float(sol.gap.max()) for *_, sol in snaps),
        ),
    }
    for frac, k, sol in snaps:
        label = f"t{k:04d}"
        head = f"{name}, t = {1e3 * run.result.time[k]:.3g} ms ({frac:g} T)"
        for path in plot.plot_film_maps(
            sol, out_dir / "snapshots", prefix=f"{label}_", title=head, limits=limits
        ):
            files[f"{path.stem}_map"] = path
    fields = ("pressure", "fill_fraction", "gap") + (
        () if run.contact is None else ("asperity_pressure",)
    )
    index = write_solution_series(
        out_dir / "cycle", [(float(run.result.time[k]), sol) for _, k, sol in snaps], fields=fields,
        field_data=film_metrics,
    )
    files["series"] = index
    files.update(_series_files(index, len(snaps)))
    return files


def _write_load_cycle_files(run: _CycleRun, history: dict, out_dir: Path) -> dict:
    """The orbit, the histories, the snapshot maps and series and the final film."""
    res, name = run.result, run.case.name
    files = {}
    marks = [(f"{frac:g} T", k) for frac, k, _ in run.snaps]
    files["orbit"] = plot.plot_orbit(
        res.eccentricity,
        run.geom.radial_clearance,
        out_dir / "orbit.png",
        time=np.asarray(res.time, dtype=float),
        marks=marks,
        load=res.load,
        title=f"{name}: journal orbit, {res.cycles} cycles to periodicity",
    )
    files["history_plot"] = plot.plot_cycle_history(
        history,
        out_dir / "history.png",
        marks=[float(res.time[k]) for _, k, _ in run.snaps],
        title=f"{name}: one load cycle, T = {1e3 * run.period:.4g} ms, {run.n} steps",
    )
    files["load_diagram"] = plot.plot_load_diagram(
        res.load,
        out_dir / "load_diagram.png",
        time=np.asarray(res.time, dtype=float),
        title=f"{name}: load diagram, T = {1e3 * run.period:.4g} ms",
    )
    files["extremes_plot"] = plot.plot_cycle_extremes(
        history,
        out_dir / "extremes.png",
        marks=[float(res.time[k]) for _, k, _ in run.snaps],
        title=f"{name}: smallest gap and peak pressures over the cycle, and where",
    )
    if run.snaps:
        files.update(_write_snapshot_files(run, out_dir))
    files["final_npz"] = save_solution(out_dir / "film_final.npz", res.final)
    return files


def run_load_cycle_case(case: Case, out_dir: Path, *, progress: bool = False) -> tuple[dict, dict]:
    """Load cycles of the rigid bearing until they repeat (:func:`ehdfem.ehd.load_cycle.run_load_cycle`).

    The film is saved at the steps nearest ``load_cycle.snapshot_fractions`` of the
    period; the one at t = 0 is the film at the end of the periodic cycle (t = T,
    the same state to ``periodic_tol``).
    With ``[thermal] enabled = true`` one effective temperature holds for the cycle:
    the one at which the cycle-mean friction power balances the cycle-mean outflow;
    each trial temperature runs the cycles to periodicity.

    Returns
    -------
    results : dict
        Cycle scalars, ``snapshots`` (one entry per saved instant) and ``history``
        (per-step arrays of length n_steps + 1), SI.
    files : dict
        Label -> written path.
    """
    run, heat = _solve_load_cycle_thermal(case, progress)
    results = _load_cycle_results(run)
    if heat is not None:
        results["viscosity"] = float(run.oil.viscosity(temperature=heat.effective_temperature))
        results.update(_thermal_results(heat))
    return results, _write_load_cycle_files(run, results["history"], out_dir)


class _CycleSolve:
    """``evaluate(T)`` for a load cycle: the cycles run to periodicity at T, and their
    cycle means of friction power, side and supply flow; the run kept as ``self.last``."""

    def __init__(self, case: Case, progress: bool):
        self.case, self.progress, self.last = case, progress, None

    def __call__(self, temperature: float) -> tuple:
        run = _solve_load_cycle(self.case, self.progress, temperature)
        self.last = run
        res = run.result
        t = np.asarray(res.time, dtype=float)
        return (_cycle_mean(res.friction_power, t), _cycle_mean(res.side_flow, t),
                _cycle_mean(res.supply_flow, t))


def _solve_load_cycle_thermal(case: Case, progress: bool):
    """``(run, heat)``: the load cycle at the case's temperature (``heat`` None) or, with
    [thermal] on, at the one effective temperature per cycle that balances the cycle-mean
    friction power with the cycle-mean outflow; each evaluation runs the cycles to
    periodicity at its temperature."""
    oil = case.lubricant.build(case.operating.temperature_C)
    balance = _heat_balance(case, oil)
    if balance is None:
        return _solve_load_cycle(case, progress), None
    evaluate = _CycleSolve(case, progress)
    try:
        heat = solve_heat_balance(balance, evaluate, _first_guess(case, balance))
    except ConvergenceError as err:
        raise SolveError(f"load cycle: heat balance failed: {err}") from err
    return evaluate.last, heat


# ---------------------------------------------------------------------------------------------
# running-in


def _peak_load(cycle, samples: int = 720):
    """The largest load of a cycle (sampled), N."""
    t = np.linspace(0.0, cycle.period, samples + 1)[:-1]
    W = np.array([cycle.load(tt) for tt in t])
    return W[int(np.argmax(np.linalg.norm(W, axis=1)))]


def _final_state(mesh, geom, oil, point, op, profile, contact, elastic, orbit=None):
    """The film at the largest load of ``point`` on ``profile``, quasi-static (None if it fails).

    ``orbit``: the last load cycle's states (:class:`~ehdfem.ehd.load_cycle.Orbit`); Newton
    starts from its state at the time level nearest the peak load, and from a cold start
    (load continuation) only if that does not converge. Measured on the main job: 0.4 s
    CPU against 20 s cold, the same state to 1e-9 (the Newton tolerance)."""
    load = _peak_load(point.cycle)
    speed = float(point.cycle.speed(0.0))
    temperature = op.temperature_C if point.temperature is None else point.temperature
    film = FilmOptions(temperature=temperature, ambient_pressure=op.ambient_pressure,
                       contact=contact, profile=profile)
    starts = [None]
    if orbit is not None and elastic is not None:
        n = len(orbit) - 1
        T = point.cycle.period
        k = int(np.argmin([np.linalg.norm(point.cycle.load(i * T / n) - load) for i in range(n + 1)]))
        starts.insert(0, orbit.point(k))
    for start in starts:
        try:
            if elastic is None:
                eq = static_equilibrium(mesh, geom, oil, load=load, speed=speed,
                                        cavitation=op.cavitation, options=film)
                return eq.solution, eq.eccentricity, load
            r = ehd_equilibrium(mesh, geom, oil, load, speed, elastic, cavitation=op.cavitation,
                                options=film, initial=start)
            return r.solution, r.eccentricity, load
        except (ConvergenceError, ValueError) as err:
            if start is not None:
                logger.info("the final state did not converge from the last cycle's state at peak "
                            "load (%s); solving it from a cold start", err)
                continue
            logger.warning(
                "the final state at peak load did not converge (%s); no final maps", err
            )
    return None


def _case_sections(case: Case) -> dict:
    """Per-section fingerprints (16 hex digits) of what a running-in result depends on.

    Left out: the case's name, description and assumptions, ``running_in.max_steps``
    and ``running_in.checkpoint`` (a resumed run may go further than the first),
    ``running_in.error_estimate`` (it reads a result, it does not change one), and
    ``mesh.memory_check`` and ``mesh.memory_fraction`` (they refuse a run, never change it). Files
    named by the case count by their content. ``housing.load_transfer`` counts only when it is
    not the default "nodal" (checkpoints written before the key existed resume).
    """
    d = case.to_dict()
    for name in ("case", "assumptions"):
        d.pop(name, None)
    ri = dict(d.get("running_in") or {})
    ri.pop("max_steps", None)
    ri.pop("checkpoint", None)
    ri.pop("error_estimate", None)
    d["running_in"] = ri
    if d.get("mesh"):  # the memory check does not change a result
        d["mesh"] = {k: v for k, v in d["mesh"].items() if not k.startswith("memory_")}
    geom = dict(d["geometry"])
    if geom.get("profile_file"):
        geom["profile_file"] = file_digest(case_path(case, geom["profile_file"]))
    d["geometry"] = geom
    if d.get("housing"):
        housing = dict(d["housing"])
        housing["mesh"] = file_digest(case_path(case, housing["mesh"]))
        if housing.get("load_transfer") == "nodal":  # the default: the fingerprints of before
            del housing["load_transfer"]
        d["housing"] = housing
    return {name: fingerprint(sec)[:16] for name, sec in sorted(d.items())}


@dataclass
class _RunningInSetup:
    """What a running-in case describes, built once before the steps."""

    geom: object
    oil: object
    mesh: object
    contact: object
    elastic: object
    info: dict
    profile0: np.ndarray | None
    points: tuple
    criteria: object
    checkpoint: Path | None
    resumed: int
    orbit: object = None  # the last step's load cycle (Orbit): the final state's Newton start


def _set_up_running_in(case: Case, out_dir: Path) -> _RunningInSetup:
    """The bearing, structure, programme and criteria of a case, and its checkpoint."""
    geom, oil, mesh = bearing_from_case(case)
    contact = contact_from_case(case)
    elastic, info = elastic_from_case(case, mesh)
    profile0 = profile_from_case(case, mesh)
    points = case.programme.build(case.operating.temperature_C)
    criteria = case.criteria.build()
    checkpoint, resumed = (None, 0)
    if case.running_in.checkpoint:
        try:
            checkpoint, resumed = open_case_checkpoint(out_dir, _case_sections(case))
        except CheckpointMismatchError as err:
            raise SolveError(str(err)) from None
    return _RunningInSetup(geom, oil, mesh, contact, elastic, info, profile0, points, criteria,
                           checkpoint, resumed)


def _bar_total(records: list, s: _RunningInSetup, wear, max_steps: int) -> int:
    """The running-in bar's total after ``records``: the steps so far plus the criteria's
    estimate of those to come on the last operating point (one without a duration), at most
    ``max_steps``; ``max_steps`` where there is no estimate."""
    last = records[-1]
    if last.point != len(s.points) - 1 or s.points[last.point].duration is not None:
        return max_steps
    here = [r for r in records if r.point == last.point]
    est = s.criteria.steps_to_run_in(here, wear.max_depth_increment, s.contact)
    return max_steps if est is None else min(max_steps, len(records) + est)


def _run_steps(case: Case, s: _RunningInSetup, progress: bool) -> list:
    """The running-in records of a case (resumed ones first), with a tqdm bar on stderr."""
    op = case.operating
    ri = case.running_in
    cycle = CycleSettings(max_cycles=ri.max_cycles, periodic_tol=ri.periodic_tol,
                          periodic_norm=ri.periodic_norm, scheme=ri.scheme,
                          step_refinement=ri.step_refinement,
                          cavitation=op.cavitation, tol=ri.newton_tol)
    records = []
    wear = case.wear.build()
    bar = tqdm(total=ri.max_steps, desc="running-in", unit="step", disable=not progress)
    try:
        for rec in running_in(
            s.mesh,
            s.geom,
            s.oil,
            s.points,
            wear,
            contact=s.contact,
            elastic=s.elastic,
            n_steps=ri.n_steps,
            criteria=s.criteria,
            checkpoint=s.checkpoint,
            profile0=s.profile0,
            max_steps=ri.max_steps,
            progress=False,
            cycle=cycle,
            cycle_progress=progress,
            options=FilmOptions(temperature=op.temperature_C, ambient_pressure=op.ambient_pressure),
            on_step=lambda _rec, orbit: setattr(s, "orbit", orbit),
        ):
            records.append(rec)
            bar.total = _bar_total(records, s, wear, ri.max_steps)
            bar.set_postfix_str(
                f"p_c {rec.peak_asperity_pressure * 1e-6:.3g} MPa, "
                f"wear {rec.max_wear_depth * 1e6:.3g} um",
                refresh=False,
            )
            bar.update(1)
    except (ConvergenceError, ValueError) as err:
        kept = (
            f"; the checkpoint keeps the {len(records)} finished steps"
            if s.checkpoint is not None and records
            else ""
        )
        raise SolveError(f"running-in step {len(records)} failed: {err}{kept}") from err
    finally:
        if bar.n < bar.total and records:  # run in before max_steps: a full bar
            bar.total = bar.n
            bar.refresh()
        bar.close()
    if not records:  # pragma: no cover - max_steps >= 1 and a non-empty programme
        raise SolveError("running-in made no step")
    return records


def _write_wear_files(name: str, s: _RunningInSetup, records: list, results: dict,
                      history: dict, out_dir: Path) -> dict:
    """The wear map and profiles, the step histories and the wear series, label -> path."""
    mesh, last = s.mesh, records[-1]
    wear = np.asarray(last.wear, dtype=float)
    files = {}
    phi_k = results["max_wear_location"][0]
    files["wear_map"] = plot.plot_wear_map(
        mesh,
        wear,
        out_dir / "wear.png",
        threshold=WORN_ZONE_THRESHOLD,
        title=f"{name}: wear depth after {len(records)} steps, max "
        f"{results['max_wear_depth'] * 1e6:.3g} µm",
    )
    every = -(-len(records) // 12)  # at most about a dozen lines
    shown = [r for i, r in enumerate(records) if i % every == 0 or r is last]
    files["wear_axial_profile"] = plot.plot_axial_wear_profile(
        mesh,
        [(f"step {r.step}, {r.operating_time / 3600:.3g} h", r.wear) for r in shown],
        phi_k,
        out_dir / "wear_axial_profile.png",
        title=f"{name}\naxial wear profile at phi = {np.degrees(phi_k):.1f} deg "
        "(the deepest wear)",
    )
    files["wear_circumferential_profile"] = plot.plot_circumferential_wear_profile(
        mesh,
        wear,
        out_dir / "wear_circumferential_profile.png",
        title=f"{name}\ncircumferential wear profile at the axial edges",
    )
    files["history_plot"] = plot.plot_running_in_history(
        history,
        out_dir / "history.png",
        criteria={
            "peak_asperity_pressure": s.criteria.peak_asperity_pressure,
            "asperity_load_share": s.criteria.asperity_load_share,
        },
        title=f"{name}: {len(records)} running-in steps, {last.operating_time / 3600:.3g} h "
        f"({results['stopped_by'].replace('_', ' ')})",
    )
    index = write_vtu_series(
        out_dir / "wear_series",
        mesh,
        ((r.operating_time, {"wear": r.wear}) for r in records),
    )
    files["wear_series"] = index
    files.update(_series_files(index, len(records)))
    return files


def _final_peak_load(final, geom) -> dict:
    """The scalars of the final state at peak load (SI)."""
    sol, ecc, load = final
    return {
        "load": [float(v) for v in load],
        "eccentricity_ratio": float(np.linalg.norm(ecc) / geom.radial_clearance),
        "p_max": float(sol.p_max),
        "gap_min": float(sol.gap_min),
        "gap_min_phi": _wrap_angle(sol.gap_min_location[0] / geom.radius),
        "gap_min_z": float(sol.gap_min_z),
        "peak_asperity_pressure": float(sol.peak_asperity_pressure),
        "asperity_load_share": float(sol.asperity_load_share),
        "friction_power": float(sol.friction_power),
    }


def _write_final_state(case: Case, s: _RunningInSetup, last, out_dir: Path) -> tuple[dict, dict]:
    """The worn profile, and the film at the last point's peak load on it: (results, files)."""
    wear = np.asarray(last.wear, dtype=float)
    total = wear if s.profile0 is None else s.profile0 + wear
    files = {}
    save_profile(out_dir / "worn_profile.npz", s.mesh, total)
    files["worn_profile"] = out_dir / "worn_profile.npz"
    final = _final_state(s.mesh, s.geom, s.oil, s.points[last.point], case.operating, total,
                         s.contact, s.elastic, s.orbit)
    fields = {"wear": wear, "profile": total}
    if final is None:
        files["final_vtu"] = write_vtu(out_dir / "final.vtu", s.mesh, fields)
        return {"final_peak_load": None}, files
    sol, _, load = final
    for path in plot.plot_film_maps(
        sol,
        out_dir,
        prefix="final_",
        title=f"{case.name}, worn, {np.linalg.norm(load) * 1e-3:.3g} kN",
        asperity=True,
    ):
        files[f"{path.stem}_map"] = path
    fields = {
        "pressure": sol.pressure,
        "fill_fraction": sol.fill_fraction,
        "gap": sol.gap,
        "asperity_pressure": sol.asperity_pressure,
        **fields,
    }
    files["final_npz"] = save_solution(out_dir / "final_film.npz", sol)
    files["final_vtu"] = write_vtu(out_dir / "final.vtu", sol, fields)
    return {"final_peak_load": _final_peak_load(final, s.geom)}, files


def running_in_resolution(case: Case, housing_modes=None) -> dict:
    """What resolves a running-in run: the film mesh, the time steps per load cycle, the
    wear increment per step, the housing mesh (file name) and its modes."""
    m, housing = case.mesh, case.sections.get("housing")
    return {
        "n_circumferential": m.n_circumferential,
        "n_axial": m.n_axial,
        "axial_grading": m.axial_grading,
        "circumferential_zone_deg": None if m.circumferential_zone_deg is None
        else list(m.circumferential_zone_deg),
        "circumferential_refinement": m.circumferential_refinement,
        "n_steps": case.running_in.n_steps,
        "max_depth_increment": case.wear.max_depth_increment,
        "housing_mesh": None if housing is None else Path(housing.mesh).name,
        "housing_modes": housing_modes,
    }


#: the resolution entries a convergence study's base must share with a run to lend it its
#: error estimates (the housing's modes: the full compliance's rank, or ``housing.n_modes``)
_RESOLUTION_MATCH = ("n_circumferential", "n_axial", "axial_grading", "circumferential_zone_deg",
                     "circumferential_refinement", "n_steps", "max_depth_increment",
                     "housing_mesh", "housing_modes")


def _error_estimate(case: Case, results: dict) -> dict | None:
    """The discretisation error estimates of ``running_in.error_estimate`` for this run's
    headline numbers: {"status", "source", and per headline its value, estimated error,
    relative error, extrapolated value and uncertainty}; None without the key. A run at the
    study's base resolution gets the base's estimates, one at a study's variant (the base
    with one setting changed, ``variants``) the variant's, one at a family's refined level
    that level's."""
    name = case.running_in.error_estimate
    if not name:
        return None
    path = case_path(case, name)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        base, table = doc["resolution"], doc["headlines"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        logger.warning("running_in.error_estimate: no convergence study read from %s (%s)", path,
                       err)
        return {"status": f"not read: {err}", "source": str(name)}
    mine = results["resolution"]
    differ = [k for k in _RESOLUTION_MATCH if base.get(k) != mine.get(k)]
    def estimates(status: str, headlines: dict) -> dict:
        out = {"status": status, "source": str(name)}
        for key, entry in headlines.items():
            out[key] = {k: entry.get(k) for k in ("base", "base_error", "relative_error",
                                                  "extrapolated", "uncertainty")}
        return out

    if not differ:
        return estimates("from the convergence study at this resolution", table)
    for label, var in (doc.get("variants") or {}).items():
        res = var.get("resolution") or {}
        if all(res.get(k) == mine.get(k) for k in _RESOLUTION_MATCH):
            return estimates(f"from the convergence study: its variant {label} (one run against "
                             "the base)", var.get("headlines") or {})
    level = _study_level(table, differ, mine) if len(differ) == 1 else None
    if level is None:
        return {"status": "the study's base resolution differs (" + ", ".join(differ) + ")",
                "source": str(name)}
    family, k = level
    out = {"status": f"from the convergence study: its {family} family's level {k} "
                     f"({differ[0]} = {mine[differ[0]]})", "source": str(name)}
    for key, entry in table.items():
        out[key] = _level_error(entry, family, k)
    return out


#: a convergence study's family -> the resolution entry it refines
_FAMILY_RESOLUTION = {"circumferential": "n_circumferential", "axial": "n_axial",
                      "time": "n_steps", "wear": "max_depth_increment"}


def _study_level(table: dict, differ: list, mine: dict):
    """(family, level) of a convergence study whose refined run has this resolution: the one
    entry that differs from the study's base is a family's refined value; else None."""
    want = differ[0]
    for entry in table.values():
        for family, fam in (entry.get("families") or {}).items():
            if _FAMILY_RESOLUTION.get(family) != want:
                continue
            for k, v in enumerate(fam.get("levels") or []):
                if k > 0 and v is not None and np.isclose(float(v), float(mine[want]),
                                                          rtol=1e-9, atol=0.0):
                    return family, k
    return None


def _level_error(entry: dict, family: str, k: int) -> dict:
    """One headline's estimate at level ``k`` of ``family`` (the others at the base): the
    value of that run, its error (the other families' base errors plus this family's error
    at level k, ``values[k]`` minus the family's own extrapolation), the relative error and
    the extrapolated value (the study's) with its uncertainty."""
    fam = (entry.get("families") or {}).get(family)
    keys = ("base", "base_error", "relative_error", "extrapolated", "uncertainty")
    if fam is None or entry.get("base") is None or entry.get("base_error") is None:
        return dict.fromkeys(keys)
    value = fam["values"][k]
    own = fam.get("extrapolated")
    if own is None or not np.isfinite(own) or not np.isfinite(fam.get("base_error", np.nan)):
        return {**dict.fromkeys(keys), "base": value}
    err = entry["base_error"] - fam["base_error"] + (value - own)
    extrap = entry.get("extrapolated")
    return {"base": value, "base_error": err,
            "relative_error": None if not extrap else abs(err / extrap),
            "extrapolated": extrap, "uncertainty": entry.get("uncertainty")}


def run_running_in_case(
    case: Case, out_dir: Path, *, progress: bool = False
) -> tuple[dict, dict]:
    """Running-in (:func:`ehdfem.running_in.loop.running_in`): load cycles alternating with wear.

    Each step runs the load cycle of the current operating point to its periodic
    state on the current shell profile (with the shaft and housing of the case),
    integrates Archard's wear rate over it and adds the wear of the operating time
    the step stands for (capped by ``wear.max_depth_increment``); a point ends when
    its duration is used up or it is run in ([criteria]). With
    ``running_in.checkpoint`` the state after every step is kept in ``out_dir`` and
    a run started again on the same folder resumes from it (the finished steps are
    reused, not recomputed). After the last step the film at the largest load of the
    last point is solved quasi-statically on the worn profile (the "final state").

    Returns
    -------
    results : dict
        Wear and worn zone, the first and last step's contact, film and friction
        scalars, ``history`` (one entry per step) and ``final_peak_load``, SI.
    files : dict
        Label -> written path.
    """
    s = _set_up_running_in(case, out_dir)
    records = _run_steps(case, s, progress)
    results = {
        **summarize(s.mesh, records, s.points, s.criteria, steps_resumed=s.resumed),
        **s.info,
    }
    results["resolution"] = running_in_resolution(case, s.info.get("housing_modes"))
    results["discretisation_error"] = _error_estimate(case, results)
    history = step_history(s.mesh, records)
    files = _write_wear_files(case.name, s, records, results, history, out_dir)
    final_results, final_files = _write_final_state(case, s, records[-1], out_dir)
    results.update(final_results)
    files.update(final_files)
    results["history"] = history
    if s.checkpoint is not None:
        files["checkpoint"] = s.checkpoint
        files["checkpoint_case"] = out_dir / CHECKPOINT_CASE_NAME
    return results, files


#: kind -> ``runner(case, out_dir, *, progress=False)`` -> ``(results, files)``.
RUNNERS: dict[str, Callable[..., tuple[dict, dict]]] = {
    "static": run_static,
    "load_cycle": run_load_cycle_case,
    "ehd": run_ehd,
    "running_in": run_running_in_case,
}


def _takes_progress(runner) -> bool:
    try:
        params = inspect.signature(runner).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins and the like
        return False
    return "progress" in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def run_case(case: Case, out_dir, *, progress: bool = False, blas_threads: int | None = 1,
             threads: int | None = None) -> dict:
    """Run a validated case; write summary.json and the other files into ``out_dir``.

    ``progress``: show the runner's progress bar (tqdm, on stderr), if it has one.
    ``blas_threads``: the BLAS thread pools' size during the run (threadpoolctl; None:
    as they are). One by default: the films' multi-column triangular solves and the
    dense Schur complements of the structure's modes are small, and threaded BLAS
    only adds overhead there; beside other work its threads wait for each other
    (measured on 2 cores under load: one time step of the rig's running-in with the
    rod, 17 s with two threads against 2.4 s with one).
    ``threads``: the run's thread budget (:func:`ehdfem.linalg.threads.thread_budget`): the
    housing compliance's and a fresh Schur complement's multi-column solves shared out to
    that many threads, each on a one-thread BLAS, and the compliance's range factorisation
    and eigenpairs on that many BLAS threads; None: the BLAS pools' size.
    """
    out_dir = Path(out_dir)
    runner = RUNNERS.get(case.kind)
    if runner is None:
        raise CaseError(
            "case.kind", f"no runner for this kind (runnable: {', '.join(RUNNERS)})", case.kind
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    if not HAVE_MATPLOTLIB:
        logger.warning("matplotlib is not installed (pip install 'ehdfem[plot]'): the run writes "
                       "its data, summary.json and VTU files but no PNG figures")
    limits = threadpool_limits(limits=blas_threads, user_api="blas") if blas_threads else nullcontext()
    with limits, thread_budget(threads):
        if _takes_progress(runner):
            results, files = runner(case, out_dir, progress=progress)
        else:
            results, files = runner(case, out_dir)
    files = {"summary": out_dir / "summary.json",
             **{k: v for k, v in files.items() if not isinstance(v, _NoFile)}}
    summary = summary_dict(case, results, files, out_dir)
    write_json(out_dir / "summary.json", summary)
    return summary
