"""The sections of the case kinds: one frozen dataclass per TOML table, with its SI builder.

Units: every key without a unit suffix is SI (m, Pa, Pa s, kg/m^3, s); a suffix
names the unit of the file value (``_deg`` degrees, ``_rpm`` rev/min,
``_C`` degC, ``_N`` newton, ``_s`` second, ``_Hz`` hertz). The section objects
convert to SI for the solver (``OperatingSection.speed`` in rad/s,
``SupplyHoleEntry.angle`` in rad, ...) and build the objects of the pipeline
(``GeometrySection.build()`` -> :class:`ehdfem.geometry.BearingGeometry`, ...).
Lubricant models live in :data:`LUBRICANT_MODELS`; add an entry there for a new law.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import ClassVar

from ..contact import ContactModel
from ..ehd.load_cycle import LoadCycle
from ..film.mesh import film_mesh
from ..geometry import HOLE_FRAMES, BearingGeometry, SupplyGroove, SupplyHole
from ..linalg.settings import MemorySettings
from ..lubricant import DENSITY_LAWS, PRESSURE_LAWS, Lubricant
from ..running_in.loop import Criteria, OperatingPoint, rig_programme
from ..structure.compliance import RESIDUALS
from ..structure.housing import LOAD_TRANSFERS, ElasticMaterial, Support, load_housing
from ..structure.shaft import Shaft, ShaftMaterial, ShaftSection, ShaftSupport
from ..thermal import HeatBalance
from ..wear import WearModel
from .schema import (
    POSITIVE,
    Array,
    CaseError,
    Choice,
    Flag,
    Integer,
    Real,
    Section,
    Tables,
    Text,
    Variants,
    Vector,
    _cos_sin_deg,
    _rejected_as,
    key,
    parse_table,
    section,
    variant_section,
)

__all__ = [
    "ContactSection",
    "CriteriaSection",
    "CycleOperatingSection",
    "GeometrySection",
    "HOUSING_REGIONS",
    "HousingSection",
    "LOAD_CYCLE_TYPES",
    "LUBRICANT_MODELS",
    "LUBRICANT_SECTION",
    "LoadCyclePulsating",
    "LoadCycleRotating",
    "LoadCycleTable",
    "LubricantNewtonian",
    "LubricantSAE0W20",
    "LubricantVogel",
    "MeshSection",
    "OperatingSection",
    "PROGRAMME_TYPES",
    "ProgrammeRig",
    "ProgrammeSingle",
    "RunningInOperatingSection",
    "RunningInSection",
    "ShaftCaseSection",
    "ShaftSegmentEntry",
    "SupplyGrooveEntry",
    "SupplyHoleEntry",
    "THERMAL_SECTION",
    "ThermalSection",
    "WearSection",
]


# ---------------------------------------------------------------------------------------------
# sections of the static case (geometry, lubricant, mesh, operating)


@dataclass(frozen=True)
class SupplyHoleEntry:
    """``[[geometry.supply]] type = "hole"``: a circular supply hole."""

    TAG: ClassVar = ("type", "hole")
    angle_deg: float = key(
        type=Real(),
        unit="deg",
        doc="circumferential position of the hole centre, from +X towards +Y (a rotating hole: "
        "where it is when the journal has not turned against the shell)",
    )
    diameter: float = key(type=POSITIVE, unit="m", doc="hole diameter")
    pressure: float = key(0.0, Real(min=0.0), "Pa", "supply pressure (gauge)")
    z: float = key(0.0, Real(), "m", "axial position of the hole centre (0: mid-plane)")
    rotates_with: str = key(
        "shell",
        Choice(HOLE_FRAMES),
        "-",
        "\"shell\": fixed in the shell; \"journal\": drilled in the journal (a crankpin "
        "drilling), at angle_deg plus the journal's turn against the shell",
    )

    @property
    def angle(self) -> float:
        """rad."""
        return math.radians(self.angle_deg)

    def build(self):
        return SupplyHole(
            angle=self.angle,
            diameter=self.diameter,
            pressure=self.pressure,
            z=self.z,
            rotates_with=self.rotates_with,
        )


@dataclass(frozen=True)
class SupplyGrooveEntry:
    """``[[geometry.supply]] type = "groove"``: a supply groove, partial or full (360 deg)."""

    TAG: ClassVar = ("type", "groove")
    angle_deg: float = key(
        type=Real(),
        unit="deg",
        doc="circumferential position of the groove centre line (any value for a full groove)",
    )
    arc_width_deg: float = key(
        type=Real(min=0.0, max=360.0, min_inclusive=False),
        unit="deg",
        doc="circumferential width of the groove; 360 for a full circumferential groove",
    )
    pressure: float = key(0.0, Real(min=0.0), "Pa", "supply pressure (gauge)")
    axial_length: float | None = key(
        None,
        POSITIVE,
        "m",
        "axial width of the groove; omit for the full bearing width (not with arc_width_deg = 360)",
    )
    axial_position: float = key(
        0.0, Real(), "m", "axial position of the groove centre line (0: mid-plane)"
    )

    @property
    def angle(self) -> float:
        """rad."""
        return math.radians(self.angle_deg)

    def build(self):
        return SupplyGroove(
            angle=self.angle,
            arc_width=math.radians(self.arc_width_deg),
            pressure=self.pressure,
            axial_length=self.axial_length,
            axial_position=self.axial_position,
        )


SUPPLY_TYPES = MappingProxyType({"hole": SupplyHoleEntry, "groove": SupplyGrooveEntry})


@dataclass(frozen=True)
class GeometrySection:
    """``[geometry]``: bearing dimensions and oil supply features."""

    diameter: float = key(type=POSITIVE, unit="m", doc="journal diameter D")
    width: float = key(type=POSITIVE, unit="m", doc="bearing width B")
    radial_clearance: float = key(
        type=POSITIVE, unit="m", doc="radial clearance c (below 5 % of D)"
    )
    supply: tuple = key(
        (),
        Variants("type", SUPPLY_TYPES, many=True),
        "-",
        "oil supply features, `[[geometry.supply]]` entries (see below)",
    )
    profile_file: str | None = key(
        None,
        Text(),
        "-",
        "initial shell profile deviation (m, positive where material is absent): an .npz from "
        "`ehdfem.running_in.loop.save_profile`, e.g. a running-in run's `worn_profile.npz`; a "
        "relative path is taken from the case file's folder",
    )

    def validate(self, k: str) -> None:
        if self.radial_clearance >= 0.05 * self.diameter:
            raise CaseError(
                f"{k}.radial_clearance",
                f"out of range: must be below 0.05 * diameter = {0.05 * self.diameter:g} m",
                self.radial_clearance,
            )
        for i, s in enumerate(self.supply):
            kk = f"{k}.supply[{i}]"
            if isinstance(s, SupplyHoleEntry):
                if abs(s.z) + s.diameter / 2 >= self.width / 2:
                    raise CaseError(
                        f"{kk}.diameter",
                        f"the hole at z = {s.z:g} m does not fit inside the width {self.width:g} m",
                        s.diameter,
                    )
            else:
                self._validate_groove(kk, s)
        if self.profile_file is not None and not self.profile_file.endswith(".npz"):
            raise CaseError(
                f"{k}.profile_file",
                "must name an .npz file written by ehdfem.running_in.loop.save_profile",
                self.profile_file,
            )
        with _rejected_as(k):  # anything BearingGeometry knows and we do not
            self.build()

    def _validate_groove(self, kk: str, s: SupplyGrooveEntry) -> None:
        full = s.arc_width_deg == 360.0
        if s.axial_length is None:
            if full:
                raise CaseError(
                    f"{kk}.axial_length",
                    "is required for a full circumferential groove (arc_width_deg = 360)",
                )
            if s.axial_position != 0.0:
                raise CaseError(
                    f"{kk}.axial_position",
                    "needs axial_length (a groove without one spans the whole width)",
                    s.axial_position,
                )
            return
        if s.axial_length > self.width:
            raise CaseError(
                f"{kk}.axial_length", f"exceeds the width {self.width:g} m", s.axial_length
            )
        if full and s.axial_length >= self.width:
            raise CaseError(
                f"{kk}.axial_length",
                f"a full circumferential groove as wide as the bearing ({self.width:g} m) "
                "leaves no film",
                s.axial_length,
            )
        if abs(s.axial_position) + s.axial_length / 2 > self.width / 2 * (1 + 1e-12):
            raise CaseError(
                f"{kk}.axial_position",
                f"the groove, {s.axial_length:g} m wide, does not fit inside the width "
                f"{self.width:g} m there",
                s.axial_position,
            )

    def build(self):
        """The :class:`ehdfem.BearingGeometry` (SI, angles in rad; ``profile_file`` is read
        by the runners, on the film mesh)."""
        return BearingGeometry(
            diameter=self.diameter,
            width=self.width,
            radial_clearance=self.radial_clearance,
            supply=[s.build() for s in self.supply],
        )


def _pressure_law_key():
    return key(
        "none",
        Choice(PRESSURE_LAWS),
        "-",
        "pressure-viscosity law (a rigid film has no solution beyond a limiting load)",
    )


def _alpha_key():
    return key(None, Real(min=0.0), "1/Pa", 'Barus coefficient (with pressure_law = "barus")')


def _roelands_z_key():
    return key(
        None,
        POSITIVE,
        "-",
        'Roelands index Z (with pressure_law = "roelands")',
    )


def _density_law_key():
    return key(
        "constant",
        Choice(DENSITY_LAWS),
        "-",
        'density against pressure ("dowson_higginson": a compressible film)',
    )


def _check_pressure_law(sec, k: str, *, alpha_for_roelands: bool = False) -> None:
    law = sec.pressure_law
    if law == "barus" and sec.alpha is None:
        raise CaseError(f"{k}.alpha", "is required with pressure_law = 'barus'")
    if law != "barus" and sec.alpha is not None and not (law == "roelands" and alpha_for_roelands):
        raise CaseError(
            f"{k}.alpha", f"is only used with pressure_law = 'barus', not {law!r}", sec.alpha
        )
    if (
        law == "roelands"
        and sec.roelands_z is None
        and not (alpha_for_roelands and sec.alpha is not None)
    ):
        raise CaseError(
            f"{k}.roelands_z",
            "is required with pressure_law = 'roelands'"
            + (" (or alpha, to match its slope)" if alpha_for_roelands else ""),
        )
    if law != "roelands" and sec.roelands_z is not None:
        raise CaseError(
            f"{k}.roelands_z",
            f"is only used with pressure_law = 'roelands', not {law!r}",
            sec.roelands_z,
        )
    if law == "roelands" and sec.roelands_z is not None and sec.alpha is not None:
        raise CaseError(
            f"{k}.alpha",
            "give roelands_z or alpha with pressure_law = 'roelands', not both",
            sec.alpha,
        )


@dataclass(frozen=True)
class LubricantNewtonian:
    """``[lubricant] model = "newtonian"``: constant viscosity, independent of temperature."""

    TAG: ClassVar = ("model", "newtonian")
    temperature_dependent: ClassVar = False
    viscosity: float = key(
        type=POSITIVE,
        unit="Pa s",
        doc="dynamic viscosity (an effective value at the operating temperature)",
    )
    density: float = key(850.0, POSITIVE, "kg/m^3", "density at p = 0")
    pressure_law: str = _pressure_law_key()
    alpha: float | None = _alpha_key()
    roelands_z: float | None = _roelands_z_key()
    density_law: str = _density_law_key()

    def validate(self, k: str) -> None:
        _check_pressure_law(self, k)

    def build(self, temperature_C=None):
        """The :class:`ehdfem.Lubricant` (``temperature_C`` is not used)."""
        return Lubricant.newtonian(
            viscosity=self.viscosity,
            density=self.density,
            pressure_law=self.pressure_law,
            alpha=self.alpha,
            roelands_z=self.roelands_z,
            density_law=self.density_law,
        )


@dataclass(frozen=True)
class LubricantVogel:
    """``[lubricant] model = "vogel"``: eta0(T) = a exp(b / (T + c)), T in degC.

    T is ``operating.temperature_C``, the reference (effective) temperature of the film.
    """

    TAG: ClassVar = ("model", "vogel")
    temperature_dependent: ClassVar = True
    a: float = key(type=POSITIVE, unit="Pa s", doc="Vogel pre-factor a")
    b: float = key(type=POSITIVE, unit="degC", doc="Vogel parameter b")
    c: float = key(
        type=Real(), unit="degC", doc="Vogel parameter c (T + c > 0 at the operating point)"
    )
    density: float = key(850.0, POSITIVE, "kg/m^3", "density at p = 0")
    pressure_law: str = _pressure_law_key()
    alpha: float | None = key(
        None,
        Real(min=0.0),
        "1/Pa",
        'Barus coefficient; with "roelands" instead of roelands_z: Z matching this slope at p = 0',
    )
    roelands_z: float | None = _roelands_z_key()
    cross_eta_inf_ratio: float | None = key(
        None,
        Real(min=0.0, max=1.0),
        "-",
        "Cross thinning: eta_inf / eta (all three cross_ keys or none)",
    )
    cross_K: float | None = key(None, POSITIVE, "s", "Cross time constant K")
    cross_m: float | None = key(None, POSITIVE, "-", "Cross exponent m")
    density_law: str = _density_law_key()

    def validate(self, k: str) -> None:
        _check_pressure_law(self, k, alpha_for_roelands=True)
        cross = {
            "cross_eta_inf_ratio": self.cross_eta_inf_ratio,
            "cross_K": self.cross_K,
            "cross_m": self.cross_m,
        }
        given = [n for n, v in cross.items() if v is not None]
        if given and len(given) < 3:
            missing = next(n for n in cross if n not in given)
            raise CaseError(
                f"{k}.{missing}",
                f"is required with {', '.join(given)} (Cross thinning takes all three)",
            )

    def build(self, temperature_C):
        """The :class:`ehdfem.Lubricant` at its reference temperature ``temperature_C`` (degC)."""
        return Lubricant.vogel(
            self.a,
            self.b,
            self.c,
            temperature_C,
            density=self.density,
            pressure_law=self.pressure_law,
            alpha=self.alpha,
            roelands_z=self.roelands_z,
            cross_eta_inf_ratio=self.cross_eta_inf_ratio,
            cross_K=self.cross_K,
            cross_m=self.cross_m,
            density_law=self.density_law,
        )


@dataclass(frozen=True)
class LubricantSAE0W20:
    """``[lubricant] model = "sae_0w20"``: the 0W-20-like preset (Vogel, Cross fitted to HTHS).

    See :meth:`ehdfem.Lubricant.sae_0w20` for its data and their status.
    """

    TAG: ClassVar = ("model", "sae_0w20")
    temperature_dependent: ClassVar = True
    pressure_law: str = key(
        "none",
        Choice(PRESSURE_LAWS),
        "-",
        '"barus"/"roelands" with the preset\'s alpha',
    )
    shear_thinning: bool = key(True, Flag(), "-", "include the preset's Cross thinning")
    density_law: str = _density_law_key()

    def build(self, temperature_C):
        """:meth:`ehdfem.Lubricant.sae_0w20` at ``temperature_C`` (degC)."""
        return Lubricant.sae_0w20(
            temperature_C,
            pressure_law=self.pressure_law,
            shear_thinning=self.shear_thinning,
            density_law=self.density_law,
        )


#: ``[lubricant] model = ...`` -> its section dataclass, each with ``build(temperature_C)``
#: -> Lubricant and a ``temperature_dependent`` flag (then operating.temperature_C is required).
LUBRICANT_MODELS: dict[str, type] = {
    "newtonian": LubricantNewtonian,
    "vogel": LubricantVogel,
    "sae_0w20": LubricantSAE0W20,
}


#: the largest film mesh a case may ask for, nodes (``n_circumferential x (n_axial + 1)``);
#: the finest benchmarked film, 720 x 160, has 115 920 (docs/performance.md)
MAX_FILM_NODES = 2_000_000


@dataclass(frozen=True)
class MeshSection:
    """``[mesh]``: the film mesh; the defaults suit the test-rig bearing."""

    n_circumferential: int = key(
        120, Integer(min=3, max=1_000_000), "-", "intervals around the circumference"
    )
    n_axial: int = key(30, Integer(min=1, max=100_000), "-", "intervals across the width")
    axial_grading: float = key(
        0.0,
        Real(min=0.0, max=1.0, max_inclusive=False),
        "-",
        "0 uniform; towards 1 clusters the axial spacing at both edges",
    )
    circumferential_zone_deg: tuple | None = key(
        None,
        Array(Real(), min_len=2, max_len=2),
        "deg",
        "[start, end] of an angular zone (counter-clockwise from start to end, from +X towards "
        "+Y) whose circumferential spacing is circumferential_refinement times finer: where a "
        "load of fixed direction is carried; omit: uniform",
    )
    circumferential_refinement: float = key(
        1.0,
        Real(min=1.0, max=100.0),
        "-",
        "ratio of the circumferential spacing outside circumferential_zone_deg to inside it",
    )
    memory_check: bool = key(
        True,
        Flag(),
        "-",
        "estimate the run's memory before the set-up and refuse a run that exceeds "
        "memory_fraction of the available memory (exit status 1); false: never refuse",
    )
    memory_fraction: float = key(
        0.8,
        Real(min=0.0, max=1.0, min_inclusive=False),
        "-",
        "the fraction of the available memory a run may take (see memory_check)",
    )

    @property
    def nodes(self) -> int:
        """The film nodes of this mesh (before supply features move grid lines), ``n_c (n_a + 1)``."""
        return self.n_circumferential * (self.n_axial + 1)

    def memory_settings(self) -> MemorySettings:
        """The :class:`ehdfem.linalg.settings.MemorySettings` of ``memory_check`` and ``memory_fraction``."""
        return MemorySettings(check=self.memory_check, fraction=self.memory_fraction)

    def validate(self, k: str) -> None:
        if self.circumferential_refinement > 1.0 and self.circumferential_zone_deg is None:
            raise CaseError(
                f"{k}.circumferential_refinement",
                "needs circumferential_zone_deg (the zone to refine)",
                self.circumferential_refinement,
            )
        nodes = self.nodes
        if nodes > MAX_FILM_NODES:
            raise CaseError(
                k,
                f"n_circumferential x (n_axial + 1) = {nodes} film nodes, more than "
                f"{MAX_FILM_NODES} (beyond the memory and run time of the film solvers)",
                [self.n_circumferential, self.n_axial],
            )

    def build(self, geom):
        """The :class:`ehdfem.FilmMesh` for ``geom``.

        Raises
        ------
        CaseError
            At ``mesh`` when the mesh cannot be made for this geometry (a supply feature it
            does not resolve): known only when it is built, so not by :func:`parse_case`.
        """
        with _rejected_as("mesh", also=(RuntimeError,)):  # RuntimeError: snapping inverted cells
            zone = self.circumferential_zone_deg
            return film_mesh(
                geom,
                self.n_circumferential,
                self.n_axial,
                axial_grading=self.axial_grading,
                circumferential_zone=None if zone is None else tuple(map(math.radians, zone)),
                circumferential_refinement=self.circumferential_refinement,
            )


def _speed_key():
    return key(
        type=Real(nonzero=True),
        unit="rev/min",
        doc="journal speed, positive in +phi (from +X towards +Y)",
    )


def _shell_speed_key():
    return key(0.0, Real(), "rev/min", "shell speed (0 for the test rig)")


def _temperature_key():
    return key(
        None,
        Real(min=-273.15, min_inclusive=False),
        "degC",
        "effective oil temperature (needed by temperature-dependent oils)",
    )


def _cavitation_key():
    return key(
        "jfo",
        Choice(("jfo", "reynolds", "none")),
        "-",
        "mass-conserving JFO, Swift-Stieber (Reynolds) or none (negative pressures)",
    )


@dataclass(frozen=True)
class _EdgePressures:
    """A pressure >= 0 for both axial edges, or an array of two (edge z0, edge z1)."""

    def parse(self, v, k: str):
        if isinstance(v, list | tuple):
            if len(v) != 2:
                raise CaseError(k, "must be a number or an array of 2 numbers (z0 edge, z1 edge)", v)
            a, b = (Real(min=0.0).parse(x, f"{k}[{i}]") for i, x in enumerate(v))
            return a if a == b else (a, b)
        return Real(min=0.0).parse(v, k)

    def describe(self) -> str:
        return "float >= 0, or array of 2 floats >= 0"


def _ambient_key():
    return key(
        0.0,
        _EdgePressures(),
        "Pa",
        "gauge pressure at the axial edges: one value, or [z0 edge (z = -B/2), z1 edge (z = +B/2)]",
    )


class _Speeds:
    """SI speeds of an operating section (``speed_rpm``, ``shell_speed_rpm`` in the file)."""

    @property
    def speed(self) -> float:
        """Journal angular speed, rad/s."""
        return self.speed_rpm * 2.0 * math.pi / 60.0

    @property
    def shell_speed(self) -> float:
        """Shell angular speed, rad/s."""
        return self.shell_speed_rpm * 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class OperatingSection(_Speeds):
    """``[operating]``: one operating point; the load as ``load_N`` or magnitude and direction."""

    speed_rpm: float = _speed_key()
    load_N: tuple | None = key(
        None,
        Vector(2, nonzero=True),
        "N",
        "external load (WX, WY) on the journal (or the next two keys)",
    )
    load_magnitude_N: float | None = key(
        None, POSITIVE, "N", "load magnitude, with load_direction_deg"
    )
    load_direction_deg: float | None = key(
        None, Real(), "deg", "direction of the load on the journal, from +X towards +Y"
    )
    shell_speed_rpm: float = _shell_speed_key()
    temperature_C: float | None = _temperature_key()
    cavitation: str = _cavitation_key()
    ambient_pressure: float | tuple = _ambient_key()

    def validate(self, k: str):
        if self.load_N is not None and (
            self.load_magnitude_N is not None or self.load_direction_deg is not None
        ):
            raise CaseError(
                f"{k}.load_N",
                "give either load_N or load_magnitude_N with load_direction_deg, not both",
                self.load_N,
            )
        if self.load_N is None:
            if self.load_magnitude_N is None:
                raise CaseError(
                    f"{k}.load_N", "is required (or load_magnitude_N with load_direction_deg)"
                )
            if self.load_direction_deg is None:
                raise CaseError(f"{k}.load_direction_deg", "is required with load_magnitude_N")
            cs = _cos_sin_deg(self.load_direction_deg)
            # resolved form: the load vector, whichever way the file gave it
            return replace(
                self,
                load_N=(self.load_magnitude_N * cs[0], self.load_magnitude_N * cs[1]),
                load_magnitude_N=None,
                load_direction_deg=None,
            )
        return None

    @property
    def load(self) -> tuple:
        """(WX, WY), N."""
        return self.load_N


@dataclass(frozen=True)
class CycleOperatingSection(_Speeds):
    """``[operating]``: constant speeds and film conditions of a load cycle (load: [load_cycle]).

    The load is given by ``[load_cycle]``; ``load_N`` and its alternatives are not keys here.
    """

    speed_rpm: float = _speed_key()
    shell_speed_rpm: float = _shell_speed_key()
    temperature_C: float | None = _temperature_key()
    cavitation: str = _cavitation_key()
    ambient_pressure: float | tuple = _ambient_key()


_STATIC_LOAD_KEYS = ("load_N", "load_magnitude_N", "load_direction_deg")


def _parse_cycle_operating(table, k: str):
    if isinstance(table, Mapping):
        for name in _STATIC_LOAD_KEYS:
            if name in table:
                raise CaseError(
                    f"{k}.{name}",
                    "is not a key of a load cycle's [operating]: the load over the cycle is "
                    "given by the [load_cycle] section",
                    table[name],
                )
    return parse_table(CycleOperatingSection, table, k)


# ---------------------------------------------------------------------------------------------
# mixed lubrication (optional for every bearing kind)


@dataclass(frozen=True)
class ContactSection:
    """``[contact]``: Greenwood-Tripp asperity contact of rough surfaces (mixed lubrication).

    Built into :meth:`ehdfem.contact.ContactModel.from_surfaces`; the contact modulus
    follows 1/E* = (1 - nu_journal^2)/E_journal + (1 - nu_shell^2)/E_shell.
    """

    sigma_journal: float = key(type=POSITIVE, unit="m", doc="rms roughness of the journal")
    sigma_shell: float = key(type=POSITIVE, unit="m", doc="rms roughness of the shell")
    eta_beta_sigma: float = key(
        type=POSITIVE,
        unit="-",
        doc="roughness parameter: summit density x summit radius x sigma (about 0.03-0.07)",
    )
    sigma_over_beta: float = key(
        type=POSITIVE, unit="-", doc="sigma / summit radius (about 1e-4 to 1e-2)"
    )
    E_journal: float = key(type=POSITIVE, unit="Pa", doc="Young's modulus of the journal")
    nu_journal: float = key(
        type=Real(min=-1.0, max=0.5, min_inclusive=False),
        unit="-",
        doc="Poisson ratio of the journal",
    )
    E_shell: float = key(type=POSITIVE, unit="Pa", doc="Young's modulus of the shell lining")
    nu_shell: float = key(
        type=Real(min=-1.0, max=0.5, min_inclusive=False),
        unit="-",
        doc="Poisson ratio of the shell lining",
    )
    boundary_friction: float = key(
        0.02, Real(min=0.0), "-", "boundary friction coefficient mu_b (asperity shear mu_b p_c)"
    )
    film_gap_model: str = key(
        "mean",
        Choice(("mean", "nominal")),
        "-",
        '"mean": the rough film\'s mean gap (stays > 0 in contact); "nominal": the gap itself',
    )
    flow_factors: bool = key(
        False, Flag(), "-", "Patir-Cheng pressure and shear flow factors in the Reynolds equation"
    )
    peklenik_number: float = key(
        1.0,
        Real(min=1.0 / 9.0, max=9.0),
        "-",
        "Peklenik number gamma of the roughness (1: isotropic; Patir-Cheng tabulate 1/9 to 9)",
    )
    hardness: float | None = key(
        None,
        POSITIVE,
        "Pa",
        "hardness of the softer surface: elastic-plastic summits (Zhao-Maietta-Chang) when set",
    )
    hardness_coefficient: float = key(
        0.577,
        Real(min=0.0, max=1.0, min_inclusive=False, max_inclusive=False),
        "-",
        "mean summit pressure at yield inception / hardness (0.454 + 0.41 nu; with hardness)",
    )

    def validate(self, k: str) -> None:
        if self.hardness is None and self.hardness_coefficient != 0.577:
            raise CaseError(
                f"{k}.hardness_coefficient", "is only used with hardness", self.hardness_coefficient
            )
        with _rejected_as(k):  # what ContactModel checks beyond the schema
            self.build()

    def build(self):
        """The :class:`ehdfem.contact.ContactModel`."""
        model = ContactModel.from_surfaces(
            self.sigma_journal,
            self.sigma_shell,
            self.eta_beta_sigma,
            self.sigma_over_beta,
            self.E_journal,
            self.nu_journal,
            self.E_shell,
            self.nu_shell,
            boundary_friction=self.boundary_friction,
            film_gap_model=self.film_gap_model,
            flow_factors=self.flow_factors,
        )
        # from_surfaces takes the surfaces; the summit and texture model are the model's fields
        return replace(
            model,
            peklenik_number=self.peklenik_number,
            hardness=self.hardness,
            hardness_coefficient=self.hardness_coefficient,
        )


# ---------------------------------------------------------------------------------------------
# the load over a cycle


#: the most time steps per load cycle a case may ask for (each step is a film solve)
MAX_STEPS_PER_CYCLE = 1_000_000


def _n_steps_key(default: int = 180):
    return key(
        default, Integer(min=4, max=MAX_STEPS_PER_CYCLE), "-", "time steps per load cycle"
    )


def _max_cycles_key():
    return key(
        10,
        Integer(min=1),
        "-",
        "give up (the run fails) after this many cycles without periodicity",
    )


def _periodic_tol_key():
    return key(
        1e-4,
        POSITIVE,
        "-",
        "periodicity: orbit change / c and film-content change over one cycle, as periodic_norm "
        "measures it",
    )


def _periodic_norm_key():
    return key(
        "mass",
        Choice(("mass", "max")),
        "-",
        "the film-content change of periodic_tol: mass = the share of the film's oil that "
        "changed, max = the largest nodal change / the largest content",
    )


def _step_refinement_key():
    return key(
        1.0,
        Real(min=1.0),
        "-",
        "1: equal time steps; above 1: the steps graded by the load's magnitude, this many "
        "times shorter at its largest than at its smallest (where the contact and the wear are)",
    )


def _scheme_key():
    return key(
        "bdf2",
        Choice(("bdf2", "euler")),
        "-",
        "time integration of the film content theta gap: BDF2 or backward Euler",
    )


def _snapshot_key():
    return key(
        (0.0, 0.25, 0.5, 0.75),
        Array(Real(min=0.0, max=1.0, max_inclusive=False)),
        "-",
        "increasing fractions of the period at which film maps and series steps are saved",
    )


def _mass_key():
    return key(
        None,
        POSITIVE,
        "kg",
        'journal mass (needs scheme = "euler"); omit for a quasi-static journal',
    )


class _CycleKeys:
    """Keys and checks every ``[load_cycle]`` type shares (time stepping, snapshots)."""

    def _validate_common(self, k: str) -> None:
        fr = self.snapshot_fractions
        for i in range(1, len(fr)):
            if fr[i] <= fr[i - 1]:
                raise CaseError(
                    f"{k}.snapshot_fractions[{i}]", "must be larger than the entry before", fr[i]
                )
        steps = self.snapshot_steps
        for i in range(1, len(steps)):
            if steps[i] == steps[i - 1]:
                raise CaseError(
                    f"{k}.snapshot_fractions[{i}]",
                    f"falls on the same time step as {fr[i - 1]!r} with n_steps = {self.n_steps}",
                    fr[i],
                )
        if self.journal_mass is not None and self.scheme != "euler":
            raise CaseError(
                f"{k}.scheme",
                'must be "euler" with a journal mass (BDF2 is implemented for the film only)',
                self.scheme,
            )

    @property
    def snapshot_steps(self) -> tuple:
        """The step index 0 <= n < n_steps nearest to each snapshot fraction."""
        n = self.n_steps
        return tuple(min(round(f * n), n - 1) for f in self.snapshot_fractions)

    def build(self, operating):
        """The :class:`ehdfem.ehd.load_cycle.LoadCycle` at the (constant) speeds of ``operating``."""
        cycle = self._build(operating)
        if operating.shell_speed != 0.0:
            om_b = operating.shell_speed
            cycle = replace(cycle, shell_speed=lambda t: om_b)
        return cycle


@dataclass(frozen=True)
class LoadCyclePulsating(_CycleKeys):
    """``[load_cycle] type = "pulsating"``: a raised-cosine load of fixed direction, as on the rig.

    W(t) = [minimum_N + (peak_N - minimum_N) (1 - cos(2 pi f t)) / 2] (cos d, sin d): the
    cycle starts at the minimum, the peak is at half the period 1/f.
    """

    TAG: ClassVar = ("type", "pulsating")
    peak_N: float = key(type=POSITIVE, unit="N", doc="largest load magnitude")
    minimum_N: float = key(
        type=POSITIVE, unit="N", doc="smallest load magnitude (> 0: the cycle starts there)"
    )
    frequency_Hz: float = key(type=POSITIVE, unit="Hz", doc="pulsation frequency, 1 / period")
    direction_deg: float = key(
        90.0, Real(), "deg", "direction of the load on the journal, from +X towards +Y"
    )
    n_steps: int = _n_steps_key()
    max_cycles: int = _max_cycles_key()
    periodic_tol: float = _periodic_tol_key()
    periodic_norm: str = _periodic_norm_key()
    scheme: str = _scheme_key()
    step_refinement: float = _step_refinement_key()
    snapshot_fractions: tuple = _snapshot_key()
    journal_mass: float | None = _mass_key()

    def validate(self, k: str) -> None:
        if self.minimum_N > self.peak_N:
            raise CaseError(f"{k}.minimum_N", f"exceeds peak_N = {self.peak_N:g}", self.minimum_N)
        self._validate_common(k)

    def _build(self, op):
        return LoadCycle.pulsating(
            self.peak_N,
            self.minimum_N,
            self.frequency_Hz,
            op.speed,
            direction=math.radians(self.direction_deg),
        )


@dataclass(frozen=True)
class LoadCycleTable(_CycleKeys):
    """``[load_cycle] type = "table"``: loads at times, interpolated linearly and periodically."""

    TAG: ClassVar = ("type", "table")
    time_s: tuple = key(
        type=Array(Real(), min_len=2), unit="s", doc="strictly increasing times within one cycle"
    )
    load_N: tuple = key(
        type=Array(Vector(2), min_len=2),
        unit="N",
        doc="(WX, WY) on the journal at those times, one row per time",
    )
    period_s: float | None = key(
        None,
        POSITIVE,
        "s",
        "cycle length (> the span of time_s, closing back to the first row); "
        "omit: the span, the last row then equal to the first",
    )
    n_steps: int = _n_steps_key()
    max_cycles: int = _max_cycles_key()
    periodic_tol: float = _periodic_tol_key()
    periodic_norm: str = _periodic_norm_key()
    scheme: str = _scheme_key()
    step_refinement: float = _step_refinement_key()
    snapshot_fractions: tuple = _snapshot_key()
    journal_mass: float | None = _mass_key()

    def validate(self, k: str) -> None:
        t, W = self.time_s, self.load_N
        for i in range(1, len(t)):
            if t[i] <= t[i - 1]:
                raise CaseError(f"{k}.time_s[{i}]", "must be larger than the time before", t[i])
        if len(W) != len(t):
            raise CaseError(
                f"{k}.load_N", f"must have one row per entry of time_s ({len(t)} rows)", list(W)
            )
        span = t[-1] - t[0]
        if self.period_s is None:
            if W[-1] != W[0]:
                raise CaseError(
                    f"{k}.load_N[{len(W) - 1}]",
                    f"must equal the first row {list(W[0])!r}: without period_s the table "
                    "closes on itself (or give period_s for a segment back to the first row)",
                    list(W[-1]),
                )
        elif not self.period_s > span:
            raise CaseError(
                f"{k}.period_s", f"must exceed the span of time_s ({span:g} s)", self.period_s
            )
        self._validate_common(k)
        w0 = self._build(None).load(0.0)
        if not any(w0):
            raise CaseError(
                f"{k}.load_N",
                "the load at t = 0 must be non-zero (the cycle starts from the static "
                "equilibrium under it)",
                list(W),
            )

    def _build(self, op):
        return LoadCycle.from_table(
            self.time_s,
            self.load_N,
            0.0 if op is None else op.speed,
            period=self.period_s,
        )


@dataclass(frozen=True)
class LoadCycleRotating(_CycleKeys):
    """``[load_cycle] type = "rotating"``: a load of constant magnitude turning at a constant speed.

    W(t) = magnitude_N (cos(w t + phase), sin(w t + phase)); the period is 2 pi / abs(w).
    """

    TAG: ClassVar = ("type", "rotating")
    magnitude_N: float = key(type=POSITIVE, unit="N", doc="load magnitude")
    load_speed_rpm: float | None = key(
        None,
        Real(nonzero=True),
        "rev/min",
        "speed of the load vector, positive from +X towards +Y; omit: operating.speed_rpm",
    )
    phase_deg: float = key(0.0, Real(), "deg", "direction of the load at t = 0, from +X")
    n_steps: int = _n_steps_key()
    max_cycles: int = _max_cycles_key()
    periodic_tol: float = _periodic_tol_key()
    periodic_norm: str = _periodic_norm_key()
    scheme: str = _scheme_key()
    step_refinement: float = _step_refinement_key()
    snapshot_fractions: tuple = _snapshot_key()
    journal_mass: float | None = _mass_key()

    def validate(self, k: str) -> None:
        self._validate_common(k)

    def _build(self, op):
        load_speed = None if self.load_speed_rpm is None else self.load_speed_rpm * math.pi / 30.0
        return LoadCycle.rotating(
            self.magnitude_N, op.speed, load_speed=load_speed, phase=math.radians(self.phase_deg)
        )


#: ``[load_cycle] type = ...`` -> its section dataclass, each with ``build(operating)`` ->
#: :class:`ehdfem.ehd.load_cycle.LoadCycle` and the time-stepping keys of :class:`_CycleKeys`.
LOAD_CYCLE_TYPES: dict[str, type] = {
    "pulsating": LoadCyclePulsating,
    "table": LoadCycleTable,
    "rotating": LoadCycleRotating,
}


# ---------------------------------------------------------------------------------------------
# elastic structures: the shaft and the housing (kinds "ehd" and "running_in")

POISSON = Real(min=-1.0, max=0.5, min_inclusive=False, max_inclusive=False)


@dataclass(frozen=True)
class ShaftSegmentEntry:
    """``[[shaft.sections]]``: a uniform circular segment of the shaft."""

    z_start: float = key(
        type=Real(), unit="m", doc="axial start of the segment (z = 0: the bearing mid-plane)"
    )
    z_end: float = key(type=Real(), unit="m", doc="axial end of the segment (> z_start)")
    diameter: float = key(type=POSITIVE, unit="m", doc="outer diameter")
    E: float = key(type=POSITIVE, unit="Pa", doc="Young's modulus")
    nu: float = key(type=POISSON, unit="-", doc="Poisson ratio")
    inner_diameter: float = key(0.0, Real(min=0.0), "m", "bore diameter (0: a solid section)")

    def validate(self, k: str) -> None:
        if not self.z_end > self.z_start:
            raise CaseError(f"{k}.z_end", f"must exceed z_start = {self.z_start:g} m", self.z_end)
        if self.inner_diameter >= self.diameter:
            raise CaseError(
                f"{k}.inner_diameter",
                f"must be below diameter = {self.diameter:g} m",
                self.inner_diameter,
            )

    def build(self):
        """The :class:`ehdfem.structure.shaft.ShaftSection`."""
        return ShaftSection(
            self.z_start,
            self.z_end,
            self.diameter,
            ShaftMaterial(self.E, self.nu),
            inner_diameter=self.inner_diameter,
        )


@dataclass(frozen=True)
class ShaftCaseSection:
    """``[shaft]``: the journal's shaft, a Timoshenko beam on supports (its bending loads the edges).

    z = 0 is the bearing mid-plane; the shaft must cover the bearing width. The film's
    pressure and asperity loads bend it; the deflection at the film's axial stations
    enters the gap (``ehdfem.structure.coupling.shaft_elastic``).
    """

    sections: tuple = key(
        type=Tables(ShaftSegmentEntry, min_len=1),
        unit="-",
        doc="the shaft's uniform segments, `[[shaft.sections]]` entries (below): contiguous, "
        "covering the bearing width",
    )
    supports: tuple = key(
        type=Array(Real(), min_len=1),
        unit="m",
        doc="axial positions of the supports (e.g. the support bearings' centres), on the shaft",
    )
    support_stiffness: tuple | None = key(
        None,
        Array(POSITIVE),
        "N/m",
        "radial stiffness of each support (both planes), one per entry of supports; "
        "omit: rigid supports",
    )
    shear_deformation: bool = key(
        True,
        Flag(),
        "-",
        "Timoshenko (true) or Euler-Bernoulli (false: too stiff for a short, thick shaft)",
    )

    def validate(self, k: str) -> None:
        if self.support_stiffness is not None and len(self.support_stiffness) != len(
            self.supports
        ):
            raise CaseError(
                f"{k}.support_stiffness",
                f"must have one entry per support ({len(self.supports)})",
                list(self.support_stiffness),
            )
        def where(message: str) -> str:  # Shaft's messages start with what they are about
            first = message.split(" ", 1)[0]
            if first.startswith("section"):
                return f"{k}.sections"
            return f"{k}.supports" if first.startswith("support") else k

        with _rejected_as(k, where):  # what Shaft checks beyond the schema
            self.build()

    @property
    def span(self) -> tuple:
        """(z_min, z_max) of the shaft, m."""
        return (min(s.z_start for s in self.sections), max(s.z_end for s in self.sections))

    def build(self):
        """The :class:`ehdfem.structure.shaft.Shaft`."""
        stiff = self.support_stiffness or (None,) * len(self.supports)
        return Shaft(
            [s.build() for s in self.sections],
            [ShaftSupport(z, stiffness=s) for z, s in zip(self.supports, stiff, strict=True)],
            shear_deformation=self.shear_deformation,
        )


#: the volume regions of a housing mesh that ``[housing]`` gives materials to
HOUSING_REGIONS = ("rod", "back", "lining")


@dataclass(frozen=True)
class HousingSection:
    """``[housing]``: the elastic housing (connecting-rod big end and steel-backed shell), 3-D FE.

    A tetrahedral gmsh mesh with the volume regions "rod", "back" and "lining" (the
    shipped ``meshes/rod_*.msh``), clamped on one surface. The dense compliance at the
    film dofs is computed once per housing and film mesh and cached on disk by content
    hash (``$EHDFEM_CACHE``, default ``~/.cache/ehdfem``).
    """

    mesh: str = key(
        type=Text(),
        unit="-",
        doc="gmsh .msh file in m with volume regions rod, back, lining; a relative path is "
        "taken from the case file's folder",
    )
    lining_E: float = key(type=POSITIVE, unit="Pa", doc="Young's modulus of the shell lining")
    lining_nu: float = key(type=POISSON, unit="-", doc="Poisson ratio of the shell lining")
    back_E: float = key(210e9, POSITIVE, "Pa", "Young's modulus of the shell's (steel) back")
    back_nu: float = key(0.3, POISSON, "-", "Poisson ratio of the shell's back")
    rod_E: float = key(
        210e9, POSITIVE, "Pa", "Young's modulus of the rod (steel; an aluminium rod: 70e9)"
    )
    rod_nu: float = key(0.3, POISSON, "-", "Poisson ratio of the rod")
    support_surface: str = key(
        "shank_end", Text(), "-", "physical surface of the mesh held fixed (all components)"
    )
    order: int = key(2, Integer(min=1), "-", "polynomial order of the displacement, 1 or 2")
    n_modes: int | None = key(
        None,
        Integer(min=1),
        "-",
        "modes of the low-rank compliance; omit: all of them (the full matrix to its numerical "
        "rank, eigenvalues above 1e-12 of the largest: a truncated one loses the local "
        "compliance that limits the edge pressure peaks)",
    )
    load_transfer: str = key(
        "nodal",
        Choice(LOAD_TRANSFERS),
        "-",
        "how the film's load reaches the bore: nodal (the film's nodal forces as point forces "
        "on the bore, interpolation) or distributed (the pressure as a traction, integrated "
        "against the bore's shape functions: an edge compliance with a mesh limit)",
    )
    residual: str = key(
        "none",
        Choice(RESIDUALS),
        "-",
        "the local compliance the n_modes kept modes leave out, carried as a diagonal next to "
        "them: none, diagonal (each node's residual point compliance) or lumped (its "
        "residual's response to a locally uniform pressure); needs n_modes",
    )

    def validate(self, k: str) -> None:
        if not self.mesh.strip():
            raise CaseError(f"{k}.mesh", "must name a mesh file", self.mesh)
        if self.order not in (1, 2):
            raise CaseError(f"{k}.order", "must be 1 or 2", self.order)
        if self.residual != "none" and self.n_modes is None:
            raise CaseError(f"{k}.residual", "needs n_modes: the full compliance (n_modes "
                            "omitted) leaves no residual", self.residual)

    def build(self, path):
        """The :class:`ehdfem.structure.housing.Housing` from the mesh at ``path`` (resolved)."""
        mats = {
            "rod": ElasticMaterial(self.rod_E, self.rod_nu),
            "back": ElasticMaterial(self.back_E, self.back_nu),
            "lining": ElasticMaterial(self.lining_E, self.lining_nu),
        }
        return load_housing(
            path,
            mats,
            supports=(Support(self.support_surface),),
            order=self.order,
            load_transfer=self.load_transfer,
        )


# ---------------------------------------------------------------------------------------------
# running-in (kind "running_in")


@dataclass(frozen=True)
class RunningInOperatingSection:
    """``[operating]``: film conditions of a running-in study (speeds and loads: [programme])."""

    temperature_C: float | None = _temperature_key()
    cavitation: str = _cavitation_key()
    ambient_pressure: float | tuple = _ambient_key()


_PROGRAMME_KEYS = ("speed_rpm", "shell_speed_rpm", *_STATIC_LOAD_KEYS)


def _parse_running_in_operating(table, k: str):
    if isinstance(table, Mapping):
        for name in _PROGRAMME_KEYS:
            if name in table:
                raise CaseError(
                    f"{k}.{name}",
                    "is not a key of a running-in study's [operating]: the speeds and loads "
                    "are given by the [programme] section (the shell does not rotate)",
                    table[name],
                )
    return parse_table(RunningInOperatingSection, table, k)


class _PulsatingKeys:
    def _check_load(self, k: str) -> None:
        if self.minimum_N > self.peak_N:
            raise CaseError(f"{k}.minimum_N", f"exceeds peak_N = {self.peak_N:g}", self.minimum_N)


@dataclass(frozen=True)
class ProgrammeSingle(_PulsatingKeys):
    """``[programme] type = "single"``: one operating point, a pulsating load at a constant speed.

    The load is that of ``[load_cycle] type = "pulsating"``: a raised cosine from
    ``minimum_N`` (t = 0) to ``peak_N`` (t = T/2) in a fixed direction.
    """

    TAG: ClassVar = ("type", "single")
    speed_rpm: float = _speed_key()
    peak_N: float = key(type=POSITIVE, unit="N", doc="largest load magnitude")
    minimum_N: float = key(
        type=POSITIVE, unit="N", doc="smallest load magnitude (> 0: the cycle starts there)"
    )
    frequency_Hz: float = key(type=POSITIVE, unit="Hz", doc="pulsation frequency, 1 / period")
    direction_deg: float = key(
        90.0, Real(), "deg", "direction of the load on the journal, from +X towards +Y"
    )
    duration_s: float | None = key(
        None,
        POSITIVE,
        "s",
        "operating time at the point; omit: until it is run in ([criteria])",
    )

    def validate(self, k: str) -> None:
        self._check_load(k)

    def build(self, temperature_C=None) -> tuple:
        """The programme: a tuple of one :class:`ehdfem.running_in.loop.OperatingPoint`."""
        cycle = LoadCycle.pulsating(
            self.peak_N,
            self.minimum_N,
            self.frequency_Hz,
            self.speed_rpm * math.pi / 30.0,
            direction=math.radians(self.direction_deg),
        )
        return (
            OperatingPoint(
                cycle=cycle,
                duration=self.duration_s,
                temperature=temperature_C,
                name=f"{self.speed_rpm:g} rpm",
            ),
        )


_RIG_SPEEDS = (1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0, 7000.0, 6000.0, 5000.0, 4000.0)
_RIG_SPEEDS = _RIG_SPEEDS + (3000.0, 2000.0, 1000.0)


@dataclass(frozen=True)
class ProgrammeRig(_PulsatingKeys):
    """``[programme] type = "rig"``: the test rig's procedure, a pulsating load at a sequence of speeds.

    ``step_duration_s`` at each speed in turn (1000 rpm up to 7000 rpm and back, 20
    minutes each on the rig); within a speed the running-in steps adapt their
    operating time, and a speed ends early when it is run in ([criteria]).
    """

    TAG: ClassVar = ("type", "rig")
    peak_N: float = key(type=POSITIVE, unit="N", doc="largest load magnitude")
    minimum_N: float = key(
        type=POSITIVE, unit="N", doc="smallest load magnitude (> 0: the cycle starts there)"
    )
    frequency_Hz: float = key(80.0, POSITIVE, "Hz", "pulsation frequency, 1 / period")
    direction_deg: float = key(
        90.0, Real(), "deg", "direction of the load on the journal, from +X towards +Y"
    )
    speeds_rpm: tuple = key(
        _RIG_SPEEDS,
        Array(Real(nonzero=True), min_len=1),
        "rev/min",
        "journal speed of each step of the procedure, in order",
    )
    step_duration_s: float = key(1200.0, POSITIVE, "s", "operating time at each speed")

    def validate(self, k: str) -> None:
        self._check_load(k)

    def build(self, temperature_C=None) -> tuple:
        """The programme (:func:`ehdfem.running_in.loop.rig_programme`), one point per speed."""
        speeds = tuple(int(v) if float(v).is_integer() else v for v in self.speeds_rpm)
        return rig_programme(
            self.peak_N,
            self.minimum_N,
            frequency=self.frequency_Hz,
            speeds_rpm=speeds,
            step_duration=self.step_duration_s,
            direction=math.radians(self.direction_deg),
            temperature=temperature_C,
        )


#: ``[programme] type = ...`` -> its section dataclass, each with ``build(temperature_C)`` ->
#: a tuple of :class:`ehdfem.running_in.loop.OperatingPoint`.
PROGRAMME_TYPES: dict[str, type] = {"single": ProgrammeSingle, "rig": ProgrammeRig}


@dataclass(frozen=True)
class WearSection:
    """``[wear]``: Archard wear of the shell, depth rate k_w p_c abs(U_slide) (ehdfem.wear)."""

    coefficient: float = key(
        type=POSITIVE,
        unit="m^2/N",
        doc="dimensional wear coefficient k_w = k / H; uncertain by a factor of several, so a "
        "parameter of the study",
    )
    max_depth_increment: float = key(
        0.2e-6,
        POSITIVE,
        "m",
        "cap on the depth added anywhere in one running-in step (sets the step's operating time)",
    )

    def build(self):
        """The :class:`ehdfem.wear.WearModel`."""
        return WearModel(
            coefficient=self.coefficient, max_depth_increment=self.max_depth_increment
        )


@dataclass(frozen=True)
class CriteriaSection:
    """``[criteria]``: when an operating point is run in; the first that holds after a step ends it."""

    peak_asperity_pressure: float = key(
        1e6, Real(min=0.0), "Pa", "the cycle's peak asperity pressure below this (0: never)"
    )
    asperity_load_share: float = key(
        1e-3,
        Real(min=0.0, max=1.0),
        "-",
        "the cycle's largest asperity share of the load below this (0: never)",
    )
    min_increment: float = key(
        1e-9, Real(min=0.0), "m", "the step's deepest wear increment below this (0: never)"
    )

    def build(self):
        """The :class:`ehdfem.running_in.loop.Criteria`."""
        return Criteria(
            peak_asperity_pressure=self.peak_asperity_pressure,
            asperity_load_share=self.asperity_load_share,
            min_increment=self.min_increment,
        )


@dataclass(frozen=True)
class RunningInSection:
    """``[running_in]``: the running-in loop: its load cycles' time stepping, its limits, the checkpoint."""

    n_steps: int = _n_steps_key(60)
    max_steps: int = key(
        100,
        Integer(min=1),
        "-",
        "stop after this many running-in steps (a later run with more resumes from the "
        "checkpoint)",
    )
    max_cycles: int = key(
        10,
        Integer(min=1),
        "-",
        "give up (the run fails) after this many load cycles without periodicity in one step",
    )
    periodic_tol: float = key(
        1e-3,
        POSITIVE,
        "-",
        "periodicity of each step's load cycle: orbit change / c and film-content change",
    )
    periodic_norm: str = _periodic_norm_key()
    scheme: str = _scheme_key()
    step_refinement: float = _step_refinement_key()
    newton_tol: float = key(
        1e-6,
        POSITIVE,
        "-",
        "Newton tolerance of each time step of the load cycles (scaled residual, max norm); "
        "the headline numbers move by about 1e-8 relative between 1e-6 and 1e-9",
    )
    checkpoint: bool = key(
        True,
        Flag(),
        "-",
        "write running_in_checkpoint.npz into the output folder after every step; a killed or "
        "stopped run started again on the same folder resumes from it",
    )
    error_estimate: str | None = key(
        None,
        Text(),
        "-",
        "a convergence study's convergence.json (relative to this file's folder; "
        "docs/running_in_convergence.md): its discretisation error estimates go into "
        "summary.json when this run's resolution is the study's base resolution or one of "
        "its refined runs (one family refined)",
    )



