"""The bearing film at one instant: solve at a given journal position, and static equilibrium.

Orchestrates geometry -> gap -> Reynolds/JFO -> results, with the elastic
structure (:mod:`ehdfem.structure.coupling`) solved with the film.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .. import nondim
from .._validation import ConvergenceError, choice, finite, finite_array, positive
from ..film.flow_factors import poiseuille_conductance, shear_flow_factor_pc
from ..film.gap import JournalPosition, bearing_gap, quadrature_trig
from ..film.mesh import FilmMesh
from ..film.newton import NewtonHistory, solve_film_problem
from ..film.prolong import prolongate
from ..film.results import FilmSolution, RoughFilm, film_solution
from ..film.reynolds import CAVITATION_MODELS, assemble
from ..geometry import BearingGeometry
from ..linalg.settings import SolverSettings
from ..linalg.solvers import LINEAR_SOLVERS
from ..linalg.sparse import FactoredColumns, GeneratedColumns, ProductTerms, dense, stack_rows
from ..structure.coupling import ElasticModel, StructureBlock, axial_stations
from .options import FilmOptions, as_options

logger = logging.getLogger(__name__)


def _check_bearing(mesh, geom):
    if not isinstance(mesh, FilmMesh) or mesh.radius is None:
        raise TypeError("mesh must be a bearing film mesh from ehdfem.film_mesh")
    if not isinstance(geom, BearingGeometry):
        raise TypeError(f"geom must be a BearingGeometry, got {type(geom).__name__}")
    if not (np.isclose(mesh.radius, geom.radius, rtol=1e-12) and np.isclose(mesh.width, geom.width,
                                                                              rtol=1e-12)):
        raise ValueError(
            f"mesh does not fit the geometry: mesh radius {mesh.radius!r} m and width {mesh.width!r} m, "
            f"geometry radius {geom.radius!r} m and width {geom.width!r} m")


class _QuadGap:
    """A gap already evaluated at the dofs and quadrature points (duck-typed for evaluate_gap)."""

    def __init__(self, gn, gq):
        self.nodal = gn
        self.quad = gq


def warn_contact_range(sol: FilmSolution, what: str) -> None:
    """Log a warning when the solution's real contact area ratio leaves the
    Greenwood-Tripp model's range (:attr:`FilmSolution.contact_model_out_of_range`)."""
    if sol.contact_model_out_of_range:
        logger.warning("%s: Greenwood-Tripp contact outside its range, real contact area ratio up to "
                       "%.3g (the model holds below about 0.1)", what, sol.max_contact_area_ratio)


def force_functionals(mesh: FilmMesh, *, moments: bool = False) -> np.ndarray:
    """Rows f_k with F_k = f_k . p for the film force (FX, FY) on the journal (and moments).

    Returns
    -------
    ndarray, shape (2, n_dofs) or (4, n_dofs)
        -int phi_i (cos phi, sin phi) dA [and -int phi_i z (cos phi, sin phi) dA], m^2 (m^3).
        Built once per mesh and ``moments`` flag and kept on the mesh: the array is
        read-only (copy it to modify it).
    """
    cached = mesh._cache.force_functionals
    if bool(moments) not in cached:
        _, cq, sq = quadrature_trig(mesh)
        weights = [cq, sq]
        if moments:
            _, zq = mesh._quadrature_xz()
            weights += [zq * cq, zq * sq]
        f = np.array([-mesh.ops.load(w) for w in weights])
        f.flags.writeable = False
        cached[bool(moments)] = f
    return cached[bool(moments)]


@dataclass(eq=False)
class FilmState:
    """The assembled film at one iterate: the problem and its quadrature-point fields."""

    prob: object
    eta_q: np.ndarray
    gap_q: np.ndarray  # hydrodynamic (floored) gap at the quadrature points
    raw_gap_q: np.ndarray  # the geometric gap (may be <= 0 under asperity contact)
    raw_gap_n: np.ndarray
    dfilm_q: np.ndarray | None  # d film gap / d raw gap at the quadrature points
    dfilm_n: np.ndarray | None
    pc_q: np.ndarray | None
    dpc_q: np.ndarray | None
    averaged: AveragedFilm | None = None  # the flow factor terms (flow_factors on)
    density_q: np.ndarray | None = None  # rho / rho_0 of a compressible oil (else None)


@dataclass(eq=False)
class AveragedFilm:
    """The flow factor terms of the averaged Reynolds equation at one iterate.

    Attributes
    ----------
    conductance_q : tuple of two ndarrays, shape (n_elements, n_quad)
        Poiseuille coefficients k_x / (12 eta), k_z / (12 eta), m^3/(Pa s).
    dconductance_q : tuple of two ndarrays, shape (n_elements, n_quad)
        Their derivatives in the nominal gap (viscosity held fixed), m^2/(Pa s).
    dshear_q, dshear_n : ndarray
        d(sigma phi_s) / d nominal gap = d phi_s / dH at the quadrature points and
        dofs (dimensionless); phi_s carries Vr1 - Vr2.
    shear_q : ndarray
        The shear flow content sigma phi_s at the quadrature points, m.
    """

    conductance_q: tuple
    dconductance_q: tuple
    dshear_q: np.ndarray
    dshear_n: np.ndarray
    shear_q: np.ndarray | None = None


def averaged_film_terms(contact, gap_q, gap_n, eta_q, u_slide: float) -> tuple:
    """The averaged film's Poiseuille conductances and shear flow (docs/theory.md,
    "Mixed lubrication") on the NOMINAL gap: ``(conductance, shear_flow, AveragedFilm)``
    with ``conductance`` = (k_x, k_z) in m^3 and ``shear_flow`` = (U_s, sigma phi_s at
    the quadrature points, at the dofs) as :func:`ehdfem.film.reynolds.assemble` takes
    them. ``gap_q``, ``gap_n``: nominal gap, m; ``eta_q``: viscosity, Pa s."""
    sig = contact.roughness.sigma
    gamma, vr = contact.peklenik_number, contact.variance_ratio_difference
    kx, kz, dkx, dkz = poiseuille_conductance(gap_q, sig, gamma)
    phis_q, dphis_q = shear_flow_factor_pc(gap_q / sig, gamma, vr)
    phis_n, dphis_n = shear_flow_factor_pc(gap_n / sig, gamma, vr)
    c12 = 12.0 * eta_q
    avg = AveragedFilm(conductance_q=(kx / c12, kz / c12), dconductance_q=(dkx / c12, dkz / c12),
                       dshear_q=dphis_q, dshear_n=dphis_n, shear_q=sig * phis_q)
    return (kx, kz), (u_slide, sig * phis_q, sig * phis_n), avg


