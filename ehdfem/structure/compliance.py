"""Compliance of the bearing shell and housing at the film dofs (docs/structures.md).

The compliance C (n_film x n_film) maps radial nodal forces at the film dofs
(N, positive pushing the shell outwards: film pressure times nodal area,
``p * film_mesh.lumped_mass()``) to the radial displacement of the bore at the
film dofs (m, positive outwards, so pressure opens the gap):

    u = C f,    C = B S B^T,    B = P N

with S the static flexibility of the housing (supports and inertia relief,
:class:`~ehdfem.structure.housing.StaticSolver`), N the radial components at
the bore nodes and P the transfer from bore nodes to film dofs
(:meth:`~ehdfem.structure.housing.Housing.transfer`: interpolation for the
housing's ``load_transfer = "nodal"``, the lumped L2 projection for
``"distributed"``). The stiffness is
factorised once and all right-hand sides are solved in blocks, on whichever
side is smaller: the film dofs (C = B (S B^T)) or the bore nodes
(S_b = N S N^T, then C = P S_b P^T).

The models here, all with ``apply(f)`` and ``matrix``:

============================  ==================================================
:class:`Compliance`           dense C of a 3-D housing, checked and cached
:class:`FactoredCompliance`   C = P S_b P^T kept factored (a film finer than the bore)
:class:`LowRankCompliance`    C ~ V diag(lam) V^T, from the eigen-decomposition or
                              a randomised Nystrom range finder (few solves)
:class:`CirculantCompliance`  block-circulant C of an axisymmetric housing,
                              applied by FFT
:class:`DiagonalCompliance`   thin-liner Winkler model, u = k p
============================  ==================================================

:func:`residual_compliance` is the local (diagonal) compliance a truncated
eigen-decomposition leaves out, carried next to the modes.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from dataclasses import dataclass, field, replace
from functools import cached_property
from os import PathLike
from pathlib import Path

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, eigsh

from .._validation import choice, finite_array, positive
from ..linalg.memory import check_memory, compliance_memory, housing_memory, setup_phase
from ..linalg.ordering import OrderedLU, nested_dissection
from ..linalg.settings import MemorySettings
from ..linalg.threads import solve_columns, solve_threads
from .housing import Housing, blas_threads

logger = logging.getLogger(__name__)

#: a factored compliance keeps its modes' bore coefficients X (V = P X) where the triangular
#: factor R of the transfer P (P = Q R) has no pivot below FACTOR_MIN_PIVOT of the largest and
#: the modes P X are orthonormal (Cholesky route) or meet Q U (QR route) to FACTOR_TOL (the
#: rod's bore: pivots within a factor 16; V^T V = I to 3e-15, P X = Q U to 1.7e-15)
FACTOR_MIN_PIVOT = 1e-8
FACTOR_TOL = 1e-12

__all__ = [
    "CirculantCompliance",
    "Compliance",
    "DiagonalCompliance",
    "FactoredCompliance",
    "LowRankCompliance",
    "compliance_key",
    "compliance_matrix",
    "default_cache_dir",
    "diagonal_compliance",
    "RESIDUALS",
    "randomized_low_rank",
    "residual_compliance",
    "ring_compliance",
    "winkler_stiffness",
]

#: bump when the meaning of a cached matrix changes
_CACHE_VERSION = "ehdfem.compliance/2"


def _as_forces(f, n):
    f = np.asarray(f, dtype=float)
    if f.shape[0] != n:
        raise ValueError(f"f must have {n} rows (film dofs), got shape {f.shape}")
    return f


@dataclass(frozen=True)
class BuildInfo:
    """How a compliance was built: sizes and wall-clock times (s)."""

    n_dofs: int = 0
    n_bore_nodes: int = 0
    n_film_dofs: int = 0
    n_solves: int = 0
    route: str = ""
    assemble_time: float = 0.0
    factorize_time: float = 0.0
    solve_time: float = 0.0
    check_time: float = 0.0
    from_cache: bool = False
    #: "trailing": one factorisation with the loaded dofs ordered last, C from its trailing
    #: block (:func:`_trailing_compliance`); "solves": one solve per right-hand side
    elimination: str = "solves"


@dataclass(frozen=True, eq=False)
class LowRankCompliance:
    """C ~ V diag(values) V^T with orthonormal V.

    Attributes
    ----------
    modes : ndarray, shape (n_film, k)
        Orthonormal modes.
    values : ndarray, shape (k,)
        Eigenvalues, descending, m/N.
    error : float
        Relative truncation error in the spectral norm, ||C - C_k||_2 / ||C||_2
        (exact from the eigen-decomposition; an estimate from random probes
        for the randomised form).
    build_time : float
        Wall-clock time to build it, s.
    factors : tuple (scipy.sparse.csr_matrix, ndarray) or None
        ``(P, X)`` with ``modes = P X`` to round-off, where the compliance comes through the
        bore nodes (:class:`FactoredCompliance`): the sparse film-from-bore transfer P
        (n_film x n_bore) and the modes' bore coefficients X (n_bore x k). The coupling's
        products with the modes then cost n_bore k instead of n_film k
        (:class:`~ehdfem.linalg.sparse.FactoredColumns`). None otherwise.
    """

    modes: np.ndarray
    values: np.ndarray
    error: float
    build_time: float = 0.0
    method: str = "eigh"
    factors: tuple | None = None

    @property
    def n(self) -> int:
        return self.modes.shape[0]

    @property
    def n_modes(self) -> int:
        return self.values.size

    @property
    def matrix(self) -> np.ndarray:
        """The dense low-rank matrix, m/N."""
        return (self.modes * self.values) @ self.modes.T

    def apply(self, f: np.ndarray) -> np.ndarray:
        """Radial displacement (m) at the film dofs for radial nodal forces ``f`` (N)."""
        f = _as_forces(f, self.n)
        c = self.modes.T @ f
        c = c * (self.values if f.ndim == 1 else self.values[:, None])
        return self.modes @ c


@dataclass(frozen=True, eq=False, kw_only=True)
class _Checked:
    """What a built compliance carries besides its numbers: the film dofs it was built for,
    its checks, its cache identity (see :class:`Compliance`), and its truncation by the
    eigenpairs its subclass provides (``n``, ``_range_eig``, ``_eig``)."""

    x: np.ndarray
    z: np.ndarray
    symmetry_error: float
    min_eigenvalue: float
    max_eigenvalue: float
    rank: int
    key: str = ""
    info: BuildInfo = field(default_factory=BuildInfo)

    @property
    def positive_definite(self) -> bool:
        """True when the smallest eigenvalue of the symmetric part (of S_b for a compliance
        through the bore nodes) is positive."""
        return self.min_eigenvalue > 0.0

    def _pairs(self, k: int):
        """Eigenpairs holding the ``k`` largest and the (k+1)-th eigenvalue (if k < n): those
        on C's range where they do (:attr:`_range_eig`), else the full decomposition."""
        w, V = self._range_eig
        return (w, V) if k < w.size or w.size == self.n else self._eig

    def low_rank(self, n_modes: int) -> LowRankCompliance:
        """Truncated eigen-decomposition with ``n_modes`` modes.

        The reported ``error`` is lam_{k+1} / lam_1, the exact relative error in
        the spectral norm. The eigenpairs are computed on the first call and
        reused: on C's range where C is rank-deficient enough (:attr:`_range_eig`;
        up to rank + 16 modes), else (or for more modes) the full dense
        eigen-decomposition (O(n^3)). A :class:`FactoredCompliance` keeps at most its
        rank: the other eigenvalues are zero.
        """
        k = int(n_modes)
        if not (1 <= k <= self.n):
            raise ValueError(f"n_modes must lie in [1, {self.n}], got {n_modes!r}")
        t0 = time.perf_counter()
        w, V = self._pairs(k)
        kept = min(k, V.shape[1])  # beyond a factored C's rank the eigenvalues are zero
        err = float(max(w[kept], 0.0) / w[0]) if kept < w.size else 0.0
        return LowRankCompliance(modes=V[:, :kept].copy(), values=w[:kept].copy(), error=err,
                                 build_time=time.perf_counter() - t0, method="eigh")

    def modes_for(self, rtol: float) -> int:
        """Smallest number of modes whose spectral truncation error is below ``rtol``."""
        def first_below(w):
            below = np.flatnonzero(np.maximum(w, 0.0) / w[0] < rtol)
            return int(below[0]) if below.size else None

        w, _ = self._range_eig
        k = first_below(w)
        if k is None and w.size < self.n:  # every pair on the range above rtol
            k = first_below(self._eig[0])
        return self.n if k is None else k


