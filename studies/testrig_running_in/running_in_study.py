"""The running-in study of the test-rig bearing (Sander et al. 2016), end to end.

Stage 1 runs the test-rig bearing in (``studies/testrig/running_in.toml``, with the elastic
connecting rod, or ``running_in_rigid.toml`` with a rigid housing) through
:func:`ehdfem.cases.runners.run_case`, the command line's code path, with its checkpoint: a
killed run resumes after its last finished running-in step.

Stage 2 takes the new (cylindrical) shell and the worn shell of stage 1 and runs
one periodic load cycle (:func:`ehdfem.ehd.load_cycle.run_load_cycle`, elastic shaft,
Greenwood-Tripp contact) for each value of the shaft speed, the oil temperature
(the ``sae_0w20`` oil's Vogel law) and the roughness (both sigmas scaled, the
dimensionless roughness groups eta beta sigma and sigma / beta kept), the other
two at the baseline of stage 1. Each finished case is kept as a JSON file and
reused by a later run with the same inputs.

Everything is SI inside; the tables and figures show MPa, um, W, um/h.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import logging
import math
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomllib

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
TESTRIG = ROOT / "studies" / "testrig"

logger = logging.getLogger("testrig_running_in")

#: the stage-1 figures of ``run_case`` copied into the results folder
STAGE1_FIGURES = ("wear.png", "wear_axial_profile.png", "wear_circumferential_profile.png",
                  "history.png", "final_asperity_pressure.png")


@dataclass(frozen=True)
class Settings:
    """What a run of the study computes.

    Parameters
    ----------
    housing : bool
        The elastic connecting rod (``meshes/rod_coarse.msh``, full compliance) in
        both stages (the default); False: rigid housing (``--rigid``: about as fast
        since the coupling's Jacobians were vectorised, and a worse model of the rig).
    n_circumferential, n_axial : int
        Film mesh intervals (the base case's axial grading is kept).
    n_steps : int
        Time steps per load cycle.
    max_steps : int
        Most running-in steps of stage 1.
    baseline : tuple
        (speed rpm, temperature degC, roughness factor) of stage 1 and of the
        parameters not varied in a stage-2 series.
    speeds_rpm, temperatures_C, roughness_factors : tuple of float
        The stage-2 series.
    label : str
        Names the work folders (a different label never meets another's checkpoint).
    case : str
        The stage-1 case file in ``studies/testrig/`` with the elastic rod (its film
        zone, grading and housing mesh are kept; ``running_in_rigid.toml`` without).
    flag : str
        The ``run.py`` option that selects these settings (for the report).
    warm_start : bool
        True (default): every stage-2 cycle starts from the film state and orbit of
        stage 1's last load cycle (its checkpoint,
        :func:`ehdfem.running_in.checkpoint_warm_state`) instead of its own static
        equilibrium. The periodic state is the same to the periodicity tolerance, for
        about three quarters of the stage-2 work. False (``run.py --static-starts``):
        each cycle from its static equilibrium.
    """

    housing: bool = True
    n_circumferential: int = 96
    n_axial: int = 24
    n_steps: int = 24
    max_steps: int = 12
    baseline: tuple = (3000.0, 100.0, 1.0)
    speeds_rpm: tuple = (1000.0, 2000.0, 3000.0, 5000.0, 7000.0)
    temperatures_C: tuple = (60.0, 80.0, 100.0, 120.0, 140.0)
    roughness_factors: tuple = (0.5, 1.0, 2.0)
    label: str = "default"
    case: str = "running_in.toml"
    flag: str = ""
    warm_start: bool = True


#: the default run (elastic rod, the quick case's 96 x 24 film, 24 steps per cycle)
DEFAULT = Settings(label="rod96")
#: ``--fine``: twice the resolution in space and time (192 x 48 film, 48 steps per cycle)
FINE = Settings(n_circumferential=192, n_axial=48, n_steps=48, label="fine192", flag="--fine")
#: ``--converged``: the zone-resolved case (128 x 48 film, twice as fine on the loaded shell,
#: ``rod_edge_060`` with the distributed load transfer), within 5 % of its convergence study's
#: extrapolation in the deepest wear and the friction power
CONVERGED = Settings(case="running_in_edge_zone.toml", n_circumferential=128, n_axial=48,
                     n_steps=24, max_steps=20, label="zone128", flag="--converged")
#: ``--rigid``: the default with a rigid housing (the study's default before the rod
#: became cheap: the same mechanism, but wear across the whole width once the edges open)
RIGID = Settings(housing=False, n_circumferential=48, n_axial=12, label="default", flag="--rigid")

#: stage-2 parameters: name -> (Settings field, heading, unit)
PARAMETERS = {
    "speed": ("speeds_rpm", "shaft speed", "rpm"),
    "temperature": ("temperatures_C", "oil temperature", "degC"),
    "roughness": ("roughness_factors", "roughness factor on sigma", "-"),
}


# ---------------------------------------------------------------------------------------------
# stage 1: running-in


def stage1_data(settings: Settings) -> tuple[dict, Path]:
    """The stage-1 case as a TOML-like dict, and the case file it comes from."""
    src = TESTRIG / (settings.case if settings.housing else "running_in_rigid.toml")
    with src.open("rb") as f:
        data = tomllib.load(f)
    speed, temperature, roughness = settings.baseline
    data["case"]["name"] = f"testrig_running_in_study_{settings.label}"
    data["mesh"].update(n_circumferential=settings.n_circumferential, n_axial=settings.n_axial)
    data["running_in"].update(n_steps=settings.n_steps, max_steps=settings.max_steps,
                              checkpoint=True)
    data["programme"]["speed_rpm"] = float(speed)
    data["operating"]["temperature_C"] = float(temperature)
    for k in ("sigma_journal", "sigma_shell"):
        data["contact"][k] = data["contact"][k] * float(roughness)
    data["assumptions"]["resolution"] = (
        f"{settings.n_circumferential} x {settings.n_axial} film mesh (axial grading "
        f"{data['mesh'].get('axial_grading', 0.0)}), {settings.n_steps} steps per load cycle")
    return data, src


def stage1_case(settings: Settings):
    """The validated stage-1 case (:class:`ehdfem.cases.kinds.Case`, kind running_in)."""
    from ehdfem.cases import parse_case

    data, src = stage1_data(settings)
    return parse_case(data, source=str(src))


def run_stage1(settings: Settings, work: Path, *, progress: bool = False) -> dict:
    """Run (or resume) the running-in; returns its summary.json document."""
    from ehdfem.cases.runners import run_case

    case = stage1_case(settings)
    return run_case(case, work / f"stage1_{settings.label}", progress=progress)


# ---------------------------------------------------------------------------------------------
# stage 2: one periodic load cycle per parameter value


def sensitivity_cases(settings: Settings) -> list[dict]:
    """The distinct stage-2 operating points, each with the series it belongs to."""
    speed0, temp0, rough0 = settings.baseline
    out = {}
    for name, values in (("speed", settings.speeds_rpm), ("temperature", settings.temperatures_C),
                         ("roughness", settings.roughness_factors)):
        for v in values:
            point = {"speed": speed0, "temperature": temp0, "roughness": rough0, name: float(v)}
            key = (point["speed"], point["temperature"], point["roughness"])
            entry = out.setdefault(key, {"speed_rpm": key[0], "temperature_C": key[1],
                                         "roughness_factor": key[2], "series": []})
            entry["series"].append(name)
    return list(out.values())


def case_label(point: dict) -> str:
    return (f"n{point['speed_rpm']:g}_T{point['temperature_C']:g}_"
            f"r{point['roughness_factor']:g}").replace(".", "p")


def _digest(*parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        if isinstance(p, np.ndarray):
            h.update(np.ascontiguousarray(p, dtype=float).tobytes())
        else:
            h.update(json.dumps(p, sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


class Bearing:
    """The stage-1 case's bearing, mesh and elastic model, built once for all stage-2 cycles."""

    def __init__(self, case):
        from ehdfem.cases.build import bearing_from_case, elastic_from_case

        self.case = case
        self.geom, _, self.mesh = bearing_from_case(case)
        self.elastic, self.elastic_info = elastic_from_case(case, self.mesh)
        d = case.to_dict()
        for k in ("case", "assumptions", "running_in"):
            d.pop(k, None)
        self.fingerprint = _digest(d)


def cycle_case(bearing: Bearing, profile, point: dict, n_steps: int, initial=None) -> dict:
    """One periodic load cycle at ``point`` on ``profile``; the study's outputs, SI.

    Parameters
    ----------
    bearing : Bearing
    profile : ndarray, shape (n_dofs,) or None
        Shell profile deviation, m (None: the new, cylindrical shell).
    point : dict
        ``speed_rpm``, ``temperature_C``, ``roughness_factor``.
    n_steps : int
        Time steps per cycle.
    initial : ehdfem.running_in.WarmState, optional
        The cycles' start (stage 1's last cycle); None: the static equilibrium at t = 0.

    Returns
    -------
    dict
        ``converged`` and, if so, the cycle's peak asperity pressure (Pa), asperity
        load share (cycle max and mean), gap_min (m), p_max (Pa), mean friction power
        (W) and torque (N m), mean friction coefficient, the Archard wear rate at the
        deepest point (m/h) with its place (deg, m) and at the edge and mid-plane
        stations (m/h), the cycles to periodicity, the wall time (s) and the histories
        over the cycle.
    """
    from ehdfem._validation import ConvergenceError
    from ehdfem.ehd.load_cycle import LoadCycle, run_load_cycle
    from ehdfem.ehd.options import FilmOptions
    from ehdfem.structure.coupling import axial_stations
    from ehdfem.wear import cycle_wear_rate

    case, mesh, geom = bearing.case, bearing.mesh, bearing.geom
    T = float(point["temperature_C"])
    f = float(point["roughness_factor"])
    oil = case.lubricant.build(T)
    contact = dataclasses.replace(case.contact, sigma_journal=case.contact.sigma_journal * f,
                                  sigma_shell=case.contact.sigma_shell * f).build()
    prog = case.programme
    omega = float(point["speed_rpm"]) * math.pi / 30.0
    cycle = LoadCycle.pulsating(prog.peak_N, prog.minimum_N, prog.frequency_Hz, omega,
                                direction=math.radians(prog.direction_deg))
    ri, op = case.running_in, case.operating
    film = FilmOptions(contact=contact, temperature=T, ambient_pressure=op.ambient_pressure,
                       profile=profile)
    t0 = time.perf_counter()
    try:
        res = run_load_cycle(mesh, geom, oil, cycle, n_steps, max_cycles=max(ri.max_cycles, 12),
                             periodic_tol=ri.periodic_tol, periodic_norm=ri.periodic_norm,
                             scheme=ri.scheme, step_refinement=ri.step_refinement,
                             cavitation=op.cavitation, elastic=bearing.elastic, options=film,
                             initial=initial)
    except (ConvergenceError, ValueError) as err:
        logger.warning("load cycle %s did not converge: %s", case_label(point), err)
        return {"converged": False, "error": str(err)[:300], "wall_time": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    t = np.asarray(res.time)
    span = t[-1] - t[0]

    def mean(a):
        a = np.asarray(a, dtype=float)
        return float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(t)) / span)

    W = np.linalg.norm(np.asarray(res.load), axis=1)
    sliding = res.asperity_sliding_integral
    rate = (np.zeros(mesh.n_dofs) if sliding is None
            else cycle_wear_rate(mesh, sliding, cycle.period, case.wear.build())) * 3600.0
    zs, station = axial_stations(mesh)
    edge = (station == 0) | (station == zs.size - 1)
    mid = station == int(np.argmin(np.abs(zs)))
    j = int(np.argmax(rate))
    return {
        "converged": True,
        "cycles": int(res.cycles),
        "wall_time": wall,
        "peak_asperity_pressure": float(np.max(res.peak_asperity_pressure)),
        "asperity_load_share_max": float(np.max(res.asperity_load_share)),
        "asperity_load_share_mean": mean(res.asperity_load_share),
        "gap_min": float(np.min(res.gap_min)),
        "p_max": float(np.max(res.p_max)),
        "friction_power": mean(res.friction_power),
        "friction_torque": mean(res.friction_torque),
        # the cycle-mean friction force over the cycle-mean load
        "friction_coefficient": mean(np.asarray(res.friction_torque) / geom.radius) / mean(W),
        "wear_rate_max": float(rate[j]),
        "wear_rate_max_phi_deg": float(np.degrees(np.mod(mesh.phi[j], 2 * np.pi))),
        "wear_rate_max_z": float(mesh.z[j]),
        "wear_rate_edge": float(rate[edge].max()),
        "wear_rate_mid_plane": float(rate[mid].max()),
        "viscosity": float(oil.viscosity(temperature=T)),
        "history": {
            "time": t.tolist(),
            "load": W.tolist(),
            "peak_asperity_pressure": np.asarray(res.peak_asperity_pressure).tolist(),
            "asperity_load_share": np.asarray(res.asperity_load_share).tolist(),
            "gap_min": np.asarray(res.gap_min).tolist(),
        },
    }


#: the stage-2 cycles' bearings, built once per process (a dask worker builds its own: the
#: elastic model does not pickle), by the fingerprint of the case they come from
_BEARINGS: dict = {}


def bearing_for(case_data: dict, source: str | None) -> Bearing:
    """The :class:`Bearing` of a case given as its resolved dict, built once per process."""
    key = _digest(case_data, source)
    if key not in _BEARINGS:
        from ehdfem.cases import parse_case

        _BEARINGS[key] = Bearing(parse_case(case_data, source=source))
    return _BEARINGS[key]


def cycle_task(case_data: dict, source: str | None, profile, point: dict, n_steps: int,
               initial=None) -> dict:
    """One stage-2 cycle as a task (in this process or a dask worker): :func:`cycle_case`
    on the case's bearing, with the BLAS thread pools limited to one thread."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return cycle_case(bearing_for(case_data, source), profile, point, n_steps, initial)


def _warm_key(warm) -> list:
    """What identifies a stage-2 start in the cycles' keys: [] for the static equilibria,
    else the digest of the warm state's arrays."""
    if warm is None:
        return []
    return [_digest(*(np.asarray(v) for _, v in sorted(warm.arrays().items())))]


def stage2_tasks(bearing: Bearing, profiles: dict, settings: Settings, folder: Path,
                 warm=None) -> list:
    """Every stage-2 cycle: (profile name, case label, point, JSON path, input key, profile);
    ``warm``: the cycles' start (None: each its static equilibrium), part of the key."""
    out = []
    for pname, profile in profiles.items():
        for point in sensitivity_cases(settings):
            label = case_label(point)
            key = _digest(bearing.fingerprint, None if profile is None else profile,
                          [point["speed_rpm"], point["temperature_C"], point["roughness_factor"]],
                          settings.n_steps, *_warm_key(warm))
            out.append((pname, label, point, folder / f"{pname}_{label}.json", key, profile))
    return out


def _reuse(path: Path, key: str) -> dict | None:
    """The entry of a finished cycle's JSON file written for the same inputs, else None."""
    if not path.is_file():
        return None
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except ValueError:
        return None
    return old if old.get("key") == key else None


def run_stage2(bearing: Bearing, profiles: dict, settings: Settings, work: Path, *,
               scheduler=None, n_workers: int | None = None, progress: bool = False,
               warm=None) -> dict:
    """All stage-2 cycles: {profile name: {case label: point dict with its results}}.

    ``warm``: the start of every cycle (:class:`ehdfem.running_in.WarmState`, stage 1's
    last cycle), None for each cycle's static equilibrium.
    A case whose JSON file in ``work/cases_<label>`` was written for the same inputs
    (bearing, profile, point, steps, start) is read back instead of recomputed. The others are
    independent tasks (:func:`ehdfem.cases.parallel.run_tasks`): on a dask
    ``LocalCluster`` of ``n_workers`` processes (default: the cores, at most the cycles
    to run), the workers of the dask scheduler at the address ``scheduler``, or in this
    process, one after the other (``scheduler="serial"``). Each finished cycle's JSON
    file is written as soon as it comes back, with its wall time (s) in ``wall_time``.

    Raises
    ------
    RuntimeError
        When a task failed on dask (its worker died, or it raised): after all the others
        have finished and been written, naming the failed cycles. (A cycle that does not
        converge is a result, ``converged`` False, not a failure.)
    """
    from ehdfem.cases.parallel import run_tasks

    folder = work / f"cases_{settings.label}"
    folder.mkdir(parents=True, exist_ok=True)
    tasks = stage2_tasks(bearing, profiles, settings, folder, warm)
    entries, todo = {}, []
    for task in tasks:
        pname, label, point, path, key, profile = task
        entry = _reuse(path, key)
        if entry is not None:
            entries[(pname, label)] = {**entry, "reused": True}
            print(f"  [{pname}] {label}: reused", flush=True)
        else:
            todo.append(task)
    case_data, source = bearing.case.to_dict(), bearing.case.source
    _BEARINGS.setdefault(_digest(case_data, source), bearing)  # serial: this very bearing
    failed, finished = [], [len(tasks) - len(todo)]
    from tqdm.auto import tqdm

    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), disable=not progress,
               desc="stage 2", unit="cycle")

    def done(task, res, error):
        pname, label, point, path, key, _ = task
        bar.update(1)
        finished[0] += 1
        if error is not None:
            failed.append(f"{pname} {label}: {error}")
            logger.error("stage-2 cycle %s %s failed: %s", pname, label, error)
            return
        entry = {**point, "key": key, "profile": pname, **res}
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(entry), encoding="utf-8")
        os.replace(tmp, path)
        entries[(pname, label)] = {**entry, "reused": False}
        summary = (f"p_c {entry['peak_asperity_pressure'] * 1e-6:.3g} MPa, "
                   f"gap_min {entry['gap_min'] * 1e6:.3g} um"
                   if entry["converged"] else "did not converge")
        line = (f"  [{pname} {finished[0]}/{len(tasks)}] {label}: {summary} "
                f"({entry['wall_time']:.0f} s)")
        if progress:
            bar.write(line)  # above the bar
        else:
            print(line, flush=True)

    try:
        run_tasks(cycle_task, [(t, (case_data, source, t[5], t[2], settings.n_steps, warm))
                               for t in todo], done, scheduler=scheduler, n_workers=n_workers,
                  upload_files=(Path(__file__).resolve(),), key_prefix="testrig-stage2")
    finally:
        bar.close()
    if failed:
        raise RuntimeError(f"{len(failed)} of {len(tasks)} stage-2 load cycles failed (the "
                           "finished ones are kept; a rerun computes only these): "
                           + "; ".join(failed))
    out = {pname: {} for pname in profiles}
    for pname, label, point, *_ in tasks:  # in the order of the study, however they finished
        out[pname][label] = {**entries[(pname, label)], "series": point["series"]}
    return out


