"""Frozen result objects of film solves, and their scalar post-processing."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..friction import boundary_shear, couette_shear, dissipated_power, mixed_shear_stress, poiseuille_shear
from .gap import quadrature_trig
from .mesh import FilmMesh


@dataclass(frozen=True, eq=False)
class FilmSolution:
    """The film at one instant.

    Nodal arrays have shape (n_dofs,) on the mesh's dofs (periodic duplicates removed);
    ``mesh.to_nodes(a)`` gives values on every mesh node.

    Attributes
    ----------
    mesh : FilmMesh
    x, z : ndarray
        Dof coordinates, m.
    pressure : ndarray
        Gauge pressure, Pa.
    fill_fraction : ndarray
        theta in [0, 1] (1 in the full film).
    gap : ndarray
        Film thickness, m.
    force : ndarray, shape (2,)
        (FX, FY) on the journal from film and asperity pressures,
        -int (p + p_c) (cos phi, sin phi) dA, N (bearing films; zeros otherwise).
    hydrodynamic_force : ndarray, shape (2,)
        The film's part, -int p (cos phi, sin phi) dA, N.
    asperity_force : ndarray, shape (2,)
        The asperities' part, N (zero without a contact model).
    asperity_pressure : ndarray
        Greenwood-Tripp pressure at the dofs (lumped L2 projection of its
        quadrature-point values), Pa.
    peak_asperity_pressure : float
        Largest asperity pressure at the quadrature points, Pa.
    asperity_load : float
        int p_c dA, N.
    asperity_load_share : float
        The asperities' share of the total force: ``F_c . F / |F|^2``.
    moment : ndarray, shape (2,)
        -int p z (cos phi, sin phi) dA about the mid-plane, N m (the moments conjugate
        to the tilt (tX, tY) of the journal axis).
    load : float
        int p dA, N.
    p_max : float
        Pa.
    gap_min : float
        m.
    gap_min_location : tuple
        (x, z) of the smallest nodal gap, m.
    boundary_flow : dict
        Outflow through each named boundary (positive leaving the film), m^3/s.
    supply_flow : float
        Inflow through the supply regions (positive entering), m^3/s.
    side_flow : float
        Total outflow through the axial edges ("z0" and "z1" of a bearing film), m^3/s.
    cavity_volume : float
        int (1 - theta) gap dA, m^3.
    film_content : float
        int theta gap dA, m^3.
    mass_balance_residual : float
        (net inflow - d content/dt) relative to the largest of the flows; zero
        to solver tolerance.
    friction_force : float
        Shear force on the moving surface, N: the hydrodynamic part
        int [eta U_slide theta_q / gap + (gap/2) dp/dx] dA (Couette shear weighted
        with theta, plus the Poiseuille part) of a smooth film, or with a contact
        model Patir and Cheng's mean shear stress of the rough film on the nominal
        gap (:func:`ehdfem.friction.mixed_shear_stress`, finite as the film closes),
        plus the boundary friction mu_b int p_c dA (signed with the sliding speed).
    friction_force_hydrodynamic, friction_force_asperity : float
        The two parts, N.
    friction_torque : float
        R * friction_force, N m (bearing films; resisting the journal's rotation when positive).
    friction_torque_hydrodynamic, friction_torque_asperity : float
        N m.
    friction_power : float
        friction_force * U_slide, W.
    history : NewtonHistory
    max_contact_area_ratio : float
        Largest real-to-apparent contact area ratio A_c / A at the quadrature points
        (0 without a contact model).
    contact_model_out_of_range : bool
        True where that ratio exceeds the Greenwood-Tripp model's range (0.1,
        :func:`ehdfem.contact.greenwood_tripp_range`).
    """

    mesh: FilmMesh
    pressure: np.ndarray
    fill_fraction: np.ndarray
    gap: np.ndarray
    force: np.ndarray
    hydrodynamic_force: np.ndarray
    asperity_force: np.ndarray
    asperity_pressure: np.ndarray
    peak_asperity_pressure: float
    asperity_load: float
    asperity_load_share: float
    moment: np.ndarray
    load: float
    p_max: float
    gap_min: float
    gap_min_location: tuple
    boundary_flow: dict
    supply_flow: float
    side_flow: float
    cavity_volume: float
    film_content: float
    mass_balance_residual: float
    friction_force: float
    friction_force_hydrodynamic: float
    friction_force_asperity: float
    friction_torque: float
    friction_torque_hydrodynamic: float
    friction_torque_asperity: float
    friction_power: float
    history: object
    cavitation: str = "jfo"
    max_contact_area_ratio: float = 0.0
    contact_model_out_of_range: bool = False
    film_content_nodal: np.ndarray = field(default=None, repr=False)
    extras: dict = field(default_factory=dict, repr=False)

    @property
    def x(self) -> np.ndarray:
        return self.mesh.x

    @property
    def z(self) -> np.ndarray:
        return self.mesh.z

    @property
    def phi(self) -> np.ndarray:
        return self.mesh.phi

    @property
    def void_dofs(self) -> np.ndarray:
        return 1.0 - self.fill_fraction

    @property
    def pressure_dofs(self) -> np.ndarray:
        return self.pressure

    @property
    def gap_min_z(self) -> float:
        """Axial position of the smallest gap, m."""
        return float(self.gap_min_location[1])

    @property
    def side_flow_per_edge(self) -> dict:
        return {k: v for k, v in self.boundary_flow.items() if k in ("z0", "z1")}

    def summary(self) -> dict:
        """Scalar results under the stable keys of docs/output.md (SI)."""
        out = {
            "p_max": self.p_max,
            "gap_min": self.gap_min,
            "gap_min_z": self.gap_min_z,
            "load": self.load,
            "force": [float(f) for f in self.force],
            "moment": [float(m) for m in self.moment],
            "friction_force": self.friction_force,
            "friction_torque": self.friction_torque,
            "friction_torque_hydrodynamic": self.friction_torque_hydrodynamic,
            "friction_torque_asperity": self.friction_torque_asperity,
            "peak_asperity_pressure": self.peak_asperity_pressure,
            "asperity_load": self.asperity_load,
            "asperity_load_share": self.asperity_load_share,
            "hydrodynamic_force": [float(f) for f in self.hydrodynamic_force],
            "asperity_force": [float(f) for f in self.asperity_force],
            "friction_power": self.friction_power,
            "side_flow": self.side_flow,
            "supply_flow": self.supply_flow,
            "cavity_volume": self.cavity_volume,
            "mass_balance_residual": self.mass_balance_residual,
            "max_contact_area_ratio": self.max_contact_area_ratio,
        }
        out = {k: (float(v) if np.isscalar(v) else v) for k, v in out.items()}
        out["contact_model_out_of_range"] = bool(self.contact_model_out_of_range)
        out["newton_iterations"] = int(self.history.iterations)
        return out


@dataclass(frozen=True, eq=False)
class RoughFilm:
    """What the post-processing of a rough film needs beyond the smooth film's fields.

    Attributes
    ----------
    nominal_gap_q : ndarray, shape (n_elements, n_quad)
        Nominal gap (mean-plane separation) at the quadrature points, m.
    sigma : float
        Combined rms roughness, m.
    peklenik_number : float
        gamma of the combined roughness, in [1/9, 9].
    variance_ratio_difference : float
        Vr1 - Vr2 (surface 1: the journal).
    max_area_ratio : float
        Largest real contact area ratio A_c / A.
    out_of_range : bool
        Whether it exceeds the Greenwood-Tripp model's range.
    """

    nominal_gap_q: np.ndarray
    sigma: float
    peklenik_number: float = 1.0
    variance_ratio_difference: float = 0.0
    max_area_ratio: float = 0.0
    out_of_range: bool = False


def _force_weights(fm: FilmMesh) -> np.ndarray:
    """Rows (cos phi, sin phi, z cos phi, z sin phi) dx over the flattened quadrature
    points, kept on the mesh (recomputing the trigonometry was 8 % of a load-cycle step)."""
    if fm._cache.force_weights is None:
        zq = fm._quadrature_xz()[1]
        _, cq, sq = quadrature_trig(fm)  # the trigonometry the gap already needed
        dx = np.asarray(fm.basis.dx)
        W = np.empty((4,) + dx.shape)  # written in place: no temporaries of the film's size
        np.multiply(cq, dx, out=W[0])
        np.multiply(sq, dx, out=W[1])
        np.multiply(zq, W[0], out=W[2])
        np.multiply(zq, W[1], out=W[3])
        W = W.reshape(4, -1)
        W.flags.writeable = False
        fm._cache.force_weights = W
    return fm._cache.force_weights


def film_solution(fm: FilmMesh, prob, p, s, eta_q, gap_q, *, sliding_speed: float, history,
                  cavitation: str, asperity_q=None, boundary_friction: float = 0.0,
                  nominal_gap=None, rough: RoughFilm | None = None) -> FilmSolution:
    """Post-process a solved film problem into a :class:`FilmSolution`.

    ``asperity_q`` is the asperity pressure at the quadrature points (Pa), None
    without a contact model. ``nominal_gap`` (dofs) is the geometric gap when the
    film sees another one (the mean gap of a rough film); ``gap`` and ``gap_min``
    then report the nominal one, which may be negative in contact. ``rough``: the
    rough film's data for its mixed friction and the contact model's range.
    """
    gap_n = prob.gap if nominal_gap is None else np.asarray(nominal_gap)
    basis = fm.basis
    dx = basis.dx
    theta = 1.0 - s
    ops = fm.ops
    p_q = ops.interpolate(p)
    dpdx = ops.gradient(p)[0][:, None]
    theta_q = ops.interpolate(theta)
    load = float(np.sum(p_q * dx))
    if fm.radius is not None:
        W = _force_weights(fm)
        fm_q = -(W @ p_q.ravel())
        force, moment = fm_q[:2], fm_q[2:]
    else:
        force = np.zeros(2)
        moment = np.zeros(2)
    R = prob.residual(p, s)
    # each prescribed dof's reaction is counted once: supply regions first, then
    # the named boundaries in order (corners go to the first boundary naming them)
    fixed = np.zeros(R.size, dtype=bool)
    fixed[prob.dirichlet] = True
    counted = np.zeros(R.size, dtype=bool)
    for reg in fm.supply:
        counted[reg.dofs] = True
    flows = {}
    for name, d in fm.boundaries.items():
        d = d[fixed[d] & ~counted[d]]
        flows[name] = float(-R[d].sum())
        counted[d] = True
    supply = float(sum(R[reg.dofs].sum() for reg in fm.supply))
    # net inflow through all prescribed dofs equals minus the sum of their reactions
    net_in = float(R[fixed].sum())
    content_nodal = prob.content(s)
    dVdt = 0.0 if prob.dt is None else float((content_nodal - prob.content_old).sum() / prob.dt)
    flow_scale = max(np.abs(R[fixed]).sum(), abs(dVdt), 1e-300)
    mass_res = (net_in - dVdt) / flow_scale
    gross = 0.5 * float(np.abs(R[fixed]).sum())
    side = sum(v for k, v in flows.items() if k in ("z0", "z1")) if fm.periodic else float("nan")
    if rough is None:
        tau = couette_shear(eta_q, sliding_speed, gap_q, theta_q) + poiseuille_shear(gap_q, dpdx)
    else:  # Patir-Cheng on the nominal gap: finite where the mean planes meet
        tau = mixed_shear_stress(eta_q, sliding_speed, rough.nominal_gap_q, rough.sigma, dpdx, theta_q,
                                 rough.peklenik_number, rough.variance_ratio_difference)
    ff_h = float(np.sum(tau * dx))
    if asperity_q is None:  # no contact model: no asperity pressure (and no arrays of zeros)
        pc_q = None
        pc_load = 0.0
        ff_a = float(boundary_shear(0.0, boundary_friction, sliding_speed))
    else:
        pc_q = np.asarray(asperity_q)
        pc_load = float(np.sum(pc_q * dx))
        ff_a = float(np.sum(boundary_shear(pc_q, boundary_friction, sliding_speed) * dx))
    ff = ff_h + ff_a
    if fm.radius is not None:
        fc = np.zeros(2) if asperity_q is None else -(W[:2] @ pc_q.ravel())
    else:
        fc = np.zeros(2)
    ftot = force + fc
    share = float(fc @ ftot / (ftot @ ftot)) if ftot @ ftot > 0 else (1.0 if pc_load > 0 else 0.0)
    pc_nodal = np.zeros(prob.M.size) if pc_q is None else ops.load(pc_q) / prob.M
    rad = fm.radius if fm.radius is not None else float("nan")
    # smallest gap; among (numerically) tied nodes the one nearest the mid-plane, so an
    # aligned journal does not report an edge
    gmin = gap_n.min()
    tied = np.flatnonzero(gap_n <= gmin + 1e-9 * abs(gmin))
    k = int(tied[np.argmin(np.abs(fm.z[tied] - (fm.z_min + 0.5 * fm.width)))])
    return FilmSolution(
        mesh=fm, pressure=p, fill_fraction=theta, gap=gap_n, force=ftot, hydrodynamic_force=force,
        asperity_force=fc, asperity_pressure=pc_nodal,
        peak_asperity_pressure=0.0 if pc_q is None else float(pc_q.max()),
        asperity_load=pc_load, asperity_load_share=share, moment=moment, load=load,
        p_max=float(p.max()), gap_min=float(gmin), gap_min_location=(float(fm.x[k]), float(fm.z[k])),
        boundary_flow=flows, supply_flow=supply, side_flow=float(side),
        cavity_volume=float(np.sum(prob.M * s * prob.gap)), film_content=float(content_nodal.sum()),
        mass_balance_residual=float(mass_res), friction_force=ff, friction_force_hydrodynamic=ff_h,
        friction_force_asperity=ff_a, friction_torque=ff * rad, friction_torque_hydrodynamic=ff_h * rad,
        friction_torque_asperity=ff_a * rad, friction_power=dissipated_power(ff, sliding_speed),
        history=history, cavitation=cavitation,
        max_contact_area_ratio=0.0 if rough is None else rough.max_area_ratio,
        contact_model_out_of_range=False if rough is None else rough.out_of_range,
        film_content_nodal=content_nodal, extras={"gross_flow": gross, "net_inflow": net_in, "dVdt": dVdt},
    )


#: the asperity-carrying area is where the asperity pressure exceeds this fraction of the
#: specific load abs(F) / (D B) at that instant (:func:`film_metrics`)
ASPERITY_AREA_FRACTION = 0.01


def negative_area(mesh: FilmMesh, values) -> float:
    """Area where the P1 interpolant of a dof field is negative, m^2 (exact for P1).

    On a triangle whose vertex values change sign the linear field is negative on a
    sub-triangle (one vertex negative, value a, the others b, c: the fraction
    a^2 / ((a - b)(a - c)) of the area) or on the complement of one (two negative).
    """
    v = np.asarray(values, dtype=float)
    if v.shape != (mesh.n_dofs,):
        raise ValueError(f"values must have shape ({mesh.n_dofs},), got {v.shape}")
    ops = mesh.ops
    tv = v[ops.dofs]  # (3, n_elements)
    neg = tv < 0
    k = neg.sum(axis=0)
    frac = (k == 3).astype(float)
    for odd, sign in ((1, 1.0), (2, -1.0)):  # the vertex on its own: negative (k=1), not (k=2)
        m = k == odd
        if not np.any(m):
            continue
        lone = neg[:, m] if odd == 1 else ~neg[:, m]
        t = tv[:, m]
        i = np.argmax(lone, axis=0)
        cols = np.arange(t.shape[1])
        a, b, c = t[i, cols], t[(i + 1) % 3, cols], t[(i + 2) % 3, cols]
        f = a * a / ((a - b) * (a - c))
        frac[m] = f if sign > 0 else 1.0 - f
    return float(np.sum(frac * ops.area))


def _line_min(values, phi, on_line):
    """(smallest value, its phi) of the dofs on a line (nan, nan when empty)."""
    if not np.any(on_line):
        return float("nan"), float("nan")
    idx = np.flatnonzero(on_line)
    j = idx[int(np.argmin(values[idx]))]
    return float(values[j]), float(phi[j])


def _argmax_mid(values, z, z_mid) -> int:
    """Index of the largest value; among (numerically) tied ones the nearest the mid-plane
    (an aligned journal's film does not vary axially: no edge is reported)."""
    v = np.asarray(values, dtype=float).ravel()
    top = v.max()
    tied = np.flatnonzero(v >= top - 1e-9 * abs(top))
    return int(tied[np.argmin(np.abs(np.asarray(z).ravel()[tied] - z_mid))])


def film_metrics(sol: FilmSolution) -> dict:
    """Where the extremes of a bearing film are, its contact areas, its line gaps and edge flows.

    Returns
    -------
    dict
        SI, angles phi in [0, 2 pi) from +X:
        ``gap_min_phi``, ``gap_min_z`` (the smallest nominal gap's dof, as
        ``gap_min_location``); ``p_max_phi``, ``p_max_z`` (the largest film pressure's
        dof); ``peak_asperity_pressure_phi``, ``peak_asperity_pressure_z`` (its
        quadrature point; nan without asperity pressure); among tied maxima the one
        nearest the mid-plane; ``contact_area`` (m^2, where
        the nominal gap is negative: the rough surfaces' mean planes overlap, from the P1
        gap exactly); ``asperity_area`` (m^2, where the asperity pressure exceeds
        :data:`ASPERITY_AREA_FRACTION` of the specific load abs(F) / (D B), F the
        film's total force; from the nodal asperity pressure);
        ``gap_min_mid_plane`` and ``gap_min_mid_plane_phi`` (the smallest gap on the
        axial station nearest z = 0), ``gap_min_edge_z0``, ``gap_min_edge_z0_phi``
        (on the edge z = -B/2), ``gap_min_edge_z1``, ``gap_min_edge_z1_phi`` (z = +B/2);
        ``side_flow_z0``, ``side_flow_z1`` (m^3/s, the outflow through each edge).
    """
    fm = sol.mesh
    if fm.radius is None:
        raise ValueError("film_metrics needs a bearing film (mesh.radius is None)")
    two_pi = 2 * np.pi
    phi = np.mod(fm.phi, two_pi)
    z = fm.z
    gap = np.asarray(sol.gap, dtype=float)
    z_mid = fm.z_min + 0.5 * fm.width
    kp = _argmax_mid(sol.pressure, z, z_mid)
    out = {
        "gap_min_phi": float(np.mod(sol.gap_min_location[0] / fm.radius, two_pi)),
        "gap_min_z": float(sol.gap_min_location[1]),
        "p_max_phi": float(phi[kp]),
        "p_max_z": float(z[kp]),
        "peak_asperity_pressure_phi": float("nan"),
        "peak_asperity_pressure_z": float("nan"),
        "contact_area": negative_area(fm, gap),
        "asperity_area": 0.0,
    }
    pc_q = sol.extras.get("asperity_q")
    peak = float(sol.peak_asperity_pressure)
    if peak > 0:
        if pc_q is not None:
            xq, zq = fm._quadrature_xz()
            j = _argmax_mid(pc_q, zq, z_mid)
            out["peak_asperity_pressure_phi"] = float(np.mod(xq.ravel()[j] / fm.radius, two_pi))
            out["peak_asperity_pressure_z"] = float(zq.ravel()[j])
        else:
            j = _argmax_mid(sol.asperity_pressure, z, z_mid)
            out["peak_asperity_pressure_phi"], out["peak_asperity_pressure_z"] = (
                float(phi[j]), float(z[j]))
        specific = float(np.linalg.norm(sol.force)) / (2 * fm.radius * fm.width)
        out["asperity_area"] = negative_area(
            fm, ASPERITY_AREA_FRACTION * specific - np.asarray(sol.asperity_pressure, dtype=float))
    tol = 1e-9 * fm.width
    zs = np.unique(np.round(z / fm.width, 12)) * fm.width
    z_mid = zs[int(np.argmin(np.abs(zs - (fm.z_min + 0.5 * fm.width))))]
    for key, z_line in (("mid_plane", z_mid), ("edge_z0", fm.z_min),
                        ("edge_z1", fm.z_min + fm.width)):
        g, ph = _line_min(gap, phi, np.abs(z - z_line) <= tol)
        out[f"gap_min_{key}"] = g
        out[f"gap_min_{key}_phi"] = ph
    flows = sol.boundary_flow
    out["side_flow_z0"] = float(flows.get("z0", float("nan")))
    out["side_flow_z1"] = float(flows.get("z1", float("nan")))
    return out