@dataclass(frozen=True, eq=False, kw_only=True)
class Compliance(_Checked):
    """Dense compliance of a housing at the film dofs, u = C f.

    Attributes
    ----------
    matrix : ndarray, shape (n_film, n_film)
        The symmetrised compliance, m/N.
    x, z : ndarray, shape (n_film,)
        Film dof coordinates it was built for, m.
    symmetry_error : float
        ||C - C^T||_F / ||C||_F of the computed matrix before symmetrisation.
    min_eigenvalue : float
        Smallest eigenvalue of the symmetric part, m/N. When C is computed
        through the bore nodes (route "bore", the film having more dofs than
        the bore has nodes), C = P S_b P^T has rank n_bore_nodes by construction
        and this is the smallest eigenvalue of S_b (which must be > 0).
    max_eigenvalue : float
        Largest eigenvalue of C (= ||C||_2), m/N.
    rank : int
        min(n_film, n_bore_nodes): the rank C has when the housing is well posed.
    key : str
        SHA-256 content hash (the cache key).
    info : BuildInfo
    """

    matrix: np.ndarray

    @property
    def n(self) -> int:
        return self.matrix.shape[0]

    def apply(self, f: np.ndarray) -> np.ndarray:
        """Radial displacement (m) at the film dofs for radial nodal forces ``f`` (N).

        ``f`` has shape (n_film,) or (n_film, m).
        """
        return self.matrix @ _as_forces(f, self.n)

    def diagonal(self) -> np.ndarray:
        """C's diagonal, m/N: the response at each film dof to its own point force."""
        return np.diagonal(self.matrix).copy()

    @cached_property
    def _eig(self):
        # the full eigen-decomposition, computed once on first use (descending order);
        # on the BLAS pool in effect, one thread by default (ehdfem run --blas-threads):
        # with other processes on the 2 cores, OpenBLAS's threads made a 3720 x 3720 eigh
        # 3x and a 432 x 432 one 100x slower (measured)
        with blas_threads(solve_threads()):
            w, V = np.linalg.eigh(self.matrix)
        return w[::-1].copy(), V[:, ::-1].copy()

    @cached_property
    def _range_eig(self):
        """The eigenpairs of C on its range, descending: ``rank + RANGE_OVERSAMPLING`` of
        them where that is under half the film dofs, else all (:attr:`_eig`).

        A compliance through the bore nodes, C = P S_b P^T, has rank ``rank`` = n_bore_nodes
        below n_film, so its range is spanned by C Omega for any n x (rank + p) Omega of
        full rank (Gaussian: with probability one), to round-off: an orthonormal basis Q of
        it, the eigen-decomposition of Q^T C Q (rank + p square) and Q U are then the
        eigenpairs of C, not an approximation. Two products with C (4 n^2 (rank + p) flops)
        in place of the O(n^3) dense eigh: on a 192 x 48 film of the rod (9408 dofs, rank
        380), 147 s of eigh. The p surplus pairs have eigenvalues at round-off."""
        n, k = self.n, int(self.rank) + RANGE_OVERSAMPLING
        if k >= 0.5 * n:
            return self._eig
        with blas_threads(solve_threads()):  # as in _eig
            omega = np.random.default_rng(0).standard_normal((n, k))
            Q, _ = np.linalg.qr(self.matrix @ omega)
            B = Q.T @ (self.matrix @ Q)
            w, U = np.linalg.eigh(0.5 * (B + B.T))
        return w[::-1].copy(), Q @ U[:, ::-1]


