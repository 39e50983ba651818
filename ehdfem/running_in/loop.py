"""The running-in simulation: periodic EHD load cycles alternating with Archard wear updates.

Each step (docs/running_in.md, after Sander et al. 2016, the iterative approach of
Offner): run the load cycle to its periodic state with the current shell profile
(warm-started from the last cycle), integrate the Archard wear rate over the
cycle at the quadrature points, choose the operating time the step represents
(the rest of the operating point, capped so no node wears deeper than the
wear model's ``max_depth_increment``), add the projected depth to the profile,
and yield a record. The programme's operating points follow one another; a point
ends early when contact has become insignificant. A checkpoint after every step
lets a killed run resume from the last finished step with the same result.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.interpolate import LinearNDInterpolator
from tqdm.auto import tqdm

from .._validation import finite, positive
from ..ehd.load_cycle import CycleSettings, LoadCycle, Orbit, run_load_cycle
from ..ehd.options import FilmOptions, as_options
from ..wear import WearModel, cycle_wear_rate, step_duration, worn_volume
from .checkpoint import load_checkpoint, run_fingerprint, save_checkpoint, warm_arrays

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class OperatingPoint:
    """One point of the operating programme.

    Parameters
    ----------
    cycle : LoadCycle
        Load and speed over one cycle.
    duration : float or None
        Operating time at this point, s; None: until running-in is complete.
    temperature : float, optional
        Effective oil temperature, degC.
    name : str
    """

    cycle: LoadCycle
    duration: float | None = None
    temperature: float | None = None
    name: str = ""

    def __post_init__(self):
        if not isinstance(self.cycle, LoadCycle):
            raise TypeError(f"cycle must be a LoadCycle, got {type(self.cycle).__name__}")
        if self.duration is not None:
            positive("duration", self.duration)
        if self.temperature is not None:
            finite("temperature", self.temperature)


def rig_programme(peak: float, minimum: float, frequency: float = 80.0,
                  speeds_rpm=(1000, 2000, 3000, 4000, 5000, 6000, 7000, 6000, 5000, 4000, 3000, 2000,
                              1000),
                  step_duration: float = 1200.0, direction: float = np.pi / 2,
                  temperature: float | None = None) -> tuple:
    """The test rig's procedure: a pulsating load at each speed for ``step_duration`` s
    (1000 rpm up to 7000 rpm in steps and back down, 20 minutes each)."""
    return tuple(OperatingPoint(cycle=LoadCycle.pulsating(peak, minimum, frequency, n * np.pi / 30,
                                                          direction), duration=step_duration,
                                temperature=temperature, name=f"{n} rpm") for n in speeds_rpm)


@dataclass(frozen=True)
class Criteria:
    """When contact has become insignificant.

    Parameters
    ----------
    peak_asperity_pressure : float
        Pa; the cycle's peak asperity pressure below this ends the point.
    asperity_load_share : float
        The cycle's largest asperity share of the load below this ends the point.
    min_increment : float
        m; a step that wears less than this anywhere is negligible.
    """

    peak_asperity_pressure: float = 1e6
    asperity_load_share: float = 1e-3
    min_increment: float = 1e-9

    def met(self, peak, share, increment) -> bool:
        return bool(peak < self.peak_asperity_pressure or share < self.asperity_load_share
                    or increment < self.min_increment)

    def landing_fraction(self, previous: RunningInRecord | None, peak: float, share: float,
                         increment: float, contact=None) -> float:
        """The fraction of the next full step that lands on the first of the contact
        criteria, from the log-linear trend of the peak asperity pressure and the share
        over the last step; 1 when no criterion is predicted to be crossed within it.

        ``previous`` is the last step's record (its contact before its wear and its deepest
        increment), ``peak`` and ``share`` the contact now, ``increment`` the deepest wear
        of the next full step. Without a previous step, the peak asperity pressure's trend
        is the contact model's own (``contact``, a :class:`ehdfem.contact.ContactModel`):
        d ln p_c / d h at the gap that gives the peak, the gap at the peak opening by the
        wear. That overestimates the fall (the journal and the housing follow the worn
        surface), so the first step lands short of the threshold rather than past it. The
        fraction is at least :data:`MIN_LANDING_FRACTION`, so a trend that flattens near a
        threshold cannot make the steps vanish.
        """
        if increment <= 0.0:
            return 1.0
        if previous is None or previous.max_increment <= 0.0:
            limit = self.peak_asperity_pressure
            if contact is None or limit <= 0.0 or not peak > limit:
                return 1.0
            slope = _contact_slope(contact, peak)
            if not slope > 0.0:
                return 1.0
            theta = float(np.log(peak / limit) / (slope * increment))
            return float(np.clip(theta, MIN_LANDING_FRACTION, 1.0))
        theta = 1.0
        for now, before, limit in ((peak, previous.peak_asperity_pressure,
                                    self.peak_asperity_pressure),
                                   (share, previous.asperity_load_share,
                                    self.asperity_load_share)):
            if limit <= 0.0 or now <= limit or before <= now or now <= 0.0:
                continue  # off, already met (handled by met) or not falling
            slope = (np.log(before) - np.log(now)) / previous.max_increment  # per metre of wear
            theta = min(theta, float(np.log(now / limit) / (slope * increment)))
        return float(np.clip(theta, MIN_LANDING_FRACTION, 1.0))


    def steps_to_run_in(self, records: Sequence[RunningInRecord], max_depth_increment: float,
                        contact=None) -> int | None:
        """An estimate of the running-in steps still to come after ``records`` (those of
        one operating point, the last one not run in): the wear still needed to bring the
        peak asperity pressure or the share to its criterion, by the trend of the last two
        steps (one step: the contact law's slope, as :meth:`landing_fraction`), in steps of
        ``max_depth_increment``, plus the step whose cycle finds the point run in. None
        when no contact criterion is active and falling (the step limit is the only
        estimate). For progress bars: the landing steps and a changing trend make it
        approximate."""
        positive("max_depth_increment", max_depth_increment)
        last = records[-1]
        if self.met(last.peak_asperity_pressure, last.asperity_load_share, last.max_increment):
            return 0
        before = records[-2] if len(records) > 1 else None
        needed = []
        for name, limit in (("peak_asperity_pressure", self.peak_asperity_pressure),
                            ("asperity_load_share", self.asperity_load_share)):
            now = getattr(last, name)
            if limit <= 0.0 or not now > limit:
                continue
            if before is not None and before.max_increment > 0.0:
                prev = getattr(before, name)
                if not prev > now:
                    continue  # not falling
                slope = (np.log(prev) - np.log(now)) / before.max_increment
            elif name == "peak_asperity_pressure" and contact is not None:
                slope = _contact_slope(contact, now)
            else:
                continue
            if slope > 0.0:
                needed.append(np.log(now / limit) / slope - last.max_increment)
        if not needed:
            return None
        return int(np.ceil(max(min(needed), 0.0) / max_depth_increment - 1e-9)) + 1


#: the smallest fraction of a full step :meth:`Criteria.landing_fraction` shortens a step to
MIN_LANDING_FRACTION = 0.1


def _contact_slope(contact, pressure: float) -> float:
    """-d ln p_c / d h (1/m) of the contact model at the gap where p_c = ``pressure``
    (bisection on the monotone law over [-10, 10] combined roughnesses)."""
    sigma = contact.roughness.sigma
    lo, hi = -10.0 * sigma, 10.0 * sigma
    if not (float(contact.pressure(lo)) > pressure > float(contact.pressure(hi))):
        return float("nan")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if float(contact.pressure(mid)) > pressure:
            lo = mid
        else:
            hi = mid
    h = 0.5 * (lo + hi)
    return float(-contact.pressure_derivative(h) / contact.pressure(h))


@dataclass(frozen=True)
class RunningInRecord:
    """One running-in step (SI units).

    ``wear`` is the accumulated nodal wear depth after the step (m, on the film
    dofs); the scalars describe the load cycle the step was computed on, and
    ``metrics`` holds all its cycle scalars (:meth:`ehdfem.ehd.load_cycle.CycleResult.metrics`).
    """

    step: int
    point: int
    point_name: str
    operating_time: float
    duration: float
    peak_asperity_pressure: float
    asperity_load_share: float
    gap_min: float
    p_max: float
    friction_power: float
    friction_torque: float
    max_wear_depth: float
    max_increment: float
    worn_volume: float
    cycles: int
    wear: np.ndarray = field(repr=False, default=None)
    metrics: dict = field(repr=False, default_factory=dict)

    def scalars(self) -> dict:
        d = asdict(self)
        d.pop("wear")
        return d


@dataclass(frozen=True, eq=False)
class RunningInResult:
    """All records of a running-in run, and the final state."""

    records: tuple
    profile: np.ndarray
    final_cycle: object

    def history(self) -> dict:
        keys = [k for k in RunningInRecord.__dataclass_fields__ if k != "wear"]
        return {k: [getattr(r, k) for r in self.records] for k in keys}


class WarmState:
    """The film state that warm-starts the next load cycle (exactly restorable): the
    pressure, fill fraction, film content and journal (and structure) position at the end
    of a cycle, with the cycle's orbit where it was kept. ``run_load_cycle(...,
    initial=...)`` takes it (:func:`checkpoint_warm_state`)."""

    SCALARS = ("gap_min", "p_max", "friction_torque", "friction_power", "supply_flow", "side_flow",
               "cavity_volume", "film_content", "peak_asperity_pressure", "asperity_load_share",
               "asperity_load")

    def __init__(self, sol, orbit: Orbit | None = None):
        self.orbit = orbit  # the cycle's states: the next cycle's Newton starts
        self.pressure = np.array(sol.pressure)
        self.fill_fraction = np.array(sol.fill_fraction)
        self.film_content_nodal = np.array(sol.film_content_nodal)
        for k in self.SCALARS:
            setattr(self, k, float(getattr(sol, k)))
        self.extras = {"eccentricity": tuple(float(v) for v in sol.extras["eccentricity"]),
                       "clearance": float(sol.extras["clearance"])}
        if sol.extras.get("structural") is not None:
            self.extras["structural"] = np.array(sol.extras["structural"])

    def arrays(self) -> dict:
        out = {"warm_pressure": self.pressure, "warm_fill_fraction": self.fill_fraction,
               "warm_content": self.film_content_nodal,
               "warm_eccentricity": np.array(self.extras["eccentricity"]),
               "warm_scalars": np.array([getattr(self, k) for k in self.SCALARS]),
               "warm_clearance": np.array(self.extras["clearance"])}
        if "structural" in self.extras:
            out["warm_structural"] = self.extras["structural"]
        if self.orbit is not None:
            out.update(self.orbit.arrays("warm_orbit_"))
        return out

    @classmethod
    def from_arrays(cls, a) -> WarmState:
        self = cls.__new__(cls)
        self.pressure = np.array(a["warm_pressure"])
        self.fill_fraction = np.array(a["warm_fill_fraction"])
        self.film_content_nodal = np.array(a["warm_content"])
        for k, v in zip(cls.SCALARS, np.asarray(a["warm_scalars"]), strict=True):
            setattr(self, k, float(v))
        self.extras = {"eccentricity": tuple(float(v) for v in a["warm_eccentricity"]),
                       "clearance": float(a["warm_clearance"])}
        if "warm_structural" in a:
            self.extras["structural"] = np.array(a["warm_structural"])
        self.orbit = Orbit.from_arrays(a, "warm_orbit_")
        return self


def checkpoint_warm_state(path) -> WarmState | None:
    """The film state that ended the last finished step of a running-in checkpoint
    (``running_in_checkpoint.npz``), with that step's load cycle as its orbit where the
    cycle kept one; None where the checkpoint holds no step yet.

    A Newton start for load cycles on the same mesh and steps per cycle at other
    operating points or on another profile (``run_load_cycle(..., initial=...)``), in
    place of their own static equilibria: the test-rig study's stage-2 cycles start from
    the running-in's last one. The periodic state they reach is the same to the
    periodicity tolerance.

    Raises
    ------
    FileNotFoundError
        When there is no file at ``path``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"path: no running-in checkpoint at {str(path)!r}")
    with np.load(path, allow_pickle=False) as a:
        arrays = warm_arrays(a)
    return None if arrays is None else WarmState.from_arrays(arrays)


