"""The crank train of a reciprocating engine: slider-crank kinematics and bearing loads.

A pure model (numpy only): the exact kinematics of the slider crank at constant
crank speed, the forces between its rigid bodies (piston, connecting rod, crank)
under the cylinder pressure and their inertia, and from them the loads on the
big-end (crankpin) bearing and on the main bearings (docs/crank_train.md).

Frames and signs (angles from +X towards +Y, as in :mod:`ehdfem.geometry`):

* **Block frame** (X, Y), fixed to the engine block: the origin on the crank axis,
  +X along the cylinder axis towards the cylinder head, Z along the crank axis.
  The crank turns at ``speed`` > 0 from +X towards +Y.
* **Crank angle** theta: the angle of the crank (main axis -> crankpin centre) from
  +X. theta = 0 is the top dead centre (TDC) at which the cycle of the pressure
  table starts; for a four-stroke table over 720 deg that is the gas-exchange TDC
  and the firing TDC is at 360 deg.
* **Rod angle** beta: the angle of the rod axis (big-end centre -> small-end
  centre) from +X; sin beta = -(r / l) sin theta, beta = 0 at both dead centres.
* **Crank frame**: x along the crank (towards the crankpin), rotated by theta.
  **Rod frame**: x along the rod (big end -> small end), rotated by beta; it turns
  at beta' relative to the block.
* **Big-end force** F_B: the force the crankpin exerts on the rod's big end (the
  load the big-end bearing transmits; on the crankpin the film pushes with -F_B).
* **Main-bearing load** W_M: the external load on the crank's main journal (the
  rod's push on the crankpin, -F_B, plus the crank's own centrifugal force); the
  main-bearing film carries -W_M.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import choice, finite, finite_array, positive

ROD_MODELS = ("exact", "two_mass")


@dataclass(frozen=True, eq=False)
class CrankTrain:
    """One cylinder's crank train at constant crank speed.

    Parameters
    ----------
    crank_radius : float
        r, main axis to crankpin centre, m.
    rod_length : float
        l, big-end centre to small-end centre, m (> r).
    bore : float
        Cylinder bore, m (the gas force is p pi bore^2 / 4).
    speed : float
        Crank angular speed, rad/s (> 0, from +X towards +Y).
    reciprocating_mass : float
        Piston, rings and piston pin, kg.
    rod_mass : float
        Connecting rod with its bearing shells, cap and bolts, kg.
    rod_cg : float
        Distance of the rod's centre of gravity from the big-end centre along
        the rod axis, m (0 <= rod_cg <= l).
    rod_inertia : float, optional
        The rod's moment of inertia about its centre of gravity (Z axis), kg m^2;
        needed by ``rod_model="exact"``.
    rod_model : {"exact", "two_mass"}
        "exact": the rod is a rigid body (mass, centre of gravity, inertia).
        "two_mass": the rod is a massless link with m_rod (l - a) / l rotating at
        the big end and m_rod a / l reciprocating at the small end (a =
        ``rod_cg``); this keeps mass and centre of gravity but implies the inertia
        m_rod a (l - a).
    pressure_angles_deg : sequence of float
        Crank angles of the cylinder-pressure table, deg, strictly increasing in
        [0, ``cycle_deg``).
    pressure : sequence of float
        Cylinder pressure above the crankcase pressure at those angles, Pa;
        interpolated linearly and periodically over ``cycle_deg``.
    cycle_deg : float
        Length of the working cycle, deg: 720 (four-stroke, default) or 360.
    crank_mass : float
        The crank's rotating mass reduced to the crank radius (crankpin and the
        webs' share), kg; it loads the main bearings, not the big end.
    counterweight : float
        Counterweight unbalance, kg m (mass times the radius of its centre of
        gravity), opposite the crankpin.
    """

    crank_radius: float
    rod_length: float
    bore: float
    speed: float
    reciprocating_mass: float
    rod_mass: float
    rod_cg: float
    pressure_angles_deg: tuple
    pressure: tuple
    rod_inertia: float | None = None
    rod_model: str = "exact"
    cycle_deg: float = 720.0
    crank_mass: float = 0.0
    counterweight: float = 0.0

    def __post_init__(self):
        r = positive("crank_radius", self.crank_radius)
        l_ = positive("rod_length", self.rod_length)
        if l_ <= r:
            raise ValueError(f"rod_length={self.rod_length!r} must exceed crank_radius={self.crank_radius!r}")
        positive("bore", self.bore)
        positive("speed", self.speed)
        positive("reciprocating_mass", self.reciprocating_mass, allow_zero=True)
        positive("rod_mass", self.rod_mass, allow_zero=True)
        a = positive("rod_cg", self.rod_cg, allow_zero=True)
        if a > l_:
            raise ValueError(f"rod_cg={self.rod_cg!r} must lie between 0 and rod_length={self.rod_length!r}")
        choice("rod_model", self.rod_model, ROD_MODELS)
        if self.rod_model == "exact":
            if self.rod_inertia is None:
                raise ValueError("rod_inertia is needed with rod_model='exact' (or use 'two_mass')")
            positive("rod_inertia", self.rod_inertia, allow_zero=True)
        elif self.rod_inertia is not None:
            positive("rod_inertia", self.rod_inertia, allow_zero=True)
        cyc = finite("cycle_deg", self.cycle_deg)
        if cyc not in (360.0, 720.0):
            raise ValueError(f"cycle_deg must be 360 or 720, got {self.cycle_deg!r}")
        positive("crank_mass", self.crank_mass, allow_zero=True)
        positive("counterweight", self.counterweight, allow_zero=True)
        ang = finite_array("pressure_angles_deg", self.pressure_angles_deg)
        p = finite_array("pressure", self.pressure)
        if ang.ndim != 1 or ang.size < 2 or np.any(np.diff(ang) <= 0) or ang[0] < 0 or ang[-1] >= cyc:
            raise ValueError(f"pressure_angles_deg must be strictly increasing in [0, {cyc:g}) with "
                             f">= 2 values, got {self.pressure_angles_deg!r}")
        if p.shape != ang.shape:
            raise ValueError(f"pressure must have the shape of pressure_angles_deg {ang.shape}, "
                             f"got {p.shape}")
        object.__setattr__(self, "pressure_angles_deg", ang)
        object.__setattr__(self, "pressure", p)

    @property
    def piston_area(self) -> float:
        """pi bore^2 / 4, m^2."""
        return float(np.pi * self.bore**2 / 4.0)

    @property
    def period(self) -> float:
        """Duration of one working cycle, s (720 deg: two revolutions)."""
        return float(np.deg2rad(self.cycle_deg) / self.speed)

    @property
    def rod_masses(self) -> tuple[float, float]:
        """The two-mass split (rotating at the big end, reciprocating at the small end), kg."""
        m, a, l_ = self.rod_mass, self.rod_cg, self.rod_length
        return m * (l_ - a) / l_, m * a / l_

    @property
    def equivalent_rod_inertia(self) -> float:
        """m_rod a (l - a): the inertia about the CG that the two-mass model implies, kg m^2."""
        return self.rod_mass * self.rod_cg * (self.rod_length - self.rod_cg)

    def angle(self, t, start_deg: float = 0.0):
        """Crank angle at time t, rad: theta = start + speed t."""
        return np.deg2rad(start_deg) + self.speed * np.asarray(t, dtype=float)


@dataclass(frozen=True, eq=False)
class Kinematics:
    """The slider crank at given crank angles (arrays of the angles' shape).

    Attributes
    ----------
    x, velocity, acceleration : ndarray
        Piston pin position along +X from the crank axis (m) and its time
        derivatives (m/s, m/s^2). The stroke from TDC is s = r + l - x.
    beta, beta_dot, beta_ddot : ndarray
        Rod angle (rad) and its angular velocity and acceleration (rad/s, rad/s^2).
    """

    x: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    beta: np.ndarray
    beta_dot: np.ndarray
    beta_ddot: np.ndarray


def kinematics(train: CrankTrain, theta) -> Kinematics:
    """Exact slider-crank kinematics at crank angles ``theta`` (rad), constant speed.

    sin beta = -lam sin theta (lam = r / l), x = r cos theta + l cos beta,
    beta' = -lam w cos theta / cos beta, beta'' = (lam w^2 sin theta + beta'^2 sin beta) / cos beta,
    x' = -r w sin theta - l beta' sin beta,
    x'' = -r w^2 cos theta - l (beta'' sin beta + beta'^2 cos beta).
    """
    th = finite_array("theta", theta)
    r, l_, w = train.crank_radius, train.rod_length, train.speed
    lam = r / l_
    sb = -lam * np.sin(th)
    cb = np.sqrt(1.0 - sb**2)
    beta = np.arctan2(sb, cb)
    bd = -lam * w * np.cos(th) / cb
    bdd = (lam * w**2 * np.sin(th) + bd**2 * sb) / cb
    x = r * np.cos(th) + l_ * cb
    v = -r * w * np.sin(th) - l_ * bd * sb
    a = -r * w**2 * np.cos(th) - l_ * (bdd * sb + bd**2 * cb)
    return Kinematics(x=x, velocity=v, acceleration=a, beta=beta, beta_dot=bd, beta_ddot=bdd)


def cylinder_pressure(train: CrankTrain, theta) -> np.ndarray:
    """Cylinder pressure above the crankcase at crank angles ``theta`` (rad), Pa.

    Linear interpolation in the table, periodic over ``train.cycle_deg``.
    """
    th = np.rad2deg(finite_array("theta", theta)) % train.cycle_deg
    ang = np.append(train.pressure_angles_deg, train.pressure_angles_deg[0] + train.cycle_deg)
    p = np.append(train.pressure, train.pressure[0])
    th = np.where(th < ang[0], th + train.cycle_deg, th)
    return np.interp(th, ang, p)


def gas_force(train: CrankTrain, theta) -> np.ndarray:
    """The gas force p A on the piston, N (it pushes the piston towards -X)."""
    return cylinder_pressure(train, theta) * train.piston_area


@dataclass(frozen=True, eq=False)
class CrankForces:
    """Forces in the crank train at given crank angles, block frame, N.

    Attributes
    ----------
    theta : ndarray, shape (n,)
        Crank angles, rad.
    big_end : ndarray, shape (n, 2)
        F_B: the force the crankpin exerts on the rod's big end.
    small_end : ndarray, shape (n, 2)
        The force the piston pin exerts on the rod's small end.
    side_force : ndarray, shape (n,)
        The cylinder wall's force on the piston, along +Y.
    torque : ndarray, shape (n,)
        The torque the rod exerts on the crank about +Z, N m (> 0 drives the crank).
    gas_force : ndarray, shape (n,)
        p A, N.
    kinematics : Kinematics
    """

    theta: np.ndarray
    big_end: np.ndarray
    small_end: np.ndarray
    side_force: np.ndarray
    torque: np.ndarray
    gas_force: np.ndarray
    kinematics: Kinematics


def crank_forces(train: CrankTrain, theta) -> CrankForces:
    """The forces between piston, rod and crank at crank angles ``theta`` (rad).

    Rigid bodies, frictionless joints, gravity neglected. The piston (mass m_p) moves
    along X under the gas force -p A, the wall's side force and the small-end force;
    the rod follows from Newton's and Euler's laws ("exact") or is a massless link
    between its two point masses ("two_mass"). See docs/crank_train.md.
    """
    th = np.atleast_1d(finite_array("theta", theta))
    k = kinematics(train, th)
    r, l_, w = train.crank_radius, train.rod_length, train.speed
    Fg = gas_force(train, th)
    u = np.stack([np.cos(k.beta), np.sin(k.beta)], axis=-1)  # big end -> small end
    un = np.stack([-np.sin(k.beta), np.cos(k.beta)], axis=-1)
    a_B = -r * w**2 * np.stack([np.cos(th), np.sin(th)], axis=-1)  # crankpin centre
    mp = train.reciprocating_mass
    if train.rod_model == "exact":
        m, a, J = train.rod_mass, train.rod_cg, train.rod_inertia
        a_G = a_B + a * (k.beta_ddot[:, None] * un - (k.beta_dot**2)[:, None] * u)
        Fsx = -Fg - mp * k.acceleration  # the piston's X balance
        # Euler about the rod's CG: J beta'' = -a F_B . un + (l - a) F_S . un with F_B = m a_G - F_S
        Fs_n = (J * k.beta_ddot + a * m * np.sum(a_G * un, axis=-1)) / l_
        Fsy = (Fs_n + Fsx * np.sin(k.beta)) / np.cos(k.beta)
        F_S = np.stack([Fsx, Fsy], axis=-1)
        F_B = m * a_G - F_S
    else:
        m1, m2 = train.rod_masses
        # massless link: the pin body (piston + m2) pushes along the rod, P u on the pin body
        P = ((mp + m2) * k.acceleration + Fg) / np.cos(k.beta)
        F_B = m1 * a_B + P[:, None] * u
        F_S = -P[:, None] * u + m2 * np.stack([k.acceleration, np.zeros_like(th)], axis=-1)
    side = F_S[:, 1]  # the piston's Y balance: wall force = rod's push back on the pin
    rB = r * np.stack([np.cos(th), np.sin(th)], axis=-1)
    torque = -(rB[:, 0] * F_B[:, 1] - rB[:, 1] * F_B[:, 0])
    return CrankForces(theta=th, big_end=F_B, small_end=F_S, side_force=side, torque=torque,
                       gas_force=Fg, kinematics=k)


def to_frame(vectors, angle) -> np.ndarray:
    """Components (n, 2) of block-frame vectors in a frame rotated by ``angle`` (rad)."""
    v = np.atleast_2d(np.asarray(vectors, dtype=float))
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]], axis=-1)


def big_end_load(train: CrankTrain, theta, frame: str = "rod") -> np.ndarray:
    """F_B, the force the crankpin exerts on the rod's big end, shape (n, 2), N.

    Parameters
    ----------
    frame : {"rod", "crank", "block"}
        Components in the rod frame (x big end -> small end), the crank frame
        (x main axis -> crankpin) or the block frame.
    """
    choice("frame", frame, ("rod", "crank", "block"))
    f = crank_forces(train, theta)
    if frame == "block":
        return f.big_end
    return to_frame(f.big_end, f.kinematics.beta if frame == "rod" else f.theta)


def lever_share(distance_this: float, distance_other: float) -> float:
    """The share of a throw's force on one of the two main bearings either side of it.

    Statically determinate beam on two supports: the bearing at ``distance_this``
    (m, axially from the throw's mid-plane) takes distance_other / (sum).
    """
    a = positive("distance_this", distance_this, allow_zero=True)
    b = positive("distance_other", distance_other, allow_zero=True)
    if a + b == 0:
        raise ValueError("distance_this and distance_other must not both be 0")
    return b / (a + b)


def main_bearing_load(train: CrankTrain, theta, share: float = 1.0) -> np.ndarray:
    """The load on the crank's main journal, block frame, shape (n, 2), N.

    W_M = share [-F_B + w^2 (m_c r - U_cw) (cos theta, sin theta)]: the rod's push on
    the crankpin and the centrifugal force of the crank's rotating mass m_c
    (``crank_mass``) net of the counterweight U_cw, all in the throw's plane. One
    bearing takes all of it (``share`` = 1, default) or the share of the lever rule
    (:func:`lever_share`).
    """
    s = positive("share", share)
    if s > 1.0:
        raise ValueError(f"share must be in (0, 1], got {share!r}")
    f = crank_forces(train, theta)
    unb = train.speed**2 * (train.crank_mass * train.crank_radius - train.counterweight)
    cen = unb * np.stack([np.cos(f.theta), np.sin(f.theta)], axis=-1)
    return s * (-f.big_end + cen)