#: surplus probes of the range of a rank-deficient compliance (Compliance._range_eig)
RANGE_OVERSAMPLING = 16


@dataclass(frozen=True, eq=False, kw_only=True)
class FactoredCompliance(_Checked):
    """A compliance through the bore nodes kept as its factors, C = P S_b P^T.

    Where the film has more dofs than the bore has nodes (the "bore" route of
    :func:`compliance_matrix`), C has rank n_bore_nodes and is the product of the sparse
    transfer P (n_film x n_bore) and the dense bore compliance S_b (n_bore x n_bore). Kept
    so, it costs n_film n_bore of memory instead of n_film^2 (on a 256 x 96 film of the
    rod: 0.23 GB against 4.9 GB for C alone), and its eigenpairs follow from a QR
    factorisation of P, P = Q R: the eigen-decomposition of the small R S_b R^T = U L U^T
    gives C = (Q U) L (Q U)^T exactly, with Q U = P (R^-1 U). R is the Cholesky factor of
    the sparse P^T P where the modes come out orthonormal to round-off (n_bore^3
    operations), else that of the dense QR of P (n_film n_bore^2, against the
    4 n_film^2 (n_bore + 16) of the dense route's range probes). ``matrix`` is formed on
    first use (the symmetrised P S_b P^T of the dense route).

    Attributes
    ----------
    transfer : scipy.sparse.csr_matrix, shape (n_film, n_bore)
        P (:meth:`~ehdfem.structure.housing.Housing.transfer`).
    bore : ndarray, shape (n_bore, n_bore)
        The symmetrised bore compliance S_b, m/N.
    x, z, symmetry_error, min_eigenvalue, max_eigenvalue, rank, key, info
        As for :class:`Compliance` (``symmetry_error`` and ``min_eigenvalue`` those of S_b).
    """

    transfer: sp.csr_matrix
    bore: np.ndarray

    @property
    def n(self) -> int:
        return self.transfer.shape[0]

    @cached_property
    def matrix(self) -> np.ndarray:
        P, S = self.transfer, self.bore
        C = np.asarray(P @ (P @ S).T).T
        return 0.5 * (C + C.T)

    def apply(self, f: np.ndarray) -> np.ndarray:
        f = _as_forces(f, self.n)
        P = self.transfer
        return P @ (self.bore @ (P.T @ f))

    def diagonal(self) -> np.ndarray:
        P = self.transfer
        return np.asarray(P.multiply(P @ self.bore).sum(axis=1)).ravel()

    @cached_property
    def _range_eig(self):
        """All ``rank`` eigenpairs of C on its range, descending, from P = Q R; the
        eigenvalues beyond them are exactly zero."""
        w, V, _ = self._range_factors
        return w, V

    @cached_property
    def _range_factors(self):
        """(eigenvalues, eigenvectors V = Q U, their bore coefficients X = R^-1 U with
        V = P X, or None where R is too ill-conditioned for that to hold to round-off),
        from P = Q R: R by the Cholesky factor of P^T P where that holds to round-off
        (:meth:`_cholesky_range_factors`), else by the dense QR of P."""
        with blas_threads(solve_threads()):
            out = self._cholesky_range_factors()
            return out if out is not None else self._qr_range_factors()

    @staticmethod
    def _pivots_hold(R) -> bool:
        """Whether no pivot of the triangular R is below FACTOR_MIN_PIVOT of the largest."""
        d = np.abs(np.diagonal(R))
        return bool(d.size and d.min() > FACTOR_MIN_PIVOT * d.max())

    def _range_decomposition(self, R):
        """(w descending, U) of R S R^T, C's eigen-decomposition on its range."""
        M = R @ self.bore @ R.T
        w, U = np.linalg.eigh(0.5 * (M + M.T))
        return w[::-1], U[:, ::-1]

    def _cholesky_range_factors(self):
        """The range's factors from R^T R = P^T P (Cholesky QR: Q = P R^-1 is never formed,
        V = P X): P^T P is as sparse as the bore's node graph and its factor costs a few
        per cent of the dense QR and of the product Q U (measured on the rod's bore, 6 272 x
        1 140: 0.5 s against 2.6 s). Its loss of orthogonality grows with cond(R)^2, so V's
        is measured (V^T V = X^T (P^T P) X): None where a pivot of R is below
        FACTOR_MIN_PIVOT of the largest, P^T P is not numerically positive definite or V^T V
        misses I by more than FACTOR_TOL."""
        P = self.transfer
        G = (P.T @ P).toarray()
        try:
            R = sla.cholesky(G, lower=False, check_finite=False)
        except np.linalg.LinAlgError:
            return None
        if not self._pivots_hold(R):
            return None
        w, U = self._range_decomposition(R)
        X = sla.solve_triangular(R, U, check_finite=False)
        E = X.T @ (G @ X)
        E[np.diag_indices_from(E)] -= 1.0
        err = float(np.abs(E).max(initial=0.0))
        if not err <= FACTOR_TOL:
            logger.debug("the Cholesky QR of the transfer loses orthogonality (%.2e): by the dense QR", err)
            return None
        return np.maximum(w, 0.0), P @ X, X

    def _qr_range_factors(self):
        """The range's factors from the dense QR of P (V = Q U; X where it meets V)."""
        Q, R = np.linalg.qr(self.transfer.toarray())
        w, U = self._range_decomposition(R)
        V = Q @ U
        X = None
        if self._pivots_hold(R):
            X = sla.solve_triangular(R, U, check_finite=False)
            err = float(np.abs(self.transfer @ X - V).max()) / max(float(np.abs(V).max()), 1e-300)
            if not err <= FACTOR_TOL:
                logger.debug("the modes' bore coefficients miss P X = V by %.2e: not kept", err)
                X = None
        return np.maximum(w, 0.0), V, X

    def low_rank(self, n_modes: int) -> LowRankCompliance:
        """As :meth:`Compliance.low_rank`, with the modes' factors ``(P, X)`` (V = P X) where
        they hold to round-off (:attr:`LowRankCompliance.factors`)."""
        low = super().low_rank(n_modes)
        w, V, X = self._range_factors
        k = low.n_modes
        if X is None or k > V.shape[1] or low.modes.shape[1] != k:
            return low
        return replace(low, factors=(self.transfer, X[:, :k].copy()))

    @cached_property
    def _eig(self):
        """All n eigenvalues (zero beyond the rank) and the rank's eigenvectors."""
        w, V = self._range_eig
        return np.concatenate([w, np.zeros(self.n - w.size)]), V


