"""3-D linear elasticity of the bearing shell and housing (docs/structures.md).

A tetrahedral mesh (gmsh ``.msh`` read with meshio; physical groups name the
bore surface, the support surfaces and the material regions) is discretised
with P1 or P2 Lagrange elements on straight-sided tetrahedra. The stiffness is
assembled by a vectorised einsum kernel over the scalar basis (scikit-fem's
vector assembly loops in Python over local basis pairs and was measured 7-14x
slower). Degrees of freedom are interleaved,
``dof = 3 * node + component`` with components (X, Y, Z) of the bearing frame.

Supports are zero displacement components on named surfaces
(:class:`Support`). Rigid-body modes the supports leave free are removed
either by *inertia relief* (default: the load is projected onto the
self-equilibrated subspace by d'Alembert body forces proportional to the mass,
and the rigid part of the displacement, mass-orthogonally, is removed; the
answer does not depend on how the body is held) or by a *minimal* constraint
of as many dofs as there are free modes (the answer then contains the rigid
motion those dofs impose).

The bore is found by a tolerance band on the radius (not facet midpoints,
which lie inside a curved surface); the transfer between film dofs and the
bore works in the (R phi, z) parametrisation of the bore triangles
(:meth:`Housing.transfer`): by interpolation at the film dofs (``"nodal"``, the
film's nodal forces act as point forces) or by the film's pressure integrated
against the bore's shape functions (``"distributed"``, a traction).

Sign convention (docs/theory.md, "The gap"): the radial displacement of the bore
surface is positive outwards (away from the journal); a radial nodal force is
positive when it pushes the shell outwards (film pressure times nodal area).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from scipy.spatial import cKDTree
from skfem import Basis, ElementTetP1, ElementTetP2, MeshTet1
from threadpoolctl import threadpool_limits

from .._validation import positive
from ..linalg.ordering import OrderedLU, nested_dissection

logger = logging.getLogger(__name__)

__all__ = [
    "LOAD_TRANSFERS",
    "STEEL",
    "ElasticMaterial",
    "Housing",
    "StaticSolver",
    "Support",
    "blas_threads",
    "load_housing",
    "splu_factorization",
]


@dataclass(frozen=True)
class ElasticMaterial:
    """Isotropic linear elastic material.

    Parameters
    ----------
    E : float
        Young's modulus, Pa.
    nu : float
        Poisson's ratio, in (-1, 0.5).
    density : float
        Mass density, kg/m^3; used only to distribute inertia-relief body forces.
    """

    E: float
    nu: float
    density: float = 7850.0

    def __post_init__(self):
        positive("ElasticMaterial.E", self.E)
        positive("ElasticMaterial.density", self.density)
        if not (-1.0 < float(self.nu) < 0.5):
            raise ValueError(f"ElasticMaterial.nu must lie in (-1, 0.5), got {self.nu!r}")

    @property
    def lame(self) -> tuple[float, float]:
        """Lame parameters (lambda, mu), Pa."""
        E, nu = float(self.E), float(self.nu)
        return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


#: structural steel
STEEL = ElasticMaterial(E=210e9, nu=0.3, density=7850.0)


@dataclass(frozen=True)
class Support:
    """Zero displacement components on a named surface of the mesh.

    Parameters
    ----------
    surface : str
        Name of a physical surface group (e.g. "shank_end").
    components : str
        Which Cartesian components are held: any of "x", "y", "z" ("xyz" clamps).
    """

    surface: str
    components: str = "xyz"

    def __post_init__(self):
        c = self.components
        if not c or any(ch not in "xyz" for ch in c) or len(set(c)) != len(c):
            raise ValueError(f"Support.components must be a non-empty subset of 'xyz', got {c!r}")


#: the film-to-bore load transfers of :meth:`Housing.transfer` (the first is the default)
LOAD_TRANSFERS = ("nodal", "distributed")


def _check_load_transfer(load_transfer) -> str:
    if not isinstance(load_transfer, str) or load_transfer not in LOAD_TRANSFERS:
        raise ValueError(f"load_transfer must be one of {', '.join(map(repr, LOAD_TRANSFERS))}, "
                         f"got {load_transfer!r}")
    return load_transfer


#: ``Housing.factorize`` orders the stiffness by nested dissection from this many free
#: dofs (below, minimum degree): measured factorisations 0.27 against 0.28 s on
#: ring_coarse (7.7e3 dofs: even), 0.75 against 1.43 s on rod_coarse (1.7e4), 6.0 against
#: 46.9 s on rod_fine (6.3e4; docs/structures.md)
ORDER_MIN_DOFS = 12_000


def splu_factorization(K: sp.spmatrix, coords: np.ndarray | None = None
                       ) -> Callable[[np.ndarray], np.ndarray]:
    """Factorise a sparse SPD matrix with SuperLU and return its solve function.

    With ``coords`` (n, 3), the position of every row's node: SuperLU in the
    nested-dissection order of K's graph (:func:`ehdfem.linalg.ordering.nested_dissection`),
    diagonal pivots. On the test rig's fine connecting rod (P2, 6.3e4 dofs) it factorises
    in 6.0 s against 46.9 s with the minimum-degree order (docs/structures.md).
    Without: ``permc_spec="MMD_AT_PLUS_A"`` with symmetric mode and diagonal
    pivoting, measured 4-13x faster than the default COLAMD ordering for
    elasticity (docs/structures.md, "Measured numbers").
    """
    K = sp.csc_matrix(K)
    if coords is None:
        lu = splu(K, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        return lu.solve

    coords = np.asarray(coords, dtype=float)
    if coords.shape[0] != K.shape[0]:
        raise ValueError(f"coords: {coords.shape[0]} rows for a {K.shape[0]}-dof matrix")
    return OrderedLU(K, nested_dissection(K, coords), diag_pivot_thresh=0.0).solve


@contextlib.contextmanager
def blas_threads(n: int | None):
    """Limit the BLAS threads inside the block (scoped, through threadpoolctl).

    SuperLU's triangular solves call BLAS on small supernodes; with OpenBLAS's
    threads and other processes on the cores these calls were measured 4-12x
    slower than single-threaded on the 2-core CI machine.
    """
    if n is None:
        yield
        return
    with threadpool_limits(limits=int(n), user_api="blas"):
        yield


@dataclass(frozen=True, eq=False)
class StaticSolver:
    """A factorised housing: static displacement for many load vectors.

    Built by :meth:`Housing.factorize`; solves ``u = S f`` with the supports and
    the rigid-mode treatment of the housing. For inertia relief,
    ``S = Pi^T K_c^{-1} Pi`` with ``Pi = I - M N (N^T M N)^{-1} N^T`` (N the free
    rigid modes, M the mass), which is symmetric positive semi-definite.
    """

    housing: Housing
    _solve: Callable
    _free: np.ndarray
    blas_threads: int | None = 1

    def solve(self, f: np.ndarray) -> np.ndarray:
        """Displacement for nodal forces.

        Parameters
        ----------
        f : ndarray, shape (n_dofs,) or (n_dofs, m)
            Nodal forces, N (interleaved dofs).

        Returns
        -------
        ndarray, same shape
            Nodal displacements, m.
        """
        h = self.housing
        f = np.asarray(f, dtype=float)
        one = f.ndim == 1
        F = f[:, None] if one else f
        if F.shape[0] != h.n_dofs:
            raise ValueError(f"f must have {h.n_dofs} rows, got shape {f.shape}")
        N, MN, G = h.free_modes, h.mass_modes, h._gram
        relief = N.shape[1] > 0 and h.rigid_modes == "inertia_relief"
        if relief:
            # d'Alembert body forces balance the load; the rigid part is removed after
            F = F - MN @ np.linalg.solve(G, N.T @ F)
        U = np.zeros_like(F)
        with blas_threads(self.blas_threads):
            U[self._free] = self._solve(np.ascontiguousarray(F[self._free]))
        if relief:
            U = U - N @ np.linalg.solve(G, MN.T @ U)
        return U[:, 0] if one else U


class _Deferred:
    """A value built on first use and kept; the copies that ``dataclasses.replace`` makes
    of its holder share it. Picklable where ``build`` is (a partial of a module function)."""

    def __init__(self, build: Callable[[], object]):
        self._build, self._value = build, None

    def __call__(self):
        if self._build is not None:
            self._value, self._build = self._build(), None
        return self._value


@dataclass(frozen=True, eq=False)
class Housing:
    """A discretised elastic housing with its supports and bore.

    Built by :func:`load_housing`. Holds the (unconstrained) stiffness, assembled
    on first use, and everything the compliance needs; nothing else is changed
    after construction.

    Attributes
    ----------
    mesh : skfem.MeshTet1
        The tetrahedral mesh, m.
    order : int
        Polynomial order of the displacement (1 or 2).
    doflocs : ndarray, shape (3, n_nodes)
        Coordinates of the scalar nodes (vertices, then edge midpoints for P2), m.
    materials : tuple of (str, ElasticMaterial)
        Material of each volume region, sorted by name.
    element_region : ndarray, shape (n_elements,)
        Index into ``materials`` of each tetrahedron.
    surfaces : dict of str -> ndarray, shape (3, n_triangles)
        Vertex triangles of the named physical surfaces.
    supports : tuple of Support
    rigid_modes : str
        "inertia_relief" or "minimal".
    stiffness : scipy.sparse.csr_matrix, shape (n_dofs, n_dofs)
        Unconstrained stiffness, N/m; assembled on first use (a compliance read from its
        cache needs none: 1.1 s of the zone-resolved rod's set-up).
    fixed_dofs : ndarray
        Dofs held by the supports.
    free_modes : ndarray, shape (n_dofs, k)
        Orthonormal rigid-body modes the supports leave free (k = 0 .. 6).
    mass_modes : ndarray, shape (n_dofs, k)
        Mass matrix times ``free_modes``, kg.
    anchor_dofs : ndarray, shape (k,)
        The dofs held to fix the free modes in the factorised system.
    bore_radius : float
        Radius of the bore, m.
    bore_nodes : ndarray
        Scalar nodes on the bore (indices into ``doflocs``).
    bore_facets : ndarray, shape (3 or 6, n_bore_triangles)
        Nodes of each bore triangle: vertices, then (P2) edges 01, 12, 20.
    load_transfer : str
        How the film's load reaches the bore, "nodal" (default) or "distributed"
        (:meth:`transfer`); ``dataclasses.replace(housing, load_transfer=...)`` gives
        the same housing with the other one.
    """

    mesh: MeshTet1
    order: int
    doflocs: np.ndarray
    materials: tuple
    element_region: np.ndarray
    surfaces: dict
    supports: tuple
    rigid_modes: str
    _stiffness: sp.csr_matrix | _Deferred
    fixed_dofs: np.ndarray
    free_modes: np.ndarray
    mass_modes: np.ndarray
    anchor_dofs: np.ndarray
    bore_radius: float
    bore_nodes: np.ndarray
    bore_facets: np.ndarray
    _gram: np.ndarray
    volume: float
    load_transfer: str = "nodal"

    def __post_init__(self):
        _check_load_transfer(self.load_transfer)

    @property
    def stiffness(self) -> sp.csr_matrix:
        k = self._stiffness
        return k() if isinstance(k, _Deferred) else k

    @property
    def n_nodes(self) -> int:
        return self.doflocs.shape[1]

    @property
    def n_dofs(self) -> int:
        return 3 * self.n_nodes

    @property
    def bore_phi(self) -> np.ndarray:
        """Angle of each bore node, rad in [0, 2 pi)."""
        x, y = self.doflocs[0, self.bore_nodes], self.doflocs[1, self.bore_nodes]
        return np.mod(np.arctan2(y, x), 2 * np.pi)

    @property
    def bore_z(self) -> np.ndarray:
        """Axial position of each bore node, m."""
        return self.doflocs[2, self.bore_nodes]

    def radial_operator(self) -> sp.csr_matrix:
        """Matrix (n_bore_nodes x n_dofs) giving the radial displacement at the bore nodes.

        The radial direction at a node is its own (x, y) direction (outwards);
        the transpose maps radial nodal forces (positive outwards) to nodal forces.
        """
        nb = self.bore_nodes
        xy = self.doflocs[:2, nb]
        n = xy / np.hypot(xy[0], xy[1])
        rows = np.repeat(np.arange(nb.size), 2)
        cols = (3 * nb[:, None] + np.arange(2)).ravel()
        return sp.csr_matrix((n.T.ravel(), (rows, cols)), shape=(nb.size, self.n_dofs))

    def transfer(self, film_mesh) -> sp.csr_matrix:
        """Transfer P (n_film_dofs x n_bore_nodes) between bore nodes and film dofs.

        ``P @ u_r`` is the radial displacement at the film dofs for the radial
        displacement ``u_r`` of the bore nodes; ``P.T @ f`` the radial nodal forces of
        the bore for film nodal forces ``f`` (``p * film_mesh.lumped_mass()``). The
        weights of every row sum to 1, so the total force is kept. Both work in the
        (R phi, z) parametrisation of the bore triangles; by :attr:`load_transfer`:

        * ``"nodal"``: each film dof is located in a bore triangle and weighted by the
          triangle's P1 or P2 shape functions there (interpolation; the film's nodal
          forces act on the bore as point forces).
        * ``"distributed"``: P = D^{-1} M^T with M[i, j] = int N_i phi_j dA over the
          film (N_i the bore's shape functions, phi_j the film's P1 ones, the film's
          quadrature) and D = diag(int phi_j dA) the film's lumped mass. ``P @ u_r`` is
          the lumped L2 projection of the bore's displacement onto the film, ``P.T @ f``
          the work-equivalent bore forces of the traction p = D^{-1} f.

        Raises
        ------
        ValueError
            If a film dof (or, distributed, a film quadrature point) lies outside the
            bore (film wider than the bore, or a film radius different from the bore's).
        """
        R = self.bore_radius
        if film_mesh.radius is not None and abs(film_mesh.radius - R) > 1e-3 * R:
            raise ValueError(f"film radius {film_mesh.radius!r} m differs from the bore radius "
                             f"{R!r} m")
        if self.load_transfer == "distributed":
            return _distributed_transfer(self.doflocs, self.bore_nodes, self.bore_facets, R,
                                         film_mesh, self.order)
        s_f = np.mod(film_mesh.phi, 2 * np.pi) * R
        z_f = film_mesh.z
        return _transfer(self.doflocs, self.bore_nodes, self.bore_facets, R, s_f, z_f,
                         self.order)

    def sampling_operator(self, film_mesh) -> sp.csr_matrix:
        """B = P N (n_film_dofs x n_dofs): radial displacement at film dofs from nodal ones.

        ``B.T @ f`` maps radial film nodal forces (N, positive outwards) to nodal forces.
        """
        return (self.transfer(film_mesh) @ self.radial_operator()).tocsr()

    @property
    def free_dofs(self) -> np.ndarray:
        """The dofs neither a support nor a rigid-mode anchor holds, sorted: the unknowns
        of the constrained stiffness."""
        return np.setdiff1d(np.arange(self.n_dofs), np.union1d(self.fixed_dofs, self.anchor_dofs))

    def factorize(self, linear_solver: Callable | None = None, *,
                  n_blas_threads: int | None = 1) -> StaticSolver:
        """Factorise the constrained stiffness once (setup once, solve many).

        Parameters
        ----------
        linear_solver : callable, optional
            ``linear_solver(K_csc) -> solve``, where ``solve(B)`` accepts a dense
            (n, m) array; default :func:`splu_factorization`, in the nested-dissection
            order of the free dofs' node positions from :data:`ORDER_MIN_DOFS` free dofs.
        n_blas_threads : int or None
            BLAS threads during factorisation and solves (see :func:`blas_threads`);
            None leaves the process's setting.
        """
        free = self.free_dofs
        K = self.stiffness[free][:, free].tocsc()
        with blas_threads(n_blas_threads):
            if linear_solver is None:  # nested dissection on the dofs' node positions
                coords = self.doflocs[:, free // 3].T if free.size >= ORDER_MIN_DOFS else None
                solve = splu_factorization(K, coords)
            else:
                solve = linear_solver(K)
        return StaticSolver(housing=self, _solve=solve, _free=free, blas_threads=n_blas_threads)

    def fingerprint(self) -> str:
        """SHA-256 of the mesh, order, materials, supports, rigid-mode treatment and load
        transfer (the default "nodal" adds nothing: its fingerprints, and the compliance
        cache keys made from them, are those of the housings before the option existed)."""
        h = hashlib.sha256()
        h.update(b"ehdfem.housing/1")
        h.update(np.ascontiguousarray(self.mesh.p, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(self.mesh.t, dtype="<i8").tobytes())
        h.update(np.ascontiguousarray(self.element_region, dtype="<i8").tobytes())
        h.update(repr((self.order, self.rigid_modes, self.bore_radius)).encode())
        for name, m in self.materials:
            h.update(repr((name, float(m.E), float(m.nu), float(m.density))).encode())
        for s in self.supports:
            h.update(repr((s.surface, s.components)).encode())
            h.update(np.ascontiguousarray(self.surfaces[s.surface], dtype="<i8").tobytes())
        h.update(np.ascontiguousarray(self.bore_facets, dtype="<i8").tobytes())
        if self.load_transfer != "nodal":
            h.update(repr(("load_transfer", self.load_transfer)).encode())
        return h.hexdigest()


def load_housing(source: str | PathLike | object,
                 materials: ElasticMaterial | Mapping[str, ElasticMaterial],
                 *, supports: tuple = (), rigid_modes: str = "inertia_relief", order: int = 2,
                 bore_radius: float | None = None, bore_tolerance: float | None = None,
                 bore_group: str = "bore", load_transfer: str = "nodal") -> Housing:
    """Read a tetrahedral mesh and build the elastic housing.

    Parameters
    ----------
    source : path or meshio.Mesh
        A mesh in metres with tetrahedra, gmsh physical groups naming the volume
        regions and the surfaces (e.g. a shipped ``meshes/*.msh``).
    materials : ElasticMaterial or mapping str -> ElasticMaterial
        One material for every region, or one per volume region name.
    supports : tuple of Support
        Held displacement components on named surfaces.
    rigid_modes : {"inertia_relief", "minimal"}
        How rigid-body modes left free by the supports are removed.
    order : {1, 2}
        Polynomial order of the displacement.
    bore_radius : float, optional
        Radius of the bore, m; by default the median radius of the nodes of the
        physical surface ``bore_group``.
    bore_tolerance : float, optional
        Half width of the radial band that finds the bore vertices, m; default
        1e-5 times the bore radius (gmsh places nodes on circles to round-off;
        the thinnest layer of the shipped meshes is 1.3e-2 R).
    bore_group : str
        Name of the bore's physical surface (used only to find the radius).
    load_transfer : {"nodal", "distributed"}
        How the film's load reaches the bore (:meth:`Housing.transfer`).

    Returns
    -------
    Housing
    """
    import meshio

    if rigid_modes not in ("inertia_relief", "minimal"):
        raise ValueError(f"rigid_modes must be 'inertia_relief' or 'minimal', got {rigid_modes!r}")
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order!r}")
    _check_load_transfer(load_transfer)
    m = source if isinstance(source, meshio.Mesh) else meshio.read(Path(source))
    points, tets, tet_tags, tris = _read_cells(m)
    names = {int(v[0]): k for k, v in m.field_data.items()} if m.field_data else {}

    # drop nodes no tetrahedron uses (gmsh keeps geometry points), renumber
    used = np.unique(tets)
    renum = -np.ones(points.shape[0], dtype=np.int64)
    renum[used] = np.arange(used.size)
    points = points[used]
    tets = renum[tets]
    surfaces = {}
    for tag, tri in tris.items():
        name = names.get(tag, f"surface{tag}")
        t = renum[tri]
        if np.any(t < 0):
            raise ValueError(f"surface {name!r} has nodes outside the tetrahedra")
        surfaces[name] = t.T.copy()

    region_tags = sorted(set(tet_tags.tolist()))
    region_names = [names.get(t, f"region{t}") for t in region_tags]
    if isinstance(materials, ElasticMaterial):
        mats = {n: materials for n in region_names}
    else:
        mats = dict(materials)
        missing = [n for n in region_names if n not in mats]
        extra = [n for n in mats if n not in region_names]
        if missing or extra:
            raise ValueError(f"materials must name exactly the volume regions {region_names}; "
                             f"missing {missing}, unknown {extra}")
    for n, mat in mats.items():
        if not isinstance(mat, ElasticMaterial):
            raise TypeError(f"materials[{n!r}] must be an ElasticMaterial, "
                            f"got {type(mat).__name__}")
    mat_items = tuple(sorted((n, mats[n]) for n in region_names))
    index_of = {n: i for i, (n, _) in enumerate(mat_items)}
    tag_to_index = {t: index_of[n] for t, n in zip(region_tags, region_names, strict=True)}
    element_region = np.array([tag_to_index[t] for t in tet_tags], dtype=np.int64)

    mesh = MeshTet1(np.ascontiguousarray(points.T), np.ascontiguousarray(tets.T))
    # gradients products are of degree 2 (order - 1): exact quadrature
    basis = Basis(mesh, ElementTetP2() if order == 2 else ElementTetP1(),
                  intorder=max(2 * order - 2, 1))
    doflocs = np.asarray(basis.doflocs)
    lam_mu = np.array([m_.lame for _, m_ in mat_items])[element_region]
    rho = np.array([float(m_.density) for _, m_ in mat_items])[element_region]
    K = _Deferred(functools.partial(_assemble_elasticity, basis, lam_mu[:, 0], lam_mu[:, 1]))
    Ms = _assemble_mass(basis, rho, mesh, order)
    volume = float(np.sum(basis.dx))

    # supports
    edge_lookup = _EdgeLookup(mesh) if order == 2 else None
    fixed = []
    for s in supports:
        if not isinstance(s, Support):
            raise TypeError(f"supports must hold Support objects, got {type(s).__name__}")
        if s.surface not in surfaces:
            raise ValueError(f"support surface {s.surface!r} is not a physical surface of the "
                             f"mesh; it has {sorted(surfaces)}")
        nodes = np.unique(_facet_nodes(surfaces[s.surface], edge_lookup))
        comps = ["xyz".index(c) for c in s.components]
        fixed.append((3 * nodes[:, None] + np.array(comps)).ravel())
    fixed_dofs = np.unique(np.concatenate(fixed)) if fixed else np.zeros(0, dtype=np.int64)

    free_modes = _free_rigid_modes(doflocs, fixed_dofs)
    k = free_modes.shape[1]
    MN = _apply_vector_mass(Ms, free_modes)
    gram = free_modes.T @ MN
    anchor = _anchor_dofs(free_modes) if k else np.zeros(0, dtype=np.int64)
    if k:
        logger.info("housing: %d rigid-body mode(s) left free by the supports, removed by %s", k,
                    rigid_modes)

    # bore by a radial tolerance band
    if bore_radius is None:
        if bore_group not in surfaces:
            raise ValueError(f"no physical surface {bore_group!r} in the mesh: pass bore_radius")
        v = np.unique(surfaces[bore_group])
        bore_radius = float(np.median(np.hypot(points[v, 0], points[v, 1])))
    R = positive("bore_radius", bore_radius)
    tol = 1e-5 * R if bore_tolerance is None else positive("bore_tolerance", bore_tolerance)
    in_band = np.abs(np.hypot(points[:, 0], points[:, 1]) - R) <= tol
    bf = mesh.facets[:, mesh.boundary_facets()]
    bore_tri = bf[:, np.all(in_band[bf], axis=0)]
    if bore_tri.shape[1] == 0:
        raise ValueError(f"no boundary triangle has all its vertices within {tol!r} m of "
                         f"r = {R!r} m")
    if bore_group in surfaces and surfaces[bore_group].shape[1] != bore_tri.shape[1]:
        logger.warning("the radius band found %d bore triangles, the group %r has %d",
                       bore_tri.shape[1], bore_group, surfaces[bore_group].shape[1])
    bore_facets = _facet_nodes(bore_tri, edge_lookup)
    bore_nodes = np.unique(bore_facets)
    local = np.searchsorted(bore_nodes, bore_facets)

    return Housing(mesh=mesh, order=order, doflocs=doflocs, materials=mat_items,
                   element_region=element_region, surfaces=surfaces, supports=tuple(supports),
                   rigid_modes=rigid_modes, _stiffness=K, fixed_dofs=fixed_dofs,
                   free_modes=free_modes, mass_modes=MN, anchor_dofs=anchor,
                   bore_radius=R, bore_nodes=bore_nodes, bore_facets=local, _gram=gram,
                   volume=volume, load_transfer=load_transfer)


# ----------------------------------------------------------------------------- reading


def _read_cells(m):
    """Points, tetrahedra (n, 4), their physical tags, and triangles by physical tag."""
    phys = m.cell_data.get("gmsh:physical")
    tets, tet_tags, tris = [], [], {}
    for i, block in enumerate(m.cells):
        tags = (np.asarray(phys[i], dtype=np.int64) if phys is not None
                else np.zeros(len(block.data), dtype=np.int64))
        if block.type == "tetra":
            tets.append(np.asarray(block.data, dtype=np.int64))
            tet_tags.append(tags)
        elif block.type == "triangle":
            for t in np.unique(tags):
                cells = np.asarray(block.data, dtype=np.int64)[tags == t]
                tris.setdefault(int(t), []).append(cells)
        elif block.type in ("tetra10", "triangle6"):
            raise ValueError("second-order mesh cells are not supported: write a first-order mesh "
                             "and use order=2")
    if not tets:
        raise ValueError("the mesh has no tetrahedra")
    tris = {t: np.concatenate(v) for t, v in tris.items()}
    return (np.asarray(m.points, dtype=float)[:, :3], np.concatenate(tets),
            np.concatenate(tet_tags), tris)


class _EdgeLookup:
    """Edge index of vertex pairs (P2 edge dofs are n_vertices + edge index)."""

    def __init__(self, mesh):
        e = np.sort(mesh.edges, axis=0)
        self.nv = mesh.p.shape[1]
        keys = e[0].astype(np.int64) * self.nv + e[1]
        self.order = np.argsort(keys)
        self.keys = keys[self.order]

    def __call__(self, a, b):
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        k = lo.astype(np.int64) * self.nv + hi
        i = np.searchsorted(self.keys, k)
        if np.any(i >= self.keys.size) or np.any(self.keys[np.minimum(i, self.keys.size - 1)] != k):
            raise ValueError("a surface edge is not an edge of the tetrahedral mesh")
        return self.nv + self.order[i]


def _facet_nodes(tri, edge_lookup):
    """Nodes of triangles (3, n): vertices, plus edge nodes 01, 12, 20 for P2."""
    tri = np.asarray(tri, dtype=np.int64)
    if edge_lookup is None:
        return tri.copy()
    e = [edge_lookup(tri[0], tri[1]), edge_lookup(tri[1], tri[2]), edge_lookup(tri[2], tri[0])]
    return np.vstack([tri, np.array(e)])


# ----------------------------------------------------------------------------- assembly


def _assemble_elasticity(basis, lam, mu, chunk=4000) -> sp.csr_matrix:
    """Isotropic elasticity stiffness by an einsum kernel over the scalar basis.

    K[3i+a, 3j+b] = sum_q w_q (lam g_ia g_jb + mu (g_ic g_jc delta_ab + g_ib g_ja)),
    g the physical gradients of the scalar shape functions.
    """
    G = np.stack([np.asarray(phi[0].grad) for phi in basis.basis])  # (nl, 3, ne, nq)
    G = np.transpose(G, (2, 0, 1, 3))  # (ne, nl, 3, nq)
    dx = np.asarray(basis.dx)  # (ne, nq)
    edofs = np.asarray(basis.element_dofs).T  # (ne, nl)
    ne, nl = edofs.shape
    vd = (3 * edofs[:, :, None] + np.arange(3)).reshape(ne, 3 * nl)
    eye = np.eye(3)
    data, rows, cols = [], [], []
    for s in range(0, ne, chunk):
        g, w = G[s:s + chunk], dx[s:s + chunk]
        gl = g * (w[:, None, None, :] * lam[s:s + chunk, None, None, None])
        gm = g * (w[:, None, None, :] * mu[s:s + chunk, None, None, None])
        Ke = np.einsum("eiaq,ejbq->eiajb", gl, g, optimize=True)
        Ke += np.einsum("eibq,ejaq->eiajb", gm, g, optimize=True)
        A = np.einsum("eicq,ejcq->eij", gm, g, optimize=True)
        Ke += A[:, :, None, :, None] * eye[None, None, :, None, :]
        n = g.shape[0]
        Ke = Ke.reshape(n, 3 * nl, 3 * nl)
        d = vd[s:s + chunk]
        data.append(Ke.ravel())
        rows.append(np.repeat(d, 3 * nl, axis=1).ravel())
        cols.append(np.tile(d, (1, 3 * nl)).ravel())
    nd = 3 * basis.N
    K = sp.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(nd, nd)).tocsr()
    K.sum_duplicates()
    # exact symmetry (the kernel is symmetric up to round-off)
    return ((K + K.T) * 0.5).tocsr()


def _assemble_mass(basis, rho, mesh, order) -> sp.csr_matrix:
    """Scalar consistent mass matrix with density per element, kg."""
    basis = Basis(mesh, basis.elem, intorder=2 * order)  # exact for the mass
    V = np.stack([np.asarray(phi[0]) for phi in basis.basis])  # (nl, ne, nq)
    dx = np.asarray(basis.dx) * rho[:, None]
    Me = np.einsum("ieq,jeq,eq->eij", V, V, dx, optimize=True)
    edofs = np.asarray(basis.element_dofs).T
    nl = edofs.shape[1]
    rows = np.repeat(edofs, nl, axis=1).ravel()
    cols = np.tile(edofs, (1, nl)).ravel()
    return sp.coo_matrix((Me.ravel(), (rows, cols)), shape=(basis.N, basis.N)).tocsr()


def _apply_vector_mass(Ms, U):
    """(Ms kron I3) @ U for interleaved dofs; U shape (3 n, k)."""
    n = Ms.shape[0]
    k = U.shape[1]
    if k == 0:
        return np.zeros_like(U)
    Ur = U.reshape(n, 3 * k)
    return np.asarray(Ms @ Ur).reshape(3 * n, k)


# ----------------------------------------------------------------------------- rigid modes


def _rigid_modes(x) -> np.ndarray:
    """Six rigid-body modes (3 n, 6), orthonormal: translations, rotations about the centroid."""
    n = x.shape[1]
    c = x - x.mean(axis=1, keepdims=True)
    Rm = np.zeros((n, 3, 6))
    for a in range(3):
        Rm[:, a, a] = 1.0
    # rotation about axis e_a: e_a x r
    Rm[:, 1, 3], Rm[:, 2, 3] = -c[2], c[1]
    Rm[:, 0, 4], Rm[:, 2, 4] = c[2], -c[0]
    Rm[:, 0, 5], Rm[:, 1, 5] = -c[1], c[0]
    Q, _ = np.linalg.qr(Rm.reshape(3 * n, 6))
    return Q


def _free_rigid_modes(x, fixed_dofs) -> np.ndarray:
    """Orthonormal rigid modes that vanish on the fixed dofs (3 n, k)."""
    Rm = _rigid_modes(x)
    if fixed_dofs.size == 0:
        return Rm
    Rs = Rm[fixed_dofs]
    _, s, Vt = np.linalg.svd(Rs, full_matrices=True)
    s = np.concatenate([s, np.zeros(6 - s.size)])
    null = Vt[s <= 1e-8 * max(s.max(), 1e-300)]
    if null.shape[0] == 0:
        return np.zeros((Rm.shape[0], 0))
    Q, _ = np.linalg.qr(Rm @ null.T)
    # the modes must vanish on the fixed dofs exactly
    Q[fixed_dofs] = 0.0
    return Q


def _anchor_dofs(N) -> np.ndarray:
    """k dofs where the free modes are most independent (pivoted QR on N^T)."""
    k = N.shape[1]
    _, _, piv = sla.qr(N.T, mode="economic", pivoting=True)
    return np.sort(piv[:k])


# ----------------------------------------------------------------------------- transfer


def _transfer(doflocs, bore_nodes, facets, R, s_f, z_f, order, what="film dof") -> sp.csr_matrix:
    """Interpolation from bore nodes to points (s = R phi, z); see Housing.transfer.

    Row k holds the bore's shape functions at point k (``what`` names the points in the
    error for one outside the bore)."""
    nb = bore_nodes
    phi = np.mod(np.arctan2(doflocs[1, nb], doflocs[0, nb]), 2 * np.pi)
    z = doflocs[2, nb]
    v = facets[:3]  # local vertex indices into bore_nodes
    ph = phi[v]
    # unwrap each triangle about its first vertex, then copy it one period either side
    ph = ph[0] + np.mod(ph - ph[0] + np.pi, 2 * np.pi) - np.pi
    two_pi_R = 2 * np.pi * R
    S = np.concatenate([R * ph, R * ph + two_pi_R, R * ph - two_pi_R], axis=1)  # (3, 3 nt)
    Z = np.tile(z[v], (1, 3))
    nt = facets.shape[1]
    ids = np.tile(np.arange(nt), 3)
    cen = np.column_stack([S.mean(axis=0), Z.mean(axis=0)])
    tree = cKDTree(cen)
    k = min(16, cen.shape[0])
    _, cand = tree.query(np.column_stack([s_f, z_f]), k=k)
    cand = np.atleast_2d(cand).reshape(s_f.size, k)
    # barycentric coordinates of every point in each candidate
    x0, x1, x2 = S[0, cand], S[1, cand], S[2, cand]
    y0, y1, y2 = Z[0, cand], Z[1, cand], Z[2, cand]
    det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    px, py = s_f[:, None], z_f[:, None]
    l1 = ((px - x0) * (y2 - y0) - (x2 - x0) * (py - y0)) / det
    l2 = ((x1 - x0) * (py - y0) - (px - x0) * (y1 - y0)) / det
    l0 = 1.0 - l1 - l2
    lmin = np.minimum(np.minimum(l0, l1), l2)
    best = np.argmax(lmin, axis=1)
    r = np.arange(s_f.size)
    worst = lmin[r, best]
    if np.any(worst < -1e-6):
        i = int(np.argmin(worst))
        raise ValueError(f"{what} {i} at (R phi, z) = ({s_f[i]!r}, {z_f[i]!r}) m lies outside "
                         "the bore surface of the housing mesh")
    L = np.column_stack([l0[r, best], l1[r, best], l2[r, best]])
    L = np.clip(L, 0.0, None)
    L /= L.sum(axis=1, keepdims=True)
    tri = ids[cand[r, best]]
    if order == 1:
        W = L
    else:
        l0_, l1_, l2_ = L.T
        W = np.column_stack([l0_ * (2 * l0_ - 1), l1_ * (2 * l1_ - 1), l2_ * (2 * l2_ - 1),
                             4 * l0_ * l1_, 4 * l1_ * l2_, 4 * l2_ * l0_])
    cols = facets[:, tri].T  # (n_points, 3 or 6)
    rows = np.repeat(r[:, None], W.shape[1], axis=1)
    P = sp.csr_matrix((W.ravel(), (rows.ravel(), cols.ravel())), shape=(s_f.size, nb.size))
    P.sum_duplicates()
    P.eliminate_zeros()
    return P


#: quadrature points per call of :func:`_transfer` in :func:`_distributed_transfer` (its
#: candidate search holds about 2 kB per point)
_TRANSFER_CHUNK = 50_000


def _distributed_transfer(doflocs, bore_nodes, facets, R, film_mesh, order) -> sp.csr_matrix:
    """Q = D^{-1} M^T (n_film_dofs x n_bore_nodes), M[i, j] = int N_i phi_j dA; see
    Housing.transfer.

    The integral is the film's quadrature (points and weights of its P1 basis); the bore's
    shape functions N_i at those points are the interpolation :func:`_transfer`. On a film
    triangle inside one bore triangle the integrand N_i phi_j is a polynomial of degree
    order + 1 (at most 3), integrated exactly by the film's default intorder 4; a film
    triangle a bore edge crosses sees a kink of N_i, integrated approximately. Each row's
    weights still sum to 1 exactly (the N_i sum to 1 at every point), and D is the film's
    lumped mass (periodic seam included: the film's element dofs wrap).
    """
    ops = film_mesh.ops
    dofs, phi_q, dx = ops.dofs, ops.phi_q, ops.dx  # (3, ne), (3, nq), (ne, nq)
    ne, nq = dx.shape
    xq, zq = film_mesh.quadrature_points()
    R_f = R if film_mesh.radius is None else float(film_mesh.radius)
    s_q = np.mod(xq / R_f, 2 * np.pi).ravel() * R  # as the dofs' (R phi) in Housing.transfer
    z_q = zq.ravel()
    # W[j, q] = phi_j(x_q) w_q: the film's side of the integral, (n_film_dofs x n_points)
    w = (phi_q[:, None, :] * dx[None, :, :]).reshape(3, ne * nq)  # (3, ne * nq)
    cols = np.arange(ne * nq)
    rows = np.repeat(dofs, nq, axis=1)  # (3, ne * nq): the dof of local function a at point q
    W = sp.csr_matrix((w.ravel(), (rows.ravel(), np.tile(cols, 3))),
                      shape=(film_mesh.n_dofs, ne * nq))
    M = sp.csr_matrix((film_mesh.n_dofs, bore_nodes.size))
    for start in range(0, ne * nq, _TRANSFER_CHUNK):
        stop = min(start + _TRANSFER_CHUNK, ne * nq)
        Nb = _transfer(doflocs, bore_nodes, facets, R, s_q[start:stop], z_q[start:stop], order,
                       what="film quadrature point")
        M = M + W[:, start:stop] @ Nb
    D = np.asarray(W.sum(axis=1)).ravel()  # int phi_j dA, the film's lumped mass
    Q = (sp.diags(1.0 / D) @ M).tocsr()
    Q.sum_duplicates()
    Q.eliminate_zeros()
    return Q