def _cores() -> int:
    from ehdfem.cases.parallel import cores

    return cores()


def speedup_table(stage2: dict, workers=(1, 2, 4, 8, 22)) -> list[dict]:
    """The ideal speed-up of stage 2 on ``workers`` workers from its cycles' wall times.

    One row per worker count: ``workers``, ``makespan`` (s, the LPT schedule of the
    cycles as independent tasks, :func:`ehdfem.cases.parallel.lpt_makespan`) and
    ``speedup`` (the sum of the cycle times over the makespan). Start-up, the bearing's
    set-up on each worker and the transfer of the results are not counted.
    """
    from ehdfem.cases.parallel import ideal_speedup, lpt_makespan

    times = [e["wall_time"] for cases in stage2.values() for e in cases.values()]
    return [{"workers": int(w), "makespan": lpt_makespan(times, int(w)),
             "speedup": ideal_speedup(times, int(w))} for w in workers]


def series(stage2: dict, profile: str, name: str, settings: Settings) -> list[dict]:
    """The cases of one parameter's series on one profile, in the order of its values."""
    field = {"speed": "speed_rpm", "temperature": "temperature_C",
             "roughness": "roughness_factor"}[name]
    rows = [e for e in stage2[profile].values() if name in e["series"]]
    return sorted(rows, key=lambda e: e[field])