@dataclass(frozen=True, eq=False)
class DiagonalCompliance:
    """A local (Winkler) compliance: u_i = diagonal_i f_i.

    Attributes
    ----------
    diagonal : ndarray, shape (n_film,)
        m/N.
    """

    diagonal: np.ndarray

    @property
    def n(self) -> int:
        return self.diagonal.size

    @property
    def matrix(self) -> np.ndarray:
        return np.diag(self.diagonal)

    def apply(self, f: np.ndarray) -> np.ndarray:
        f = _as_forces(f, self.n)
        return self.diagonal * f if f.ndim == 1 else self.diagonal[:, None] * f


def winkler_stiffness(thickness: float, E: float, nu: float) -> float:
    """Displacement per unit pressure of a thin liner on a rigid back, m/Pa.

    k = t (1 + nu) (1 - 2 nu) / (E (1 - nu)): the constrained (oedometric)
    compression of a layer of thickness t under a normal pressure.
    """
    t = positive("thickness", thickness)
    E = positive("E", E)
    nu = float(nu)
    if not (-1.0 < nu < 0.5):
        raise ValueError(f"nu must lie in (-1, 0.5), got {nu!r}")
    return t * (1 + nu) * (1 - 2 * nu) / (E * (1 - nu))


def diagonal_compliance(film_mesh, thickness: float, E: float, nu: float) -> DiagonalCompliance:
    """The thin-liner Winkler model as a compliance on nodal forces.

    u = k p with k from :func:`winkler_stiffness`; a nodal force f_i = p_i A_i
    (A_i the nodal area, ``film_mesh.lumped_mass()``) gives u_i = k f_i / A_i.

    Parameters
    ----------
    film_mesh : FilmMesh
    thickness : float
        Liner thickness, m.
    E : float
        Young's modulus of the liner, Pa.
    nu : float
        Poisson's ratio of the liner.
    """
    k = winkler_stiffness(thickness, E, nu)
    return DiagonalCompliance(diagonal=k / np.asarray(film_mesh.lumped_mass(), dtype=float))


#: the residual compliances of truncated modes (:func:`residual_compliance`)
RESIDUALS = ("none", "diagonal", "lumped")


def residual_compliance(C, low: LowRankCompliance, kind: str, areas=None) -> np.ndarray | None:
    """The local compliance the truncated modes leave out, as a diagonal, m/N.

    The residual R = C - V_k diag(lam_k) V_k^T is what the ``k`` kept eigen-modes
    (``low``, from ``C.low_rank(k)``) miss: the high-index modes, short-wave and local.
    Carried as a diagonal loaded by the nodal forces f (u_r,i = r_i f_i):

    * ``"diagonal"``: r_i = R_ii = C_ii - sum_k lam_k V_ik^2, the response at a node to
      its own point force;
    * ``"lumped"``: r_i = (R A)_i / A_i, the response to a locally uniform pressure per
      unit nodal force (A the nodal areas ``areas``; on a uniform mesh, or without
      ``areas``, the row sums sum_j R_ij), clipped at 0: the film pressure is smooth at
      the residual modes' wavelengths, so the whole row answers it, not its diagonal alone;
    * ``"none"``: None.

    Parameters
    ----------
    C : Compliance
        The dense compliance.
    low : LowRankCompliance
        Its truncation (orthonormal modes, eigenvalues).
    kind : str
        One of :data:`RESIDUALS`.
    areas : ndarray, shape (n,), optional
        The nodal areas (``film_mesh.lumped_mass()``), m^2, for ``"lumped"``.
    """
    choice("kind", kind, RESIDUALS)
    if kind == "none":
        return None
    n = C.n
    V, lam = np.asarray(low.modes, dtype=float), np.asarray(low.values, dtype=float)
    if V.shape[0] != n:
        raise ValueError(f"low has {V.shape[0]} rows, C {n}")
    if kind == "diagonal":
        r = C.diagonal() - np.einsum("ik,k,ik->i", V, lam, V)
    else:
        w = np.ones(n) if areas is None else finite_array("areas", areas, (n,))
        if np.any(w <= 0):
            raise ValueError(f"areas must be positive, smallest {w.min()!r} m^2")
        r = (C.apply(w) - V @ (lam * (V.T @ w))) / w
    return np.maximum(r, 0.0)


# ----------------------------------------------------------------------------- cache


