"""Elastic structures in the film solve: the bending shaft and the housing compliance.

The structure enters the gap (docs/theory.md, "The gap"):

    gap = ... + u(phi, z) - [wX(z) cos phi + wY(z) sin phi]

with u = C r the housing's radial displacement under the nodal radial forces
r_i = int (p + p_c) phi_i dA, and w the shaft axis deflection at the film's
axial stations under the station forces F_j = -sum_{i in j} int (p + p_c) phi_i
(cos phi, sin phi) dA: w = C_s F (each plane). Both are linear in the
pressures, so their amplitudes join the journal position as global unknowns of
the film Newton (:class:`ehdfem.ehd.instant.FilmCoupling`): the shaft's 2 n_stations
deflections and the housing's k modal amplitudes of a low-rank compliance
C ~ V diag(lambda) V^T. A diagonal (thin-liner, Winkler) compliance is local and
goes into the sparse Jacobian instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .._validation import finite_array
from ..film.mesh import FilmMesh
from ..linalg.sparse import FactoredColumns, FactoredRows, ProductTerms, stack_rows


def axial_stations(mesh: FilmMesh) -> tuple[np.ndarray, np.ndarray]:
    """The film's axial node positions and each dof's station index.

    Returns
    -------
    z_stations : ndarray, shape (n_stations,)
        Sorted axial positions, m.
    station_of_dof : ndarray of int, shape (n_dofs,)
    """
    z = mesh.z
    zs = np.unique(np.round(z / mesh.width, 12)) * mesh.width
    idx = np.searchsorted(zs, z - 1e-9 * mesh.width)
    return zs, np.clip(idx, 0, zs.size - 1)


@dataclass(frozen=True, eq=False)
class ElasticModel:
    """The structural compliances seen by one film mesh.

    Parameters
    ----------
    shaft_compliance : ndarray, shape (n_stations, n_stations), optional
        Shaft axis deflection at the film's axial stations per unit point force
        at the stations, m/N (the same in both planes), e.g. from
        ``Shaft.compliance(z_stations)`` with the shaft's z origin at the bearing
        mid-plane.
    housing_modes : ndarray, shape (n_dofs, k), optional
        Orthonormal modes V of a low-rank housing compliance.
    housing_values : ndarray, shape (k,), optional
        Its eigenvalues lambda, m/N.
    housing_diagonal : ndarray, shape (n_dofs,), optional
        A diagonal (Winkler) compliance, m/N, loaded by the lumped nodal film forces
        (the film pressure times the nodal area); not with asperity contact.
    housing_residual : ndarray, shape (n_dofs,), optional
        The residual compliance of truncated housing modes, m/N: a diagonal loaded by the
        consistent nodal film forces ``M p`` (the forces the modes see), u_r = diag(r) M p
        (:func:`ehdfem.structure.compliance.residual_compliance`). It carries the film
        pressure only: the asperity load's share of it is left out (bounded by
        :meth:`StructureBlock.residual_asperity_bound`).
    mode_rtol : float
        Housing modes with an eigenvalue at or below ``mode_rtol`` times the largest are
        left out of the unknowns: round-off of the eigen-decomposition (about n eps),
        whose amplitude is zero to round-off. Default 1e-12; negative keeps every mode.
    housing_factors : tuple (sparse matrix, ndarray), optional
        ``(P, X)`` with ``housing_modes = P X`` (:attr:`~ehdfem.structure.compliance.
        LowRankCompliance.factors`: a compliance through the bore nodes): the coupling then
        applies the modes as these factors, b k + nnz(P) operations per product instead of
        n k (:class:`~ehdfem.linalg.sparse.FactoredColumns`).
    """

    shaft_compliance: np.ndarray | None = None
    housing_modes: np.ndarray | None = None
    housing_values: np.ndarray | None = None
    housing_diagonal: np.ndarray | None = None
    mode_rtol: float = 1e-12
    housing_residual: np.ndarray | None = None
    housing_factors: tuple | None = None
    #: the model's StructureBlocks, keyed by (id(mesh), clearance): built once per film
    #: mesh by StructureBlock.cached and dropped with the model
    _blocks: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.shaft_compliance is not None:
            C = finite_array("shaft_compliance", self.shaft_compliance)
            if C.ndim != 2 or C.shape[0] != C.shape[1]:
                raise ValueError(f"shaft_compliance must be square, got shape {C.shape}")
        if (self.housing_modes is None) != (self.housing_values is None):
            raise ValueError("housing_modes and housing_values go together")
        if self.housing_modes is not None:
            V = finite_array("housing_modes", self.housing_modes)
            lam = finite_array("housing_values", self.housing_values)
            if V.ndim != 2 or lam.shape != (V.shape[1],):
                raise ValueError(f"housing_modes {V.shape} and housing_values {lam.shape} do not match")
            if np.any(lam < -1e-8 * max(lam.max(), 0.0)):
                raise ValueError("housing_values must be non-negative (a compliance is positive); "
                                 f"smallest {lam.min()!r} m/N")
            # round-off of the eigen-decomposition: clip to zero
            object.__setattr__(self, "housing_values", np.maximum(lam, 0.0))
        if self.housing_factors is not None:
            if self.housing_modes is None:
                raise ValueError("housing_factors need housing_modes")
            P, X = self.housing_factors
            X = finite_array("housing_factors", X)
            if (not sp.issparse(P) or X.ndim != 2 or P.shape != (self.housing_modes.shape[0], X.shape[0])
                    or X.shape[1] != self.housing_modes.shape[1]):
                raise ValueError(f"housing_factors: P of shape {getattr(P, 'shape', None)} (sparse) and X "
                                 f"of shape {X.shape} do not give modes of shape {self.housing_modes.shape}")
        if self.housing_diagonal is not None:
            d = finite_array("housing_diagonal", self.housing_diagonal)
            if np.any(d < 0):
                raise ValueError("housing_diagonal must be non-negative")
        if self.housing_residual is not None:
            r = finite_array("housing_residual", self.housing_residual)
            if r.ndim != 1 or np.any(r < 0):
                raise ValueError(f"housing_residual must be a non-negative vector, got shape {r.shape}"
                                 f" and smallest value {r.min(initial=0.0)!r} m/N")
            if self.housing_modes is not None and r.size != self.housing_modes.shape[0]:
                raise ValueError(f"housing_residual has {r.size} entries, the housing modes "
                                 f"{self.housing_modes.shape[0]} rows")

    @classmethod
    def from_compliance(cls, compliance=None, shaft_compliance=None,
                        residual=None) -> ElasticModel:
        """From a housing compliance object of ``ehdfem.structure.compliance``
        (LowRankCompliance or DiagonalCompliance), a shaft compliance and the residual
        compliance of truncated modes (``housing_residual``, m/N)."""
        kw = {"shaft_compliance": shaft_compliance, "housing_residual": residual}
        if compliance is not None:
            if hasattr(compliance, "modes"):
                kw.update(housing_modes=compliance.modes, housing_values=compliance.values,
                          housing_factors=getattr(compliance, "factors", None))
            elif hasattr(compliance, "diagonal"):
                kw.update(housing_diagonal=compliance.diagonal)
            else:
                raise TypeError("the housing compliance must be low-rank (modes, values) or diagonal; "
                                "use Compliance.low_rank(n_modes) for a dense one")
        return cls(**kw)


class StructureBlock:
    """Gap fields and pressure-load operators of the elastic unknowns on one film mesh.

    Unknowns (all divided by the clearance c): the shaft deflections
    (wX at the stations, then wY) and the housing modal amplitudes.

    The housing modes' gap fields are the P1 interpolation of ``c V`` (nothing per
    mode is stored at the quadrature points): their Jacobian columns are one sparse
    gap Jacobian times ``c V`` and their asperity rows a product restricted to the
    dofs in contact (:meth:`contact_jacobian`). Build it with :meth:`cached` to reuse
    it across the time steps of one model and mesh.
    """

    def __init__(self, mesh: FilmMesh, model: ElasticModel, c: float):
        # (not the model itself: the model keeps its blocks, see cached())
        self.mesh, self.c = mesh, c
        ops = mesh.ops
        phin = mesh.phi
        xq, _ = mesh.quadrature_points()
        phiq = xq / mesh.radius
        n = mesh.n_dofs
        self.n_shaft = 0
        # nodal force operators: F_i = -(N p)_i - int p_c phi_i n
        cq, sq = np.cos(phiq), np.sin(phiq)
        self.Nx = ops.mass(cq)
        self.Ny = ops.mass(sq)
        self.Mc = ops.mass(np.ones_like(cq))
        self.cq, self.sq = cq, sq
        self.cos_n, self.sin_n = np.cos(phin), np.sin(phin)
        # the shaft's gap fields are (cos phi, sin phi) times the interpolation of the
        # stations' hat functions: kept as the nodal generators H = -c hat (n, n_stations)
        self.H = np.zeros((n, 0))
        if model.shaft_compliance is not None:
            zs, st = axial_stations(mesh)
            Cs = np.asarray(model.shaft_compliance, dtype=float)
            if Cs.shape[0] != zs.size:
                raise ValueError(f"shaft_compliance has {Cs.shape[0]} stations but the film has "
                                 f"{zs.size} axial node positions")
            S = sp.csr_matrix((np.ones(n), (st, np.arange(n))), shape=(zs.size, n))  # station sums
            self.S, self.Cs, self.station = S, Cs, st
            self.n_shaft = 2 * zs.size
            self.H = -c * (st[:, None] == np.arange(zs.size)[None, :]).astype(float)
            # the same as factors (the stations' indicator times -c I): the coupling's products
            self.Hop = FactoredColumns(S.T, -c * np.eye(zs.size))
        self.n_modes = 0
        self.n_modes_model = 0
        self.mode_index = np.zeros(0, dtype=int)
        if model.housing_modes is not None:
            V = np.asarray(model.housing_modes, dtype=float)
            if V.shape[0] != n:
                raise ValueError(f"housing modes have {V.shape[0]} rows, the film has {n} dofs")
            lam = np.asarray(model.housing_values, dtype=float)
            self.n_modes_model = V.shape[1]
            # modes whose eigenvalue is round-off of the eigen-decomposition (a housing
            # seen through fewer bore nodes than film dofs has C of rank n_bore) are not
            # unknowns: their amplitude is lam V^T r = 0 to round-off
            lmax = float(lam.max(initial=0.0))
            self.mode_index = np.flatnonzero(lam > model.mode_rtol * lmax) if lmax > 0 else self.mode_index
            self.V, self.lam = V[:, self.mode_index], lam[self.mode_index]
            self.n_modes = self.mode_index.size
            # the modes as an operator: V itself, or its factors P X through the bore nodes
            self.modes = self.V
            if model.housing_factors is not None:
                P, X = model.housing_factors
                self.modes = FactoredColumns(P, np.asarray(X, dtype=float)[:, self.mode_index])
            self.Vc = c * self.V if isinstance(self.modes, np.ndarray) else self.modes.scaled(c)
        self.m = self.n_shaft + self.n_modes
        self.n_full = self.n_shaft + self.n_modes_model
        self.diagonal = None if model.housing_diagonal is None else np.asarray(model.housing_diagonal)
        # the residual compliance of truncated modes: u_r = diag(r) Mc p (sparse, local)
        self.residual_operator = None
        if model.housing_residual is not None:
            r = np.asarray(model.housing_residual, dtype=float)
            if r.size != n:
                raise ValueError(f"housing_residual has {r.size} entries, the film has {n} dofs")
            self.residual_diag = r
            self.residual_operator = (sp.diags(r) @ self.Mc).tocsr()
        # dense p-coefficient of the structural residual rows (scaled by 1/c)
        blocks = []
        if self.n_shaft:
            # w_X - Cs S F_X = 0 with F_X = -Nx p - fc_X: coefficient of p is +Cs S Nx, kept
            # as its factors (Cs / c, the sparse station sums S Nx)
            blocks.append(FactoredRows(self.Cs / c, self.S @ self.Nx))
            blocks.append(FactoredRows(self.Cs / c, self.S @ self.Ny))
        factored = None
        self._modes_rows = None  # -(lam / c) X^T, the modes' rows' dense factor (factored modes)
        if self.n_modes:
            # a - lam V^T r = 0 with r = Mc p + int p_c phi: coefficient of p is -lam V^T Mc
            # (Mc is symmetric: V^T Mc = (Mc V)^T); with V = P X: -(lam / c) X^T (P^T Mc)
            if isinstance(self.modes, np.ndarray):
                blocks.append(-(self.lam[:, None] * (self.Mc @ self.V).T) / c)
            else:
                factored = FactoredRows(-(self.lam[:, None] / c) * self.modes.X.T,
                                        (self.modes.PT @ self.Mc).tocsr())
                self._modes_rows = factored.L
        if factored is not None:
            blocks.append(factored)
        self.Ap = stack_rows(blocks) if blocks else np.zeros((0, n))

    @classmethod
    def cached(cls, mesh: FilmMesh, model: ElasticModel, c: float) -> StructureBlock:
        """The block of ``model`` on ``mesh``, built once and reused (its arrays are read only)."""
        store = model._blocks
        key = (id(mesh), float(c))
        blk = store.get(key)
        if blk is None or blk.mesh is not mesh:
            blk = cls(mesh, model, c)
            store[key] = blk
        return blk

    def expand(self, y) -> np.ndarray:
        """The model's unknowns (shaft, then every mode of the model) from the block's
        (shaft, then the kept modes); the dropped modes' amplitudes are zero."""
        y = np.asarray(y, dtype=float)
        if self.m == self.n_full:
            return y.copy()
        full = np.zeros(self.n_full)
        full[:self.n_shaft] = y[:self.n_shaft]
        full[self.n_shaft + self.mode_index] = y[self.n_shaft:]
        return full

    def reduce(self, y) -> np.ndarray:
        """The block's unknowns from the model's (or from the block's: returned as they are)."""
        y = np.asarray(y, dtype=float)
        if y.shape == (self.m,):
            return y.copy()
        if y.shape != (self.n_full,):
            raise ValueError(f"structural unknowns of shape {y.shape} do not fit this structure "
                             f"({self.n_full} unknowns, {self.m} of them solved for)")
        return np.concatenate([y[:self.n_shaft], y[self.n_shaft + self.mode_index]])

    def gap(self, y):
        """Nodal and quadrature-point gap of the elastic unknowns y (divided by c)."""
        if self.m == 0:
            return None
        y = np.asarray(y, dtype=float)
        ns = self.n_shaft // 2
        ym = y[self.n_shaft:]
        gn = np.zeros(self.mesh.n_dofs)
        gq = np.zeros_like(self.cq)
        if ns:
            wx, wy = self.Hop @ y[:ns], self.Hop @ y[ns:self.n_shaft]
            gn = wx * self.cos_n + wy * self.sin_n
            ops = self.mesh.ops
            gq = ops.interpolate(wx) * self.cq + ops.interpolate(wy) * self.sq
        if self.n_modes:
            un = self.Vc @ ym
            gn = gn + un
            gq = gq + self.mesh.ops.interpolate(un)
        return gn, gq

    def contact_loads(self, pc_q):
        """Nodal asperity force vectors (X, Y, radial), N."""
        ops = self.mesh.ops
        return ops.load(pc_q * self.cq), ops.load(pc_q * self.sq), ops.load(pc_q)

    def residual(self, p, y, pc_q):
        """Structural residual rows (y - C F(p, p_c) / c), dimensionless."""
        if self.m == 0:
            return np.zeros(0)
        out = self.Ap @ p + y
        if pc_q is not None:
            fx, fy, fr = self.contact_loads(pc_q)
            parts = []
            if self.n_shaft:
                parts += [self.Cs @ (self.S @ fx) / self.c, self.Cs @ (self.S @ fy) / self.c]
            if self.n_modes:
                parts.append(-self.lam * self.modes_transpose(fr) / self.c)
            out = out + np.concatenate(parts)
        return out

    def modes_transpose(self, f) -> np.ndarray:
        """V^T f (the kept modes' components of nodal forces f)."""
        if isinstance(self.modes, np.ndarray):
            return self.V.T @ f
        return self.modes.rmatvec(f)

    def column_groups(self, offset: int = 0) -> list:
        """The structure's unknowns as gap generators: (weight name, column indices, G)
        with the gap field of column k ``a . interp(G[:, k])`` at the quadrature points
        and ``a G[:, k]`` at the dofs; a = cos phi ("cos") or sin phi ("sin") for the
        shaft's X and Y deflections, 1 ("one") for the housing modes (G = c V).
        ``offset``: the column of the first structural unknown."""
        ns = self.n_shaft // 2
        out = []
        if ns:
            out += [("cos", offset + np.arange(ns), self.Hop), ("sin", offset + ns + np.arange(ns), self.Hop)]
        if self.n_modes:
            out.append(("one", offset + self.n_shaft + np.arange(self.n_modes), self.Vc))
        return out

    @property
    def shaft_fields_n(self):
        """Nodal gap fields of the shaft's unknowns, (n_shaft, n_dofs), m (for checks)."""
        return np.concatenate([(self.H * self.cos_n[:, None]).T, (self.H * self.sin_n[:, None]).T])

    @property
    def shaft_fields_q(self):
        """Quadrature-point gap fields of the shaft's unknowns, (n_shaft, ne, nq), m."""
        ops = self.mesh.ops
        hq = np.array([ops.interpolate(h) for h in self.H.T]).reshape((-1,) + self.cq.shape)
        return np.concatenate([hq * self.cq, hq * self.sq])

    def contact_jacobian(self, dpc_q, groups, n_columns, offset: int = 0, lazy: bool = False):
        """d(structural rows)/d(unknowns) through p_c, shape (m, n_columns).

        Parameters
        ----------
        dpc_q : ndarray, shape (n_elements, n_quad)
            d p_c / d gap at the quadrature points, Pa/m.
        groups : list
            The unknowns as gap generators (name, columns, G), as from
            :meth:`column_groups` (the coupling adds the journal position's).
        n_columns : int
            All the coupling's unknowns.
        offset : int
            Row of the first structural row in the terms of ``lazy`` (ignored otherwise).
        lazy : bool
            Return the block's terms ``(rows, U, M, cols, W)`` for
            :class:`~ehdfem.linalg.sparse.ProductTerms` (rows shifted by ``offset``) instead
            of the dense matrix: U the rows' load functionals on the dofs in contact, M the
            contact's weighted mass matrix there, W the generators on those dofs. A product
            with a vector then costs (m + n_columns) d instead of m n_columns.

        Notes
        -----
        A column's asperity loads are weighted mass matrices times its generator,
        ``int phi_i d p_c (n a) phi_j G_jk``; they are nonzero only on the dofs of the
        elements in contact, to which the products are restricted. Greenwood-Tripp's
        Gaussian tail makes d p_c / d gap non-zero everywhere: elements below 1e-10 of
        its peak are left out (a relative change of the Newton matrix at round-off
        level; the residual is exact).
        """
        terms = self._contact_terms(dpc_q, groups, offset if lazy else 0)
        if lazy:
            return terms
        return ProductTerms(sp.csr_matrix((self.m, n_columns)), terms).toarray()

    def _contact_terms(self, dpc_q, groups, offset: int) -> list:
        """The contact block's (rows, U, M, cols, W) of :meth:`contact_jacobian`."""
        ops = self.mesh.ops
        amax = float(np.abs(dpc_q).max(initial=0.0))
        if amax == 0.0 or self.m == 0:
            return []
        # the mass matrices of the elements in contact only, assembled on their dofs (not
        # over the whole film and then sliced): 1.56 -> 0.72 ms on a 48 x 12 film in edge
        # contact with 28 unknowns, 6.3 -> 3.4 ms at 96 x 24 with 222
        te = np.flatnonzero(np.any(np.abs(dpc_q) > 1e-10 * amax, axis=1))
        edofs = ops.dofs[:, te]  # (3, n_touched)
        dofs, local = np.unique(edofs, return_inverse=True)
        local = local.reshape(edofs.shape)
        ri = np.broadcast_to(local[:, None, :], (3, 3, te.size)).ravel()
        ci = np.broadcast_to(local[None, :, :], (3, 3, te.size)).ravel()
        # the summed pattern once, shared by the (up to six) weighted matrices: each is
        # then one bincount into it (a COO -> CSR conversion each was 35 % of this call)
        nd = dofs.size
        keys, slot = np.unique(ri.astype(np.int64) * nd + ci, return_inverse=True)
        rows_u, cols_u = np.divmod(keys, nd)
        indptr = np.concatenate(([0], np.cumsum(np.bincount(rows_u, minlength=nd))))
        wq = dpc_q[te] * ops.dx[te]
        dirs = {"cos": self.cq[te], "sin": self.sq[te], "one": None}
        masses = {}

        def mass(a, b):  # int phi_i d p_c a b phi_j on the dofs in contact (symmetric in a, b)
            key = tuple(sorted((a, b)))
            if key not in masses:
                w = wq
                for k in key:
                    if dirs[k] is not None:
                        w = w * dirs[k]
                vals = np.bincount(slot.ravel(), weights=ops.element_mass(w).ravel(), minlength=keys.size)
                masses[key] = sp.csr_matrix((vals, cols_u, indptr), shape=(nd, nd))
            return masses[key]

        # the rows' load functionals on the contact dofs: the shaft's X and Y rows
        # Cs S F / c, the modes' -lam V^T F / c
        row_ops = []
        ns = self.n_shaft // 2
        if self.n_shaft:
            Us = np.asarray((self.S[:, dofs].T @ self.Cs.T).T) / self.c
            row_ops += [(offset + np.arange(ns), Us, "cos"), (offset + ns + np.arange(ns), Us, "sin")]
        modes_cols = None  # c V on the contact dofs: the modes' group's W
        if self.n_modes:
            if self._modes_rows is not None:
                # factored, V = P X: U = -(lam / c) X^T P[dofs]^T and W = P[dofs] (c X), so a
                # product reads the b x k factors (in the cache: the border's other products
                # read them too) and P's rows, not two d x k arrays of their own
                Pd = self.modes.P[dofs]
                U = FactoredRows(self._modes_rows, Pd.T.tocsr())
                modes_cols = FactoredColumns(Pd, self.Vc.X)
            else:
                modes_d = self.modes[dofs]  # V on the contact dofs: the rows' U and the modes' W
                U = -(self.lam[:, None] / self.c) * modes_d.T
                modes_cols = self.c * modes_d
            row_ops.append((offset + self.n_shaft + np.arange(self.n_modes), U, "one"))
        terms = []
        for name, cols, G in groups:
            Gs = modes_cols if modes_cols is not None and G is self.Vc else G[dofs]
            for rows, U, direction in row_ops:
                terms.append((rows, U, mass(name, direction), cols, Gs))
        return terms

    def residual_displacement(self, p):
        """The residual compliance's radial displacement under the film pressure ``p``, m
        (None without one)."""
        if self.residual_operator is None:
            return None
        return self.residual_operator @ np.asarray(p, dtype=float)

    def residual_asperity_bound(self, pc_q):
        """The largest displacement the residual compliance would add under the asperity
        load (which it does not carry), m: max_i r_i (int p_c phi_i). 0 without one."""
        if self.residual_operator is None or pc_q is None:
            return 0.0
        return float(np.max(self.residual_diag * self.contact_loads(pc_q)[2], initial=0.0))

    def deflection(self, y):
        """(wX, wY) at the stations, m (zeros without a shaft)."""
        if not self.n_shaft:
            return None
        ns = self.n_shaft // 2
        return self.c * y[:ns], self.c * y[ns:self.n_shaft]

    def displacement(self, y, p=None):
        """Housing radial displacement at the dofs, m (None without housing modes): the
        modes' under the unknowns ``y``, and with the film pressure ``p`` the residual
        compliance's too (:meth:`residual_displacement`)."""
        if not self.n_modes_model:
            return None
        if not self.n_modes:
            u = np.zeros(self.mesh.n_dofs)
        else:
            u = self.c * (self.modes @ np.asarray(y)[self.n_shaft:self.m])
        if p is not None and self.residual_operator is not None:
            u = u + self.residual_displacement(p)
        return u


def shaft_elastic(mesh: FilmMesh, shaft, housing=None, residual=None) -> ElasticModel:
    """The ElasticModel of a Timoshenko shaft (and optionally a housing compliance) on a film.

    Parameters
    ----------
    shaft : ehdfem.structure.shaft.Shaft
        With its z origin at the bearing mid-plane.
    housing : LowRankCompliance or DiagonalCompliance, optional
    residual : ndarray, shape (n_dofs,), optional
        The residual compliance of truncated housing modes, m/N (``housing_residual``).
    """
    zs, _ = axial_stations(mesh)
    Cs = shaft.with_stations(zs).compliance(zs) if hasattr(shaft, "with_stations") else \
        shaft.compliance(zs)
    base = ElasticModel.from_compliance(housing, shaft_compliance=Cs, residual=residual)
    return base