class BearingFilm:
    """Everything that defines the bearing film at one instant but its unknowns.

    Assembles the film problem for a journal position (and, with a
    pressure-dependent viscosity, a pressure field), with the asperity contact
    at the quadrature points when a contact model is given.

    Parameters
    ----------
    speed : float
        Journal angular speed omega_J, rad/s.
    options : FilmOptions, optional
        The film's physics (shell speed, temperature, contact, profile, ...);
        default ``FilmOptions()``.
    displacement : ndarray, shape (n_dofs,), optional
        Elastic displacement of the shell at the dofs, m.
    deflection : callable, optional
        Shaft axis deflection w(z) -> (wX, wY), m.
    previous, dt :
        Previous solution (or film content) and time step, s, of a transient step.
    """

    def __init__(self, mesh, geom, oil, *, speed, options: FilmOptions | None = None,
                 displacement=None, deflection=None, previous=None, dt=None):
        _check_bearing(mesh, geom)
        options = as_options(options)
        self.mesh, self.geom, self.oil = mesh, geom, oil
        self.options = options
        speed = finite("speed", speed)
        shell_speed = options.shell_speed
        self.u_sum = geom.radius * (speed + shell_speed)
        self.u_slide = geom.radius * (speed - shell_speed)
        self.temperature = options.temperature
        # "closed": no-flux axial edges (the long-bearing limit, for validation)
        p_z0, p_z1 = options.edge_pressures
        self.bc = {} if options.edges == "closed" else {"z0": p_z0, "z1": p_z1}
        # the film's supply dofs: the rotating holes where the journal has turned them
        # (the mesh itself without any); the structure and its caches stay on ``mesh``
        self.supply_mesh = mesh.at_journal_angle(options.journal_angle)
        self.contact = options.contact
        self.displacement, self.deflection = displacement, deflection
        self.tilt = options.tilt
        self.previous, self.dt = previous, dt
        self.piezoviscous = getattr(oil, "pressure_law", "none") not in (None, "none")
        self.compressible = getattr(oil, "density_law", "constant") != "constant"
        # either makes the film nonlinear in p: solved by the coupled Newton
        self.pressure_dependent = self.piezoviscous or self.compressible
        # continuation parameter: the viscosity sees pressure_factor * p
        self.pressure_factor = 1.0
        self.C_up = None

        # phi and (cos phi, sin phi) at the quadrature points: read-only, kept on the mesh
        self.phi_q, cq, sq = quadrature_trig(mesh)
        self.n_q = (cq, sq)

    # pressures beyond this do not enter the viscosity laws: Barus and Roelands are
    # fits below about 1 GPa, and exp(alpha p) overflows long before Newton's
    # trial steps come back
    P_VISCOSITY_MAX = 3e9

    def _pq(self, p):
        return np.clip(self.pressure_factor * self.mesh.ops.interpolate(p), 0.0, self.P_VISCOSITY_MAX)

    def viscosity(self, gq, p=None):
        pq = None if p is None else self._pq(p)
        eta = self.oil.viscosity(temperature=self.temperature,
                                 pressure=np.zeros_like(gq) if pq is None else pq,
                                 shear_rate=np.abs(self.u_slide) / gq)
        return np.broadcast_to(np.asarray(eta, dtype=float), gq.shape).copy(), pq

    def density(self, p, shape) -> np.ndarray | None:
        """rho / rho_0 at the quadrature points (None for a constant density or no
        pressure yet); the pressure as the viscosity laws see it (:meth:`_pq`)."""
        if not self.compressible or p is None:
            return None
        return np.asarray(self.oil.density_at(self._pq(p)), dtype=float) / self.oil.density_at(0.0) \
            * np.ones(shape)

    def _shear_thinning_slope(self, st: FilmState, p) -> np.ndarray | None:
        """(d eta / d h) / eta at the quadrature points, 1/m, for the film gap h that sets
        the shear rate |U_s| / h of a shear-thinning oil (None without shear thinning)."""
        if not self.oil.shear_thinning or self.u_slide == 0.0:
            return None
        rate = np.abs(self.u_slide) / st.gap_q
        pq = self._pq(p) if (self.piezoviscous and p is not None) else np.zeros_like(rate)
        deta = np.asarray(self.oil.viscosity_derivative_shear_rate(
            temperature=self.temperature, pressure=pq, shear_rate=rate), dtype=float)
        return -deta * rate / st.gap_q / st.eta_q

    def _density_slope(self, p) -> np.ndarray:
        """d(rho / rho_0) / dp at the quadrature points, 1/Pa (zero where :meth:`_pq`
        clips)."""
        raw = self.pressure_factor * self.mesh.ops.interpolate(p)
        pq = np.clip(raw, 0.0, self.P_VISCOSITY_MAX)
        return (np.asarray(self.oil.density_derivative_pressure(pq), dtype=float) / self.oil.density_at(0.0)
                * ((raw > 0) & (raw < self.P_VISCOSITY_MAX)) * self.pressure_factor)

    def state(self, eccentricity, p=None, extra=None) -> FilmState:
        """The assembled film at a journal position; ``extra`` = (nodal, quadrature)
        gap contributions of the elastic structure, m."""
        pos = JournalPosition(eccentricity=tuple(eccentricity), tilt=self.tilt)
        gn, gq = bearing_gap(self.mesh, self.geom, pos, profile=self.options.profile,
                             displacement=self.displacement, deflection=self.deflection)
        if extra is not None:
            gn = gn + extra[0]
            gq = gq + extra[1]
        pc = dpc = dfq = dfn = None
        if self.contact is None:
            if gn.min() <= 0.0 or gq.min() <= 0.0:
                raise ValueError(
                    f"the journal touches the shell: minimum gap {min(gn.min(), gq.min()):.3e} m at "
                    f"eccentricity={pos.eccentricity!r}, tilt={pos.tilt!r} (give a contact model "
                    "for mixed lubrication)")
            gfq, gfn = gq, gn
        else:
            pc, dpc = (np.asarray(a, dtype=float) for a in self.contact.pressure_and_derivative(gq))
            gfq, dfq = self.contact.film_gap(gq)
            gfn, dfn = self.contact.film_gap(gn)
        eta, _ = self.viscosity(gfq, p if self.piezoviscous else None)
        rho = self.density(p, gq.shape)
        conductance = shear_flow = avg = None
        if self.contact is not None and self.contact.flow_factors:
            # averaged Reynolds: k(h) and phi_s on the nominal gap, h_T in Couette/storage;
            # the AveragedFilm's coefficients carry rho / rho_0 (eta / rho there)
            conductance, shear_flow, avg = averaged_film_terms(
                self.contact, gq, gn, eta if rho is None else eta / rho, self.u_slide)
        prob, eta, gfq = assemble(self.supply_mesh, _QuadGap(gfn, gfq), self.u_sum, eta, self.bc,
                                  self.previous, self.dt, C_up=self.C_up, conductance=conductance,
                                  shear_flow=shear_flow, density=rho)
        self.C_up = prob.C_up
        return FilmState(prob=prob, eta_q=eta, gap_q=gfq, raw_gap_q=gq, raw_gap_n=gn, dfilm_q=dfq,
                         dfilm_n=dfn, pc_q=pc, dpc_q=dpc, averaged=avg, density_q=rho)

    def contact_force(self, st: FilmState) -> np.ndarray:
        """-int p_c (cos phi, sin phi) dA, N."""
        if st.pc_q is None:
            return np.zeros(2)
        dx = self.mesh.basis.dx
        return -np.array([np.sum(st.pc_q * n * dx) for n in self.n_q])

    def _relative_viscosity_slope(self, st: FilmState, p) -> np.ndarray:
        """(d eta / dp) / eta at the quadrature points, 1/Pa: the pressure dependence of
        the Poiseuille coefficients k / (12 eta), whose dk/dp = -k (d eta/dp) / eta (the
        gap factors k do not depend on p); the clipped pressures (:meth:`_pq`) add nothing."""
        raw = self.pressure_factor * self.mesh.ops.interpolate(p)
        pq = np.clip(raw, 0.0, self.P_VISCOSITY_MAX)
        deta = np.asarray(self.oil.viscosity_derivative_pressure(
            temperature=self.temperature, pressure=pq, shear_rate=np.abs(self.u_slide) / st.gap_q),
            dtype=float) * ((raw > 0) & (raw < self.P_VISCOSITY_MAX)) * self.pressure_factor
        return deta / st.eta_q

    def pressure_jacobian(self, st: FilmState, p) -> sp.csr_matrix | None:
        """dR/dp from the pressure dependence of the viscosity and the density (None if
        there is none).

        The Poiseuille coefficient is rho gap^3 / (12 eta), or with flow factors the
        diagonal rho diag(k_x, k_z) / (12 eta) of the averaged film (``st.averaged``),
        rho relative to rho_0; either way dR/dp adds the flux of (coefficient)
        (rho'/rho - eta'/eta) grad p. A compressible oil adds the pressure derivative
        of its Couette, shear flow and storage terms, rho' (U/2) gap d/dx and rho' gap / dt.
        """
        if not self.pressure_dependent:
            return None
        ops = self.mesh.ops
        rel = np.zeros_like(st.gap_q)
        if self.piezoviscous:
            rel = rel - self._relative_viscosity_slope(st, p)
        drho = None
        if self.compressible and st.density_q is not None:
            drho = self._density_slope(p)
            rel = rel + drho / st.density_q
        pg = ops.gradient(p)
        if st.averaged is None:
            rho = 1.0 if st.density_q is None else st.density_q
            J = ops.flux_matrix(rho * st.gap_q**3 / (12.0 * st.eta_q) * rel, pg)
        else:
            cx, cz = st.averaged.conductance_q
            zero = np.zeros_like(pg[0])
            J = (ops.flux_matrix(cx * rel, np.array([pg[0], zero]))
                 + ops.flux_matrix(cz * rel, np.array([zero, pg[1]])))
        if drho is not None:
            ones = np.array([np.ones_like(pg[0]), np.zeros_like(pg[0])])
            known = self.u_sum * st.gap_q
            if st.averaged is not None:  # the shear flow's known part sigma phi_s
                known = known + self.u_slide * st.averaged.shear_q
            J = J + ops.flux_matrix(-0.5 * drho * known, ones)
            if self.dt is not None:
                J = J + ops.mass(drho * st.gap_q) / self.dt
        return J.tocsr()

    def rough_film(self, st: FilmState) -> RoughFilm:
        """The rough film's data for the results: roughness, and the Greenwood-Tripp range."""
        ct = self.contact
        outside, ratio = ct.area_ratio_range(st.raw_gap_q)
        return RoughFilm(nominal_gap_q=st.raw_gap_q, sigma=ct.roughness.sigma,
                         peklenik_number=ct.peklenik_number,
                         variance_ratio_difference=ct.variance_ratio_difference,
                         max_area_ratio=ratio, out_of_range=bool(np.any(outside)))

    def solution(self, st: FilmState, p, s, hist, cavitation, eccentricity):
        rough = None if self.contact is None else self.rough_film(st)
        sol = film_solution(self.supply_mesh, st.prob, p, s, st.eta_q, st.gap_q, sliding_speed=self.u_slide,
                            history=hist, cavitation=cavitation, asperity_q=st.pc_q,
                            boundary_friction=0.0 if self.contact is None
                            else self.contact.boundary_friction,
                            nominal_gap=None if self.contact is None else st.raw_gap_n, rough=rough)
        sol.extras["eccentricity"] = tuple(float(v) for v in eccentricity)
        sol.extras["clearance"] = self.geom.radial_clearance
        sol.extras["asperity_q"] = st.pc_q
        sol.extras["sliding_speed"] = self.u_slide
        return sol