def default_cache_dir() -> Path:
    """``$EHDFEM_CACHE`` if set, else ``~/.cache/ehdfem``."""
    env = os.environ.get("EHDFEM_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "ehdfem"


def compliance_key(housing: Housing, film_mesh) -> str:
    """SHA-256 of the housing (mesh, materials, supports, order, load transfer) and the film
    dof coordinates.

    The load transfer enters through :meth:`~ehdfem.structure.housing.Housing.fingerprint`:
    a "nodal" and a "distributed" compliance of the same housing and film never share a
    cache entry (the "nodal" key is the one of before the option existed).
    """
    h = hashlib.sha256()
    h.update(_CACHE_VERSION.encode())
    h.update(housing.fingerprint().encode())
    h.update(np.ascontiguousarray(film_mesh.x, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(film_mesh.z, dtype="<f8").tobytes())
    h.update(repr(float(film_mesh.radius)).encode())
    return h.hexdigest()


def _cache_path(cache_dir, key):
    return Path(cache_dir) / f"compliance-{key}.npz"


def _save(path: Path, c: Compliance):
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    meta = {k: getattr(c.info, k) for k in BuildInfo.__dataclass_fields__}
    if isinstance(c, FactoredCompliance):
        P = sp.csr_matrix(c.transfer)
        arrays = {"bore": c.bore, "P_data": P.data, "P_indices": P.indices,
                  "P_indptr": P.indptr, "P_shape": np.array(P.shape)}
    else:
        arrays = {"matrix": c.matrix}
    with open(tmp, "wb") as fh:
        np.savez(fh, **arrays, x=c.x, z=c.z,
                 scalars=np.array([c.symmetry_error, c.min_eigenvalue, c.max_eigenvalue, c.rank]),
                 meta=np.array(json.dumps(meta)))
    os.replace(tmp, path)  # atomic: a reader never sees half a file


def _load(path: Path, key: str) -> Compliance | None:
    try:
        with np.load(path, allow_pickle=False) as d:
            s = d["scalars"]
            meta = json.loads(str(d["meta"]))
            meta["from_cache"] = True
            common = {"x": d["x"], "z": d["z"], "symmetry_error": float(s[0]),
                      "min_eigenvalue": float(s[1]), "max_eigenvalue": float(s[2]),
                      "rank": int(s[3]), "key": key, "info": BuildInfo(**meta)}
            if "bore" in d.files:
                P = sp.csr_matrix((d["P_data"], d["P_indices"], d["P_indptr"]),
                                  shape=tuple(int(v) for v in d["P_shape"]))
                return FactoredCompliance(transfer=P, bore=d["bore"], **common)
            return Compliance(matrix=d["matrix"], **common)
    except (OSError, KeyError, ValueError, TypeError) as exc:
        logger.warning("ignoring unreadable compliance cache %s (%s)", path, exc)
        return None


# ----------------------------------------------------------------------------- building


def _solve_blocks(solver, B_T: sp.spmatrix, B: sp.spmatrix, block_size: int,
                  n_threads: int = 1) -> np.ndarray:
    """B S B_T, solving the columns of B_T in blocks; B (m x n_dofs), B_T (n_dofs x q).

    With ``n_threads`` > 1 each block holds ``n_threads`` times ``block_size`` columns,
    shared out to the threads by :func:`ehdfem.linalg.threads.solve_columns` (each part
    on a one-thread BLAS).
    """
    B_T = sp.csc_matrix(B_T)
    q = B_T.shape[1]
    out = np.empty((B.shape[0], q))
    # about ten progress lines for the long builds (many right-hand sides), none for small ones
    level = logging.INFO if q * B.shape[0] >= 10**8 else logging.DEBUG
    n_threads = max(1, int(n_threads))
    step = block_size * n_threads
    every = max(step, -(-q // 10))
    # solve_columns sets the BLAS limit once around its threads (threadpoolctl's limits are
    # process-wide: a per-solve limit entered and left by each thread would undo another's)
    solve = solver.solve if n_threads == 1 else replace(solver, blas_threads=None).solve
    t0 = time.perf_counter()
    for s in range(0, q, step):
        F = B_T[:, s:s + step].toarray()
        out[:, s:s + step] = B @ solve_columns(solve, F, n_threads)
        done = min(s + step, q)
        if done % every < step or done == q:
            logger.log(level, "compliance: %d of %d right-hand sides solved (%.1f s)", done, q,
                       time.perf_counter() - t0)
    return out


#: the trailing-block elimination serves where the loaded dofs are at most this many (its
#: dense trailing block, n^2 doubles twice and 2/3 n^3 operations in the factorisation; the
#: main job's rod: 2 280 dofs)
TRAILING_MAX_DOFS = 6000


def _trailing_applies(housing: Housing, B: sp.spmatrix) -> bool:
    """Whether :func:`_trailing_compliance` serves ``B K^-1 B^T``: supports that hold every
    rigid mode (no inertia relief: the solve is then K_ff^-1 alone) and at most
    :data:`TRAILING_MAX_DOFS` loaded dofs."""
    if housing.free_modes.shape[1] > 0:
        return False
    loaded = np.unique(sp.csr_matrix(B).indices)
    return 0 < loaded.size <= TRAILING_MAX_DOFS


def _loaded_free_dofs(housing: Housing, B: sp.spmatrix) -> tuple[sp.csr_matrix, np.ndarray]:
    """B's columns at the housing's free dofs, and the free dofs (in their numbering) that B
    loads."""
    Bf = sp.csr_matrix(B)[:, housing.free_dofs]
    return Bf, np.unique(Bf.indices)


def _trailing_compliance(housing: Housing, Bf: sp.csr_matrix, loaded: np.ndarray,
                         n_blas_threads: int | None):
    """``B K_ff^-1 B^T`` from one factorisation, the dofs that B loads ordered last.

    With the free dofs ordered (interior in nested dissection, then the b loaded ones)
    and K = L U, diagonal pivots, the trailing b x b blocks L_bb U_bb are the LU of the
    Schur complement of the interior, and (K^-1)_bb = (L_bb U_bb)^-1: B K^-1 B^T =
    B_b U_bb^-1 L_bb^-1 B_b^T, two dense triangular solves of B's rows. No sparse
    right-hand side is solved. Measured on the main job's rod (51 390 free dofs, 1 140
    bore nodes on 2 280 radial dofs): the ordering and factorisation 11.9 s and the
    trailing solves 3.1 s on one thread against 7.5 s and 19.1 s (two threads) for the
    solves' route, the same S_b to 8.8e-13. ``Bf``, ``loaded``: :func:`_loaded_free_dofs`.
    Returns (B K^-1 B^T, the time after the factorisation)."""
    free = housing.free_dofs
    interior = np.setdiff1d(np.arange(free.size), loaded)
    K = housing.stiffness[free][:, free].tocsr()
    coords = housing.doflocs[:, free // 3].T
    Ki = K[interior][:, interior]
    order = interior[nested_dissection(Ki, coords[interior])] if interior.size else interior
    order = np.concatenate([order, loaded])
    with blas_threads(n_blas_threads):
        lu = OrderedLU(K, order, diag_pivot_thresh=0.0).lu  # natural order: the trailing block stays
        t2 = time.perf_counter()
        n, b = free.size, loaded.size
        if not (np.array_equal(lu.perm_r, np.arange(n)) and np.array_equal(lu.perm_c, np.arange(n))):
            raise RuntimeError("SuperLU reordered the trailing block: its factors are not those "
                               "of the loaded dofs")  # (not with diagonal pivots and NATURAL)
        L = lu.L.tocsc()[n - b:, n - b:].toarray()
        U = lu.U.tocsc()[n - b:, n - b:].toarray()
        Bb = Bf[:, loaded].toarray()
        Y = sla.solve_triangular(L, Bb.T, lower=True, unit_diagonal=True, check_finite=False)
        X = sla.solve_triangular(U, Y, lower=False, check_finite=False)
        return Bb @ X, t2


def _extreme_eigenvalues(A: np.ndarray) -> tuple[float, float]:
    """(smallest, largest) eigenvalue of a symmetric matrix, cheaply when it is SPD."""
    n = A.shape[0]
    if n <= 600:
        w = sla.eigvalsh(A)
        return float(w[0]), float(w[-1])
    lam_max = float(eigsh(A, k=1, which="LA", return_eigenvectors=False, tol=1e-8)[0])
    try:
        cf = sla.cho_factor(A, check_finite=False)
    except np.linalg.LinAlgError:
        w = sla.eigvalsh(A, subset_by_index=[0, 0])
        return float(w[0]), lam_max
    op = LinearOperator((n, n), matvec=lambda v: sla.cho_solve(cf, v, check_finite=False),
                        dtype=float)
    mu = float(eigsh(op, k=1, which="LA", return_eigenvectors=False, tol=1e-8)[0])
    return 1.0 / mu, lam_max


def _check_and_symmetrise(A, P, route):
    """The symmetrised C (film route) or S_b (bore route), the symmetry error and the
    eigenvalue bounds (see Compliance and FactoredCompliance)."""
    sym_err = float(np.linalg.norm(A - A.T) / np.linalg.norm(A))
    A = 0.5 * (A + A.T)
    lam_min, lam_max = _extreme_eigenvalues(A)
    if route == "film":
        return A, sym_err, lam_min, lam_max
    # the bore route keeps S_b (C = P S_b P^T is not formed); P is not orthogonal, so C's
    # largest eigenvalue is not S_b's: by its operator
    n = P.shape[0]
    op = LinearOperator((n, n), matvec=lambda v: P @ (A @ (P.T @ v)), dtype=float)
    lam_max = float(eigsh(op, k=1, which="LA", return_eigenvectors=False, tol=1e-8)[0])
    return A, sym_err, lam_min, lam_max


def compliance_matrix(housing: Housing, film_mesh, *, cache_dir: str | PathLike | None = None,
                      use_cache: bool = True, block_size: int = 256,
                      linear_solver=None, route: str | None = None,
                      n_blas_threads: int | None = 1, n_threads: int | None = None,
                      memory: MemorySettings | None = None) -> Compliance:
    """The compliance of a housing at the film dofs, u = C f: dense (:class:`Compliance`)
    where the film has at most as many dofs as the bore has nodes, else kept as its factors
    P S_b P^T (:class:`FactoredCompliance`, the "bore" route).

    A housing held against every rigid mode with at most :data:`TRAILING_MAX_DOFS` loaded
    dofs is factorised once with those dofs ordered last and its compliance read from the
    trailing block (:func:`_trailing_compliance`, ``info.elimination = "trailing"``);
    otherwise (or with a ``linear_solver``) the right-hand sides are solved in blocks.

    Parameters
    ----------
    housing : Housing
        From :func:`~ehdfem.structure.housing.load_housing`.
    film_mesh : FilmMesh
        The bearing film (its dofs' (phi, z) must lie on the bore).
    cache_dir : path, optional
        Where cached matrices live; default :func:`default_cache_dir`.
    use_cache : bool
        Read and write the disk cache (key: :func:`compliance_key`).
    block_size : int
        Right-hand sides per block solve (memory ~ 8 n_dofs block_size bytes).
    linear_solver : callable, optional
        Factorisation strategy for :meth:`Housing.factorize`.
    route : {"film", "bore"}, optional
        Solve one right-hand side per film dof or per bore node; default the
        fewer. Both give the same C (to round-off).
    n_blas_threads : int or None
        BLAS threads for the factorisation, solves and checks (see
        :func:`~ehdfem.structure.housing.blas_threads`); None keeps the process's.
    n_threads : int or None
        Threads sharing the right-hand sides' block solves, each on a one-thread BLAS;
        None: the size of the BLAS thread pool in effect at the call
        (:func:`ehdfem.linalg.threads.solve_threads`).
        Two threads halve the solves' time on two idle cores (the rod of the zone-resolved
        running-in by solves, 1140 of them on 51 795 dofs: 35 s on one thread; its
        trailing block takes 0.56 times the two threads' wall time on one).
    memory : MemorySettings, optional
        The memory check (None: the defaults): the route's matrices and their
        eigen-decomposition (:meth:`Compliance.low_rank`) are estimated
        (:func:`ehdfem.linalg.memory.compliance_memory`) once the transfer P is built,
        before the cache is read, and with the housing's factors
        (:func:`ehdfem.linalg.memory.housing_memory`) before the housing is factorised.

    Returns
    -------
    Compliance or FactoredCompliance
        Symmetrised; ``symmetry_error`` and the eigenvalue bounds report the
        checks. A housing whose C is not positive definite (on its rank) raises.

    Raises
    ------
    ehdfem.linalg.memory.InsufficientMemoryError
        When the route's matrices, or with them the housing's factors, would not fit in
        ``memory.fraction`` of the available memory.
    """
    if route not in (None, "film", "bore"):
        raise ValueError(f"route must be 'film', 'bore' or None, got {route!r}")
    key = compliance_key(housing, film_mesh)
    path = _cache_path(default_cache_dir() if cache_dir is None else cache_dir, key)
    t0 = time.perf_counter()
    P = housing.transfer(film_mesh)
    n_film, n_bore = P.shape
    if route is None:
        route = "film" if n_film <= n_bore else "bore"
    # the route's own size: n_film^2 (film) or n_film n_bore (bore, kept factored)
    estimate = check_memory(compliance_memory(n_film, n_bore=n_bore if route == "bore" else None),
                            memory, what="housing compliance")
    if use_cache and path.exists():
        c = _load(path, key)
        if c is not None:
            logger.info("compliance %s... read from %s", key[:12], path)
            return c
    Nr = housing.radial_operator()
    B = (P @ Nr).tocsr() if route == "film" else Nr
    n_solves = B.shape[0]
    t1 = time.perf_counter()
    threads = solve_threads(n_threads)
    trailing = linear_solver is None and _trailing_applies(housing, B)
    Bf, loaded = _loaded_free_dofs(housing, B) if trailing else (None, np.zeros(0, dtype=int))
    if linear_solver is None:  # the housing's own factors, before they are built (a
        # custom solver's memory is its own)
        columns = 0 if trailing else min(n_solves, block_size * threads)
        check_memory(replace(estimate, housing_factorization=housing_memory(
            housing.free_dofs.size, loaded.size, n_columns=columns)), memory,
            what="housing compliance")
    if trailing:
        with setup_phase(logger, "housing factorisation (the bore's dofs last)", housing.n_dofs):
            A, t2 = _trailing_compliance(housing, Bf, loaded, n_blas_threads)
    else:
        with setup_phase(logger, "housing factorisation", housing.n_dofs):
            solver = housing.factorize(linear_solver, n_blas_threads=n_blas_threads)
        t2 = time.perf_counter()
        A = _solve_blocks(solver, B.T, B, block_size, threads)
    t3 = time.perf_counter()
    with blas_threads(n_blas_threads):
        C, sym_err, lam_min, lam_max = _check_and_symmetrise(A, P, route)
    t4 = time.perf_counter()
    if sym_err > 1e-6:
        logger.warning("compliance asymmetry %.2e exceeds 1e-6", sym_err)
    # a C that is singular on some directions (a film-route C on more film dofs than bore
    # nodes by construction; film dofs that see the same bore displacements on a coarse
    # film) has eigenvalues of round-off size there, either sign (measured -3.9e-22 m/N
    # against 1e-9 on a 32 x 8 film of the rod): only a negative eigenvalue above
    # round-off of the largest means a wrong housing
    if not lam_min > -1e-10 * lam_max:
        raise ValueError(f"the compliance is not positive definite (smallest eigenvalue "
                         f"{lam_min!r} m/N): check the supports")
    info = BuildInfo(n_dofs=housing.n_dofs, n_bore_nodes=n_bore, n_film_dofs=n_film,
                     n_solves=n_solves, route=route, assemble_time=t1 - t0,
                     factorize_time=t2 - t1, solve_time=t3 - t2, check_time=t4 - t3,
                     elimination="trailing" if trailing else "solves")
    common = {"x": np.asarray(film_mesh.x, dtype=float).copy(),
              "z": np.asarray(film_mesh.z, dtype=float).copy(), "symmetry_error": sym_err,
              "min_eigenvalue": lam_min, "max_eigenvalue": lam_max,
              "rank": min(n_film, n_bore), "key": key, "info": info}
    if route == "bore":
        c = FactoredCompliance(transfer=sp.csr_matrix(P), bore=C, **common)
    else:
        c = Compliance(matrix=C, **common)
    logger.info("compliance %s...: %d dofs, %d right-hand sides (%s, %s) on %d thread(s), "
                "factorise %.2f s, solve %.2f s, asymmetry %.1e, eigenvalues [%.3e, %.3e] m/N",
                key[:12], housing.n_dofs, n_solves, route, info.elimination,
                1 if trailing else threads, info.factorize_time, info.solve_time, sym_err,
                lam_min, lam_max)
    if use_cache:
        _save(path, c)
    return c


def randomized_low_rank(housing: Housing, film_mesh, n_modes: int, *, oversampling: int = 10,
                        power_iterations: int = 0, n_probes: int = 8, seed: int = 0,
                        linear_solver=None, block_size: int = 256,
                        n_blas_threads: int | None = 1) -> LowRankCompliance:
    """Low-rank compliance from a randomised Nystrom range finder.

    Needs ``(1 + power_iterations) (n_modes + oversampling)`` solves (plus
    ``n_probes`` for the error estimate) instead of one per film dof or bore
    node: C Omega with a Gaussian Omega (orthonormalised, optionally through
    ``power_iterations`` subspace iterations Omega <- orth(C Omega)), then the
    stabilised Nystrom approximation C ~ Y (Omega^T Y)^+ Y^T
    (Tropp, Yurtsever, Udell and Cevher, SIAM J. Matrix Anal. Appl. 38, 2017,
    algorithm 3), truncated to ``n_modes``.

    Parameters
    ----------
    n_modes : int
        Rank of the result.
    oversampling : int
        Extra random vectors (improves accuracy at small cost).
    power_iterations : int
        Subspace iterations before the Nystrom step; each costs
        ``n_modes + oversampling`` more solves and sharpens a slowly decaying
        spectrum (the compliance's decays slowly, like an order -1 operator).
    n_probes : int
        Block size of the power iteration (3 steps, 4 n_probes solves) that
        estimates the relative spectral error ||C - C_k||_2 / lam_1 (from below).
    seed : int
        Seed of ``numpy.random.default_rng``.
    """
    k = int(n_modes)
    if k < 1:
        raise ValueError(f"n_modes must be >= 1, got {n_modes!r}")
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    Bm = housing.sampling_operator(film_mesh)
    n = Bm.shape[0]
    ell = min(n, k + int(oversampling))
    solver = housing.factorize(linear_solver, n_blas_threads=n_blas_threads)

    def apply(X):
        out = np.empty_like(X)
        for s in range(0, X.shape[1], block_size):
            out[:, s:s + block_size] = Bm @ solver.solve(Bm.T @ X[:, s:s + block_size])
        return out

    with blas_threads(n_blas_threads):
        V, lam, err = _nystrom(apply, rng, n, k, ell, int(power_iterations), int(n_probes))
    return LowRankCompliance(modes=V, values=lam, error=err,
                             build_time=time.perf_counter() - t0, method="nystrom")


def _nystrom(apply, rng, n, k, ell, power_iterations, n_probes):
    """Stabilised Nystrom approximation and its error estimate (see randomized_low_rank)."""
    Omega, _ = np.linalg.qr(rng.standard_normal((n, ell)))
    for _ in range(power_iterations):
        Omega, _ = np.linalg.qr(apply(Omega))
    Y = apply(Omega)
    nu = np.sqrt(n) * np.finfo(float).eps * np.linalg.norm(Y, 2)
    Yn = Y + nu * Omega
    M = Omega.T @ Yn
    Lc = np.linalg.cholesky(0.5 * (M + M.T))
    Bf = sla.solve_triangular(Lc, Yn.T, lower=True).T  # Yn L^{-T}
    U, s, _ = np.linalg.svd(Bf, full_matrices=False)
    lam = np.maximum(s**2 - nu, 0.0)
    V, lam = U[:, :k], lam[:k]
    err = 0.0
    if n_probes > 0 and lam.size and lam[0] > 0:
        # block power iteration on the residual E = C - C_k: its largest Ritz value
        # estimates ||E||_2 (from below) at 4 n_probes solves
        G, _ = np.linalg.qr(rng.standard_normal((n, n_probes)))
        for _ in range(3):
            EG = apply(G) - (V * lam) @ (V.T @ G)
            G, _ = np.linalg.qr(EG)
        EG = apply(G) - (V * lam) @ (V.T @ G)
        ritz = np.linalg.eigvalsh(0.5 * (G.T @ EG + EG.T @ G))
        err = float(max(np.max(np.abs(ritz)), 0.0) / lam[0])
    return V, lam, err


# ----------------------------------------------------------------------------- circulant


@dataclass(frozen=True, eq=False)
class CirculantCompliance:
    """Block-circulant compliance of an axisymmetric housing, applied by FFT.

    On a film that is a uniform tensor grid (n_phi stations around, n_z across),
    C[(i, a), (k, b)] = c[(i - k) mod n_phi, a, b]. ``blocks[m]`` is the
    Hermitian (n_z x n_z) block of the m-th circumferential harmonic.

    Attributes
    ----------
    blocks : ndarray, shape (n_phi, n_z, n_z), complex
        Fourier blocks, m/N.
    order : ndarray, shape (n_phi, n_z)
        Film dof index at each (station, axial line).
    """

    blocks: np.ndarray
    order: np.ndarray
    build_time: float = 0.0

    @property
    def n(self) -> int:
        return self.order.size

    def apply(self, f: np.ndarray) -> np.ndarray:
        f = _as_forces(f, self.n)
        one = f.ndim == 1
        F = f[:, None] if one else f
        g = F[self.order]  # (n_phi, n_z, m)
        gh = np.fft.fft(g, axis=0)
        uh = np.einsum("kab,kbm->kam", self.blocks, gh)
        u = np.fft.ifft(uh, axis=0).real
        out = np.empty_like(F)
        out[self.order.ravel()] = u.reshape(-1, F.shape[1])
        return out[:, 0] if one else out

    @property
    def matrix(self) -> np.ndarray:
        return self.apply(np.eye(self.n))


def _tensor_order(film_mesh):
    """(n_phi, n_z) dof index array of a uniform tensor-grid film; raises otherwise."""
    x, z = np.asarray(film_mesh.x), np.asarray(film_mesh.z)
    L = film_mesh.length
    xs = np.unique(np.round(x / L, 9))
    zs = np.unique(np.round(z / film_mesh.width, 9))
    n_phi, n_z = xs.size, zs.size
    if n_phi * n_z != x.size or not np.allclose(np.diff(xs), 1.0 / n_phi, rtol=0, atol=1e-8):
        raise ValueError("ring_compliance needs a film that is a uniform tensor grid in phi "
                         "(no supply features that move grid lines)")
    i = np.rint(x / L * n_phi).astype(int) % n_phi
    j = np.searchsorted(zs, np.round(z / film_mesh.width, 9))
    order = -np.ones((n_phi, n_z), dtype=int)
    order[i, j] = np.arange(x.size)
    if np.any(order < 0):
        raise ValueError("the film dofs do not form a full tensor grid")
    return order


def ring_compliance(housing: Housing, film_mesh, *, n_stations: int = 4,
                    linear_solver=None, n_blas_threads: int | None = 1) -> CirculantCompliance:
    """Block-circulant compliance of an axisymmetric housing from a few columns.

    Solves for unit loads on the axial lines of ``n_stations`` circumferential
    stations (n_stations * n_z solves instead of n_film), rotates each column
    block to station 0 and averages them (a tetrahedral mesh is only
    approximately axisymmetric), and makes every Fourier block Hermitian
    (C symmetric). Applied by FFT in O(n log n).

    Only valid for a rotationally symmetric housing with rotationally
    symmetric supports (e.g. the free ring); not for the connecting rod.
    """
    t0 = time.perf_counter()
    order = _tensor_order(film_mesh)
    n_phi, n_z = order.shape
    n_st = max(1, min(int(n_stations), n_phi))
    stations = np.unique(np.linspace(0, n_phi, n_st, endpoint=False).astype(int))
    Bm = housing.sampling_operator(film_mesh)
    solver = housing.factorize(linear_solver, n_blas_threads=n_blas_threads)
    cols = order[stations].ravel()
    E = np.zeros((Bm.shape[0], cols.size))
    E[cols, np.arange(cols.size)] = 1.0
    U = Bm @ solver.solve(Bm.T @ E)  # (n_film, n_st * n_z)
    c = np.zeros((n_phi, n_z, n_z))
    for s_i, st in enumerate(stations):
        Us = U[:, s_i * n_z:(s_i + 1) * n_z]  # columns of station st, axial line b
        blk = Us[order]  # (n_phi, n_z, n_z): response at (i, a) to load at (st, b)
        c += np.roll(blk, -st, axis=0)
    c /= stations.size
    ch = np.fft.fft(c, axis=0)
    ch = 0.5 * (ch + np.conj(np.transpose(ch, (0, 2, 1))))
    return CirculantCompliance(blocks=ch, order=order, build_time=time.perf_counter() - t0)