# ---------------------------------------------------------------------------------------------
# figures


def _save_figure(fig, path: Path) -> Path:
    """Lay out, write (85 dpi) and close a study figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=85)
    plt.close(fig)
    return path


def plot_sensitivity(stage2: dict, settings: Settings, path: Path) -> Path:
    """Trends of the stage-2 outputs against each parameter, new and worn shell."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    quantities = [
        ("peak_asperity_pressure", 1e-6, "peak asperity\npressure (MPa)", True),
        ("asperity_load_share_max", 100.0, "asperity share of\nload, cycle max (%)", True),
        ("gap_min", 1e6, "min nominal gap\n(um)", False),
        ("friction_power", 1.0, "mean friction\npower (W)", False),
        ("wear_rate_max", 1e6, "Archard wear rate,\ndeepest (um/h)", True),
    ]
    fields = {"speed": "speed_rpm", "temperature": "temperature_C",
              "roughness": "roughness_factor"}
    styles = {"new": dict(color="tab:red", marker="o", ls="-"),
              "worn": dict(color="tab:blue", marker="s", ls="--")}
    fig, axes = plt.subplots(len(quantities), 3, figsize=(11.0, 12.0), sharex="col")
    for col, name in enumerate(PARAMETERS):
        for row, (q, scale, ylabel, log) in enumerate(quantities):
            ax = axes[row, col]
            for pname in stage2:
                rows = [e for e in series(stage2, pname, name, settings) if e["converged"]]
                x = np.array([e[fields[name]] for e in rows])
                y = np.array([e[q] * scale for e in rows])
                if log:  # zeros cannot show on a log axis: they are left out (see the table)
                    keep = y > 0
                    x, y = x[keep], y[keep]
                ax.plot(x, y, label=f"{pname} shell", **styles.get(pname, {}))
            if log:
                ax.set_yscale("log")
            ax.grid(True, which="both", alpha=0.3)
            if col == 0:
                ax.set_ylabel(ylabel)
            if row == len(quantities) - 1:
                ax.set_xlabel(f"{PARAMETERS[name][1]} ({PARAMETERS[name][2]})")
    axes[0, 0].legend(fontsize=8)
    s0, t0, r0 = settings.baseline
    fig.suptitle(f"One load cycle (4-80 kN, 80 Hz) on the new and the worn shell; baseline "
                 f"{s0:g} rpm, {t0:g} degC, roughness x{r0:g}", fontsize=10)
    return _save_figure(fig, path)


