"""Bearing geometry: dimensions, oil supply holes and grooves, shell profile deviation.

Angles are in rad measured from +X towards +Y (the journal's positive rotation),
axial positions z in m with the bearing spanning [-B/2, B/2] (docs/theory.md, "Frames and coordinates").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields

import numpy as np

from ._validation import choice, finite, positive

#: what a supply hole is fixed to: the shell (the film's frame) or the journal (a crankpin drilling)
HOLE_FRAMES = ("shell", "journal")


def _repr_without_new_defaults(obj, new: dict) -> str:
    """The dataclass repr of ``obj`` without the fields of ``new`` (name -> default) that
    hold their default: a feature made without them reads as it did before they existed,
    so the fingerprints that hash the repr (running-in checkpoints) stay those of older
    runs."""
    parts = [f"{f.name}={getattr(obj, f.name)!r}" for f in fields(obj)
             if not (f.name in new and getattr(obj, f.name) == new[f.name])]
    return f"{type(obj).__name__}({', '.join(parts)})"


@dataclass(frozen=True, repr=False)
class SupplyHole:
    """A circular oil supply hole in the shell, or in the journal (a crankpin drilling).

    Parameters
    ----------
    angle : float
        Circumferential position of the hole centre in the shell frame, rad from +X;
        for a hole that rotates with the journal, its position when the journal has
        turned by 0 against the shell (``FilmOptions.journal_angle = 0``).
    diameter : float
        Hole diameter, m.
    pressure : float
        Supply pressure (gauge), Pa.
    z : float
        Axial position of the hole centre, m.
    rotates_with : {"shell", "journal"}
        "shell" (default): the hole is fixed in the shell, the film's frame, and the
        film mesh puts nodes on its circle. "journal": the hole is drilled in the
        journal and turns with it; in the shell frame its centre is at
        ``angle + FilmOptions.journal_angle``, the angle the journal has turned
        against the shell (the integral of omega_J - omega_B over time). The mesh
        cannot follow it, so its supply nodes are the fixed mesh nodes inside the
        circle at that angle (:meth:`ehdfem.film.mesh.FilmMesh.at_journal_angle`).
    """

    angle: float
    diameter: float
    pressure: float = 0.0
    z: float = 0.0
    rotates_with: str = "shell"

    def __post_init__(self):
        finite("SupplyHole.angle", self.angle)
        positive("SupplyHole.diameter", self.diameter)
        positive("SupplyHole.pressure", self.pressure, allow_zero=True)
        finite("SupplyHole.z", self.z)
        choice("SupplyHole.rotates_with", self.rotates_with, HOLE_FRAMES)

    @property
    def rotating(self) -> bool:
        """True for a hole that turns with the journal."""
        return self.rotates_with == "journal"

    def __repr__(self) -> str:
        return _repr_without_new_defaults(self, {"rotates_with": "shell"})


@dataclass(frozen=True, repr=False)
class SupplyGroove:
    """A rectangular oil supply groove (a strip on the unwrapped film), partial or full.

    A full circumferential groove (an engine main bearing's 360 deg groove) is the
    same strip with ``arc_width = 2 pi``: one class, because the film treats both
    alike (every film node inside the strip is held at the supply pressure) and a
    case file has one groove entry; :meth:`circumferential` builds one from its
    axial position and width. A full groove cuts the film into two lands that are
    coupled only through the groove pressure.

    Parameters
    ----------
    angle : float
        Circumferential position of the groove centre line, rad from +X (any value
        for a full groove).
    arc_width : float
        Circumferential width of the groove, rad, in (0, 2 pi]; 2 pi (to 1e-9
        relative) is a full circumferential groove.
    pressure : float
        Supply pressure (gauge), Pa.
    axial_length : float or None
        Axial width of the groove, m; None spans the whole bearing width (a partial
        groove only: a full groove across the whole width would leave no film).
    axial_position : float
        Axial position of the groove's centre line, m (0: the mid-plane); the groove
        must lie inside the bearing width.
    """

    angle: float
    arc_width: float
    pressure: float = 0.0
    axial_length: float | None = None
    axial_position: float = 0.0

    def __post_init__(self):
        finite("SupplyGroove.angle", self.angle)
        w = positive("SupplyGroove.arc_width", self.arc_width)
        if w > 2 * np.pi * (1 + 1e-9):
            raise ValueError(f"SupplyGroove.arc_width must be at most 2 pi rad, got {self.arc_width!r}")
        if w >= 2 * np.pi * (1 - 1e-9):
            object.__setattr__(self, "arc_width", 2 * np.pi)
        positive("SupplyGroove.pressure", self.pressure, allow_zero=True)
        if self.axial_length is not None:
            positive("SupplyGroove.axial_length", self.axial_length)
        finite("SupplyGroove.axial_position", self.axial_position)
        if self.axial_length is None and self.axial_position != 0.0:
            raise ValueError(f"SupplyGroove.axial_position={self.axial_position!r} needs an "
                             "axial_length (a groove without one spans the whole width)")
        if self.full and self.axial_length is None:
            raise ValueError("SupplyGroove: a full circumferential groove (arc_width = 2 pi) needs an "
                             "axial_length below the bearing width, got axial_length=None")

    def __repr__(self) -> str:
        return _repr_without_new_defaults(self, {"axial_position": 0.0})

    @property
    def full(self) -> bool:
        """True for a full circumferential (360 deg) groove."""
        return self.arc_width == 2 * np.pi

    @classmethod
    def circumferential(cls, axial_position: float, axial_length: float,
                        pressure: float = 0.0) -> SupplyGroove:
        """A full 360 deg groove centred at ``axial_position`` (m), ``axial_length`` (m)
        wide, at the supply ``pressure`` (Pa)."""
        return cls(angle=0.0, arc_width=2 * np.pi, pressure=pressure, axial_length=axial_length,
                   axial_position=axial_position)


@dataclass(frozen=True)
class BearingGeometry:
    """Dimensions of a plain journal bearing.

    Parameters
    ----------
    diameter : float
        Journal diameter D, m.
    width : float
        Bearing width B (axial length), m.
    radial_clearance : float
        Radial clearance c, m.
    supply : sequence of SupplyHole or SupplyGroove
        Oil supply features.
    profile : callable or None
        Shell profile deviation s(phi, z), m, positive where material is absent
        (docs/theory.md, "The gap"); a callable of (phi, z) arrays. Nodal profile
        fields (wear) are carried by the film, not the geometry.
    """

    diameter: float
    width: float
    radial_clearance: float
    supply: tuple = field(default_factory=tuple)
    profile: Callable | None = None

    def __post_init__(self):
        d = positive("diameter", self.diameter)
        positive("width", self.width)
        c = positive("radial_clearance", self.radial_clearance)
        if c >= 0.05 * d:
            raise ValueError(
                f"radial_clearance must be small against the radius (c/R < 0.1), "
                f"got radial_clearance={self.radial_clearance!r} for diameter={self.diameter!r}"
            )
        supply = tuple(self.supply)
        for k, s in enumerate(supply):
            if not isinstance(s, SupplyHole | SupplyGroove):
                raise TypeError(f"supply[{k}] must be a SupplyHole or SupplyGroove, got {s!r}")
            if isinstance(s, SupplyHole):
                if abs(s.z) + s.diameter / 2 >= self.width / 2:
                    raise ValueError(
                        f"supply[{k}]: hole at z={s.z!r} with diameter={s.diameter!r} "
                        f"does not fit inside the width {self.width!r}"
                    )
                if s.diameter >= np.pi * d / 2:
                    raise ValueError(f"supply[{k}]: hole diameter={s.diameter!r} too large")
            elif s.axial_length is not None:
                if s.axial_length > self.width:
                    raise ValueError(
                        f"supply[{k}]: groove axial_length={s.axial_length!r} exceeds width {self.width!r}"
                    )
                if abs(s.axial_position) + s.axial_length / 2 > self.width / 2 * (1 + 1e-12):
                    raise ValueError(
                        f"supply[{k}]: groove at axial_position={s.axial_position!r} with "
                        f"axial_length={s.axial_length!r} does not fit inside the width {self.width!r}"
                    )
                if s.full and s.axial_length >= self.width * (1 - 1e-12):
                    raise ValueError(
                        f"supply[{k}]: a full circumferential groove with axial_length="
                        f"{s.axial_length!r} covers the whole width {self.width!r}: no film is left"
                    )
        object.__setattr__(self, "supply", supply)
        if self.profile is not None and not callable(self.profile):
            raise TypeError(f"profile must be a callable s(phi, z) or None, got {self.profile!r}")

    @property
    def radius(self) -> float:
        """Journal radius R = D/2, m."""
        return self.diameter / 2

    @property
    def relative_clearance(self) -> float:
        """c / R."""
        return self.radial_clearance / self.radius

    def profile_at(self, phi, z) -> np.ndarray:
        """Shell profile deviation at (phi, z), m (zero when none is given)."""
        phi = np.asarray(phi, dtype=float)
        if self.profile is None:
            return np.zeros(np.broadcast(phi, np.asarray(z)).shape)
        s = np.asarray(self.profile(phi, z), dtype=float)
        if not np.all(np.isfinite(s)):
            raise ValueError("profile(phi, z) returned non-finite values")
        return np.broadcast_to(s, np.broadcast(phi, np.asarray(z)).shape).copy()