def _resume(path: Path, fingerprint: str):
    """(records, profile, warm state, point, time in point) from a checkpoint."""
    c = load_checkpoint(path, fingerprint)
    records = [RunningInRecord(**r, wear=w) for r, w in zip(c.records, c.wear_history, strict=True)]
    warm = None if c.warm is None else WarmState.from_arrays(c.warm)
    return records, c.profile, warm, c.point, c.time_in_point


def running_in(mesh, geom, oil, programme, wear: WearModel, *, contact, elastic=None,
               n_steps: int = 60, criteria: Criteria | None = None, checkpoint=None,
               profile0=None, max_steps: int = 100, progress: bool = False,
               cycle: CycleSettings | None = None, cycle_progress: bool = False,
               options: FilmOptions | None = None, on_step=None) -> Iterator[RunningInRecord]:
    """Generate running-in steps.

    Parameters
    ----------
    programme : OperatingPoint or sequence of OperatingPoint
    wear : WearModel
    contact : ContactModel
        Greenwood-Tripp contact (wear needs asperity pressure).
    elastic : ElasticModel, optional
        Shaft and housing compliances (the test rig's edge loading comes from the
        bending shaft).
    n_steps : int
        Time steps per load cycle.
    criteria : Criteria
        When a point is run in.
    checkpoint : path, optional
        An ``.npz`` written after every step; if it exists, the run resumes from
        it (records already finished are yielded again first, so the consumer
        sees the whole run).
    profile0 : ndarray, shape (n_dofs,), optional
        Initial profile deviation (e.g. a worn profile of an earlier study), m.
    max_steps : int
        Safety limit on the number of steps.
    cycle : CycleSettings, optional
        The numerics of each step's load cycles (default ``CycleSettings()``).
    cycle_progress : bool
        Show the progress bar of each load cycle (``progress`` is the running-in's).
    options : FilmOptions, optional
        The film's physics (ambient pressure, tilt, ...), as for
        :func:`ehdfem.ehd.instant.solve_film`; the contact model is ``contact``, the
        profile ``profile0`` plus the wear, and an operating point's temperature
        replaces ``options.temperature``.
    on_step : callable, optional
        ``on_step(record, orbit)``, called before each record is yielded, with the
        :class:`~ehdfem.ehd.load_cycle.Orbit` of the load cycle the step was computed on
        (its states at the cycle's time levels, e.g. to warm-start a later solve on the
        worn shell); None where it is not kept: the earlier steps of a resumed run (the
        checkpoint keeps the last one's), or a film too large for an orbit.

    Yields
    ------
    RunningInRecord
    """
    if contact is None:
        raise ValueError("running_in needs a contact model (contact=ContactModel(...))")
    if not isinstance(wear, WearModel):
        raise TypeError(f"wear must be a WearModel, got {type(wear).__name__}")
    points = (programme,) if isinstance(programme, OperatingPoint) else tuple(programme)
    if not points or not all(isinstance(p, OperatingPoint) for p in points):
        raise TypeError("programme must be an OperatingPoint or a non-empty sequence of them")
    criteria = Criteria() if criteria is None else criteria
    options = as_options(options)
    if options.contact is not None or options.profile is not None:
        raise ValueError("running_in takes the contact model as contact= and the initial profile as "
                         "profile0=, not in options")
    cycle = CycleSettings() if cycle is None else cycle
    if not isinstance(cycle, CycleSettings):
        raise TypeError(f"cycle must be a CycleSettings or None, got {type(cycle).__name__}")
    if on_step is not None and not callable(on_step):
        raise TypeError(f"on_step must be a callable or None, got {type(on_step).__name__}")
    profile = np.zeros(mesh.n_dofs) if profile0 is None else np.array(profile0, dtype=float)
    if profile.shape != (mesh.n_dofs,) or np.any(~np.isfinite(profile)):
        raise ValueError(f"profile0 must be a finite array of shape ({mesh.n_dofs},)")
    fp = run_fingerprint(mesh, points, wear, n_steps, profile0, geom=geom, oil=oil,
                         contact=contact, elastic=elastic, criteria=criteria,
                         film_kwargs=options.as_dict(), cycle_options=cycle.as_dict())
    records, warm, point, t_point = [], None, 0, 0.0
    path = None if checkpoint is None else Path(checkpoint)
    if path is not None and path.exists():
        records, profile, warm, point, t_point = _resume(path, fp)
        logger.info("resuming running-in from %s after step %d", path, len(records))
        for k, rec in enumerate(records):
            if on_step is not None:
                on_step(rec, warm.orbit if warm is not None and k == len(records) - 1 else None)
            yield rec
    op_time = records[-1].operating_time if records else 0.0
    bar = tqdm(total=max_steps, initial=len(records), disable=not progress, desc="running-in",
               unit="step")
    try:
        while point < len(points) and len(records) < max_steps:
            op = points[point]
            film = replace(options, contact=contact, profile=profile)
            if op.temperature is not None:
                film = replace(film, temperature=op.temperature)
            res = run_load_cycle(mesh, geom, oil, op.cycle, n_steps=n_steps, initial=warm,
                                 elastic=elastic, max_cycles=cycle.max_cycles,
                                 periodic_tol=cycle.periodic_tol, periodic_norm=cycle.periodic_norm,
                                 scheme=cycle.scheme, step_refinement=cycle.step_refinement,
                                 cavitation=cycle.cavitation, max_halvings=cycle.max_halvings,
                                 tol=cycle.tol, progress=cycle_progress, options=film)
            rate = cycle_wear_rate(mesh, res.asperity_sliding_integral, op.cycle.period, wear)
            remaining = np.inf if op.duration is None else op.duration - t_point
            dt_op = step_duration(rate, wear, remaining)
            if not np.isfinite(dt_op):  # no contact and no duration: nothing more to wear
                dt_op = 0.0
            peak = float(res.peak_asperity_pressure.max())
            share = float(res.asperity_load_share.max())
            last = records[-1] if records and records[-1].point == point else None
            full = float((rate * dt_op).max()) if rate.size else 0.0  # a full step's deepest wear
            met = criteria.met(peak, share, full)
            if met:  # run in on this profile: the point ends without wearing it further
                dt_op = 0.0
            else:  # land on the criterion's crossing instead of stepping past it
                dt_op *= criteria.landing_fraction(last, peak, share, full, contact)
            increment = rate * dt_op
            profile = profile + increment
            t_point += dt_op
            op_time += dt_op
            rec = RunningInRecord(
                step=len(records), point=point, point_name=op.name, operating_time=op_time,
                duration=dt_op, peak_asperity_pressure=peak, asperity_load_share=share,
                gap_min=float(res.gap_min.min()), p_max=float(res.p_max.max()),
                friction_power=float(res.summary()["friction_power"]),
                friction_torque=float(res.summary()["friction_torque"]),
                max_wear_depth=float(profile.max() - (0 if profile0 is None else np.max(profile0))),
                max_increment=float(increment.max()), worn_volume=worn_volume(mesh, profile)
                - (0.0 if profile0 is None else worn_volume(mesh, profile0)),
                cycles=res.cycles, wear=profile - (0 if profile0 is None else profile0),
                metrics=res.metrics())
            records.append(rec)
            warm = WarmState(res.final, res.orbit)
            logger.info("running-in step %d (%s): peak p_c %.3g MPa, share %.3g, max wear %.3g um",
                        rec.step, op.name, peak / 1e6, share, rec.max_wear_depth * 1e6)
            done_point = met or (op.duration is not None and t_point >= op.duration * (1 - 1e-12))
            if done_point:
                point, t_point = point + 1, 0.0
            if path is not None:
                save_checkpoint(path, records=records, profile=profile, warm=warm, point=point,
                                 time_in_point=t_point, fingerprint=fp)
            bar.update(1)
            if on_step is not None:
                on_step(rec, res.orbit)
            yield rec
    finally:
        bar.close()