class FilmCoupling:
    """Global unknowns solved with the film by one Newton (see newton.solve_film_problem).

    Unknowns q, all divided by the clearance c: the mid-plane eccentricity e / c
    when a ``load`` is given (else the position is prescribed), then the elastic
    structure's unknowns (:class:`ehdfem.structure.coupling.StructureBlock`: shaft deflections
    at the axial stations and housing modal amplitudes). Residuals:
    (F_film(p) + F_asperity + W - m a) / W_scale with the acceleration
    a = (e - 2 e_1 + e_2) / dt^2 when a journal mass is given, and the structure's
    y - C F(p, p_c) / c. A pressure-dependent viscosity and a diagonal compliance
    enter the sparse Jacobian.
    """

    def __init__(self, film: BearingFilm, eccentricity0, *, load=None, mass=None, e_history=None,
                 load_scale=None, elastic=None, y0=None, fixed_gap=None):
        self.film = film
        self.fixed_gap = fixed_gap  # (nodal, quadrature) gap of a frozen structure
        self.c = c = film.geom.radial_clearance
        self.e_fixed = np.asarray(eccentricity0, dtype=float)
        self.solve_position = load is not None
        self.W = None if load is None else np.asarray(load, dtype=float)
        self.mass = mass
        self.e_history = e_history
        self.scale = 1.0
        self.f = force_functionals(film.mesh)
        self.dgap_q = [-c * np.cos(film.phi_q), -c * np.sin(film.phi_q)]
        phin = film.mesh.phi
        self.dgap_n = [-c * np.cos(phin), -c * np.sin(phin)]
        if self.solve_position:
            self.scale = max(float(np.linalg.norm(self.W)), float(load_scale or 0.0), 1e-300)
        self.struct = None
        self.diag = None
        ms = 0
        if elastic is not None:
            self.struct = StructureBlock.cached(film.mesh, elastic, c)
            ms = self.struct.m
            if self.struct.diagonal is not None:
                if film.contact is not None:
                    raise ValueError("a diagonal (Winkler) compliance with asperity contact is not "
                                     "supported: use a low-rank housing compliance")
                self.diag = sp.diags(self.struct.diagonal * film.mesh.lumped_mass()).tocsr()
            if self.struct.residual_operator is not None:
                # the truncated modes' residual compliance: u_r = diag(r) Mc p, local
                R = self.struct.residual_operator
                self.diag = R if self.diag is None else (self.diag + R).tocsr()
        self.ms = ms
        self.nj = 2 if self.solve_position else 0
        y0 = np.zeros(ms) if y0 is None else (self.struct.reduce(y0) if self.struct is not None
                                              else np.asarray(y0, dtype=float))
        self.q0 = np.concatenate([self.e_fixed / c if self.solve_position else np.zeros(0), y0])
        self.pressure_dependent = film.pressure_dependent or self.diag is not None
        self._states = {}
        # the unknowns as gap generators (weight, columns, G): the gap field of column k
        # is a . interp(G[:, k]) with a = cos phi, sin phi or 1 (StructureBlock.column_groups)
        groups = []
        if self.solve_position:
            one = FactoredColumns(sp.csr_matrix(np.ones((phin.size, 1))), np.array([[-c]]))
            groups += [("cos", np.array([0]), one), ("sin", np.array([1]), one)]
        if self.struct is not None:
            groups += self.struct.column_groups(self.nj)
        # one group per weight (fewer sparse assemblies per Newton step)
        merged = {}
        for name, cols, G in groups:
            if name not in merged:
                merged[name] = (cols, G)  # a factored generator stays factored
                continue
            mc, mg = merged[name]
            both = isinstance(mg, FactoredColumns) and isinstance(G, FactoredColumns)
            merged[name] = (np.concatenate([mc, cols]),
                            mg.hstack(G) if both else np.hstack([dense(mg), dense(G)]))
        self._groups = [(name, cols, G) for name, (cols, G) in merged.items()]
        self._dQdp = None  # the global rows' pressure coefficients (constant)

    def eccentricity(self, q):
        return self.c * np.asarray(q[:2]) if self.solve_position else self.e_fixed

    def structural(self, q):
        """The structure's solved-for unknowns (shaft, the housing modes kept)."""
        return np.asarray(q[self.nj:])

    def structural_full(self, q):
        """The model's structural unknowns (every housing mode; the dropped ones zero)."""
        y = self.structural(q)
        return y if self.struct is None else self.struct.expand(y)

    def problem(self, q, p=None):
        extra = None if self.struct is None else self.struct.gap(self.structural(q))
        if self.fixed_gap is not None:
            extra = self.fixed_gap if extra is None else (extra[0] + self.fixed_gap[0],
                                                          extra[1] + self.fixed_gap[1])
        if self.diag is not None and p is not None:
            un = self.diag @ p
            uq = self.film.mesh.ops.interpolate(un)
            extra = (un, uq) if extra is None else (extra[0] + un, extra[1] + uq)
        st = self.film.state(self.eccentricity(q), p, extra)
        self._states[id(st.prob)] = st
        if len(self._states) > 8:
            self._states.pop(next(iter(self._states)))
        return st.prob

    def state_of(self, prob) -> FilmState:
        return self._states[id(prob)]

    def solution_state(self, out) -> FilmState:
        """The film state at a solution ``out`` of :func:`solve_film_problem` on this coupling:
        the one its last Newton iterate assembled (``out.problem``), else assembled at
        ``out.globals`` and ``out.pressure``."""
        st = self._states.get(id(out.problem)) if out.problem is not None else None
        if st is not None and st.prob is out.problem:
            return st
        return self.state_of(self.problem(out.globals, out.pressure))

    def pressure_jacobian(self, prob, p, s):
        st = self.state_of(prob)
        J = self.film.pressure_jacobian(st, p)
        if self.diag is not None:
            # u = D p (D = diag(d M), or diag(r) Mc for a residual compliance) changes the
            # gap locally: dR/dp += (dR/dgap) D
            # (the coupling's own gap Jacobian: flow factors and shear thinning included)
            element, Jn = self._gap_jacobian(st, prob, p, s)
            Jd = ((element(np.ones_like(self.film.phi_q)) + Jn) @ self.diag).tocsr()
            J = Jd if J is None else J + Jd
        return J

    def _inertia(self, q):
        if self.mass is None:
            return np.zeros(2)
        e1, e2 = self.e_history
        return self.mass * (self.c * q[:2] - 2 * np.asarray(e1) + np.asarray(e2)) / self.film.dt**2

    def residual(self, prob, p, s, q):
        st = self.state_of(prob)
        parts = []
        if self.solve_position:
            parts.append((self.f @ p + self.film.contact_force(st) + self.W - self._inertia(q))
                         / self.scale)
        if self.struct is not None and self.struct.m:
            parts.append(self.struct.residual(p, self.structural(q), st.pc_q))
        return np.concatenate(parts) if parts else np.zeros(0)

    def _weights(self, name):
        """(quadrature, nodal) weight of a column group: cos phi, sin phi or 1."""
        film = self.film
        if name == "cos":
            return film.n_q[0], np.cos(film.mesh.phi)
        if name == "sin":
            return film.n_q[1], np.sin(film.mesh.phi)
        return np.ones_like(film.phi_q), np.ones(film.mesh.n_dofs)

    def _gap_jacobian(self, st, prob, p, s):
        """dR/d gap at one iterate: a builder of the sparse dR / d(nodal gap generator)
        for a quadrature weight a (the gap a . interp(g)), and the nodal part
        (void transport and storage of a nodal gap change).

        The terms of :func:`ehdfem.film.reynolds.gap_derivative_vector` (Poiseuille flux,
        Couette and shear flow factor, void transport, storage) as matrices: per element
        and quadrature point the weights of v . grad phi_i (the Poiseuille flux), of
        d phi_i / dx (Couette) and of phi_i (storage), times phi_j.
        """
        film = self.film
        ops = film.mesh.ops
        dx = ops.dx
        phi = ops.phi_q
        dfq = np.ones_like(st.gap_q) if st.dfilm_q is None else st.dfilm_q
        pg = ops.gradient(p)
        w_cou = -0.5 * film.u_sum * dfq
        avg = st.averaged
        vgx, vgz = ops.grad[0] * pg[0], ops.grad[1] * pg[1]
        # rho / rho_0 of a compressible oil scales the known (full film) parts; the
        # averaged film's dconductance_q carries it already
        rho = 1.0 if st.density_q is None else st.density_q
        # a shear-thinning oil: eta(|U_s| / h) of the film gap h, -(coefficient) eta_h / eta
        thin = film._shear_thinning_slope(st, p)
        if avg is None:
            coef = rho * st.gap_q**3 / (12.0 * st.eta_q)
            dcoef = 3.0 * coef / st.gap_q if thin is None else coef * (3.0 / st.gap_q - thin)
            fluxes = [(dcoef * dfq, vgx + vgz)]
        else:  # the averaged film: diag(k_x, k_z) on the nominal gap, and the shear flow
            fluxes = [(avg.dconductance_q[0], vgx), (avg.dconductance_q[1], vgz)]
            if thin is not None:
                fluxes += [(-avg.conductance_q[0] * thin * dfq, vgx),
                           (-avg.conductance_q[1] * thin * dfq, vgz)]
            w_cou = w_cou - 0.5 * film.u_slide * avg.dshear_q
        fluxes = [(w * dx, vg) for w, vg in fluxes]  # vg (3, ne): v . grad phi_i
        w_cou = rho * w_cou * dx
        w_mass = None if prob.dt is None else rho * dfq * dx / prob.dt

        def element(a_q):
            E = ops.grad[0][:, None, :] * (phi @ (w_cou * a_q).T)[None]
            for w_flux, vg in fluxes:
                E = E + vg[:, None, :] * (phi @ (w_flux * a_q).T)[None]
            if w_mass is not None:
                E = E + ops.element_mass(w_mass * a_q)
            return ops.matrix(E)

        nodal = s if st.dfilm_n is None else s * st.dfilm_n
        Jn = -(prob.C_up @ sp.diags(nodal))
        if avg is not None:
            Jn = Jn - prob.C_shear @ sp.diags(s * avg.dshear_n)
        if prob.dt is not None:
            Jn = Jn - sp.diags(prob.M * nodal / prob.dt)
        return element, Jn.tocsr()

    def jacobians(self, prob, p, s, q, lazy: bool = False):
        """(dR/dq, dQ/dp, dQ/ds, dQ/dq) at one iterate, dQ/ds None (the global rows do not
        depend on the fill fraction); ``lazy``: dR/dq as a
        :class:`~ehdfem.linalg.sparse.GeneratedColumns` (the groups' sparse gap Jacobians
        times their dense generators, kept as factors: a product costs n m + nnz per group,
        the dense n x m matrix is formed only by ``toarray()``) and dQ/dq as a
        :class:`~ehdfem.linalg.sparse.ProductTerms` (the asperity contact's rows kept as
        products on the dofs in contact), else the dense matrices."""
        st = self.state_of(prob)
        ops = self.film.mesh.ops
        m = self.nj + self.ms
        element, Jn = self._gap_jacobian(st, prob, p, s)
        terms = []
        for name, cols, G in self._groups:
            a_q, a_n = self._weights(name)
            # the group's sparse gap Jacobian (Jn diag(a_n) in the matrix) and its generators
            terms.append(((element(a_q) + Jn.multiply(a_n[None, :])).tocsr(), cols, G))
        dR = GeneratedColumns(p.size, m, terms)
        if not lazy:
            dR = dR.toarray()
        if self._dQdp is None:  # constant: built once per coupling
            rows_p = []
            if self.solve_position:
                rows_p.append(self.f / self.scale)
            if self.struct is not None and self.struct.m:
                rows_p.append(self.struct.Ap)
            self._dQdp = stack_rows(rows_p)  # the housing modes' rows may be factored
        # the global rows do not depend on the fill fraction: dQ/ds is zero (None)
        dQdp, dQds = self._dQdp, None
        # dQ/dq: the structure's identity, the journal's dense rows and the contact's rows
        # of the structure as products on the dofs in contact (ProductTerms; dense unless lazy)
        top = np.zeros((self.nj, m))
        if st.dpc_q is not None and self.solve_position:
            for r, nr in enumerate(self.film.n_q):
                for name, cols, G in self._groups:
                    a_q, _ = self._weights(name)
                    top[r, cols] -= (ops.load(st.dpc_q * nr * a_q) @ G) / self.scale
        if self.mass is not None:
            top[:2, :2] -= self.mass * self.c / self.film.dt**2 * np.eye(2) / self.scale
        base = sp.vstack([sp.csr_matrix(top), sp.csr_matrix((self.ms, m))]).tocsr()
        base = base + sp.diags(np.r_[np.zeros(self.nj), np.ones(self.ms)])
        terms = []
        if st.dpc_q is not None and self.struct is not None and self.struct.m:
            terms = self.struct.contact_jacobian(st.dpc_q, self._groups, m, offset=self.nj, lazy=True)
        dQdq = ProductTerms(base, terms)
        if not lazy:
            dQdq, dQdp = dQdq.toarray(), dense(dQdp)
        return dR, dQdp, dQds, dQdq


