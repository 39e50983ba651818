"""Film meshes: the periodic unwrapped bearing film and plain rectangles.

The film is an ordinary :class:`skfem.MeshTri1` on ``[0, L] x [z0, z1]``; the
periodicity in x (``L = 2 pi R``) is imposed by a prolongation matrix ``T``
from the periodic degrees of freedom to the mesh nodes, ``A_per = T^T A T``
(scikit-fem's own periodic meshes break too many of its tools: dof sets, facet bases, probes, refinement).
All solver vectors live on the degrees of freedom ("dofs"); ``T @ u`` gives
nodal values for scikit-fem's bases and for output.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from skfem import Basis, CellBasis, ElementTriP1, MeshTri1
from skfem.assembly.basis.abstract_basis import AbstractBasis

from .._validation import count as _count
from .._validation import positive
from ..geometry import BearingGeometry, SupplyGroove, SupplyHole
from ..linalg.memory import MemoryEstimate, check_memory, estimate_memory, setup_phase
from ..linalg.ordering import nested_dissection
from ..linalg.settings import MemorySettings

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class SupplyRegion:
    """Dofs held at a prescribed supply pressure (a hole or a groove)."""

    name: str
    dofs: np.ndarray
    pressure: float


class MeshSpec(NamedTuple):
    """The arguments a :func:`film_mesh` was made with."""

    geom: object
    n_circumferential: int
    n_axial: int
    axial_grading: float
    intorder: int
    circumferential_zone: tuple | None = None
    circumferential_refinement: float = 1.0

    def coarser(self) -> FilmMesh:
        """The film mesh of half the intervals each way (at least one axially), same zones."""
        return film_mesh(self.geom, self.n_circumferential // 2, max(1, self.n_axial // 2),
                         axial_grading=self.axial_grading, intorder=self.intorder,
                         circumferential_zone=self.circumferential_zone,
                         circumferential_refinement=self.circumferential_refinement)


@dataclass(eq=False)
class _MeshCache:
    """What a :class:`FilmMesh` builds on first use and keeps: all derived from the mesh,
    none an input, so it is left out of the mesh's repr and comparison. Each field is
    None (or an empty dict) until built.

    Attributes
    ----------
    spec : MeshSpec, optional
        The arguments of a :func:`film_mesh`: how it was made, so the nested start can
        build a coarser one.
    grid_lines : tuple of ndarray, optional
        ``(x, z)`` grid lines of a tensor-product film mesh (no holes), m: the cuts of
        its nested dissection.
    p1 : P1Operators, optional
        The vectorised P1 assembly (:attr:`FilmMesh.ops`).
    dof_nodes : ndarray of int, optional
        One mesh node per dof (:attr:`FilmMesh.dof_nodes`).
    xq : tuple of ndarray, optional
        ``(x, z)`` of the quadrature points, each (n_elements, n_quad), m.
    elimination_order : ndarray of int, optional
        The nested-dissection order of the dofs (:attr:`FilmMesh.elimination_order`).
    upwind_convection : dict of float -> csr_matrix
        The upwinded Couette convection matrix per sliding speed (m/s), at most 16.
    force_weights : ndarray, optional
        Rows (cos, sin, z cos, z sin) dx at the flattened quadrature points (results).
    trig_q : tuple of ndarray, optional
        ``(phi, cos phi, sin phi)`` at the quadrature points (bearing films), read-only.
    trig : tuple of ndarray, optional
        ``(cos, sin)`` of phi at the dofs and at the quadrature points (the gap), read-only.
    force_functionals : dict of bool -> ndarray
        The film force (and moment) rows per ``moments`` flag, read-only.
    nested_coarse : FilmMesh or None
        The next coarser mesh of a nested start (None: there is none), once
        ``nested_coarse_known``.
    supply_at_angle : dict
        Journal angle (rad, rounded to 1e-12, modulo 2 pi) -> the FilmMesh with the
        rotating holes' supply dofs at that angle (:meth:`FilmMesh.at_journal_angle`),
        at most 512; the variants with equal dofs are one object.
    solver_workspace : dict
        What the film's Newton solves keep between calls on this mesh: pattern maps,
        permuted patterns, ring orders and band layouts
        (:attr:`ehdfem.film.reynolds.FilmProblem.workspace`).
    prolongation : tuple, optional
        ``(coarse mesh, shape, located)`` of the last nested-start interpolation onto this
        mesh: the coarse triangle's nodes and barycentric weights of every dof
        (:func:`ehdfem.film.prolong.prolongate`), or None where it has none.
    memory_checked : set of bool
        The linear-solver paths (True: AMG) whose memory :meth:`FilmMesh.check_memory` has
        decided on for this mesh.
    """

    spec: MeshSpec | None = None
    grid_lines: tuple | None = None
    p1: P1Operators | None = None
    dof_nodes: np.ndarray | None = None
    xq: tuple | None = None
    elimination_order: np.ndarray | None = None
    upwind_convection: dict = field(default_factory=dict)
    force_weights: np.ndarray | None = None
    trig_q: tuple | None = None
    trig: tuple | None = None
    force_functionals: dict = field(default_factory=dict)
    nested_coarse: FilmMesh | None = None
    nested_coarse_known: bool = False
    supply_at_angle: dict = field(default_factory=dict)
    solver_workspace: dict = field(default_factory=dict)
    prolongation: tuple | None = None
    memory_checked: set = field(default_factory=set)


@dataclass(frozen=True, eq=False)
class FilmMesh:
    """A film mesh with its basis, periodicity and named boundary dof sets.

    Attributes
    ----------
    mesh : skfem.MeshTri1
        The triangulation (x along the sliding direction, y = z across it), m.
    basis : skfem.CellBasis
        P1 basis; quadrature-point fields have shape (n_elements, n_quad).
    T : scipy.sparse.csr_matrix, shape (n_nodes, n_dofs)
        Prolongation from dofs to mesh nodes (identity when not periodic).
    boundaries : dict of str -> ndarray
        Dofs on the named boundaries ("x0", "x1", "z0", "z1"; periodic meshes
        have only "z0", "z1").
    supply : tuple of SupplyRegion
        Dofs at supply pressure.
    periodic : bool
        True for the unwrapped bearing film (x periodic with period ``length``).
    radius : float or None
        Journal radius for bearing films (phi = x / R), m.
    rotating_supply : tuple of (int, SupplyHole)
        The supply holes that rotate with the journal, with their index in
        ``geom.supply``; ``supply`` holds their dofs at journal angle 0 (see
        :meth:`at_journal_angle`).
    """

    mesh: MeshTri1
    basis: Basis
    T: sp.csr_matrix
    boundaries: dict
    length: float
    width: float
    z_min: float
    periodic: bool
    radius: float | None = None
    supply: tuple = field(default_factory=tuple)
    rotating_supply: tuple = field(default_factory=tuple)
    _cache: _MeshCache = field(default_factory=_MeshCache, repr=False, compare=False)

    #: variants kept per mesh by :meth:`at_journal_angle` (a load cycle needs one per step)
    MAX_SUPPLY_VARIANTS = 512

    def at_journal_angle(self, journal_angle: float) -> FilmMesh:
        """This film with the supply holes that rotate with the journal at
        ``angle + journal_angle`` (rad, the angle the journal has turned against the
        shell); the mesh itself when it has none.

        The variant shares the triangulation, basis, periodicity and every cached
        operator (it differs only in ``supply``); the dofs of a rotating hole are the
        mesh nodes inside its circle at that angle (the mesh does not move with it,
        so the held area changes by whole nodes as it turns). Variants are cached by
        angle, and those with the same supply dofs are the same object.

        Raises
        ------
        ValueError
            For a non-finite angle, or when no node lies inside a rotating hole.
        """
        if not self.rotating_supply:
            return self
        a = float(journal_angle)
        if not np.isfinite(a):
            raise ValueError(f"journal_angle must be finite, got {journal_angle!r}")
        key = round(a % (2 * np.pi), 12)
        store = self._cache.supply_at_angle
        out = store.get(key)
        if out is not None:
            return out
        moved = {f"hole{k}": _supply_region(k, s, self.mesh, self.T, self.radius, self.width, a)
                 for k, s in self.rotating_supply}
        supply = tuple(moved.get(r.name, r) for r in self.supply)
        for v in (self, *store.values()):  # the same dofs as a mesh already made: that one
            if all(np.array_equal(r.dofs, q.dofs) for r, q in zip(supply, v.supply, strict=True)):
                out = v
                break
        else:
            out = FilmMesh(mesh=self.mesh, basis=self.basis, T=self.T, boundaries=self.boundaries,
                           length=self.length, width=self.width, z_min=self.z_min,
                           periodic=self.periodic, radius=self.radius, supply=supply,
                           rotating_supply=self.rotating_supply, _cache=self._cache)
        if len(store) >= self.MAX_SUPPLY_VARIANTS:
            store.clear()
        store[key] = out
        return out

    @property
    def ops(self) -> P1Operators:
        """Vectorised P1 assembly on this mesh (built on first use, then kept)."""
        if self._cache.p1 is None:
            with setup_phase(logger, "film operators (P1 assembly)", self.n_dofs):
                self._cache.p1 = P1Operators(self)
        return self._cache.p1

    def memory_estimate(self, linear_solver: str = "direct", *, n_modes: int = 0,
                        dense_compliance: bool = False, n_shaft_dofs: int = 0) -> MemoryEstimate:
        """The memory a solve on this film will hold at its peak
        (:func:`ehdfem.linalg.memory.estimate_memory` of its dofs, triangles and quadrature)."""
        return estimate_memory(self.n_dofs, n_elements=int(self.mesh.t.shape[1]),
                               n_quadrature=int(np.asarray(self.basis.W).shape[-1]),
                               linear_solver=linear_solver, n_modes=n_modes,
                               dense_compliance=dense_compliance, n_shaft_dofs=n_shaft_dofs)

    def check_memory(self, linear_solver: str = "direct", settings: MemorySettings | None = None,
                     what: str = "film solve") -> None:
        """Refuse a first solve on this film that would not fit in memory
        (:func:`ehdfem.linalg.memory.check_memory`).

        The first call per linear-solver path (direct, or AMG) decides for the mesh: once
        it has passed, or was switched off (``settings.check`` False), later calls do
        nothing (the set-up is paid, and later solves are the same size); a mesh whose
        operators were built before any check is not checked either.

        Raises
        ------
        ehdfem.linalg.memory.InsufficientMemoryError
            When the estimate exceeds ``settings.fraction`` of the available memory.
        """
        if self._cache.p1 is not None:  # the per-call path of every later solve: nothing to do
            return
        est = self.memory_estimate(linear_solver)
        path = est.amg > 0.0
        done = self._cache.memory_checked
        if path in done:
            return
        if settings is None or settings.check:
            check_memory(est, settings, what=what)
        done.add(path)

    @property
    def n_dofs(self) -> int:
        return self.T.shape[1]

    @property
    def dof_nodes(self) -> np.ndarray:
        """For every dof, one mesh node carrying it (the first)."""
        if self._cache.dof_nodes is None:
            T = self.T.tocsc()
            self._cache.dof_nodes = T.indices[T.indptr[:-1]]
        return self._cache.dof_nodes

    @property
    def x(self) -> np.ndarray:
        """x coordinate of every dof, m."""
        return self.mesh.p[0, self.dof_nodes]

    @property
    def z(self) -> np.ndarray:
        """z coordinate of every dof, m."""
        return self.mesh.p[1, self.dof_nodes]

    @property
    def phi(self) -> np.ndarray:
        """Circumferential angle of every dof, rad (bearing films only)."""
        if self.radius is None:
            raise AttributeError("phi is defined on bearing films only (radius is None)")
        return self.x / self.radius

    def to_nodes(self, u: np.ndarray) -> np.ndarray:
        """Dof vector -> nodal vector on the mesh."""
        return self.T @ u

    def quadrature_points(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, z) of the quadrature points, each shape (n_elements, n_quad), m."""
        xq, zq = self._quadrature_xz()
        return xq.copy(), zq.copy()

    def _quadrature_xz(self) -> tuple[np.ndarray, np.ndarray]:
        """The kept (x, z) of the quadrature points, read-only (no copies: for the
        library's own passes that only read them)."""
        if self._cache.xq is None:
            xq = np.array(self.basis.global_coordinates())
            for a in xq:
                a.flags.writeable = False
            self._cache.xq = (xq[0], xq[1])
        return self._cache.xq

    def lumped_mass(self) -> np.ndarray:
        """Integral of each dof's shape function, m^2."""
        return self.ops.lumped_mass.copy()

    @property
    def elimination_order(self) -> np.ndarray:
        """Nested-dissection order of the dofs for the sparse direct solves (built on
        first use, then kept; :func:`ehdfem.linalg.ordering.nested_dissection` on the P1
        pattern and the dof coordinates)."""
        if self._cache.elimination_order is None:
            lines = self._cache.grid_lines
            with setup_phase(logger, "nested-dissection order", self.n_dofs):
                self._cache.elimination_order = nested_dissection(
                    self.ops._pattern, np.column_stack([self.x, self.z]), symmetric=True,
                    cut_coordinates=None if lines is None else _tensor_cut_coordinates(*lines))
        return self._cache.elimination_order


