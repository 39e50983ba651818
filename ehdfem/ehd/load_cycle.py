"""Load cycles: the journal and the JFO film over time, until the cycle repeats.

Backward Euler in time on the film content theta gap (mass-conserving step to
step); at every step the journal position and the film are solved together
(:func:`ehdfem.ehd.instant.solve_instant`: quasi-static force balance, optionally with
the journal mass). A step that does not converge is retried with half the time
step (down to ``min_substep``); the run never continues on an unconverged step.
(docs/load_cycles.md.)
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from tqdm.auto import tqdm

from .._validation import ConvergenceError, choice, finite, finite_array, positive
from ..contact import GREENWOOD_TRIPP_AREA_LIMIT
from ..crank import CrankTrain, big_end_load, main_bearing_load
from ..crank import kinematics as crank_kinematics
from ..film.results import FilmSolution, film_metrics
from .instant import ehd_equilibrium, solve_instant, static_equilibrium
from .options import FilmOptions, as_options, journal_rotation

logger = logging.getLogger(__name__)


def _constant(v):
    return lambda t: v


def _as_time_function(name, value, shape):
    if callable(value):
        return value
    v = finite_array(name, value, shape=shape)
    return lambda t: v


@dataclass(frozen=True, eq=False)
class LoadCycle:
    """Periodic load and speeds.

    Parameters
    ----------
    period : float
        s.
    load : callable t -> (WX, WY)
        External load on the journal, N.
    speed : callable t -> omega_J
        Journal angular speed, rad/s.
    shell_speed : callable t -> omega_B
        Shell angular speed, rad/s.
    frame_speed : callable t -> Omega
        Angular speed of the frame the load, the speeds and the orbit are given in,
        relative to an inertial frame, rad/s (default 0: an inertial frame; the big
        end of a connecting rod: the rod's beta'). With a journal mass the mass
        equation gains the frame's Coriolis, centrifugal and Euler forces
        (:func:`frame_force`); without one it does not enter.
    frame_acceleration : callable t -> dOmega/dt, optional
        rad/s^2 (default None: the central difference of ``frame_speed`` over 1e-6 of
        the period; :meth:`frame_acceleration_at` gives either).
    """

    period: float
    load: Callable
    speed: Callable
    shell_speed: Callable = field(default=lambda t: 0.0)
    frame_speed: Callable = field(default=lambda t: 0.0)
    frame_acceleration: Callable | None = None

    def __post_init__(self):
        positive("period", self.period)
        for name in ("load", "speed", "shell_speed", "frame_speed"):
            f = getattr(self, name)
            if not callable(f):
                shape = (2,) if name == "load" else ()
                object.__setattr__(self, name, _as_time_function(name, f, shape))
        if self.frame_acceleration is not None and not callable(self.frame_acceleration):
            object.__setattr__(self, "frame_acceleration",
                               _as_time_function("frame_acceleration", self.frame_acceleration, ()))
        for t in np.linspace(0.0, self.period, 7):
            finite_array("load(t)", self.load(t), shape=(2,))
            finite("speed(t)", self.speed(t))
            finite("shell_speed(t)", self.shell_speed(t))
            finite("frame_speed(t)", self.frame_speed(t))
            finite("frame_acceleration(t)", self.frame_acceleration_at(t))

    def frame_acceleration_at(self, t: float) -> float:
        """dOmega/dt at t, rad/s^2: ``frame_acceleration(t)``, or without it the central
        difference of ``frame_speed`` over 1e-6 of the period."""
        if self.frame_acceleration is not None:
            return float(self.frame_acceleration(t))
        h = 1e-6 * self.period
        return float((self.frame_speed(t + h) - self.frame_speed(t - h)) / (2.0 * h))

    @classmethod
    def big_end(cls, train: CrankTrain, start_deg: float = 0.0) -> LoadCycle:
        """The big-end bearing of a crank train, in the rod frame.

        The shell is the rod's big-end eye, the journal the crankpin. The load is
        F_B, the force the crankpin exerts on the rod (:func:`ehdfem.crank.big_end_load`),
        in the rod frame (x from the big end towards the small end). The speeds are
        relative to the rod frame: journal omega_crank - beta', shell 0; the frame
        turns at beta' (``frame_speed``, with its exact derivative beta'').

        Parameters
        ----------
        train : CrankTrain
        start_deg : float
            Crank angle at t = 0, deg (theta = start + omega t).

        Returns
        -------
        LoadCycle
            Period: one working cycle (720 deg: two revolutions).
        """
        if not isinstance(train, CrankTrain):
            raise TypeError(f"train must be a CrankTrain, got {train!r}")
        th0 = finite("start_deg", start_deg)
        w = train.speed

        def theta(t):
            return train.angle(t, th0)

        def kin(t):
            return crank_kinematics(train, theta(t))

        return cls(period=train.period,
                   load=lambda t: big_end_load(train, theta(t), frame="rod")[0],
                   speed=lambda t: w - float(kin(t).beta_dot),
                   shell_speed=_constant(0.0),
                   frame_speed=lambda t: float(kin(t).beta_dot),
                   frame_acceleration=lambda t: float(kin(t).beta_ddot))

    @classmethod
    def main_bearing(cls, train: CrankTrain, share: float = 1.0, start_deg: float = 0.0) -> LoadCycle:
        """A main bearing of a single-throw crank, in the block frame.

        The load is :func:`ehdfem.crank.main_bearing_load` (the rod's push on the
        crankpin and the crank's centrifugal force, times ``share``: 1 for one
        bearing taking all of it, else the lever rule's :func:`ehdfem.crank.lever_share`);
        the journal turns at the crank speed, the shell (block) is at rest.

        Parameters
        ----------
        train : CrankTrain
        share : float
            In (0, 1].
        start_deg : float
            Crank angle at t = 0, deg.
        """
        if not isinstance(train, CrankTrain):
            raise TypeError(f"train must be a CrankTrain, got {train!r}")
        th0 = finite("start_deg", start_deg)
        main_bearing_load(train, 0.0, share)  # checks share
        w = train.speed
        return cls(period=train.period,
                   load=lambda t: main_bearing_load(train, train.angle(t, th0), share)[0],
                   speed=_constant(w), shell_speed=_constant(0.0))

    @classmethod
    def from_table(cls, times, loads, speed, shell_speed=0.0, period=None) -> LoadCycle:
        """A cycle from a table of loads, interpolated linearly and periodically.

        Parameters
        ----------
        times : array, shape (n,)
            Increasing times within one cycle, s.
        loads : array, shape (n, 2)
            (WX, WY) at those times, N.
        speed : float or callable
            Journal angular speed, rad/s.
        period : float, optional
            Cycle length, s (default: the last time, the table then closing on itself).
        """
        t = finite_array("times", times)
        W = finite_array("loads", loads)
        if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
            raise ValueError(f"times must be a strictly increasing 1-D array of >= 2 values, got {t!r}")
        if W.shape != (t.size, 2):
            raise ValueError(f"loads must have shape ({t.size}, 2), got {W.shape}")
        T = float(t[-1] - t[0]) if period is None else positive("period", period)
        if period is not None and t[-1] - t[0] > T * (1 + 1e-12):
            raise ValueError(f"times span {t[-1] - t[0]!r} s, longer than period={period!r}")
        tt = np.concatenate([t, [t[0] + T]]) if period is not None else t
        WW = np.vstack([W, W[:1]]) if period is not None else W

        def load(tau):
            x = t[0] + (tau - t[0]) % T
            return np.array([np.interp(x, tt, WW[:, 0]), np.interp(x, tt, WW[:, 1])])

        sp = speed if callable(speed) else _constant(finite("speed", speed))
        ssp = shell_speed if callable(shell_speed) else _constant(finite("shell_speed", shell_speed))
        return cls(period=T, load=load, speed=sp, shell_speed=ssp)

    @classmethod
    def pulsating(cls, peak: float, minimum: float, frequency: float, speed: float,
                  direction: float = np.pi / 2) -> LoadCycle:
        """A raised-cosine pulsating load of fixed direction (the test rig's pulsator).

        W(t) = [W_min + (W_peak - W_min) (1 - cos(2 pi f t)) / 2] (cos d, sin d); the peak
        is at t = 1 / (2 f).

        Parameters
        ----------
        peak, minimum : float
            Load magnitudes, N.
        frequency : float
            Pulsation frequency, Hz (one cycle of this class is 1 / frequency).
        speed : float
            Journal angular speed, rad/s.
        direction : float
            Load direction, rad from +X (pi/2: towards +Y).
        """
        Wp = positive("peak", peak)
        Wm = positive("minimum", minimum, allow_zero=True)
        if Wm > Wp:
            raise ValueError(f"minimum={minimum!r} exceeds peak={peak!r}")
        f = positive("frequency", frequency)
        d = np.array([np.cos(direction), np.sin(direction)])
        om = finite("speed", speed)
        return cls(period=1.0 / f,
                   load=lambda t: (Wm + (Wp - Wm) * 0.5 * (1 - np.cos(2 * np.pi * f * t))) * d,
                   speed=lambda t: om)

    @classmethod
    def rotating(cls, magnitude: float, speed: float, load_speed: float | None = None,
                 phase: float = 0.0) -> LoadCycle:
        """A load of constant magnitude rotating at ``load_speed`` (default: the journal's)."""
        W = positive("magnitude", magnitude)
        om = finite("speed", speed)
        oml = om if load_speed is None else finite("load_speed", load_speed)
        if oml == 0:
            raise ValueError("load_speed must be non-zero for a rotating load")
        return cls(period=2 * np.pi / abs(oml),
                   load=lambda t: W * np.array([np.cos(oml * t + phase), np.sin(oml * t + phase)]),
                   speed=lambda t: om)


def frame_force(cycle: LoadCycle, mass: float, t: float, dt: float, e_history) -> np.ndarray:
    """The frame's inertial forces on the journal mass in the step that ends at t, N.

    In a frame turning at Omega(t) about +Z the journal's m e'' = W + F_film gains

        F = m (Omega^2 e - 2 Omega z x e' - Omega' z x e)

    (centrifugal, Coriolis, Euler; z x (a, b) = (-b, a)). The step evaluates them
    explicitly, at the new time's Omega and Omega' but with the last known position
    e = e_1 and velocity e' = (e_1 - e_2) / dt (``e_history`` = (e_1, e_2), the two
    positions before the step), and adds them to the load: with the second backward
    difference of the positions the step is first order in time, as without them.

    Parameters
    ----------
    cycle : LoadCycle
    mass : float
        Journal mass, kg.
    t : float
        End of the step, s.
    dt : float
        The step, s.
    e_history : (array (2,), array (2,))
        (e_1, e_2), m.
    """
    e1, e2 = (np.asarray(v, dtype=float) for v in e_history)
    om = float(cycle.frame_speed(t))
    omd = cycle.frame_acceleration_at(t)
    v = (e1 - e2) / dt
    z_cross = lambda a: np.array([-a[1], a[0]])  # noqa: E731
    return mass * (om**2 * e1 - 2.0 * om * z_cross(v) - omd * z_cross(e1))


#: the measures of the film content's change in :func:`periodicity_residual`
PERIODIC_NORMS = ("mass", "max")


@dataclass(frozen=True)
class CycleSettings:
    """The numerics of the load cycles a caller runs many times (the running-in steps).

    The fields are the keywords of :func:`run_load_cycle` of the same names.

    Attributes
    ----------
    max_cycles : int
        Load cycles run at most until the cycle repeats (default 10).
    periodic_tol : float
        The orbit and the film content repeat to this, relative (default 1e-3).
    periodic_norm : {"mass", "max"}
        How the film content's change is measured (:func:`periodicity_residual`;
        default "mass").
    scheme : {"bdf2", "euler"}
        Time integration of the film content (default "bdf2").
    step_refinement : float
        1 (default): equal time steps; above 1: graded by the load's magnitude
        (:func:`cycle_time_grid`).
    cavitation : {"jfo", "reynolds", "none"}
        The film's cavitation model (default "jfo").
    max_halvings : int
        Halvings of a time step that does not converge (default 6).
    tol : float
        Newton tolerance of each step (default 1e-6, the scaled residual's max norm; three
        orders below ``periodic_tol``). On the README's main job the headline numbers
        (deepest wear, friction power, worn zone, operating time) moved by 5e-9 to 1.5e-7
        relative against 1e-9, the cycles' oil balance from about 1e-12 to 1e-8 of the
        supply, and the run took 0.86 times the CPU: the last Newton iteration of a step
        from a residual between 1e-9 and 1e-6 is saved.
    """

    max_cycles: int = 10
    periodic_tol: float = 1e-3
    periodic_norm: str = "mass"
    scheme: str = "bdf2"
    step_refinement: float = 1.0
    cavitation: str = "jfo"
    max_halvings: int = 6
    tol: float = 1e-6

    def __post_init__(self) -> None:
        for name, least in (("max_cycles", 1), ("max_halvings", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < least:
                raise ValueError(f"{name} must be an integer >= {least}, got {v!r}")
        positive("periodic_tol", self.periodic_tol)
        choice("periodic_norm", self.periodic_norm, PERIODIC_NORMS)
        positive("tol", self.tol)
        choice("scheme", self.scheme, ("bdf2", "euler"))
        _step_refinement(self.step_refinement)
        choice("cavitation", self.cavitation, ("jfo", "reynolds", "none"))

    def as_dict(self) -> dict:
        """The fields as a plain dict (the keywords of :func:`run_load_cycle`)."""
        return {f: getattr(self, f) for f in self.__dataclass_fields__}


@dataclass(frozen=True, eq=False)
class CycleResult:
    """Histories over the last (periodic) load cycle.

    Attributes
    ----------
    time : ndarray, shape (n_steps + 1,)
        s, from the start of the cycle.
    eccentricity : ndarray, shape (n_steps + 1, 2)
        Journal orbit (eX, eY), m.
    eccentricity_ratio, gap_min, p_max, friction_torque, friction_power,
    supply_flow, side_flow, load_x, load_y, cavity_volume, film_content : ndarray
        Per step; SI units.
    newton_iterations : ndarray of int
        Per step (summed over sub-steps).
    periodicity_residuals : tuple of float
        Per cycle: ``max(|e_end - e_start| / c, max |content change| / max content)``.
    mass_balance : float
        Over the last cycle: the time integral of (net inflow - d content/dt) relative
        to the time integral of the gross flow through the film's boundaries.
    cycles : int
    periodic : bool
        False when the run stopped at ``max_cycles`` without reaching the periodic
        state (only with ``require_periodic=False``).
    final : FilmSolution
        The film at the end of the cycle (warm start for the next run).
    snapshots : dict
        Time -> FilmSolution at the requested instants.
    peak_asperity_pressure, asperity_load_share, asperity_load : ndarray
        Per step (Pa, -, N).
    max_contact_area_ratio : ndarray
        Per step, the largest real contact area ratio A_c / A (dimensionless; the
        Greenwood-Tripp model holds below about 0.1).
    friction_torque_asperity : ndarray
        Per step, the boundary-friction part of ``friction_torque``, N m.
    friction_torque_hydrodynamic : ndarray
        Per step, the film-shear part (the two parts sum to ``friction_torque``), N m.
    gap_min_ratio : ndarray
        Per step, the smallest (deformed, worn, nominal) gap over the clearance,
        gap_min / c: 1 - eccentricity ratio for a rigid aligned journal, and the
        measure of how close the surfaces come when the housing deforms or the
        shell wears (where ``eccentricity_ratio`` may exceed 1).
    gap_min_phi, gap_min_z, p_max_phi, p_max_z, peak_asperity_pressure_phi, peak_asperity_pressure_z : ndarray
        Per step, where the smallest gap, the largest film pressure and the largest
        asperity pressure are (rad in [0, 2 pi), m; nan where there is no asperity
        pressure).
    contact_area, asperity_area : ndarray
        Per step, the nominal area where the mean planes overlap (gap < 0) and where
        the asperity pressure exceeds 1 % of the specific load abs(F) / (D B), m^2
        (:func:`ehdfem.film.results.film_metrics`).
    gap_min_mid_plane, gap_min_edge_z0, gap_min_edge_z1 : ndarray
        Per step, the smallest gap on the axial station nearest z = 0 and on the edges
        z = -B/2 and z = +B/2, m; with ``_phi`` (rad) where on the line it is.
    side_flow_z0, side_flow_z1 : ndarray
        Per step, the outflow through the edges z = -B/2 and z = +B/2, m^3/s
        (their sum is ``side_flow``).
    asperity_sliding_integral : ndarray, shape (n_elements, n_quad), or None
        int over the cycle of ``p_c |U_slide| dt`` at the quadrature points, Pa m (the
        Archard wear depth over one cycle is k_w times this).
    orbit : Orbit or None
        The last cycle's states at its time levels (pressure, fill fraction, journal
        position, structural unknowns): passed back as ``initial`` of a later
        :func:`run_load_cycle` with the same steps, they start its Newton iterations
        (:func:`periodic_prediction`).
    """

    time: np.ndarray
    eccentricity: np.ndarray
    eccentricity_ratio: np.ndarray
    gap_min: np.ndarray
    p_max: np.ndarray
    friction_torque: np.ndarray
    friction_power: np.ndarray
    supply_flow: np.ndarray
    side_flow: np.ndarray
    load: np.ndarray
    cavity_volume: np.ndarray
    film_content: np.ndarray
    newton_iterations: np.ndarray
    periodicity_residuals: tuple
    mass_balance: float
    cycles: int
    final: FilmSolution
    snapshots: dict = field(default_factory=dict)
    peak_asperity_pressure: np.ndarray | None = None
    asperity_load_share: np.ndarray | None = None
    asperity_load: np.ndarray | None = None
    asperity_sliding_integral: np.ndarray | None = None
    periodic: bool = True
    max_contact_area_ratio: np.ndarray | None = None
    friction_torque_asperity: np.ndarray | None = None
    friction_torque_hydrodynamic: np.ndarray | None = None
    gap_min_ratio: np.ndarray | None = None
    gap_min_phi: np.ndarray | None = None
    gap_min_z: np.ndarray | None = None
    p_max_phi: np.ndarray | None = None
    p_max_z: np.ndarray | None = None
    peak_asperity_pressure_phi: np.ndarray | None = None
    peak_asperity_pressure_z: np.ndarray | None = None
    contact_area: np.ndarray | None = None
    asperity_area: np.ndarray | None = None
    gap_min_mid_plane: np.ndarray | None = None
    gap_min_mid_plane_phi: np.ndarray | None = None
    gap_min_edge_z0: np.ndarray | None = None
    gap_min_edge_z0_phi: np.ndarray | None = None
    gap_min_edge_z1: np.ndarray | None = None
    gap_min_edge_z1_phi: np.ndarray | None = None
    side_flow_z0: np.ndarray | None = None
    side_flow_z1: np.ndarray | None = None
    orbit: Orbit | None = field(default=None, repr=False)

    def summary(self) -> dict:
        """Cycle scalars and histories for summary.json.

        Every scalar says what kind of number it is: the keys ending in
        ``_cycle_max``, ``_cycle_min``, ``_cycle_mean`` (time average, trapezoidal
        rule), ``_cycle_integral`` (over the cycle) and ``_final`` (the state at the
        end of the cycle), with ``_phi``, ``_z``, ``_time`` beyond that suffix for
        where and when the extreme is; the older keys without a suffix
        (``gap_min``, ``p_max``, ...) are kept as aliases and their kinds are in
        ``kinds`` (key -> ``"cycle_max"``, ...), as are those of every other scalar.
        """
        hist = {k: getattr(self, k).tolist() for k in (
            "time", "eccentricity_ratio", "gap_min", "p_max", "friction_torque", "friction_power",
            "supply_flow", "side_flow", "cavity_volume", "peak_asperity_pressure",
            "asperity_load_share", "max_contact_area_ratio", "friction_torque_asperity")}
        for k in METRIC_SERIES:
            v = getattr(self, k)
            if v is not None:
                hist[k] = np.asarray(v, dtype=float).tolist()
        hist["eccentricity"] = self.eccentricity.tolist()
        hist["load"] = self.load.tolist()
        hist["newton_iterations"] = self.newton_iterations.tolist()
        mean = self._mean
        out = {
            "gap_min": float(self.gap_min.min()),
            "p_max": float(self.p_max.max()),
            "peak_asperity_pressure": float(self.peak_asperity_pressure.max()),
            "asperity_load_share": float(np.max(self.asperity_load_share)),
            "max_contact_area_ratio": float(np.max(self.max_contact_area_ratio)),
            "contact_model_out_of_range": bool(np.max(self.max_contact_area_ratio)
                                               > GREENWOOD_TRIPP_AREA_LIMIT),
            "friction_torque_asperity": mean(self.friction_torque_asperity),
            "eccentricity_ratio": float(self.eccentricity_ratio.max()),
            "friction_torque": mean(self.friction_torque),
            "friction_power": mean(self.friction_power),
            "supply_flow": mean(self.supply_flow),
            "side_flow": mean(self.side_flow),
            "cycles": self.cycles,
            "periodic": self.periodic,
            "periodicity_residuals": list(self.periodicity_residuals),
            "mass_balance": self.mass_balance,
            "newton_iterations_per_step": float(np.mean(self.newton_iterations[1:])),
        }
        metrics = self.metrics()
        out.update(metrics)
        out["kinds"] = {**{k: kind_of(k) for k in metrics}, **LEGACY_KINDS}
        out["history"] = hist
        return out

    def _mean(self, a) -> float:
        """Time average over the cycle (trapezoidal rule; nan entries left out)."""
        a = np.asarray(a, dtype=float)
        dt = np.diff(self.time)
        mid = 0.5 * (a[1:] + a[:-1])
        ok = np.isfinite(mid)
        if not np.any(ok):
            return float("nan")
        return float(np.sum(mid[ok] * dt[ok]) / np.sum(dt[ok]))

    def metrics(self) -> dict:
        """The cycle scalars with their kind in the key (see :meth:`summary`), SI."""
        t = np.asarray(self.time, dtype=float)
        out = {}

        def extreme(name, kind, where=()):
            a = getattr(self, name)
            if a is None:
                return
            a = np.asarray(a, dtype=float)
            if not np.any(np.isfinite(a)):
                out[f"{name}_{kind}"] = float("nan")
                return
            k = int(np.nanargmax(a) if kind == "cycle_max" else np.nanargmin(a))
            key = f"{name}_{kind}"
            out[key] = float(a[k])
            out[f"{key}_time"] = float(t[k])
            for w in where:
                loc = getattr(self, f"{name}_{w}")
                if loc is not None:
                    out[f"{key}_{w}"] = float(loc[k])

        for name, kind, where in _EXTREMES:
            extreme(name, kind, where)
        for name in _MEANS:
            if getattr(self, name) is not None:
                out[f"{name}_cycle_mean"] = self._mean(getattr(self, name))
        for name in _FINALS:
            if getattr(self, name) is not None:
                out[f"{name}_final"] = float(np.asarray(getattr(self, name))[-1])
        out.update(self._volumes())
        out["mass_balance_cycle_integral"] = float(self.mass_balance)
        return out

    def _volumes(self) -> dict:
        """The cycle's volumes through the supply and the edges, and its flow balance."""
        if self.side_flow_z0 is None or self.side_flow_z1 is None:
            return {}
        dt = np.diff(np.asarray(self.time, dtype=float))
        # the end-of-step flows stand for their step (as the implicit time schemes)
        vol = lambda a: float(np.sum(np.asarray(a, dtype=float)[1:] * dt))  # noqa: E731
        supply, s0, s1 = vol(self.supply_flow), vol(self.side_flow_z0), vol(self.side_flow_z1)
        change = float(self.film_content[-1] - self.film_content[0])
        # relative to the volume through the boundaries step by step (flows that reverse
        # within the cycle cancel in the net volumes)
        gross = vol(np.abs(self.supply_flow) + np.abs(self.side_flow_z0) + np.abs(self.side_flow_z1))
        return {
            "supply_volume_cycle_integral": supply,
            "side_volume_z0_cycle_integral": s0,
            "side_volume_z1_cycle_integral": s1,
            "film_content_change_cycle_integral": change,
            "flow_balance_cycle_integral": (supply - s0 - s1 - change) / max(gross, 1e-300),
        }


#: per-step series of :func:`ehdfem.film.results.film_metrics` and their companions
#: (CycleResult fields of these names; in its summary's ``history`` when recorded)
METRIC_SERIES = (
    "friction_torque_hydrodynamic", "gap_min_ratio", "gap_min_phi", "gap_min_z", "p_max_phi",
    "p_max_z", "peak_asperity_pressure_phi", "peak_asperity_pressure_z", "contact_area",
    "asperity_area", "gap_min_mid_plane", "gap_min_mid_plane_phi", "gap_min_edge_z0",
    "gap_min_edge_z0_phi", "gap_min_edge_z1", "gap_min_edge_z1_phi", "side_flow_z0", "side_flow_z1",
)

# the cycle scalars of CycleResult.metrics: (series, kind, where it is), the means, the finals
_EXTREMES = (
    ("eccentricity_ratio", "cycle_max", ()),
    ("eccentricity_ratio", "cycle_min", ()),
    ("gap_min", "cycle_min", ("phi", "z")),
    ("gap_min_ratio", "cycle_min", ()),
    ("p_max", "cycle_max", ("phi", "z")),
    ("peak_asperity_pressure", "cycle_max", ("phi", "z")),
    ("gap_min_mid_plane", "cycle_min", ("phi",)),
    ("gap_min_edge_z0", "cycle_min", ("phi",)),
    ("gap_min_edge_z1", "cycle_min", ("phi",)),
    ("asperity_load_share", "cycle_max", ()),
    ("contact_area", "cycle_max", ()),
    ("asperity_area", "cycle_max", ()),
    ("max_contact_area_ratio", "cycle_max", ()),
    ("friction_torque", "cycle_max", ()),
    ("friction_power", "cycle_max", ()),
)
_MEANS = ("asperity_load_share", "contact_area", "asperity_area", "friction_torque",
          "friction_torque_hydrodynamic", "friction_torque_asperity", "friction_power",
          "supply_flow", "side_flow", "side_flow_z0", "side_flow_z1", "cavity_volume")
_FINALS = ("eccentricity_ratio", "gap_min", "gap_min_ratio", "p_max", "asperity_load_share")
_INTEGRALS = ("supply_volume", "side_volume_z0", "side_volume_z1", "film_content_change",
              "flow_balance", "mass_balance")


def metric_keys() -> tuple:
    """Every key :meth:`CycleResult.metrics` may write (those of the series recorded)."""
    keys = []
    for name, kind, where in _EXTREMES:
        keys += [f"{name}_{kind}", f"{name}_{kind}_time"] + [f"{name}_{kind}_{w}" for w in where]
    keys += [f"{n}_cycle_mean" for n in _MEANS] + [f"{n}_final" for n in _FINALS]
    keys += [f"{n}_cycle_integral" for n in _INTEGRALS]
    return tuple(keys)


#: the kinds of number a cycle scalar is, by the suffix of its key (after any
#: ``_phi``, ``_z`` or ``_time`` telling where or when)
KINDS = ("cycle_max", "cycle_min", "cycle_mean", "cycle_integral", "final")

#: the kinds of the keys without a suffix in :meth:`CycleResult.summary`
LEGACY_KINDS = {
    "gap_min": "cycle_min",
    "p_max": "cycle_max",
    "peak_asperity_pressure": "cycle_max",
    "asperity_load_share": "cycle_max",
    "max_contact_area_ratio": "cycle_max",
    "contact_model_out_of_range": "cycle_max",
    "friction_torque_asperity": "cycle_mean",
    "eccentricity_ratio": "cycle_max",
    "friction_torque": "cycle_mean",
    "friction_power": "cycle_mean",
    "supply_flow": "cycle_mean",
    "side_flow": "cycle_mean",
    "mass_balance": "cycle_integral",
    "newton_iterations_per_step": "cycle_mean",
    "cycles": "run",
    "periodic": "run",
    "periodicity_residuals": "run",
}


def kind_of(key: str) -> str | None:
    """The kind of a suffixed cycle scalar (``"cycle_max"``, ...; None without a suffix)."""
    for where in ("_phi", "_z", "_time"):
        if key.endswith(where):
            key = key[: -len(where)]
            break
    for kind in KINDS:
        if key.endswith("_" + kind):
            return kind
    return None


def periodicity_residual(mesh, start, end, c: float, norm: str = "mass") -> float:
    """How far a load cycle from ``start`` to ``end`` is from repeating.

    ``r = max(norm(e(T) - e(0)) / c, content change)``, with the journal's mid-plane
    eccentricity e and the nodal film content V (the oil per unit area,
    ``film_content_nodal``):

    * ``"mass"``: ``sum_i M_i abs(V_i(T) - V_i(0)) / sum_i M_i abs(V_i(0))``, M_i the nodal
      areas (the lumped mass): the share of the film's oil that has not returned. It bounds
      the cycle's net flow, ``abs(content(T) - content(0))``, by ``r`` times the film's oil;
    * ``"max"``: ``max_i abs(V_i(T) - V_i(0)) / max_i abs(V_i(0))``: the largest nodal change,
      however small the region it sits in.

    Parameters
    ----------
    mesh : FilmMesh
    start, end : FilmSolution
        The states at the cycle's start and end (with ``extras["eccentricity"]``).
    c : float
        The radial clearance, m.
    norm : {"mass", "max"}

    Returns
    -------
    float
    """
    choice("periodic_norm", norm, PERIODIC_NORMS)
    e0 = np.asarray(start.extras["eccentricity"], dtype=float)
    e1 = np.asarray(end.extras["eccentricity"], dtype=float)
    v0 = np.asarray(start.film_content_nodal, dtype=float)
    change = np.abs(np.asarray(end.film_content_nodal, dtype=float) - v0)
    if norm == "mass":
        w = mesh.lumped_mass()
        content = float(change @ w) / max(float(np.abs(v0) @ w), 1e-300)
    else:
        content = float(change.max()) / max(float(np.abs(v0).max()), 1e-300)
    return float(max(np.linalg.norm(e1 - e0) / c, content))


def _step_refinement(value) -> float:
    """``step_refinement`` as a float, checked: finite and >= 1."""
    r = finite("step_refinement", value)
    if r < 1.0:
        raise ValueError(f"step_refinement must be >= 1 (1: equal steps), got {value!r}")
    return r


#: the largest ratio of neighbouring time steps a graded cycle may have: variable-step BDF2
#: is zero-stable below 1 + sqrt(2); 2 keeps a margin
MAX_STEP_RATIO = 2.0


def cycle_time_grid(cycle: LoadCycle, n_steps: int, step_refinement: float = 1.0) -> np.ndarray:
    """The time levels of one load cycle, ``n_steps + 1`` of them from 0 to the period, s.

    ``step_refinement`` r = 1: equal steps. r > 1: steps graded by the load, r times
    shorter at the largest load magnitude ``w(t) = norm(W(t))`` of the cycle than at the
    smallest; the step density is ``1 + (r - 1) (w(t) - w_min) / (w_max - w_min)``, its
    integral split into equal parts (sampled at 64 points per step). A load of constant
    magnitude gets equal steps. Where the contact and the wear sit at the load peak
    (the test rig's edges), the steps go where the wear is accumulated.

    Raises ValueError where neighbouring steps (the last and the first included: the
    cycle repeats) differ by more than MAX_STEP_RATIO.
    """
    if isinstance(n_steps, bool) or not isinstance(n_steps, int | np.integer) or n_steps < 4:
        raise ValueError(f"n_steps must be an integer >= 4, got {n_steps!r}")
    r = _step_refinement(step_refinement)
    T = cycle.period
    uniform = np.arange(n_steps + 1) * (T / n_steps)
    if r == 1.0:
        return uniform
    tf = np.linspace(0.0, T, 64 * n_steps + 1)
    w = np.array([np.hypot(*np.asarray(cycle.load(t), dtype=float)) for t in tf])
    span = w.max() - w.min()
    if not span > 1e-12 * max(w.max(), 1e-300):
        return uniform
    density = 1.0 + (r - 1.0) * (w - w.min()) / span
    F = np.concatenate(([0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(tf))))
    times = np.interp(np.linspace(0.0, F[-1], n_steps + 1), F, tf)
    times[0], times[-1] = 0.0, T
    h = np.diff(times)
    ratios = np.concatenate((h[1:] / h[:-1], [h[0] / h[-1]]))
    worst = float(max(ratios.max(), (1.0 / ratios).max()))
    if worst > MAX_STEP_RATIO:
        raise ValueError(f"step_refinement={step_refinement!r} with n_steps={n_steps} gives neighbouring "
                         f"time steps {worst:.2f} times apart (at most MAX_STEP_RATIO={MAX_STEP_RATIO:g} "
                         "for BDF2's stability): more steps or a smaller refinement")
    return times


def run_load_cycle(mesh, geom, oil, cycle: LoadCycle, n_steps: int = 180, *, max_cycles: int = 10,
                   periodic_tol: float = 1e-4, initial=None, mass: float | None = None,
                   cavitation: str = "jfo", snapshot_times=(), progress: bool = False,
                   max_halvings: int = 6, tol: float = 1e-9, scheme: str = "bdf2",
                   elastic=None, require_periodic: bool = True,
                   options: FilmOptions | None = None, predictor: bool = True,
                   periodic_norm: str = "mass", step_refinement: float = 1.0) -> CycleResult:
    """Run load cycles until the orbit and the film content repeat.

    Parameters
    ----------
    cycle : LoadCycle
    n_steps : int
        Time steps per cycle.
    max_cycles : int
        Give up (ConvergenceError with the residual per cycle) after this many cycles.
    periodic_tol : float
        Periodicity tolerance on the orbit (relative to c) and the film content
        (:func:`periodicity_residual`).
    initial : CycleResult or FilmSolution, optional
        Warm start (e.g. the previous cycle of a running-in step). Default: the
        static equilibrium under the load at t = 0. A CycleResult (or any object
        with an ``orbit``) of the same steps per cycle also lends its orbit to the
        predictor of the first cycle.
    mass : float, optional
        Journal mass, kg (default: quasi-static). In a turning frame
        (``cycle.frame_speed``) the frame's inertial forces join the mass equation
        (:func:`frame_force`).
    snapshot_times : sequence of float
        Instants within the cycle (s) whose film solutions are kept.
    progress : bool
        Show a tqdm progress bar.
    scheme : {"bdf2", "euler"}
        Time integration of the film content: BDF2 (second order; backward
        Euler on the first step and after a sub-stepped step) or backward
        Euler. A journal mass needs "euler".
    elastic : ElasticModel, optional
        Shaft and housing compliances: every step is then the coupled EHD solve
        (:func:`ehdfem.ehd.instant.ehd_equilibrium`).
    require_periodic : bool
        True (default): a run that is not periodic after ``max_cycles`` raises
        ConvergenceError with the residual per cycle. False: it returns the last
        cycle run, with ``periodic=False`` and a logged warning: the transient
        itself is the result (a load the bearing cannot carry, a start-up).
    options : FilmOptions, optional
        The film's physics, as for :func:`ehdfem.ehd.instant.solve_film`, but for the
        shell speed, which is the cycle's ``shell_speed(t)`` (``options.shell_speed``
        must stay 0).
    predictor : bool
        True (default): each step's Newton starts from a prediction of its end state
        (pressure, fill fraction, journal position, structural unknowns). Where the
        cycle before is known and the journal is within ``PREDICTOR_MAX_MOVE`` (0.1)
        times the clearance of where it was at the same instant then, from that
        cycle's next state shifted by the present offset (:func:`periodic_prediction`);
        else from the linear extrapolation of the two steps before
        (:func:`predict_state`), unless no clean step precedes it or the last step
        moved the journal by more than ``PREDICTOR_MAX_MOVE`` times the clearance; and
        from the last step alone where the prediction fails. False: always from the
        last step. The converged step is the same to the Newton tolerance either way.
    periodic_norm : {"mass", "max"}
        How the film content's change over a cycle enters the periodicity residual
        (:func:`periodicity_residual`): "mass" (default) the film's content that changed,
        integrated over the film, relative to the film's content; "max" the largest
        nodal change relative to the largest nodal content.
    step_refinement : float
        1 (default): equal time steps. Above 1: the steps graded by the load's
        magnitude, this many times shorter at its largest than at its smallest
        (:func:`cycle_time_grid`); the same time levels in every cycle.

    Returns
    -------
    CycleResult
    """
    if isinstance(n_steps, bool) or not isinstance(n_steps, int | np.integer) or n_steps < 4:
        raise ValueError(f"n_steps must be an integer >= 4, got {n_steps!r}")
    if isinstance(max_cycles, bool) or not isinstance(max_cycles, int | np.integer) or max_cycles < 1:
        raise ValueError(f"max_cycles must be an integer >= 1, got {max_cycles!r}")
    if not isinstance(require_periodic, bool):
        raise ValueError(f"require_periodic must be True or False, got {require_periodic!r}")
    if not isinstance(predictor, bool):
        raise ValueError(f"predictor must be True or False, got {predictor!r}")
    positive("periodic_tol", periodic_tol)
    choice("periodic_norm", periodic_norm, PERIODIC_NORMS)
    if mass is not None:
        positive("mass", mass)
    choice("scheme", scheme, ("bdf2", "euler"))
    options = as_options(options)
    if options.shell_speed != 0.0:
        raise ValueError(f"the shell speed of a load cycle is cycle.shell_speed(t), not "
                         f"options.shell_speed={options.shell_speed!r}")
    if mass is not None and scheme == "bdf2":
        raise ValueError("a journal mass needs scheme='euler' (BDF2 is implemented for the film only)")
    T = cycle.period
    dt0 = T / n_steps
    times = cycle_time_grid(cycle, n_steps, step_refinement)  # equal steps: the levels n dt0
    # equal steps are exactly dt0 each (np.diff of the levels differs from it by round-off)
    steps = np.diff(times) if step_refinement != 1.0 else np.full(n_steps, dt0)
    c = geom.radial_clearance
    if elastic is not None and mass is not None:
        raise ValueError("a journal mass with an elastic structure is not supported")
    if initial is None:
        W0 = cycle.load(0.0)
        if elastic is None:
            eq = static_equilibrium(mesh, geom, oil, load=W0, speed=cycle.speed(0.0) - 0.0,
                                    cavitation=cavitation,
                                    options=replace(options, shell_speed=cycle.shell_speed(0.0)))
        else:
            eq = ehd_equilibrium(mesh, geom, oil, W0, cycle.speed(0.0), elastic,
                                 cavitation=cavitation,
                                 options=replace(options, shell_speed=cycle.shell_speed(0.0)))
        state = eq.solution
    else:
        state = getattr(initial, "final", initial)
    e_prev2 = np.asarray(state.extras["eccentricity"], dtype=float)

    # one bar per cycle as it is run (how many cycles the orbit needs is not known ahead)
    bar = tqdm(total=n_steps, disable=not progress, desc="load cycle 1", unit="step", leave=False)
    residuals = []
    before = None  # the state one full step before `state` (for BDF2)
    orbit_prev = getattr(initial, "orbit", None)  # the cycle before: Newton starts
    keep_orbit = 2 * (n_steps + 1) * np.size(state.pressure) <= ORBIT_MAX_VALUES
    if not keep_orbit:
        logger.info("load cycle of %d steps on %d dofs: no orbit kept (above ORBIT_MAX_VALUES=%g "
                    "values); the steps start from the linear extrapolation", n_steps,
                    np.size(state.pressure), ORBIT_MAX_VALUES)
    if orbit_prev is not None and not orbit_prev.fits(n_steps, state):
        orbit_prev = None
    try:
        for k in range(max_cycles):
            if k:
                bar.reset(total=n_steps)
                bar.set_description(f"load cycle {k + 1}")
            rec = _Recorder(state, cycle, 0.0)
            start = state
            e_prev = np.asarray(state.extras["eccentricity"], dtype=float)
            snaps = {}
            states = [_light(state)] if keep_orbit else None
            for n in range(n_steps):
                t0, t1 = times[n], times[n + 1]
                h, h_before = steps[n], steps[n - 1]  # (n = 0: the cycle before's last step)
                prev2 = before if scheme == "bdf2" else None
                guess = None
                if predictor and orbit_prev is not None and _smooth(state, orbit_prev.point(n), c):
                    guess = periodic_prediction(state, orbit_prev.point(n), orbit_prev.point(n + 1))
                elif predictor and before is not None and _smooth(state, before, c):
                    guess = predict_state(state, before, h / h_before)
                new, e_hist, its, clean = _advance(mesh, geom, oil, cycle, state, t0, h, mass,
                                                   (e_prev, e_prev2), cavitation, max_halvings, tol,
                                                   options, prev2, elastic, guess, h_before)
                before = state if clean else None
                state = new
                e_prev2, e_prev = e_hist
                rec.add(state, cycle, t1, its)
                if keep_orbit:
                    states.append(_light(state))
                for ts in snapshot_times:
                    if abs(ts - t1) <= 0.5 * h + 1e-15 * T:
                        snaps[float(ts)] = state
                bar.update(1)
            res = periodicity_residual(mesh, start, state, c, periodic_norm)
            residuals.append(res)
            orbit_prev = Orbit.of(states) if keep_orbit else None
            logger.info("load cycle %d: periodicity residual %.3e", k + 1, res)
            if res < periodic_tol:
                return replace(rec.result(tuple(residuals), k + 1, state, snaps, start),
                               orbit=orbit_prev)
    finally:
        bar.close()
    if not require_periodic:
        logger.warning("load cycle not periodic after max_cycles=%d (residuals per cycle %s, "
                       "periodic_tol=%g): returning the last cycle run", max_cycles,
                       ", ".join(f"{r:.2e}" for r in residuals), periodic_tol)
        out = rec.result(tuple(residuals), max_cycles, state, snaps, start)
        return replace(out, periodic=False, orbit=orbit_prev)
    raise ConvergenceError(
        f"load cycle not periodic after max_cycles={max_cycles}: residuals per cycle "
        f"{', '.join(f'{r:.2e}' for r in residuals)} (periodic_tol={periodic_tol:g})",
        history=tuple(residuals))


class PredictedState:
    """A Newton start extrapolated in time: the fields a warm start reads.

    Attributes
    ----------
    pressure : ndarray
        Film pressure, Pa (non-negative).
    fill_fraction : ndarray
        Fill fraction, in [0, 1].
    extras : dict
        ``"eccentricity"`` (m) and, with an elastic structure, ``"structural"`` (the
        structural unknowns over the clearance).
    """

    def __init__(self, pressure, fill_fraction, extras):
        self.pressure = pressure
        self.fill_fraction = fill_fraction
        self.extras = extras


#: the predictor extrapolates only where the last step moved the journal by at most this
#: times the clearance: measured on a 4-step cycle (4-40 kN) a step after a move of 0.23 c
#: took 38 Newton iterations from the extrapolation, 6 from the last step; on 24 steps of
#: the same cycle (moves up to 0.055 c) the extrapolation saved an iteration in 12 steps
PREDICTOR_MAX_MOVE = 0.1


def _smooth(state, before, c) -> bool:
    """Whether the journal of ``state`` is within PREDICTOR_MAX_MOVE c of ``before``'s: the
    last step (the linear extrapolation) or the same instant of the cycle before (the
    periodic prediction)."""
    move = np.subtract(state.extras["eccentricity"], before.extras["eccentricity"])
    return bool(np.linalg.norm(move) <= PREDICTOR_MAX_MOVE * c)


#: the most values (pressure and fill fraction at every time level) an orbit may hold,
#: 200 MB: the main job's 24 steps on 2 425 dofs hold 1.2e5; a 180-step cycle on 7e4
#: dofs is the largest that keeps one
ORBIT_MAX_VALUES = 2.5e7


class Orbit:
    """A load cycle's states at its time levels: the next cycle's Newton starts.

    Attributes
    ----------
    pressure, fill_fraction : ndarray, shape (n_steps + 1, n_dofs)
        Pa and -, at t = 0, dt, ..., T.
    eccentricity : ndarray, shape (n_steps + 1, 2)
        m.
    structural : ndarray, shape (n_steps + 1, n_structural), or None
        The structural unknowns over the clearance (None without a structure).
    """

    KEYS = ("pressure", "fill_fraction", "eccentricity", "structural")

    def __init__(self, pressure, fill_fraction, eccentricity, structural=None):
        self.pressure = np.asarray(pressure, dtype=float)
        self.fill_fraction = np.asarray(fill_fraction, dtype=float)
        self.eccentricity = np.asarray(eccentricity, dtype=float)
        self.structural = None if structural is None else np.asarray(structural, dtype=float)

    @classmethod
    def of(cls, states) -> Orbit | None:
        """From the states of one cycle (None when the structure's size changes)."""
        ys = [s.extras.get("structural") for s in states]
        if any(y is None for y in ys):
            ys = None
        elif len({np.shape(y) for y in ys}) != 1:
            return None
        return cls([s.pressure for s in states], [s.fill_fraction for s in states],
                   [s.extras["eccentricity"] for s in states], ys)

    def __len__(self) -> int:
        return self.pressure.shape[0]

    def point(self, i: int) -> PredictedState:
        extras = {"eccentricity": tuple(self.eccentricity[i])}
        if self.structural is not None:
            extras["structural"] = self.structural[i]
        return PredictedState(self.pressure[i], self.fill_fraction[i], extras)

    def fits(self, n_steps: int, state) -> bool:
        """Whether this orbit can predict a cycle of ``n_steps`` from ``state``."""
        y = state.extras.get("structural")
        return (len(self) == n_steps + 1 and self.pressure.shape[1] == np.size(state.pressure)
                and (self.structural is None) == (y is None)
                and (y is None or self.structural.shape[1] == np.size(y)))

    def arrays(self, prefix: str) -> dict:
        return {prefix + k: getattr(self, k) for k in self.KEYS if getattr(self, k) is not None}

    @classmethod
    def from_arrays(cls, a, prefix: str) -> Orbit | None:
        if prefix + "pressure" not in a:
            return None
        return cls(*(np.array(a[prefix + k]) if prefix + k in a else None for k in cls.KEYS))


def _light(s) -> PredictedState:
    """The fields of a state an orbit keeps (copies: no film solution held)."""
    extras = {"eccentricity": tuple(float(v) for v in s.extras["eccentricity"])}
    if s.extras.get("structural") is not None:
        extras["structural"] = np.array(s.extras["structural"], dtype=float)
    return PredictedState(np.array(s.pressure, dtype=float), np.array(s.fill_fraction, dtype=float),
                          extras)


def _shifted(state, ref, base, w: float = 1.0) -> PredictedState:
    """``base + w (state - ref)`` for the pressure (clipped at zero), the fill fraction
    (clipped to [0, 1]), the journal position and the structural unknowns (those of
    ``state`` alone where ``ref`` or ``base`` has none of the same shape)."""
    def shift(a, b, d):
        return np.asarray(d, dtype=float) + w * (np.asarray(a, dtype=float) - np.asarray(b, dtype=float))

    extras = {"eccentricity": tuple(shift(state.extras["eccentricity"], ref.extras["eccentricity"],
                                          base.extras["eccentricity"]))}
    y = state.extras.get("structural")
    if y is not None:
        y0, y1 = ref.extras.get("structural"), base.extras.get("structural")
        extras["structural"] = shift(y, y0, y1) if y0 is not None and y1 is not None and \
            np.shape(y0) == np.shape(y) else np.array(y, dtype=float)
    return PredictedState(
        np.maximum(shift(state.pressure, ref.pressure, base.pressure), 0.0),
        np.clip(shift(state.fill_fraction, ref.fill_fraction, base.fill_fraction), 0.0, 1.0), extras)


def periodic_prediction(state, now_before, next_before) -> PredictedState:
    """The next step's Newton start from the cycle before: ``y_(n+1) + (x_n - y_n)``.

    ``state`` is x_n, ``now_before`` and ``next_before`` the previous cycle's states at
    the same instant and one step later (y_n, y_(n+1)); the fields as in
    :func:`predict_state`, with the same clipping. Exact for a periodic orbit; a cycle
    still converging to it carries its offset x_n - y_n along.
    """
    return _shifted(state, now_before, next_before)


def predict_state(state, before, ratio: float = 1.0) -> PredictedState:
    """The next step's Newton start, the linear extrapolation of the last two levels.

    ``x_n + w (x_n - x_{n-1})`` for the pressure, the fill fraction, the journal position
    and the structural unknowns of ``state`` (x_n) and ``before`` (x_{n-1}), w = ``ratio``
    the next step over the last one (1: ``2 x_n - x_{n-1}``); the pressure clipped at zero
    and the fill fraction to [0, 1] (the complementarity's bounds). Its error is O(dt^2)
    where the solution is smooth in time; where the cavitation boundary jumps it is as far
    off as the last step.
    """
    return _shifted(state, before, state, float(ratio))


def _advance(mesh, geom, oil, cycle, state, t0, dt, mass, e_hist, cavitation, max_halvings, tol,
             options, previous2=None, elastic=None, guess=None, dt_previous=None):
    """One time step of size dt from t0, sub-stepped on failure (``options``: the
    film's FilmOptions, its shell speed replaced by the cycle's). ``guess``: the
    predicted Newton start of the whole step (:func:`predict_state`), tried first; where
    it fails the step is tried once more from ``state`` before it is sub-stepped.
    ``previous2`` (BDF2): the state ``dt_previous`` before ``state``.

    Returns (state, eccentricity history, Newton iterations, whether it was one clean step).
    """
    e_prev, e_prev2 = e_hist
    n_sub = 1
    for _attempt in range(max_halvings + 1 + (guess is not None)):
        start = guess if (_attempt == 0 and guess is not None) else None
        try:
            s, ep, ep2, its = state, e_prev, e_prev2, 0
            h = dt / n_sub
            for j in range(n_sub):
                t = t0 + (j + 1) * h
                # the journal's turn against the shell carries the rotating supply holes
                opts = replace(options, shell_speed=cycle.shell_speed(t),
                               journal_angle=options.journal_angle
                               + journal_rotation(cycle.speed, cycle.shell_speed, t))
                warm = s if start is None else start
                if elastic is None:
                    W = cycle.load(t)
                    if mass:  # a turning frame's inertial forces (zero in an inertial frame)
                        W = W + frame_force(cycle, mass, t, h, (ep, ep2))
                    sol, e = solve_instant(
                        mesh, geom, oil, W, cycle.speed(t), previous=s, dt=h,
                        eccentricity0=np.asarray(warm.extras["eccentricity"]), cavitation=cavitation,
                        initial=warm, mass=mass, e_history=(ep, ep2) if mass else None, tol=tol,
                        previous2=previous2 if n_sub == 1 else None, options=opts,
                        dt_previous=dt_previous)
                else:
                    r = ehd_equilibrium(
                        mesh, geom, oil, cycle.load(t), cycle.speed(t), elastic, previous=s, dt=h,
                        initial=warm, cavitation=cavitation, tol=tol,
                        previous2=previous2 if n_sub == 1 else None, options=opts,
                        dt_previous=dt_previous)
                    sol, e = r.solution, r.eccentricity
                its += sol.history.iterations
                s, ep2, ep = sol, ep, e
            return s, (ep2, ep), its, n_sub == 1
        except (ConvergenceError, ValueError) as err:
            if start is not None:
                logger.info("step at t=%.6g s failed from the predicted start (%s); again from the "
                            "last step", t0, err)
                continue
            if n_sub == 2 ** max_halvings:
                raise ConvergenceError(
                    f"time step at t={t0:.6g} s did not converge even with dt={dt / n_sub:.3g} s "
                    f"({n_sub} sub-steps): {err}", history=getattr(err, "history", None)) from err
            logger.info("step at t=%.6g s failed (%s); retrying with %d sub-steps", t0, err, 2 * n_sub)
            n_sub *= 2
    raise AssertionError("unreachable")


class _Recorder:
    def __init__(self, state, cycle, t0):
        self.rows = []
        self.metrics = []  # film_metrics per row (None for a warm state without a film)
        self.sliding = None
        self.add(state, cycle, t0, 0)

    def add(self, s, cycle, t, its):
        e = np.asarray(s.extras["eccentricity"])
        self.rows.append((t, e, s.gap_min, s.p_max, s.friction_torque,
                          s.friction_power, s.supply_flow, s.side_flow, np.asarray(cycle.load(t)),
                          s.cavity_volume, s.film_content, its,
                          s.extras.get("net_inflow", 0.0) - s.extras.get("dVdt", 0.0),
                          s.extras.get("gross_flow", 0.0), s.peak_asperity_pressure,
                          s.asperity_load_share, s.asperity_load,
                          getattr(s, "max_contact_area_ratio", 0.0),  # a warm state has none
                          getattr(s, "friction_torque_asperity", 0.0)))
        self.metrics.append(_step_metrics(s))
        pc = s.extras.get("asperity_q")
        if pc is not None and len(self.rows) > 1:
            dt = t - self.rows[-2][0]
            # backward Euler / BDF2 levels: the state at the end of a step stands for it
            add = np.asarray(pc) * abs(s.extras.get("sliding_speed", 0.0)) * dt
            self.sliding = add if self.sliding is None else self.sliding + add

    def result(self, residuals, cycles, final, snaps, start):
        cols = list(zip(*self.rows, strict=True))
        time = np.array(cols[0])
        ecc = np.array(cols[1])
        supply = np.array(cols[6])
        side = np.array(cols[7])
        content = np.array(cols[10])
        dt = np.diff(time)
        # each step's discrete balance (net inflow - d content/dt of its time scheme)
        # acts over that step; relative to the gross flow through the film
        imbalance = float(np.sum(np.array(cols[12])[1:] * dt))
        gross = float(np.sum(np.array(cols[13])[1:] * dt))
        mb = imbalance / max(gross, 1e-300)
        _warn_range(np.array(cols[17]))
        series = self._series(np.array(cols[2]) / _clearance(start))
        return CycleResult(**series,
            time=time, eccentricity=ecc, eccentricity_ratio=np.linalg.norm(ecc, axis=1) / _clearance(start),
            gap_min=np.array(cols[2]), p_max=np.array(cols[3]), friction_torque=np.array(cols[4]),
            friction_power=np.array(cols[5]), supply_flow=supply, side_flow=side, load=np.array(cols[8]),
            cavity_volume=np.array(cols[9]), film_content=content,
            newton_iterations=np.array(cols[11], dtype=int), periodicity_residuals=residuals,
            mass_balance=float(mb), cycles=cycles, final=final, snapshots=snaps,
            peak_asperity_pressure=np.array(cols[14]), asperity_load_share=np.array(cols[15]),
            asperity_load=np.array(cols[16]), asperity_sliding_integral=self.sliding,
            max_contact_area_ratio=np.array(cols[17]), friction_torque_asperity=np.array(cols[18]))

    def _series(self, gap_ratio) -> dict:
        """The :data:`METRIC_SERIES` arrays; a start without a film (a warm state) takes
        the values of the cycle's end, the same state of the periodic cycle."""
        rows = list(self.metrics)
        if rows[0] is None:
            rows[0] = rows[-1]
        out = {"gap_min_ratio": np.asarray(gap_ratio, dtype=float)}
        if any(r is None for r in rows):
            return out
        for k in METRIC_SERIES:
            if k != "gap_min_ratio":
                out[k] = np.array([r[k] for r in rows], dtype=float)
        return out


def _step_metrics(s) -> dict | None:
    """film_metrics of a step's film and its friction split (None for a warm state)."""
    if not isinstance(s, FilmSolution) or s.mesh.radius is None:
        return None
    out = film_metrics(s)
    out["friction_torque_hydrodynamic"] = float(s.friction_torque_hydrodynamic)
    return out


def _warn_range(ratios: np.ndarray) -> None:
    """One warning per cycle run when its contact leaves the Greenwood-Tripp range."""
    top = float(np.max(ratios))
    if top > GREENWOOD_TRIPP_AREA_LIMIT:
            logger.warning("load cycle: Greenwood-Tripp contact outside its range, real contact area "
                           "ratio up to %.3g (the model holds below about 0.1)", top)


def _clearance(sol):
    return sol.extras["clearance"]