def _coarse_mesh(mesh, settings: SolverSettings | None = None):
    """The next coarser mesh of a nested start (half the intervals each way), cached on
    ``mesh``; None where there is none (not a ``film_mesh``, too coarse (below
    ``settings.nested.min_dofs``), or the coarse grid does not resolve a supply feature)."""
    settings = SolverSettings() if settings is None else settings
    if mesh._cache.nested_coarse_known:
        return mesh._cache.nested_coarse
    spec = mesh._cache.spec
    coarse = None
    if spec is not None and mesh.n_dofs >= settings.nested.min_dofs and spec.n_circumferential >= 48:
        try:
            coarse = spec.coarser()
        except (ValueError, RuntimeError):  # a supply feature lost at the coarse resolution
            coarse = None
    mesh._cache.nested_coarse, mesh._cache.nested_coarse_known = coarse, True
    return coarse


def _nested_start(mesh, geom, oil, e, cavitation, tol, max_iter, kw, linear_solver="direct",
                  settings: SolverSettings | None = None):
    """A warm start from the same film on a mesh of half the resolution (recursively).

    From the linear solution the active set of a large film travels a long way
    (measured: 13 Newton iterations at 1.2e5 dofs on the test rig, 4 at 1e3); from the
    interpolated coarse solution it moves only near the free boundary, by about one
    coarse cell, so every level takes about as many iterations as the coarsest one
    (grid sequencing). Returns (warm start or None, the coarse levels' Newton
    iterations, their cost in fine-mesh iterations: sum of iterations x dofs ratio).
    ``kw``: (speed, FilmOptions) of the film, or None for no nested start.
    """
    settings = SolverSettings() if settings is None else settings
    spec = mesh._cache.spec
    # the coarse levels are built from the mesh's own geometry: an equal one (another
    # object with the same dimensions and supply) is the same bearing
    if kw is None or spec is None or (spec.geom is not geom and spec.geom != geom):
        return None, 0, 0.0
    coarse = _coarse_mesh(mesh, settings)
    if coarse is None:
        return None, 0, 0.0

    try:  # the coarse level's film only (no post-processing)
        film = BearingFilm(coarse, geom, oil, speed=kw[0], options=kw[1])
        # the coarse levels with "amg": SuperLU below settings.amg.min_dofs, where it is faster
        coarse_solver = "auto" if linear_solver == "amg" else linear_solver
        p, s, hist, c_its, c_work, _ = _steady_film(film, coarse, geom, oil, e, cavitation,
                                                    max(tol, settings.nested.coarse_tol), max_iter, None,
                                                    True, kw, coarse_solver, settings)
    except (ConvergenceError, ValueError):
        return None, 0, 0.0
    cs = coarse._cache.spec
    f = prolongate(coarse, mesh, np.column_stack([p, s]),
                   (cs.n_circumferential + 1, cs.n_axial + 1))
    if f is None or not np.all(np.isfinite(f)):
        return None, 0, 0.0
    work = coarse.n_dofs / mesh.n_dofs * (hist.iterations + c_work)
    return _Warm(np.maximum(f[:, 0], 0.0), np.clip(f[:, 1], 0.0, 1.0)), hist.iterations + c_its, work