def plot_baseline_cycle(stage2: dict, settings: Settings, path: Path) -> Path | None:
    """The asperity share of the load and the minimum gap over the baseline cycle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    label = case_label(dict(zip(("speed_rpm", "temperature_C", "roughness_factor"),
                                settings.baseline, strict=True)))
    entries = {p: stage2[p].get(label) for p in stage2}
    entries = {p: e for p, e in entries.items() if e is not None and e["converged"]}
    if not entries:
        return None
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.4))
    for pname, e in entries.items():
        h = e["history"]
        t = 1e3 * np.asarray(h["time"])
        kw = {"label": f"{pname} shell", "ls": "-" if pname == "new" else "--"}
        axes[0].plot(t, 1e-3 * np.asarray(h["load"]), color="k", lw=0.8)
        axes[1].plot(t, 100 * np.asarray(h["asperity_load_share"]), **kw)
        axes[2].plot(t, 1e6 * np.asarray(h["gap_min"]), **kw)
    axes[0].set_ylabel("load (kN)")
    axes[1].set_ylabel("asperity share of load (%)")
    axes[2].set_ylabel("min nominal gap (um)")
    for ax in axes:
        ax.set_xlabel("t (ms)")
        ax.grid(True, alpha=0.3)
    axes[1].legend(fontsize=8)
    fig.suptitle(f"Baseline load cycle ({settings.baseline[0]:g} rpm, "
                 f"{settings.baseline[1]:g} degC)", fontsize=10)
    return _save_figure(fig, path)


# ---------------------------------------------------------------------------------------------
# the whole study


def _trend(values) -> str:
    """'falls', 'rises' or 'mixed' for a sequence (non-strict, zeros allowed)."""
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return "single value"
    d = np.diff(v)
    tol = 1e-12 * max(np.abs(v).max(), 1e-300)
    if np.all(d <= tol) and v[-1] < v[0]:
        return "falls"
    if np.all(d >= -tol) and v[-1] > v[0]:
        return "rises"
    if np.all(np.abs(d) <= tol):
        return "constant"
    return "mixed"


def trends(stage2: dict, settings: Settings) -> dict:
    """For every profile, parameter and output: how it changes as the parameter grows."""
    out = {}
    for pname in stage2:
        for name in PARAMETERS:
            rows = [e for e in series(stage2, pname, name, settings) if e["converged"]]
            for q in ("peak_asperity_pressure", "asperity_load_share_max",
                      "asperity_load_share_mean", "gap_min", "friction_power",
                      "friction_coefficient", "wear_rate_max"):
                out[(pname, name, q)] = _trend([e[q] for e in rows])
    return out


def run(settings: Settings = DEFAULT, out: Path | None = None, work: Path | None = None, *,
        progress: bool = False, scheduler=None, n_workers: int | None = None) -> dict:
    """Run the study (resuming what a killed run finished) and write its results.

    Parameters
    ----------
    settings : Settings
    out : path
        Results folder: report.md, results.json and the PNGs (default
        ``studies/testrig_running_in/results``).
    work : path
        Folder of the bulky files: stage 1's outputs and checkpoint, the stage-2
        case files (default ``studies/testrig_running_in/output`` for the study's
        own ``results*`` folders, else ``<out>/work``).
    progress : bool
        Progress bars on stderr (the running-in's, and one over the stage-2 cycles).
    scheduler : None, "serial", str or distributed.Client
        Where the stage-2 cycles run (:func:`run_stage2`): None a ``LocalCluster`` of
        ``n_workers`` processes, an address the dask scheduler there, ``"serial"`` this
        process. Stage 1 always runs here: each running-in step starts from the wear of
        the one before.
    n_workers : int, optional
        The ``LocalCluster``'s worker processes (default: the cores, at most the cycles).

    Returns
    -------
    dict
        The contents of results.json.
    """
    from ehdfem.running_in.checkpoint import CHECKPOINT_NAME
    from ehdfem.running_in.loop import checkpoint_warm_state, load_profile

    out = HERE / "results" if out is None else Path(out)
    if work is None:
        # the study's own results folders (results, results_fine, ...) share output/: the
        # settings' labels keep their checkpoints and case files apart
        own = out.resolve().parent == HERE.resolve() and out.name.startswith("results")
        work = HERE / "output" if own else out / "work"
    work = Path(work).resolve()  # the same folder for dask workers started elsewhere
    out.mkdir(parents=True, exist_ok=True)
    work.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()

    print(f"stage 1: running-in ({'elastic rod' if settings.housing else 'rigid housing'}, "
          f"{settings.n_circumferential} x {settings.n_axial} film, {settings.n_steps} steps per "
          "cycle)", flush=True)
    t0 = time.perf_counter()
    s1 = run_stage1(settings, work, progress=progress)
    t_stage1 = time.perf_counter() - t0
    stage1_dir = work / f"stage1_{settings.label}"
    # the time the running-in steps took when they were computed (kept across resumed runs)
    timing_file = stage1_dir / "study_timing.json"
    compute1 = 0.0
    if s1["steps_resumed"] > 0 and timing_file.is_file():
        compute1 = float(json.loads(timing_file.read_text(encoding="utf-8"))["compute_time"])
    if s1["steps_resumed"] < s1["steps"] or not timing_file.is_file():
        compute1 += t_stage1
        timing_file.write_text(json.dumps({"compute_time": compute1}), encoding="utf-8")
    print(f"  {s1['steps']} steps ({s1['steps_resumed']} resumed), run in: {s1['run_in']}, "
          f"deepest wear {s1['max_wear_depth'] * 1e6:.3g} um ({t_stage1:.0f} s)", flush=True)

    case = stage1_case(settings)
    bearing = Bearing(case)
    worn = load_profile(stage1_dir / "worn_profile.npz", bearing.mesh)
    warm = None
    if settings.warm_start:
        warm = checkpoint_warm_state(stage1_dir / CHECKPOINT_NAME)
    print(f"stage 2: {len(sensitivity_cases(settings))} operating points x 2 shells, "
          + ("each from stage 1's last load cycle" if warm is not None
             else "each from its static equilibrium"), flush=True)
    t0 = time.perf_counter()
    stage2 = run_stage2(bearing, {"new": None, "worn": worn}, settings, work,
                        scheduler=scheduler, n_workers=n_workers, progress=progress, warm=warm)
    t_stage2 = time.perf_counter() - t0

    figures = {}
    for name in STAGE1_FIGURES:
        src = stage1_dir / name
        if src.is_file():
            shutil.copyfile(src, out / f"stage1_{name}")
            figures[f"stage1_{Path(name).stem}"] = f"stage1_{name}"
    figures["sensitivity"] = plot_sensitivity(stage2, settings, out / "sensitivity.png").name
    p = plot_baseline_cycle(stage2, settings, out / "baseline_cycle.png")
    if p is not None:
        figures["baseline_cycle"] = p.name

    computed = sum(not e["reused"] for cases in stage2.values() for e in cases.values())
    wall = time.perf_counter() - t_start
    stage1_keys = ("steps", "steps_resumed", "run_in", "stopped_by", "operating_time",
                   "max_wear_depth", "max_wear_location", "max_wear_depth_mid_plane",
                   "worn_zone_axial_extent", "worn_zone_axial_extent_per_edge",
                   "worn_zone_circumferential_extent", "worn_area", "worn_volume",
                   "peak_asperity_pressure", "peak_asperity_pressure_first",
                   "asperity_load_share", "asperity_load_share_first", "gap_min",
                   "gap_min_first", "p_max", "p_max_first", "friction_power",
                   "friction_power_first", "final_peak_load", "history", "housing_modes")
    results = {
        "settings": {k: (list(v) if isinstance(v, tuple) else v)
                     for k, v in dataclasses.asdict(settings).items()},
        "case": case.to_dict(),
        "stage1": {k: s1[k] for k in stage1_keys if k in s1},
        "stage2": {p: {lab: {k: v for k, v in e.items() if k != "history"}
                       for lab, e in cases.items()} for p, cases in stage2.items()},
        "trends": {"/".join(k): v for k, v in trends(stage2, settings).items()},
        "stage2_start": "static_equilibrium" if warm is None else "stage1_last_cycle",
        "timing": {"wall_time": wall, "stage1": t_stage1, "stage2": t_stage2,
                   "stage1_compute": compute1,
                   "stage2_compute": sum(e["wall_time"] for c in stage2.values()
                                         for e in c.values()),
                   "stage2_computed": computed,
                   "stage2_reused": sum(len(c) for c in stage2.values()) - computed,
                   "stage2_scheduler": ("LocalCluster" if scheduler is None else str(scheduler)),
                   "stage2_workers": (n_workers or min(_cores(), max(computed, 1))
                                      if scheduler is None else None),
                   "stage2_ideal_speedup": speedup_table(stage2)},
        "figures": figures,
    }
    from ehdfem.io import write_json

    write_json(out / "results.json", results)
    from running_in_report import write_report  # the report module beside this one

    write_report(out / "report.md", results, stage2, settings)
    print(f"wrote {out / 'report.md'} ({wall:.0f} s wall clock; stage 1 {t_stage1:.0f} s, "
          f"stage 2 {t_stage2:.0f} s, {computed} cycles computed)", flush=True)
    return copy.deepcopy(results)