def run_running_in(mesh, geom, oil, programme, wear: WearModel, *, contact, elastic=None,
                   n_steps: int = 60, criteria: Criteria | None = None, checkpoint=None,
                   profile0=None, max_steps: int = 100, progress: bool = False,
                   cycle: CycleSettings | None = None, cycle_progress: bool = False,
                   options: FilmOptions | None = None, on_step=None) -> RunningInResult:
    """Consume :func:`running_in` and return all its records and the final profile.

    The parameters are those of :func:`running_in`.
    """
    records = list(running_in(mesh, geom, oil, programme, wear, contact=contact, elastic=elastic,
                              n_steps=n_steps, criteria=criteria, checkpoint=checkpoint,
                              profile0=profile0, max_steps=max_steps, progress=progress,
                              cycle=cycle, cycle_progress=cycle_progress, options=options,
                              on_step=on_step))
    prof = (records[-1].wear if records else np.zeros(mesh.n_dofs)) + (0 if profile0 is None
                                                                      else np.asarray(profile0))
    return RunningInResult(records=tuple(records), profile=prof, final_cycle=None)


def save_profile(path, mesh, profile) -> None:
    """Save a (worn) nodal profile with the dof coordinates, so a later study can load it."""
    np.savez(path, x=mesh.x, z=mesh.z, profile=np.asarray(profile, dtype=float))


def load_profile(path, mesh) -> np.ndarray:
    """Load a saved profile onto this mesh's dofs (interpolated if the meshes differ)."""
    with np.load(path) as a:
        x, z, s = a["x"], a["z"], a["profile"]
    if x.shape == mesh.x.shape and np.allclose(x, mesh.x) and np.allclose(z, mesh.z):
        return s.copy()
    L = mesh.length
    # periodic in x: pad by one period on both sides
    X = np.concatenate([x - L, x, x + L])
    Z = np.concatenate([z, z, z])
    S = np.concatenate([s, s, s])
    out = LinearNDInterpolator(np.column_stack([X, Z]), S)(mesh.x, mesh.z)
    if np.any(~np.isfinite(out)):
        raise ValueError("the saved profile does not cover this mesh")
    return out