def _steady_film(film, mesh, geom, oil, e, cavitation, tol, max_iter, initial, nested, kw,
                 linear_solver, settings: SolverSettings | None = None):
    """The rigid steady film at eccentricity e, with the nested start where asked (``kw``:
    the film's (speed, FilmOptions) for the coarse levels, None for no nested start): (p, s, history,
    coarse levels' iterations, their cost in fine iterations, FilmState)."""
    st = film.state(e)
    coarse_its, coarse_work = 0, 0.0
    if nested and initial is None and cavitation != "none":
        initial, coarse_its, coarse_work = _nested_start(mesh, geom, oil, e, cavitation, tol,
                                                         max_iter, kw, linear_solver, settings)
    try:
        out = solve_film_problem(st.prob, cavitation, initial=initial, tol=tol, max_iter=max_iter,
                                 linear_solver=linear_solver, settings=settings)
    except ConvergenceError as err:
        if coarse_its == 0 or not isinstance(err.history, NewtonHistory):
            raise
        logger.warning("the film did not converge from the nested start (%s); solving it from the "
                       "linear start instead", err)
        out = solve_film_problem(st.prob, cavitation, tol=tol, max_iter=max_iter,
                                 linear_solver=linear_solver, settings=settings)
        coarse_its, coarse_work = 0, 0.0
    return out.pressure, out.void_fraction, out.history, coarse_its, coarse_work, st


def _piezoviscous_solve(film, cpl, cavitation, initial, tol, max_iter, linear_solver="direct",
                        settings: SolverSettings | None = None):
    """Newton with the pressure-dependent viscosity; from a cold start (or when the
    direct solve fails) by continuation in the pressure seen by the viscosity law,
    0 -> 1 in adaptive steps, each warm-started from the last. Returns (p, s, history,
    the last solve's :class:`FilmProblemSolution`, whose state is the solution's)."""
    film.pressure_factor = 1.0
    try:
        out = solve_film_problem(None, cavitation, initial=initial, tol=tol,
                                 max_iter=min(max_iter, 25), coupling=cpl,
                                 linear_solver=linear_solver, settings=settings)
        return out.pressure, out.void_fraction, out.history, out
    except ConvergenceError:
        logger.debug("piezoviscous Newton failed from its start; continuing in the pressure factor")
    lam, step, warm = 0.0, 0.25, initial
    residuals, steps = [], []
    while lam < 1.0:
        trial = min(1.0, lam + step)
        film.pressure_factor = trial
        try:
            out = solve_film_problem(None, cavitation, initial=warm, tol=tol, max_iter=max_iter,
                                     coupling=cpl, linear_solver=linear_solver, settings=settings)
            p, s, h = out.pressure, out.void_fraction, out.history
        except ConvergenceError:
            logger.debug("continuation step to %.4f failed", trial)
            step *= 0.5
            if step < 1e-3:
                film.pressure_factor = 1.0
                raise
            continue
        residuals += list(h.residuals)
        steps += list(h.steps)
        logger.debug("continuation: pressure factor %.4f in %d iterations", trial, h.iterations)
        lam, warm = trial, _Warm(p, s)
        step = min(2 * step, 0.5)
    film.pressure_factor = 1.0

    return p, s, NewtonHistory(residuals=tuple(residuals), steps=tuple(steps), converged=True), out


class _Warm:
    """A warm start from raw arrays."""

    def __init__(self, p, s):
        self.pressure = p
        self.fill_fraction = 1.0 - s


def solve_film(mesh: FilmMesh, geom: BearingGeometry, oil, eccentricity=(0.0, 0.0), speed: float = 0.0,
               cavitation: str = "jfo", *, options: FilmOptions | None = None, displacement=None,
               deflection=None, previous=None, dt=None, initial=None, tol: float = 1e-10,
               max_iter: int = 100, elastic=None, nested: bool | None = None,
               linear_solver: str = "direct",
               solver_settings: SolverSettings | None = None) -> FilmSolution:
    """The bearing film at a prescribed journal position.

    Parameters
    ----------
    mesh : FilmMesh
        From :func:`ehdfem.film_mesh` for ``geom``.
    geom : BearingGeometry
    oil : Lubricant
        A pressure-dependent viscosity (Barus, Roelands) is solved with the film:
        its derivative is in the Newton Jacobian.
    eccentricity : (float, float)
        (eX, eY) of the journal centre in the mid-plane, m.
    speed : float
        Journal angular speed omega_J, rad/s.
    cavitation : {"jfo", "reynolds", "none"}
    options : FilmOptions, optional
        The film's physics: shell speed, temperature, ambient pressure, asperity
        contact, profile deviation, tilt, axial edges (see :class:`FilmOptions`);
        default ``FilmOptions()``.
    displacement : ndarray, shape (n_dofs,), optional
        Elastic displacement of the shell at the dofs, m.
    deflection : callable, optional
        Shaft axis deflection w(z) -> (wX, wY), m.
    previous, dt :
        Previous solution and time step for a transient step (squeeze from the
        implicit time derivative), s.
    elastic : ElasticModel, optional
        Shaft and housing compliances, solved with the film (the journal
        position stays prescribed; :func:`ehd_equilibrium` balances a load).
    nested : bool or None
        Cold start from the same film on coarser meshes (half the resolution,
        recursively, while a mesh has ``NestedSettings.min_dofs`` (2000) dofs or more; the
        coarse meshes are cached on ``mesh``), interpolated level to level. It keeps
        the fine-mesh Newton iterations at 2 to 4 at every size (test rig from the
        cold start: 5 to 6 with the local active-set rounds, 4 at 1e3 dofs to 12 at
        5.3e4 without them) and is faster from about 2.4e3 dofs (docs/performance.md).
        None (default): on from ``NestedSettings.auto_dofs`` (2000) dofs. The coarse levels'
        iterations and their cost in fine-mesh iterations are
        ``extras["coarse_newton_iterations"]`` and ``extras["coarse_work"]`` of the
        solution. Only for cold steady solves (no ``initial``, ``previous``,
        profile, displacement, deflection or elastic structure) of the geometry the mesh
        was built for (or one equal to it); a fine solve that
        fails from the nested start is repeated from the linear start (logged).
    linear_solver : {"direct", "amg", "auto"}
        Solver of the Newton systems (see :func:`ehdfem.film.newton.solve_film_problem`
        and docs/linear_solvers.md): SuperLU, AMG-preconditioned BiCGStab (faster
        from about 2e5 dofs), or "auto" (AMG from ``AMGSettings.min_dofs`` free dofs).
    solver_settings : SolverSettings, optional
        The solvers' tuning (None: the defaults); used by the film alone and its nested start.
        Its ``memory`` group: the memory check before the first solve on a mesh.

    Returns
    -------
    FilmSolution

    Raises
    ------
    ehdfem.linalg.memory.InsufficientMemoryError
        Before the first solve on ``mesh`` when its estimated memory exceeds the fraction
        ``solver_settings.memory.fraction`` of the available memory (docs/performance.md).
    """
    choice("cavitation", cavitation, CAVITATION_MODELS)
    choice("linear_solver", linear_solver, LINEAR_SOLVERS)
    mesh.check_memory(linear_solver, (solver_settings or SolverSettings()).memory, "solve_film")
    options = as_options(options)
    pos = JournalPosition(eccentricity=eccentricity, tilt=options.tilt)
    kw_nested = (speed, options)
    if previous is not None or options.profile is not None or displacement is not None or \
            deflection is not None:
        kw_nested = None  # the nested start is for plain steady solves
    film = BearingFilm(mesh, geom, oil, speed=speed, options=options, displacement=displacement,
                       deflection=deflection, previous=previous, dt=dt)
    e = np.asarray(pos.eccentricity)
    if elastic is not None:
        cpl = FilmCoupling(film, e, elastic=elastic)
        out = solve_film_problem(None, cavitation, initial=initial, tol=tol,
                                 max_iter=max_iter, coupling=cpl, linear_solver=linear_solver,
                                 settings=solver_settings)
        p, s, hist, q = out.pressure, out.void_fraction, out.history, out.globals
        st = cpl.solution_state(out)
        sol = film.solution(st, p, s, hist, cavitation, e)
        sol.extras["structural"] = np.array(cpl.structural_full(q))
        return sol
    if film.pressure_dependent:
        cpl = FilmCoupling(film, e)
        p, s, hist, out = _piezoviscous_solve(film, cpl, cavitation, initial, tol, max_iter,
                                              linear_solver, solver_settings)
        st = cpl.solution_state(out)  # the last iterate's state: at pressure factor 1
    else:
        if nested is None:
            nested = mesh.n_dofs >= (solver_settings or SolverSettings()).nested.auto_dofs
        p, s, hist, coarse_its, coarse_work, st = _steady_film(
            film, mesh, geom, oil, e, cavitation, tol, max_iter, initial, nested, kw_nested,
            linear_solver, solver_settings)
    sol = film.solution(st, p, s, hist, cavitation, e)
    if not film.pressure_dependent:
        sol.extras["coarse_newton_iterations"] = coarse_its
        sol.extras["coarse_work"] = coarse_work
    return sol


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """The journal position that balances a load.

    Attributes
    ----------
    eccentricity : ndarray, shape (2,)
        (eX, eY), m.
    eccentricity_ratio : float
        ``|e| / c``.
    attitude_angle : float
        Angle between the load line and the eccentricity vector, rad.
    applied_load : ndarray, shape (2,)
        The applied load (WX, WY) on the journal, N (the film's own load capacity
        is ``solution.load``).
    solution : FilmSolution
        The film at equilibrium.
    residual : float
        ``|F + W| / |W|`` at the returned position.
    history : tuple of float
        That residual at every iteration.
    film_solves : int
    """

    eccentricity: np.ndarray
    eccentricity_ratio: float
    attitude_angle: float
    applied_load: np.ndarray
    solution: FilmSolution
    residual: float
    history: tuple
    film_solves: int

    def summary(self) -> dict:
        out = {"eccentricity_ratio": self.eccentricity_ratio, "attitude_angle": self.attitude_angle,
               "eccentricity": [float(v) for v in self.eccentricity],
               "equilibrium_residual": self.residual, "film_solves": self.film_solves}
        out.update(self.solution.summary())
        return out


