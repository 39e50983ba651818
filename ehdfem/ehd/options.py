"""The film's physics at an operating point (``FilmOptions``), apart from the journal's position."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.integrate import quad

from .._validation import choice, finite, finite_array
from ..contact import ContactModel


@dataclass(frozen=True, eq=False)
class FilmOptions:
    """The film's physics at an operating point: what the film solves take as ``options=``.

    What describes the film rather than the journal's position (eccentricity,
    speed, elastic deflection) or the time step. ``None`` where a function takes
    ``options`` means ``FilmOptions()``, the defaults below. Change a field
    with ``dataclasses.replace(options, temperature=80.0)``.

    Parameters
    ----------
    shell_speed : float
        Shell angular speed omega_B, rad/s.
    temperature : float or None
        Effective oil temperature, degC (for temperature-dependent lubricants);
        None: the lubricant's reference.
    ambient_pressure : float or (float, float)
        Gauge pressure at the axial edges, Pa: one value for both, or a pair
        (edge z0 at z = -B/2, edge z1 at z = +B/2). A pair of equal values is
        stored as the one value. :attr:`edge_pressures` gives the pair.
    contact : ContactModel or None
        Greenwood-Tripp asperity contact at the quadrature points (mixed
        lubrication); None: a full film.
    profile : ndarray, shape (n_dofs,), or None
        Nodal profile deviation of the shell (e.g. accumulated wear), m, added to
        the geometry's profile. Kept as a read-only copy.
    tilt : (float, float)
        Slope of the journal axis (tX, tY), dimensionless (m/m).
    edges : {"ambient", "closed"}
        Axial edges at ``ambient_pressure``, or no-flux (the long-bearing limit,
        for validation).
    journal_angle : float
        The angle the journal has turned against the shell, rad (the integral of
        omega_J - omega_B over time, :func:`journal_rotation`): the supply holes
        that rotate with the journal (``SupplyHole(rotates_with="journal")``) sit
        at their ``angle`` plus this. A load cycle sets it at every step; a
        static solve takes it as given (default 0).

    Raises
    ------
    TypeError, ValueError
        Naming the parameter and its value, for a non-finite number, a profile
        with non-finite entries, a tilt that is not two numbers, an unknown
        ``edges`` or a ``contact`` that is not a ContactModel.
    """

    shell_speed: float = 0.0
    temperature: float | None = None
    ambient_pressure: float | tuple = 0.0
    contact: ContactModel | None = None
    profile: np.ndarray | None = None
    tilt: tuple = (0.0, 0.0)
    edges: str = "ambient"
    journal_angle: float = 0.0

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "shell_speed", finite("shell_speed", self.shell_speed))
        if self.temperature is not None:
            set_(self, "temperature", finite("temperature", self.temperature))
        set_(self, "ambient_pressure", _edge_values(self.ambient_pressure))
        set_(self, "journal_angle", finite("journal_angle", self.journal_angle))
        if self.contact is not None and not isinstance(self.contact, ContactModel):
            raise TypeError(f"contact must be a ContactModel or None, got {type(self.contact).__name__}")
        if self.profile is not None:
            profile = np.array(finite_array("profile", self.profile), dtype=float)
            profile.flags.writeable = False
            set_(self, "profile", profile)
        set_(self, "tilt", tuple(float(v) for v in finite_array("tilt", self.tilt, shape=(2,))))
        choice("edges", self.edges, ("ambient", "closed"))

    @property
    def edge_pressures(self) -> tuple[float, float]:
        """(p at edge z0, p at edge z1), Pa: :attr:`ambient_pressure` as a pair."""
        a = self.ambient_pressure
        return (a, a) if isinstance(a, float) else a

    def as_dict(self) -> dict:
        """The fields that differ from the defaults, as a plain dict (name -> value).

        The film keywords a caller would have had to pass for these options; the
        running-in checkpoint fingerprint hashes this dict.
        """
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("profile", "contact"):
                if v is not None:
                    out[f.name] = v
            elif v != f.default:
                out[f.name] = v
        return out


def _edge_values(value) -> float | tuple:
    """``ambient_pressure`` checked: a finite number, or a pair of finite numbers (one
    number when both are equal)."""
    if isinstance(value, list | tuple | np.ndarray):
        pair = finite_array("ambient_pressure", value, shape=(2,))
        a, b = float(pair[0]), float(pair[1])
        return a if a == b else (a, b)
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"ambient_pressure must be a number or a pair (z0 edge, z1 edge) of numbers, "
                        f"got {value!r}")
    return finite("ambient_pressure", value)


def journal_rotation(speed, shell_speed, t: float) -> float:
    """The angle the journal has turned against the shell from time 0 to ``t``, rad:
    int_0^t (omega_J - omega_B) dt'.

    Parameters
    ----------
    speed, shell_speed : callable t -> rad/s
        omega_J(t) and omega_B(t), as a :class:`ehdfem.ehd.load_cycle.LoadCycle` holds them.
    t : float
        s (>= 0).

    Returns
    -------
    float
        rad. Adaptive Gauss-Kronrod quadrature (``scipy.integrate.quad``) to 1e-12
        rad: exact to round-off for constant and linear speeds; a tabled
        (piecewise-linear) speed to the tolerance, the adaptive rule splitting at
        its breaks.
    """
    t = finite("t", t)
    if t < 0.0:
        raise ValueError(f"t must be >= 0, got {t!r}")
    if t == 0.0:
        return 0.0
    val, _ = quad(lambda s: float(speed(s) - shell_speed(s)), 0.0, t, epsabs=1e-12, epsrel=1e-12,
                  limit=200)
    return float(val)


def as_options(options) -> FilmOptions:
    """``options``, or ``FilmOptions()`` for None; a TypeError for anything else."""
    if options is None:
        return FilmOptions()
    if not isinstance(options, FilmOptions):
        raise TypeError(f"options must be a FilmOptions or None, got {type(options).__name__}")
    return options