#: ``[lubricant]`` as every bearing kind reads it (``model`` selects the law, "newtonian" default).
LUBRICANT_SECTION = variant_section(
    Variants("model", LUBRICANT_MODELS, default="newtonian"),
    doc='the oil; `model` selects the law (default "newtonian")',
)

#: ``[contact]`` as every bearing kind reads it: absent -> None (smooth surfaces, no contact).
CONTACT_SECTION = section(ContactSection, absent_is_none=True)

#: ``[load_cycle]``: ``type`` selects the load over the cycle.
LOAD_CYCLE_SECTION = variant_section(
    Variants("type", LOAD_CYCLE_TYPES),
    doc="the load over one cycle and the time stepping; `type` selects the load form",
)

#: ``[shaft]`` and ``[housing]``: absent -> None (a rigid shaft, a rigid housing).
SHAFT_SECTION = section(ShaftCaseSection, absent_is_none=True)
HOUSING_SECTION = section(HousingSection, absent_is_none=True)

#: ``[programme]`` of a running-in study: ``type`` selects a single point or the rig's procedure.
PROGRAMME_SECTION = variant_section(
    Variants("type", PROGRAMME_TYPES),
    doc="the operating programme; `type` selects one operating point or the rig's procedure",
)

#: ``[operating]`` of a running-in study (film conditions only; speeds and loads: [programme]).
RUNNING_IN_OPERATING_SECTION = Section(
    parse=_parse_running_in_operating,
    doc=(RunningInOperatingSection.__doc__ or "").strip(),
    schema=RunningInOperatingSection,
)