def _ocvirk_eccentricity(geom, eta, speed, W):
    """Eccentricity ratio of the short bearing for load W (initial guess)."""
    U = geom.radius * abs(speed)
    L, c = geom.width, geom.radial_clearance

    def load(e):
        wr = eta * U * L**3 * e**2 / (c**2 * (1 - e**2) ** 2)
        wt = np.pi * eta * U * L**3 * e / (4 * c**2 * (1 - e**2) ** 1.5)
        return np.hypot(wr, wt)

    lo, hi = 1e-6, 0.999
    if load(hi) < W:
        return 0.95
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if load(mid) < W else (lo, mid)
    return 0.5 * (lo + hi)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def static_equilibrium(mesh: FilmMesh, geom: BearingGeometry, oil, load, speed: float,
                       cavitation: str = "jfo", *, tol: float = 1e-8, max_iter: int = 50,
                       initial_eccentricity=None, options: FilmOptions | None = None,
                       nested: bool | None = None, linear_solver: str = "direct") -> Equilibrium:
    """Find the mid-plane eccentricity at which the film balances ``load``: F(e) + W = 0.

    Newton on (logit of the eccentricity ratio, angle of e) for the residual
    ``(log |F| - log |W|, angle of F - angle of -W)``, with a finite-difference
    Jacobian from warm-started film solves and a backtracking line search. The
    logit keeps every iterate inside the clearance; the log-magnitude makes the
    residual of order one from eccentricity ratio 0.01 to 0.99. With a contact
    model (mixed lubrication, down to zero speed) the ratio is exp(xi) instead,
    as the asperities can carry the journal past eccentricity ratio 1. F
    includes the asperity force.

    Parameters
    ----------
    load : (float, float)
        External load (WX, WY) on the journal, N.
    speed : float
        Journal angular speed, rad/s (non-zero).
    tol : float
        Required ``|F + W| / |W|``.
    initial_eccentricity : (float, float), optional
        Starting position (eX, eY), m (default: the short-bearing estimate).
    options : FilmOptions, optional
        The film's physics, as for :func:`solve_film`.
    nested, linear_solver :
        The film solves' start and linear solver, as for :func:`solve_film`.

    Returns
    -------
    Equilibrium

    Raises
    ------
    ConvergenceError
        With the residual history when the balance is not reached.
    """
    _check_bearing(mesh, geom)
    W = finite_array("load", load, shape=(2,))
    Wn = float(np.linalg.norm(W))
    if Wn <= 0:
        raise ValueError(f"load must be non-zero, got {tuple(W)!r}")
    speed = finite("speed", speed)
    options = as_options(options)
    if speed + options.shell_speed == 0.0 and options.contact is None:
        raise ValueError(f"speed must be non-zero for a hydrodynamic equilibrium (or give a "
                         f"contact model), got {speed!r}")
    positive("tol", tol)
    c = geom.radial_clearance
    target = np.arctan2(-W[1], -W[0])  # direction of the film force at equilibrium
    eta0 = float(np.asarray(oil.viscosity(temperature=options.temperature)))
    n_solves = 0
    last = {"sol": None}
    # with asperity contact the journal may sink past the clearance (the mean planes
    # interpenetrate): parametrise eps = exp(xi) instead of the logit
    mixed = options.contact is not None

    def film(xi, psi, warm=True):
        nonlocal n_solves
        eps = np.exp(xi) if mixed else 1.0 / (1.0 + np.exp(-xi))
        e = eps * c * np.array([np.cos(psi), np.sin(psi)])
        init = last["sol"] if warm else None
        try:
            sol = solve_film(mesh, geom, oil, eccentricity=e, speed=speed, cavitation=cavitation,
                             initial=init, options=options, nested=nested,
                             linear_solver=linear_solver)
        except ConvergenceError:
            if init is None:
                raise
            sol = solve_film(mesh, geom, oil, eccentricity=e, speed=speed, cavitation=cavitation,
                             options=options, nested=nested, linear_solver=linear_solver)
        n_solves += 1
        F = sol.force
        r = np.array([np.log(max(np.linalg.norm(F), 1e-300) / Wn), _wrap(np.arctan2(F[1], F[0]) - target)])
        return r, sol, e

    if initial_eccentricity is None:
        eps0 = min(max(_ocvirk_eccentricity(geom, eta0, speed, Wn), 0.02), 0.95) if speed else 0.95
        psi0 = np.arctan2(W[1], W[0])
    else:
        e0 = finite_array("initial_eccentricity", initial_eccentricity, shape=(2,))
        eps0 = float(np.clip(np.linalg.norm(e0) / c, 1e-3, 10.0 if mixed else 0.995))
        psi0 = float(np.arctan2(e0[1], e0[0]))
    xi, psi = (np.log(eps0) if mixed else np.log(eps0 / (1 - eps0))), psi0
    r, sol, e = film(xi, psi, warm=False)
    last["sol"] = sol
    # the film force turns with the eccentricity vector: align the angle first
    for _ in range(3):
        psi = psi - r[1]
        r, sol, e = film(xi, psi)
        last["sol"] = sol
    history = []

    def balance(sol):
        return float(np.linalg.norm(sol.force + W) / Wn)

    history.append(balance(sol))
    for _it in range(max_iter):
        if history[-1] < tol:
            break
        h = 1e-6
        J = np.empty((2, 2))
        r1, _, _ = film(xi + h, psi)
        J[:, 0] = (r1 - r) / h
        r2, _, _ = film(xi, psi + h)
        J[:, 1] = (r2 - r) / h
        try:
            d = -np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            d = -r
        scale = max(abs(d[0]) / 1.5, abs(d[1]) / 0.5, 1.0)
        d = d / scale
        lam = 1.0
        while True:
            try:
                rt, st, et = film(xi + lam * d[0], psi + lam * d[1])
                ok = np.linalg.norm(rt) < (1 - 1e-4 * lam) * np.linalg.norm(r)
            except (ConvergenceError, ValueError):
                if lam < 1e-3:
                    raise
                ok, rt = False, None
            if ok or (lam < 1e-3 and rt is not None):
                break
            lam *= 0.5
        xi, psi = xi + lam * d[0], psi + lam * d[1]
        r, sol, e = rt, st, et
        last["sol"] = sol
        history.append(balance(sol))
        logger.debug("equilibrium iteration %d: |F+W|/|W| = %.3e, eps = %.5f", _it, history[-1],
                     np.linalg.norm(e) / c)
    if history[-1] >= tol:
        raise ConvergenceError(
            f"static_equilibrium did not balance load={tuple(float(v) for v in W)!r} N at "
            f"speed={speed!r} rad/s: "
            f"|F+W|/|W| history {', '.join(f'{v:.2e}' for v in history)}", history=tuple(history))
    sol.extras["eccentricity"] = tuple(float(v) for v in e)
    sol.extras["clearance"] = c
    warn_contact_range(sol, "static_equilibrium")
    return Equilibrium(eccentricity=e, eccentricity_ratio=float(np.linalg.norm(e) / c),
                       attitude_angle=nondim.attitude_angle(W, e), applied_load=W, solution=sol,
                       residual=history[-1], history=tuple(history), film_solves=n_solves)