def _tensor_cut_coordinates(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The cut coordinates of :func:`ehdfem.linalg.ordering.nested_dissection` on a periodic
    tensor-product film (dof k on the grid lines x[k // nz], z[k % nz], ``x`` without
    the seam's copy) from its grid lines, without the mesh graph: along each axis
    (rank + 1/2) / lines x span / median edge length, the numbers that
    :func:`ehdfem.linalg.ordering._grid_coordinates` reads off the graph (every interval of
    an axis carries the same number of edges, the seam's of length span included, so
    the median over the edges is the median over the intervals; tested equal)."""
    nx, nz = x.size, z.size
    out = np.empty((nx * nz, 2))
    for k, (c, idx) in enumerate(((x, np.arange(nx * nz) // nz), (z, np.arange(nx * nz) % nz))):
        span = float(c[-1] - c[0])
        de = np.diff(c)
        if k == 0:  # the periodic seam joins the last line to the first: an edge of length span
            de = np.append(de, span)
        cells = span / np.median(de)
        out[:, k] = (idx.astype(float) + 0.5) / c.size * cells
    return out


class P1Operators:
    """Vectorised assembly of P1 forms on the dofs of a film mesh.

    P1 gradients are constant per element, so every form of the film problem is a
    product over elements followed by one scatter into a precomputed sparse pattern. The
    quadrature sums are matrix products with the shape functions' values (BLAS; on the
    main job's 12 288 elements of six points 5 to 20 times faster than the equivalent
    einsums).
    scikit-fem's generic assembly gives the same matrices (checked in the tests)
    but spent most of a transient step in Python overhead.

    Attributes
    ----------
    dofs : ndarray, shape (3, n_elements)
        Element dof indices.
    grad : ndarray, shape (2, 3, n_elements)
        Shape-function gradients, 1/m.
    phi_q : ndarray, shape (3, n_quad)
        Shape-function values at the quadrature points.
    dx : ndarray, shape (n_elements, n_quad)
        Quadrature weights times ``|det J|``, m^2.
    """

    def __init__(self, fm: FilmMesh):
        t = fm.mesh.t
        node2dof = fm.T.tocsr().indices  # one dof per node
        self.n = fm.n_dofs
        self.dofs = node2dof[t]
        p = fm.mesh.p
        x0, x1, x2 = (p[:, t[k]] for k in range(3))
        det = (x1[0] - x0[0]) * (x2[1] - x0[1]) - (x2[0] - x0[0]) * (x1[1] - x0[1])
        self.area = 0.5 * np.abs(det)
        # gradients of the barycentric coordinates
        g = np.empty((2, 3, t.shape[1]))
        g[0, 0] = (x1[1] - x2[1]) / det
        g[1, 0] = (x2[0] - x1[0]) / det
        g[0, 1] = (x2[1] - x0[1]) / det
        g[1, 1] = (x0[0] - x2[0]) / det
        g[0, 2] = (x0[1] - x1[1]) / det
        g[1, 2] = (x1[0] - x0[0]) / det
        self.grad = g
        X = fm.basis.X
        self.phi_q = np.vstack([1.0 - X[0] - X[1], X[0], X[1]])
        #: phi_i phi_j at the quadrature points, (9, n_quad): the element mass matrices'
        #: quadrature sums as one matrix product
        self._phi_phi = (self.phi_q[:, None, :] * self.phi_q[None, :, :]).reshape(9, -1)
        self.dx = np.asarray(fm.basis.dx)
        self._pattern, self._slot, self._transpose = _p1_pattern(self.dofs, self.n)
        #: the data positions of the diagonal, row by row (the entries that are their own transpose)
        self._diagonal = np.flatnonzero(self._transpose == np.arange(self._transpose.size))
        self.lumped_mass = np.bincount(self.dofs.ravel(), weights=np.repeat(self.area[None] / 3.0, 3,
                                                                          axis=0).ravel(),
                                       minlength=self.n)

    def matrix(self, vals: np.ndarray) -> sp.csr_matrix:
        """Sum element matrices vals (3, 3, n_elements) into a CSR matrix on the dofs."""
        data = np.bincount(self._slot, weights=vals.ravel(), minlength=self._pattern.nnz)
        A = self._pattern.copy()
        A.data = data
        return A

    def stiffness(self, k_q: np.ndarray) -> sp.csr_matrix:
        """int k grad phi_i . grad phi_j for k at the quadrature points."""
        wk = np.sum(k_q * self.dx, axis=1)
        g0, g1 = self.grad
        return self.matrix((g0[:, None, :] * g0[None] + g1[:, None, :] * g1[None]) * wk)

    def convection_x(self, speed: float) -> sp.csr_matrix:
        """C_ij = -int (speed/2) phi_j dphi_i/dx."""
        vals = -0.5 * speed * self.grad[0][:, None, :] * (self.area / 3.0)[None, None, :]
        return self.matrix(np.broadcast_to(vals, (3, 3, self.area.size)))

    def load(self, f_q: np.ndarray) -> np.ndarray:
        """int f phi_i for f at the quadrature points."""
        vals = self.phi_q @ (f_q * self.dx).T
        return np.bincount(self.dofs.ravel(), weights=vals.ravel(), minlength=self.n)

    def load_grad(self, f_q: np.ndarray, k: int = 0) -> np.ndarray:
        """int f dphi_i/dx_k for f at the quadrature points."""
        wf = np.sum(f_q * self.dx, axis=1)
        return np.bincount(self.dofs.ravel(), weights=(self.grad[k] * wf).ravel(), minlength=self.n)

    def load_flux(self, f_q: np.ndarray, vx: np.ndarray, vz: np.ndarray) -> np.ndarray:
        """int f (v . grad phi_i) with v = (vx, vz) constant per element."""
        wf = np.sum(f_q * self.dx, axis=1)
        vals = (self.grad[0] * vx + self.grad[1] * vz) * wf
        return np.bincount(self.dofs.ravel(), weights=vals.ravel(), minlength=self.n)

    def element_mass(self, wdx_q: np.ndarray) -> np.ndarray:
        """Element matrices int w phi_i phi_j, shape (3, 3, n), for ``wdx_q`` = w times
        the quadrature weights ``dx`` of n elements, (n, n_quad)."""
        return (self._phi_phi @ wdx_q.T).reshape(3, 3, -1)

    def mass(self, w_q: np.ndarray) -> sp.csr_matrix:
        """Weighted mass matrix int w phi_i phi_j for w at the quadrature points."""
        return self.matrix(self.element_mass(w_q * self.dx))

    def flux_matrix(self, c_q: np.ndarray, v: np.ndarray) -> sp.csr_matrix:
        """M_ij = int c phi_j (v . grad phi_i) for c at the quadrature points and v
        (shape (2, n_elements)) constant per element."""
        wphi = self.phi_q @ (c_q * self.dx).T  # int c phi_j per element, (3, n_elements)
        vg = self.grad[0] * v[0] + self.grad[1] * v[1]  # (3, n_elements): v . grad phi_i
        return self.matrix(vg[:, None, :] * wphi[None])

    def interpolate(self, u: np.ndarray) -> np.ndarray:
        """Dof values -> values at the quadrature points (n_elements, n_quad)."""
        return u[self.dofs].T @ self.phi_q

    def gradient(self, u: np.ndarray) -> np.ndarray:
        """Dof values -> element gradients, shape (2, n_elements)."""
        return np.einsum("kie,ie->ke", self.grad, u[self.dofs])


def _p1_pattern(dofs: np.ndarray, n: int) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """The summed P1 pattern (CSR, sorted indices, data 1) of triangles ``dofs`` (3, ne),
    the slot in its data of every element-matrix entry (i, j, e), ravelled, and the
    transpose map: entry k of the data is (i, j), entry ``transpose[k]`` is (j, i)
    (the pattern is symmetric; the diagonal maps to itself).

    The pattern is the diagonal and both directions of every edge, so only the 3 ne
    edges are sorted (np.unique) and the n + 2 x edges entries placed by a COO -> CSR
    pass, instead of sorting and searching all 9 ne entries: 3.5 against 8 ms at
    180 x 60, 57 against 115 ms at 720 x 160 (the same pattern and slots, tested).
    Triangles with a repeated dof (none on the film meshes) take the general path.
    """
    ne = dofs.shape[1]
    pairs = ((0, 1), (1, 2), (2, 0))
    a = np.concatenate([dofs[i] for i, _ in pairs]).astype(np.int64)
    c = np.concatenate([dofs[j] for _, j in pairs]).astype(np.int64)
    if np.any(a == c):
        rows = np.broadcast_to(dofs[:, None, :], (3, 3, ne)).ravel()
        cols = np.broadcast_to(dofs[None, :, :], (3, 3, ne)).ravel()
        pattern = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))
        pattern.sum_duplicates()
        pattern.data[:] = 1.0
        pc = pattern.tocoo()
        pkey = pc.row.astype(np.int64) * n + pc.col
        transpose = np.searchsorted(pkey, pc.col.astype(np.int64) * n + pc.row)
        return pattern, np.searchsorted(pkey, rows.astype(np.int64) * n + cols), transpose
    lo, hi = np.minimum(a, c), np.maximum(a, c)
    ekey, einv = np.unique(lo * n + hi, return_inverse=True)
    einv = einv.reshape(3, ne)
    elo, ehi = ekey // n, ekey % n
    diag = np.arange(n)
    # entry k of (r, q): the diagonal, the edges (lo, hi), the edges (hi, lo); distinct,
    # so the CSR conversion sums nothing and its data say where every entry went
    r = np.concatenate([diag, elo, ehi])
    q = np.concatenate([diag, ehi, elo])
    pattern = sp.csr_matrix((np.arange(r.size, dtype=float), (r, q)), shape=(n, n))
    pattern.sort_indices()
    pos = np.empty(r.size, dtype=np.int64)
    pos[pattern.data.astype(np.int64)] = np.arange(r.size)
    pattern.data[:] = 1.0
    m = ekey.size
    up, down = pos[n:n + m], pos[n + m:]
    transpose = np.empty(r.size, dtype=np.int64)
    transpose[pos[:n]] = pos[:n]
    transpose[up] = down
    transpose[down] = up
    slot = np.empty((3, 3, ne), dtype=np.int64)
    for i in range(3):
        slot[i, i] = pos[dofs[i]]
    for k, (i, j) in enumerate(pairs):
        fwd = dofs[i] < dofs[j]  # (i, j) is (lo, hi)
        slot[i, j] = np.where(fwd, up[einv[k]], down[einv[k]])
        slot[j, i] = np.where(fwd, down[einv[k]], up[einv[k]])
    return pattern, slot.ravel(), transpose


def _graded(n: int, a: float, b: float, grading: float) -> np.ndarray:
    """n intervals on [a, b], clustered towards both ends for grading in (0, 1)."""
    xi = np.linspace(-1.0, 1.0, n + 1)
    s = (1.0 - grading) * xi + grading * np.sin(0.5 * np.pi * xi)
    return a + (b - a) * 0.5 * (s + 1.0)


def _zone_refined(n: int, length: float, zone, ratio: float) -> np.ndarray:
    """n + 1 periodic grid coordinates on [0, length] whose spacing is ``ratio`` times finer in
    the angular ``zone`` (start, end), rad, counter-clockwise, than outside it.

    The spacing is inversely proportional to a density 1 + (ratio - 1) b(phi), b = 1 in the
    zone and falling to 0 over :data:`ZONE_RAMP` outside it along a half cosine, so
    neighbouring cells differ by a few per cent only; the nodes are the density's
    equidistributed points (its cumulative integral inverted on a fine sampling).
    """
    lo, hi = zone
    width = (hi - lo) % (2 * np.pi) or 2 * np.pi
    ramp = min(ZONE_RAMP, 0.5 * (2 * np.pi - width))
    phi = np.linspace(0.0, 2 * np.pi, 64 * n + 1)
    ahead = (phi - lo) % (2 * np.pi)  # angle past the zone's start
    outside = np.where(ahead <= width, 0.0, np.minimum(ahead - width, 2 * np.pi - ahead))
    bump = np.where(outside < ramp, 0.5 * (1.0 + np.cos(np.pi * outside / max(ramp, 1e-300))),
                    0.0)
    bump[outside == 0.0] = 1.0
    density = 1.0 + (ratio - 1.0) * bump
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(phi))])
    x = np.interp(np.linspace(0.0, cum[-1], n + 1), cum, phi) * (length / (2 * np.pi))
    x[0], x[-1] = 0.0, length
    return x


#: the angle over which a refined circumferential zone's spacing returns to the coarse one, rad
ZONE_RAMP = np.pi / 3


def _insert_lines(coords: np.ndarray, targets, periodic_length=None) -> np.ndarray:
    """Move the nearest interior grid line onto each target coordinate."""
    c = coords.copy()
    fixed = {0, len(c) - 1}
    for t in targets:
        if periodic_length is not None:
            t = t % periodic_length
        k = int(np.argmin(np.abs(c - t)))
        if k in fixed:
            continue
        lo, hi = c[k - 1], c[k + 1]
        if lo + 0.2 * (c[k] - lo) < t < hi - 0.2 * (hi - c[k]):
            c[k] = t
            fixed.add(k)
    return c


def _tensor_triangles(x, z) -> MeshTri1:
    """Tensor-product triangulation, mirror-symmetric about the middle of the z range.

    The split diagonal alternates from column to column in x and is mirrored
    between the two halves in z. scikit-fem's init_tensor splits all cells alike:
    that biases the upwinded cavity transport towards one edge (2.6 % asymmetry of
    the side leakage at 120 x 40) and, through the one-sided supports of the
    no-flux boundary rows, makes the nodal pressure error first order on a
    long-bearing strip (second order with the alternating split).
    """
    nx, nz = len(x), len(z)
    X, Z = np.meshgrid(x, z, indexing="ij")
    p = np.vstack([X.ravel(), Z.ravel()])
    idx = np.arange(nx * nz).reshape(nx, nz)
    a = idx[:-1, :-1].ravel()
    b = idx[1:, :-1].ravel()
    c = idx[1:, 1:].ravel()
    d = idx[:-1, 1:].ravel()
    zc = 0.5 * (z[:-1] + z[1:])
    upper = (zc > 0.5 * (z[0] + z[-1]))[None, :] ^ (np.arange(nx - 1) % 2 == 1)[:, None]
    upper = upper.ravel()
    # lower half: diagonal a-c; upper half: diagonal b-d (mirror images). Each triangle's
    # vertices in ascending order (a < d = a + 1 < b = a + nz < c), the order scikit-fem's
    # sort would give them: the mesh skips that sort (0.16 of the 0.35 ms this took at 120 x 20)
    t1 = np.where(upper, np.vstack([a, d, b]), np.vstack([a, b, c]))
    t2 = np.where(upper, np.vstack([d, b, c]), np.vstack([a, d, c]))
    return MeshTri1(p, np.hstack([t1, t2]).astype(np.int32), sort_t=False)


class _LazyCellBasis(CellBasis):
    """scikit-fem's :class:`~skfem.CellBasis` whose shape functions at the quadrature
    points (its ``basis`` list) are evaluated on first use.

    Those values are the costly part of a basis (7.5 of 8.5 ms on a 180 x 60 film) and
    the film solvers never read them: the P1 assembly (:class:`P1Operators`) needs only
    ``X``, ``W`` and ``dx``. Everything else (``interpolate``, ``asm``, ``project``,
    ...) reads ``basis`` and so gets exactly the eager basis's arrays (tested).
    The constructor is :class:`~skfem.CellBasis`'s.
    """

    def __init__(self, mesh, elem, mapping=None, intorder=None, elements=None, quadrature=None,
                 dofs=None, disable_doflocs=False):
        # the global dof locations are evaluated on first use as well (``doflocs``)
        AbstractBasis.__init__(self, mesh, elem, mapping, intorder, quadrature, mesh.refdom, dofs, True)
        self._doflocs_disabled = disable_doflocs
        if elements is None:
            self.tind = None
            self.nelems = mesh.nelements
        else:
            self.tind = mesh.normalize_elements(elements)
            self.nelems = len(self.tind)
        self.dx = (np.abs(self.mapping.detDF(self.X, tind=self.tind))
                   * np.broadcast_to(self.W, (self.nelems, self.W.shape[-1])))

    @property
    def basis(self):
        b = self.__dict__.get("_basis_values")
        if b is None:
            b = [self.elem.gbasis(self.mapping, self.X, j, tind=self.tind) for j in range(self.Nbfun)]
            self.__dict__["_basis_values"] = b
        return b

    @basis.setter
    def basis(self, value):
        self.__dict__["_basis_values"] = value

    @property
    def doflocs(self):
        """The global dof locations, as scikit-fem's basis computes them (on first use)."""
        d = self.__dict__.get("_doflocs")
        if d is None:
            if self._doflocs_disabled:
                raise AttributeError("doflocs: disabled (disable_doflocs=True)")
            mapped = self.mapping.F(self.elem.doflocs.T)
            d = np.zeros((mapped.shape[0], self.N))
            for i in range(mapped.shape[0]):
                for j in range(self.dofs.element_dofs.shape[0]):
                    d[i, self.dofs.element_dofs[j]] = mapped[i, :, j]
            self.__dict__["_doflocs"] = d
        return d

    @doflocs.setter
    def doflocs(self, value):
        self.__dict__["_doflocs"] = value


def p1_basis(mesh: MeshTri1, intorder: int) -> CellBasis:
    """The P1 basis of a film mesh, its shape-function values evaluated lazily
    (:class:`_LazyCellBasis`); an eager :class:`~skfem.CellBasis` where this
    scikit-fem's internals differ from the ones it was written for (12.x)."""
    try:
        return _LazyCellBasis(mesh, ElementTriP1(), intorder=intorder)
    except TypeError:  # AbstractBasis.__init__'s signature changed
        return Basis(mesh, ElementTriP1(), intorder=intorder)


def _build(x, z, intorder, periodic, with_basis=True):
    """(mesh, basis, T); ``with_basis=False`` leaves the basis (None) to the caller, who
    moves nodes first (building a basis is the costly part of a mesh)."""
    mesh = _tensor_triangles(np.asarray(x, dtype=float), np.asarray(z, dtype=float))
    basis = p1_basis(mesh, intorder) if with_basis else None
    n = mesh.p.shape[1]
    if periodic:
        # the tensor grid numbers node (i, j) i nz + j (_tensor_triangles): the last column of
        # nodes (x = x[-1]) is the first one (x = x[0]) at the same z, the others keep their
        # numbers as dofs, so dof k sits on node k
        nz = len(z)
        cols = np.arange(n)
        cols[n - nz:] -= n - nz
        T = sp.csr_matrix((np.ones(n), cols, np.arange(n + 1)), shape=(n, n - nz))
    else:
        T = sp.identity(n, format="csr")
    return mesh, basis, T


def _dofs_where(mesh, T, mask_nodes):
    Tc = T.tocsc()
    nodes = Tc.indices[Tc.indptr[:-1]]
    return np.flatnonzero(mask_nodes[nodes])


def rectangle_mesh(length: float, width: float, n_x: int, n_z: int, *, x0: float = 0.0,
                   z0: float = 0.0, intorder: int = 4) -> FilmMesh:
    """A plain rectangular film mesh for sliders, pads and 1-D strips.

    Parameters
    ----------
    length, width : float
        Extent in x (sliding direction) and z, m.
    n_x, n_z : int
        Number of intervals in x and z.
    x0, z0 : float
        Lower-left corner, m.

    Returns
    -------
    FilmMesh
        With boundaries "x0", "x1", "z0", "z1".
    """
    positive("length", length)
    positive("width", width)
    n_x, n_z = _count("n_x", n_x), _count("n_z", n_z)
    x = np.linspace(x0, x0 + length, n_x + 1)
    z = np.linspace(z0, z0 + width, n_z + 1)
    mesh, basis, T = _build(x, z, intorder, periodic=False)
    p = mesh.p
    tol = 1e-12 * max(length, width)
    b = {
        "x0": np.flatnonzero(np.abs(p[0] - x[0]) < tol),
        "x1": np.flatnonzero(np.abs(p[0] - x[-1]) < tol),
        "z0": np.flatnonzero(np.abs(p[1] - z[0]) < tol),
        "z1": np.flatnonzero(np.abs(p[1] - z[-1]) < tol),
    }
    return FilmMesh(mesh=mesh, basis=basis, T=T, boundaries=b, length=float(length),
                    width=float(width), z_min=float(z0), periodic=False)


def film_mesh(geom: BearingGeometry, n_circumferential: int, n_axial: int, *,
              axial_grading: float = 0.0, intorder: int = 4,
              circumferential_zone: tuple[float, float] | None = None,
              circumferential_refinement: float = 1.0) -> FilmMesh:
    """The periodic unwrapped bearing film, x = R phi in [0, 2 pi R), z in [-B/2, B/2].

    Parameters
    ----------
    geom : BearingGeometry
        Bearing dimensions and supply features.
    n_circumferential, n_axial : int
        Number of intervals around the circumference and across the width.
    axial_grading : float
        0 for uniform axial spacing; towards 1 the spacing clusters at both axial
        edges (edge loading needs resolution there). The edge interval is about
        (1 - axial_grading) times the uniform one.
    intorder : int
        Quadrature order of the basis.
    circumferential_zone : (float, float), optional
        An angular zone (start, end), rad, from +X towards +Y, counter-clockwise from start
        to end (it may contain phi = 0): there the circumferential spacing is
        ``circumferential_refinement`` times finer than elsewhere, with a smooth transition
        over 60 degrees outside it. For a load of fixed direction the zone of the film's
        pressure peak and of the asperity contact: the resolution goes where the
        load is carried (docs/running_in.md).
    circumferential_refinement : float
        >= 1; the ratio of the spacing outside the zone to the spacing inside it (1:
        uniform, and the zone is ignored).

    Returns
    -------
    FilmMesh
        Boundaries "z0" (z = -B/2) and "z1" (z = +B/2); supply regions resolved
        by moving grid lines to the edges of grooves and holes and nodes onto
        the circles of the holes fixed in the shell. A full circumferential groove
        gets grid lines on its two axial edges only; a hole that rotates with the
        journal gets its axial edges only, and no nodes on its circle (its supply
        dofs are the nodes inside it at a given journal angle,
        :meth:`FilmMesh.at_journal_angle`).

    Raises
    ------
    ValueError
        When an axial edge of a full circumferential groove gets no grid line of its
        own (both edges in one cell, or an edge in the cell next to a bearing edge:
        refine; a partial groove narrower than a cell is a line of nodes), when a
        rotating hole is smaller than a cell's diagonal (it would hold no node at
        some angles), or when a supply feature holds no node.
    """
    if not isinstance(geom, BearingGeometry):
        raise TypeError(f"geom must be a BearingGeometry, got {type(geom).__name__}")
    n_c = _count("n_circumferential", n_circumferential, 3)
    n_a = _count("n_axial", n_axial, 1)
    if not (0.0 <= float(axial_grading) < 1.0):
        raise ValueError(f"axial_grading must lie in [0, 1), got {axial_grading!r}")
    ratio = float(circumferential_refinement)
    if not (np.isfinite(ratio) and ratio >= 1.0):
        raise ValueError(f"circumferential_refinement must be a finite number >= 1, "
                         f"got {circumferential_refinement!r}")
    zone = None
    if circumferential_zone is not None:
        zone = tuple(float(a) for a in np.asarray(circumferential_zone, dtype=float).ravel())
        if len(zone) != 2 or not all(np.isfinite(zone)):
            raise ValueError("circumferential_zone must be two finite angles (start, end) in rad, "
                             f"got {circumferential_zone!r}")
    R, B = geom.radius, geom.width
    L = 2 * np.pi * R
    if zone is not None and ratio > 1.0:
        x = _zone_refined(n_c, L, zone, ratio)
    else:
        zone, ratio = None, 1.0
        x = np.linspace(0.0, L, n_c + 1)
    z = _graded(n_a, -B / 2, B / 2, float(axial_grading))
    xt, zt = _supply_lines(geom)
    x = _insert_lines(x, xt, periodic_length=L)
    z = _insert_lines(z, zt)
    _check_supply_resolved(geom, x, z)
    holes = [s for s in geom.supply if isinstance(s, SupplyHole) and not s.rotating]
    with setup_phase(logger, "film mesh", (x.size - 1) * z.size, "nodes"):
        # with a hole the nodes move before the basis is built (once)
        mesh, basis, T = _build(x, z, intorder, periodic=True, with_basis=not holes)
        if holes:
            mesh = _snap_to_holes(mesh, holes, x, z, R)
            basis = p1_basis(mesh, intorder)  # the only basis of this mesh
    tol = 1e-12 * max(L, B)
    b = {
        "z0": _dofs_where(mesh, T, np.abs(mesh.p[1] + B / 2) < tol),
        "z1": _dofs_where(mesh, T, np.abs(mesh.p[1] - B / 2) < tol),
    }
    regions = tuple(_supply_region(k, s, mesh, T, R, B) for k, s in enumerate(geom.supply))
    rotating = tuple((k, s) for k, s in enumerate(geom.supply)
                     if isinstance(s, SupplyHole) and s.rotating)
    fm = FilmMesh(mesh=mesh, basis=basis, T=T, boundaries=b, length=L, width=B, z_min=-B / 2,
                  periodic=True, radius=R, supply=regions, rotating_supply=rotating)
    # how it was made, so a solver can build the coarser mesh of a nested start
    fm._cache.spec = MeshSpec(geom, n_c, n_a, float(axial_grading), intorder, zone, ratio)
    if not holes:  # a tensor-product grid (dof k on x[k // nz], z[k % nz]): its grid lines
        fm._cache.grid_lines = (np.asarray(x[:-1], dtype=float), np.asarray(z, dtype=float))
    return fm


def _supply_lines(geom: BearingGeometry) -> tuple[list, list]:
    """The x and z coordinates (m) the grid lines of a film mesh are moved onto: the edges
    of the grooves (a full groove: its axial edges only) and of the fixed holes; a rotating
    hole gets its axial edges only (it moves along x)."""
    R, B = geom.radius, geom.width
    xt, zt = [], []
    for s in geom.supply:
        if isinstance(s, SupplyGroove):
            if not s.full:
                xt += [R * (s.angle - s.arc_width / 2), R * (s.angle + s.arc_width / 2)]
            if s.axial_length is not None and s.axial_length < B:
                zt += [s.axial_position - s.axial_length / 2, s.axial_position + s.axial_length / 2]
        else:
            if not s.rotating:
                xt += [R * s.angle - s.diameter / 2, R * s.angle + s.diameter / 2]
            zt += [s.z - s.diameter / 2, s.z + s.diameter / 2]
    return xt, zt


def _check_supply_resolved(geom: BearingGeometry, x: np.ndarray, z: np.ndarray) -> None:
    """ValueError unless both axial edges of every full circumferential groove lie on grid
    lines (after :func:`_insert_lines`) and every rotating hole holds a node at every angle.

    A full groove's edge that no grid line could be moved onto (both edges in one cell,
    an edge in the cell at a bearing edge) would make the groove, and with it both lands,
    wider or narrower by up to a cell. A partial groove keeps the nodes inside it as they
    come: narrower than a cell it is a line of nodes (a supply line), which is how it is
    used. A circle of diameter d holds a node of a grid wherever it sits if every cell's
    diagonal is at most d.
    """
    B = geom.width
    for k, s in enumerate(geom.supply):
        if isinstance(s, SupplyGroove) and s.full:
            for e in (s.axial_position - s.axial_length / 2, s.axial_position + s.axial_length / 2):
                if min(abs(e + B / 2), abs(e - B / 2)) <= 1e-9 * B:
                    continue  # at a bearing edge: the mesh boundary
                d = float(np.abs(z - e).min())
                if d > 1e-9 * B:
                    raise ValueError(
                        f"supply[{k}] (groove{k}, full circumferential): its edge at z={e!r} m is "
                        f"not on a grid line (nearest {d:.3g} m away; n_axial={z.size - 1}): refine "
                        "the axial mesh so that each groove edge has a grid line of its own")
        elif isinstance(s, SupplyHole) and s.rotating:
            cell = float(np.hypot(np.diff(x).max(), np.diff(z).max()))
            if cell > s.diameter:
                raise ValueError(
                    f"supply[{k}] (hole{k}, rotating with the journal): the mesh cells' diagonal "
                    f"{cell:.3g} m exceeds the hole diameter {s.diameter!r} m, so the hole would hold "
                    "no node at some angles: refine the mesh")


def _snap_to_holes(mesh: MeshTri1, holes: list, x: np.ndarray, z: np.ndarray, R: float) -> MeshTri1:
    """The mesh with the nodes near each fixed hole's circle moved onto it (the hole is
    then resolved by the mesh); RuntimeError if that inverts an element."""
    p = mesh.p.copy()
    L = 2 * np.pi * R
    hx = np.diff(x).min()
    hz = np.diff(z).min()
    for s in holes:
        r = s.diameter / 2
        cx = (R * s.angle) % L
        dx = (p[0] - cx + L / 2) % L - L / 2
        dz = p[1] - s.z
        d = np.hypot(dx / 1.0, dz)
        band = 0.3 * min(hx, hz)
        seam = np.isclose(p[0], 0.0, atol=1e-12 * L) | np.isclose(p[0], L, atol=1e-12 * L)
        near = (np.abs(d - r) < band) & (d > 0) & ~seam
        p[0, near] = cx + dx[near] * r / d[near]
        p[1, near] = s.z + dz[near] * r / d[near]
    sign0 = np.sign(_signed_areas(mesh))
    mesh = MeshTri1(p, mesh.t)
    if np.any(np.sign(_signed_areas(mesh)) != sign0):
        raise RuntimeError("snapping nodes to a supply hole inverted elements; refine the mesh")
    return mesh


def _supply_region(k: int, s, mesh: MeshTri1, T: sp.csr_matrix, R: float, B: float,
                   journal_angle: float = 0.0) -> SupplyRegion:
    """The dofs of supply feature ``k`` (a groove, or a hole: a rotating one with its
    centre at ``angle + journal_angle``); ValueError if the mesh has none there."""
    px, pz = mesh.p
    L = 2 * np.pi * R
    if isinstance(s, SupplyGroove):
        if s.full:
            inside = np.ones(px.size, dtype=bool)
        else:
            dphi = (px / R - s.angle + np.pi) % (2 * np.pi) - np.pi
            inside = np.abs(dphi) <= s.arc_width / 2 * (1 + 1e-9)
        if s.axial_length is not None:
            inside &= np.abs(pz - s.axial_position) <= s.axial_length / 2 + 1e-9 * B
        name = f"groove{k}"
    else:
        angle = s.angle + (journal_angle if s.rotating else 0.0)
        dx = (px - R * angle + L / 2) % L - L / 2
        inside = np.hypot(dx, pz - s.z) <= s.diameter / 2 * (1 + 1e-9)
        name = f"hole{k}"
    dofs = _dofs_where(mesh, T, inside)
    if dofs.size == 0:
        where = f" at journal angle {journal_angle!r} rad" if journal_angle else ""
        raise ValueError(f"supply[{k}] ({name}) is not resolved by the mesh{where}: refine it")
    return SupplyRegion(name=name, dofs=dofs, pressure=float(s.pressure))


def _signed_areas(mesh: MeshTri1) -> np.ndarray:
    p, t = mesh.p, mesh.t
    a = p[:, t[1]] - p[:, t[0]]
    b = p[:, t[2]] - p[:, t[0]]
    return 0.5 * (a[0] * b[1] - a[1] * b[0])