#: ``[operating]`` of a load cycle (no load keys; a load key there gets a pointed message).
CYCLE_OPERATING_SECTION = Section(
    parse=_parse_cycle_operating,
    doc=(CycleOperatingSection.__doc__ or "").strip(),
    schema=CycleOperatingSection,
)


# ---------------------------------------------------------------------------------------------
# the heat balance (optional for the static, ehd and load_cycle kinds)


@dataclass(frozen=True)
class ThermalSection:
    """``[thermal]``: One effective film temperature from a global heat balance (docs/thermal.md).

    Off unless ``enabled = true``; then ``operating.temperature_C`` is only the first
    guess and the film runs at the temperature where its friction heat leaves with
    the oil and through journal and housing (:class:`ehdfem.thermal.HeatBalance`).
    """

    enabled: bool = key(False, Flag(), "-", "iterate the film temperature to the heat balance")
    supply_temperature_C: float | None = key(
        None,
        Real(min=-273.15, min_inclusive=False),
        "degC",
        "oil supply (inlet) temperature T_in (required with enabled = true)",
    )
    conduction_share: float = key(
        0.0,
        Real(min=0.0, max=1.0, max_inclusive=False),
        "-",
        "share of the friction power conducted away through journal and housing",
    )
    heat_transfer_coefficient: float | None = key(
        None,
        Real(min=0.0),
        "W/(m^2 K)",
        "convective variant: k_A in k_A A (T_eff - T_amb) (with the area and ambient keys)",
    )
    heat_transfer_area: float | None = key(
        None, POSITIVE, "m^2", "convective variant: the housing surface that gives the heat off"
    )
    ambient_temperature_C: float | None = key(
        None,
        Real(min=-273.15, min_inclusive=False),
        "degC",
        "convective variant: ambient temperature T_amb",
    )
    mixing_coefficient: float = key(
        0.5,
        Real(min=0.0, max=1.0, min_inclusive=False),
        "-",
        "k in T_eff = T_in + k (T_out - T_in) (0.5: mean of inlet and outlet)",
    )
    specific_heat: float = key(
        2100.0, POSITIVE, "J/(kg K)", "oil specific heat c_p (a mineral engine oil near 80 degC)"
    )
    density: float | None = key(
        None, POSITIVE, "kg/m^3", "oil density in the balance (default: the lubricant's)"
    )
    tolerance: float = key(0.01, POSITIVE, "K",
                           "converged when the balance's temperature residual g(T) - T is within this")
    max_iterations: int = key(30, Integer(min=2, max=1000), "-", "film solves allowed")

    def validate(self, k: str) -> None:
        if not self.enabled:
            return
        if self.supply_temperature_C is None:
            raise CaseError(f"{k}.supply_temperature_C", "is required with enabled = true")
        names = ("heat_transfer_coefficient", "heat_transfer_area", "ambient_temperature_C")
        given = [n for n in names if getattr(self, n) is not None]
        if given and len(given) < 3:
            missing = next(n for n in names if n not in given)
            raise CaseError(
                f"{k}.{missing}",
                f"is required with {', '.join(given)} (the convective variant takes all three)",
            )
        if given and self.conduction_share != 0.0:
            raise CaseError(
                f"{k}.conduction_share",
                "must be 0 with the convective variant (heat_transfer_coefficient, "
                "heat_transfer_area, ambient_temperature_C)",
                self.conduction_share,
            )
        with _rejected_as(k):  # what HeatBalance checks beyond the schema
            self.build(850.0)

    def build(self, oil_density: float) -> HeatBalance:
        """The :class:`ehdfem.thermal.HeatBalance` (``oil_density``, kg/m^3, where
        ``density`` is not given)."""
        return HeatBalance(
            supply_temperature=self.supply_temperature_C,
            density=oil_density if self.density is None else self.density,
            specific_heat=self.specific_heat,
            conduction_share=self.conduction_share,
            heat_transfer_coefficient=self.heat_transfer_coefficient,
            heat_transfer_area=self.heat_transfer_area,
            ambient_temperature=self.ambient_temperature_C,
            mixing=self.mixing_coefficient,
            tolerance=self.tolerance,
            max_iterations=self.max_iterations,
        )


#: ``[thermal]``: absent -> None (the film at ``operating.temperature_C``).
THERMAL_SECTION = section(ThermalSection, absent_is_none=True)