class _Content:
    """The 'previous' film content a backward-Euler-form step sees."""

    def __init__(self, film_content_nodal):
        self.film_content_nodal = film_content_nodal


def bdf2_previous(previous, previous2, dt, dt_previous=None):
    """BDF2 as a backward-Euler step: the film content's rate at the new time level as
    (V - V*) / dt*.

    With equal steps (``dt_previous`` None or equal to ``dt``): (3 V - 4 V_n + V_n-1) /
    (2 dt), so V* = (4 V_n - V_n-1) / 3 and dt* = 2 dt / 3. With a step ratio
    w = dt / dt_previous (the variable-step BDF2 of the quadratic through the three
    levels): V* = ((1 + w)^2 V_n - w^2 V_n-1) / (1 + 2 w) and dt* = dt (1 + w) / (1 + 2 w).

    Returns (content holder with V*, dt*).
    """
    vn = np.asarray(previous.film_content_nodal)
    vm = np.asarray(previous2.film_content_nodal)
    if dt_previous is None or dt_previous == dt:
        return _Content((4.0 * vn - vm) / 3.0), 2.0 * dt / 3.0
    positive("dt_previous", dt_previous)
    w = dt / dt_previous
    return _Content(((1.0 + w) ** 2 * vn - w * w * vm) / (1.0 + 2.0 * w)), dt * (1.0 + w) / (1.0 + 2.0 * w)


def solve_instant(mesh: FilmMesh, geom: BearingGeometry, oil, load, speed: float, *,
                  previous=None, dt=None, eccentricity0=None, cavitation: str = "jfo",
                  tol: float = 1e-9, max_iter: int = 60, initial=None, previous2=None,
                  mass=None, e_history=None, load_scale=None, linear_solver: str = "direct",
                  options: FilmOptions | None = None,
                  dt_previous: float | None = None) -> tuple[FilmSolution, np.ndarray]:
    """The journal position and the film at one instant, solved together by Newton.

    Quasi-static force balance F_film(p) + F_asperity + W = 0 (minus m a with a
    journal mass), the film's storage term with ``previous`` and ``dt`` carrying
    the squeeze: backward Euler, or BDF2 when ``previous2`` (the state one step
    earlier) is given.

    Parameters
    ----------
    load : (float, float)
        External load (WX, WY) on the journal, N.
    speed : float
        Journal angular speed, rad/s.
    linear_solver : {"direct", "amg", "auto"}
        As for :func:`solve_film`; the journal position's two unknowns cost two more
        Krylov solves per Newton step with AMG.
    options : FilmOptions, optional
        The film's physics, as for :func:`solve_film`.
    dt_previous : float, optional
        With ``previous2``: the step from ``previous2`` to ``previous``, s (default
        ``dt``: equal steps); the variable-step BDF2 of :func:`bdf2_previous`.

    Returns
    -------
    (FilmSolution, eccentricity ndarray (2,))
    """
    W = finite_array("load", load, shape=(2,))
    if eccentricity0 is None:
        eccentricity0 = (0.0, 0.0) if previous is None else previous.extras.get("eccentricity", (0, 0))
    if previous2 is not None:
        if previous is None or dt is None:
            raise ValueError("previous2 (BDF2) needs previous= and dt=")
        if mass is not None:
            raise ValueError("BDF2 with a journal mass is not supported; use the backward Euler scheme")
        previous, dt = bdf2_previous(previous, previous2, dt, dt_previous)
    film = BearingFilm(mesh, geom, oil, speed=speed, options=options, previous=previous, dt=dt)
    cpl = FilmCoupling(film, eccentricity0, load=W, mass=mass, e_history=e_history,
                       load_scale=load_scale)
    out = solve_film_problem(None, cavitation, initial=initial, tol=tol, max_iter=max_iter,
                             coupling=cpl, linear_solver=linear_solver)
    p, s, hist, q = out.pressure, out.void_fraction, out.history, out.globals
    e = cpl.eccentricity(q)
    st = cpl.solution_state(out)
    return film.solution(st, p, s, hist, cavitation, e), e


@dataclass(frozen=True, eq=False)
class EHDSolution:
    """The elastic bearing at equilibrium.

    Attributes
    ----------
    solution : FilmSolution
        The film (its gap includes the elastic deformation).
    eccentricity : ndarray, shape (2,)
        Mid-plane eccentricity of the journal relative to the shell, m.
    deflection : tuple of ndarray or None
        Shaft axis deflection (wX, wY) at the axial stations, m.
    z_stations : ndarray or None
        The stations, m.
    displacement : ndarray or None
        Housing radial displacement at the film dofs, m.
    structural_unknowns : ndarray
        The structure's unknowns / c (warm start for the next solve).
    continuation : tuple of (str, float)
        The continuation steps the solve took: ("compliance", factor) and
        ("load", fraction of the load).
    """

    solution: FilmSolution
    eccentricity: np.ndarray
    deflection: tuple | None
    z_stations: np.ndarray | None
    displacement: np.ndarray | None
    structural_unknowns: np.ndarray
    continuation: tuple

    @property
    def eccentricity_ratio(self) -> float:
        return float(np.linalg.norm(self.eccentricity) / self.solution.extras["clearance"])

    def summary(self) -> dict:
        out = {"eccentricity_ratio": self.eccentricity_ratio,
               "eccentricity": [float(v) for v in self.eccentricity]}
        out.update(self.solution.summary())
        if self.deflection is not None:
            out["shaft_deflection_center"] = [float(np.interp(0.0, self.z_stations, w))
                                              for w in self.deflection]
            out["shaft_deflection_edge_to_center"] = [
                float(np.interp(0.0, self.z_stations, w) - 0.5 * (w[0] + w[-1]))
                for w in self.deflection]
        if self.displacement is not None:
            out["housing_displacement_max"] = float(self.displacement.max())
            out["housing_displacement_min"] = float(self.displacement.min())
        return out


def _continuation(solve, step, name, log, *, start=0.0, grow=1.0, max_step=0.5):
    """Step a parameter from ``start`` to 1 with ``solve(value)``: steps halved on
    failure (down to 1e-3, then the failure is raised), grown by ``grow`` on success."""
    value = start
    while value < 1.0:
        trial = min(1.0, value + step)
        try:
            solve(trial)
        except ConvergenceError:
            step *= 0.5
            if step < 1e-3:
                raise
            continue
        value = trial
        log.append((name, trial))
        step = min(grow * step, max_step)


def _scaled(elastic, kappa):
    return ElasticModel(
        shaft_compliance=None if elastic.shaft_compliance is None else kappa * elastic.shaft_compliance,
        housing_modes=elastic.housing_modes,
        housing_values=None if elastic.housing_values is None else kappa * elastic.housing_values,
        housing_diagonal=None if elastic.housing_diagonal is None else kappa * elastic.housing_diagonal,
        mode_rtol=elastic.mode_rtol,
        housing_residual=None if elastic.housing_residual is None else kappa * elastic.housing_residual,
        housing_factors=elastic.housing_factors)


def ehd_equilibrium(mesh: FilmMesh, geom: BearingGeometry, oil, load, speed: float, elastic, *,
                    cavitation: str = "jfo", tol: float = 1e-9, max_iter: int = 60, initial=None,
                    previous=None, dt=None, previous2=None, method: str = "newton",
                    fixed_point_tol: float = 1e-7, fixed_point_max_iter: int = 200,
                    options: FilmOptions | None = None,
                    dt_previous: float | None = None) -> EHDSolution:
    """The coupled elasto-hydrodynamic solve at one instant.

    Pressure, fill fraction, journal position, shaft deflection and housing
    deformation by one Newton with the structural compliances in the Jacobian
    (:class:`FilmCoupling`). Without a warm start it begins from the rigid
    equilibrium at a tenth of the load, switches the compliance on there and
    steps the load up to ``load`` (continuation, steps halved on failure); with
    ``initial`` (a previous EHDSolution or FilmSolution) it goes straight to the
    full problem. With ``previous`` and ``dt`` it is a time step of a load cycle
    (backward Euler; BDF2 with ``previous2``, the state one step earlier, and
    ``dt_previous``, that step's size, default ``dt``: :func:`bdf2_previous`).

    Parameters
    ----------
    load : (float, float)
        External load on the journal, N.
    speed : float
        Journal angular speed, rad/s.
    elastic : ElasticModel
        Shaft and housing compliances on this film mesh.
    method : {"newton", "fixed_point"}
        "newton" (default) falls back to the fixed point when Newton and its
        continuation fail; "fixed_point" goes there directly.
    fixed_point_tol : float
        The fixed point's tolerance on ``|y_new - y| / max(|y|, 1e-3)`` (y: the
        structure's unknowns over the clearance).
    options : FilmOptions, optional
        The film's physics, as for :func:`solve_film`.

    Returns
    -------
    EHDSolution
    """

    choice("method", method, ("newton", "fixed_point"))
    if previous2 is not None:  # BDF2 in its backward-Euler form from here on
        if previous is None or dt is None:
            raise ValueError("previous2 (BDF2) needs previous= and dt=")
        previous, dt = bdf2_previous(previous, previous2, dt, dt_previous)
    if method == "fixed_point":
        return _ehd_fixed_point(mesh, geom, oil, load, speed, elastic, cavitation=cavitation,
                                tol=tol, max_iter=max_iter, initial=initial, previous=previous, dt=dt,
                                fp_tol=fixed_point_tol,
                                fp_max_iter=fixed_point_max_iter, options=options)
    try:
        return _ehd_newton(mesh, geom, oil, load, speed, elastic, cavitation=cavitation, tol=tol,
                           max_iter=max_iter, initial=initial, previous=previous, dt=dt,
                           options=options)
    except ConvergenceError as err:
        if getattr(elastic, "housing_residual", None) is not None:
            raise  # the fixed point does not carry a residual compliance: no fallback
        logger.warning("coupled EHD Newton failed (%s); falling back to the Aitken fixed point", err)
        return _ehd_fixed_point(mesh, geom, oil, load, speed, elastic, cavitation=cavitation,
                                tol=tol, max_iter=max_iter, initial=initial, previous=previous, dt=dt,
                                fp_tol=fixed_point_tol,
                                fp_max_iter=fixed_point_max_iter, options=options)


def _ehd_fixed_point(mesh, geom, oil, load, speed, elastic, *, cavitation, tol, max_iter, initial,
                     previous, dt, fp_tol, fp_max_iter, options) -> EHDSolution:
    """The partitioned solve: the film with the journal balance for a frozen structure,
    then the structure's response to the film's loads, Aitken-relaxed (Irons-Tuck)."""

    W = finite_array("load", load, shape=(2,))
    struct = StructureBlock.cached(mesh, elastic, geom.radial_clearance)
    if struct.diagonal is not None and struct.m == 0:
        raise ValueError("the fixed point needs a shaft or a low-rank housing (the Winkler liner "
                         "is local: use the Newton)")
    if struct.residual_operator is not None:
        raise ValueError("the fixed point does not carry a residual compliance "
                         "(housing_residual): use the Newton")
    init_sol = None if initial is None else getattr(initial, "solution", initial)
    y = np.zeros(struct.m) if init_sol is None or init_sol.extras.get("structural") is None \
        else struct.reduce(init_sol.extras["structural"])
    e0 = None if init_sol is None else np.asarray(init_sol.extras["eccentricity"])
    warm = init_sol
    omega, delta_old, history = 0.5, None, []
    for _it in range(fp_max_iter):
        film = BearingFilm(mesh, geom, oil, speed=speed, options=options, previous=previous, dt=dt)
        if e0 is None:
            eq = static_equilibrium(mesh, geom, oil, load=W, speed=speed, cavitation=cavitation,
                                    options=options)
            e0, warm = eq.eccentricity, eq.solution
        cpl = FilmCoupling(film, e0, load=W, fixed_gap=struct.gap(y))
        out = solve_film_problem(None, cavitation, initial=warm, tol=tol, max_iter=max_iter,
                                 coupling=cpl)
        p, s, hist, q = out.pressure, out.void_fraction, out.history, out.globals
        st = cpl.solution_state(out)
        delta = -struct.residual(p, y, st.pc_q)  # y_new - y with y_new = C F(p, p_c) / c
        res = float(np.linalg.norm(delta) / max(np.linalg.norm(y), 1e-3))
        history.append(res)
        e0 = cpl.eccentricity(q)
        warm = film.solution(st, p, s, hist, cavitation, e0)
        if res < fp_tol:
            break
        if delta_old is not None:
            dd = delta - delta_old
            omega = -omega * float(delta_old @ dd) / max(float(dd @ dd), 1e-300)
            omega = float(np.clip(omega, 0.05, 1.5))
        y = y + omega * delta
        delta_old = delta
    else:
        raise ConvergenceError(
            f"EHD fixed point did not converge in {fp_max_iter} iterations: residuals "
            f"{', '.join(f'{r:.2e}' for r in history[-8:])} (last 8)", history=tuple(history))
    sol = warm
    zs = axial_stations(mesh)[0] if struct.n_shaft else None
    sol.extras["shaft_stations"] = zs
    sol.extras["structural"] = struct.expand(y)
    sol.extras["fixed_point_residuals"] = tuple(history)
    warn_contact_range(sol, "ehd_equilibrium")
    return EHDSolution(solution=sol, eccentricity=e0, deflection=struct.deflection(y), z_stations=zs,
                       displacement=struct.displacement(y), structural_unknowns=struct.expand(y),
                       continuation=(("fixed_point", float(len(history))),))


def _ehd_newton(mesh, geom, oil, load, speed, elastic, *, cavitation, tol, max_iter, initial,
                previous, dt, options) -> EHDSolution:
    """The monolithic Newton with continuation (see :func:`ehd_equilibrium`)."""

    W = finite_array("load", load, shape=(2,))

    def attempt(kappa, e0, y0, warm, load_factor=1.0):
        film = BearingFilm(mesh, geom, oil, speed=speed, options=options, previous=previous, dt=dt)
        # kappa = 1: the model itself, whose StructureBlock is cached across the time steps
        model = elastic if kappa == 1.0 else _scaled(elastic, kappa)
        cpl = FilmCoupling(film, e0, load=load_factor * W, elastic=model, y0=y0)
        out = solve_film_problem(None, cavitation, initial=warm, tol=tol, max_iter=max_iter,
                                 coupling=cpl)
        p, s, hist, q = out.pressure, out.void_fraction, out.history, out.globals
        st = cpl.solution_state(out)
        return cpl, film.solution(st, p, s, hist, cavitation, cpl.eccentricity(q)), q

    factors = []
    if initial is not None:
        # an EHDSolution, or a FilmSolution carrying the position and structure in extras
        init_sol = getattr(initial, "solution", initial)
        e0 = np.asarray(init_sol.extras["eccentricity"])
        y0 = init_sol.extras.get("structural")
        cpl, sol, q = attempt(1.0, e0, y0, init_sol)
        factors.append(("compliance", 1.0))
    else:
        if previous is not None:
            raise ValueError("a time step (previous=) needs initial= (the EHD solution at the old time)")
        # continuation in the load: the rigid equilibrium at a tenth of the load, the
        # elastic one there (compliance ramped up if needed), then the load stepped up
        # to W (adaptive steps, halved on failure), each solve warm-started
        frac = 0.1
        eq = static_equilibrium(mesh, geom, oil, load=frac * W, speed=speed, cavitation=cavitation,
                                options=options)
        state = {"e0": eq.eccentricity, "y0": None, "warm": eq.solution}

        def solve_at(load_factor, kappa):
            out = attempt(kappa, state["e0"], state["y0"], state["warm"], load_factor=load_factor)
            c, so, qq = out
            state.update(e0=c.eccentricity(qq), y0=c.structural(qq), warm=so, out=out)

        _continuation(lambda k: solve_at(frac, k), 0.5, "compliance", factors, grow=1.0)
        # the load from 0.1 in steps of 0.15, 0.225, 0.3375 (growing by 1.5, at most 0.5):
        # measured on the rig's load-cycle start (4 kN, the rod), a first step of 0.3 took 42
        # Newton iterations on the main job's film and failed after 60 (30 s) on the
        # edge-resolved one, where 0.15 then 0.225 take 8 to 12; the start 6.8 -> 3.6 s and
        # 40 -> 10 s CPU, at 80 kN 3.0 -> 2.8 s (one step more, each shorter)
        _continuation(lambda f: solve_at(f, 1.0), 0.15, "load", factors, start=frac, grow=1.5)
        cpl, sol, q = state["out"]
    st = cpl.struct
    zs = axial_stations(mesh)[0] if st is not None and st.n_shaft else None
    y = cpl.structural(q)
    y_full = cpl.structural_full(q)
    sol.extras["shaft_stations"] = zs
    sol.extras["structural"] = np.array(y_full)
    if st is not None and st.residual_operator is not None:
        sol.extras["residual_asperity_bound"] = st.residual_asperity_bound(sol.extras.get("asperity_q"))
    warn_contact_range(sol, "ehd_equilibrium")
    return EHDSolution(solution=sol, eccentricity=cpl.eccentricity(q),
                       deflection=None if st is None else st.deflection(y), z_stations=zs,
                       displacement=None if st is None else st.displacement(y, sol.pressure),
                       structural_unknowns=y_full, continuation=tuple(factors))
