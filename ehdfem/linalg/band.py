"""The band LU of narrow films: LAPACK's partial-pivoting factorisation in a ring order.

A film mesh is a strip: a few tens of nodes across the width, many along the sliding
direction. Numbered ring by ring (all nodes at one position x, then the next), a P1
matrix couples a node only to the rings beside it, so it is a band matrix whose
half-width is about one ring. LAPACK's ``dgbtrf`` factorises such a band with partial
pivoting at ``2 n kl (kl + ku)`` flops with no symbolic phase and no fill outside the
band, several times faster than SuperLU on strips of up to about 30 nodes across
(docs/linear_solvers.md, "The direct solver").

A periodic strip has its seam: the first and last rings are neighbours. Where a full
line of fixed pressure (an axial supply line) cuts the ring of unknowns, the numbering
starts behind that cut and the band stays one ring wide. An uncut strip is folded: the
rings are taken from both ends in turn (0, N-1, 1, N-2, ...), so each ring's neighbours
lie at most two rings away and the band is about twice as wide (:func:`ring_order`).

:class:`BandLU` is a drop-in for SuperLU's factors (its ``solve`` takes and returns the
matrix's own numbering); :func:`band_width` decides beforehand whether a matrix in an order
is narrow enough for it (``DirectSettings.band_max_width``).
"""

from __future__ import annotations

import threading

import numpy as np
import scipy.sparse as sp
from scipy.linalg import blas, lapack

__all__ = ["BandLU", "BandLayout", "BandTooWide", "band_width", "ring_order"]


def ring_order(x: np.ndarray, period: float | None = None, *, cut: bool = True) -> np.ndarray:
    """A band-reducing order of unknowns at the positions ``x`` along the sliding direction.

    The unknowns are sorted by a key computed from ``x``; unknowns with equal keys (one
    ring of a structured mesh) keep their relative numbering. Without a period the key is
    x itself. On a periodic strip:

    * ``cut=True``: the strip is read from just behind the widest gap between
      neighbouring positions (where a line of fixed unknowns, an axial supply line,
      cuts it), once round. Where nothing cuts the strip, its seam couples the first
      unknowns to the last and the band is as wide as the matrix.
    * ``cut=False``: the strip is folded. Its rings (the distinct positions, numbered 0
      to N-1 in increasing x) are taken from both ends in turn (0, N-1, 1, N-2, ...), so
      each unknown's neighbours, the seam's too, lie at most about two rings away. The
      fold counts rings, not distances: graded spacing does not disturb it, and a ring
      the mesh shifts (around a meshed supply hole) is one more ring.

    The caller tries both and keeps the narrower band
    (:meth:`~ehdfem.linalg.solvers.LinearSolver.band_factors`).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Each unknown's coordinate along the sliding direction.
    period : float, optional
        The strip's period in x (None or 0: not periodic).
    cut : bool
        See above (ignored without a period).

    Returns
    -------
    ndarray of int, shape (n,)
        The order: position k holds the unknown numbered k-th.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"x must be one-dimensional, got shape {x.shape}")
    if x.size == 0 or period is None or not period > 0:
        return np.argsort(x, kind="stable")
    s = np.mod(x, period)
    if cut:
        xs = np.unique(s)
        gaps = np.diff(np.append(xs, xs[0] + period))
        start = xs[(int(np.argmax(gaps)) + 1) % xs.size]
        key = np.mod(s - start, period)
    else:  # ring numbers r = 0 .. N-1 (the distinct positions), folded: 0, N-1, 1, N-2, ...
        _, r = np.unique(s, return_inverse=True)
        n_rings = int(r.max()) + 1
        key = np.where(r < (n_rings + 1) // 2, 2 * r, 2 * (n_rings - r) - 1)
    return np.argsort(key, kind="stable")


def _offsets(A: sp.csr_matrix, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(i - j, j) in ``order``'s numbering for every stored entry (i, j) of the CSR matrix A."""
    rank = np.empty(A.shape[0], dtype=np.int64)
    rank[np.asarray(order)] = np.arange(A.shape[0])
    c = rank[A.indices]
    return np.repeat(rank, np.diff(A.indptr)) - c, c


def _widths(d: np.ndarray) -> tuple[int, int]:
    """(kl, ku) of the offsets i - j of a matrix's entries."""
    return int(max(d.max(initial=0), 0)), int(max(-d.min(initial=0), 0))


def band_width(A: sp.spmatrix, order: np.ndarray) -> tuple[int, int]:
    """(kl, ku): the lower and upper bandwidth of ``A[order][:, order]`` (its stored entries)."""
    return _widths(_offsets(sp.csr_matrix(A), order)[0])


class BandTooWide(ValueError):
    """A matrix whose band in the order given is wider than ``max_width`` (:class:`BandLU`)."""


class BandLayout:
    """Where the stored entries of a CSR pattern go in LAPACK's band storage, in ``order``:
    computed once per pattern, so that a :class:`BandLU` of any matrix on that pattern (the
    Newton matrices of a film, their values updated in place) only scatters its values.

    Parameters
    ----------
    A : sparse (n, n)
        The pattern (CSR, canonical: sorted indices, no entry stored twice); its values
        are not read.
    order : ndarray of int, shape (n,)

    Attributes
    ----------
    kl, ku : int
        The lower and upper bandwidth of the pattern in ``order``.
    order : ndarray of int
    """

    def __init__(self, A: sp.spmatrix, order: np.ndarray):
        A = canonical_csr(A)
        n = A.shape[0]
        order = np.asarray(order, dtype=np.int64)
        if order.shape != (n,):
            raise ValueError(f"order must have shape ({n},), got {order.shape}")
        d, c = _offsets(A, order)
        self.kl, self.ku = _widths(d)
        self.order = order
        self.shape = (n, n)
        self._indptr, self._indices = A.indptr.copy(), A.indices.copy()
        # A[i, j] at ab[kl + ku + i - j, j] of the (2 kl + ku + 1, n) Fortran array, flattened
        self._flat = (self.kl + self.ku + d) + c * self.ldab

    @property
    def ldab(self) -> int:
        """Rows of the band storage, with the kl rows of the pivoting's fill: 2 kl + ku + 1."""
        return 2 * self.kl + self.ku + 1

    def matches(self, A: sp.csr_matrix) -> bool:
        """Whether the CSR matrix A stores exactly this layout's entries."""
        return sp.isspmatrix_csr(A) and A.shape == self.shape and \
            A.indices.size == self._indices.size and np.array_equal(A.indptr, self._indptr) and \
            np.array_equal(A.indices, self._indices)

    def band_storage(self, A: sp.csr_matrix) -> np.ndarray:
        """A's values in LAPACK's band storage (Fortran order, shape (ldab, n))."""
        ab = np.zeros(self.ldab * self.shape[0])
        ab[self._flat] = A.data
        return ab.reshape((self.ldab, self.shape[0]), order="F")


def canonical_csr(A: sp.spmatrix) -> sp.csr_matrix:
    """A as a square CSR matrix in canonical format (an entry stored twice summed: one
    band slot each)."""
    A = sp.csr_matrix(A)
    if not A.has_canonical_format:
        A = A.copy()
        A.sum_duplicates()
    if A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be square, got shape {A.shape}")
    return A


class BandLU:
    """LU factors of ``A[order][:, order]`` as a band matrix (LAPACK ``dgbtrf``, partial
    pivoting); :meth:`solve` takes and returns A's numbering.

    Parameters
    ----------
    A : sparse (n, n)
        Its stored entries define the band (drop stored zeros beforehand for the
        narrowest one).
    order : ndarray of int, shape (n,), optional
        E.g. :func:`ring_order`; may be left out when ``layout`` is given.
    max_width : int, optional
        The widest band (kl + ku) to factorise: a wider one raises :class:`BandTooWide`
        before the band is allocated (None: any).
    layout : BandLayout, optional
        The layout of A's pattern, computed beforehand; used when it matches A (else
        recomputed from ``order``).

    Attributes
    ----------
    kl, ku : int
        The lower and upper bandwidth in ``order``.
    interchanges : int
        Row interchanges of the partial pivoting. Without any, L and U are kept as two
        triangular bands (kl and ku wide) and solved by ``dtbsv`` / ``dtbtrs``; with some,
        the factors stay in LAPACK's form and ``dgbtrs`` solves.

    Raises
    ------
    RuntimeError
        For an exactly singular matrix (LAPACK's info > 0), as SuperLU does.
    BandTooWide
        For kl + ku above ``max_width``.
    """

    def __init__(self, A: sp.spmatrix, order: np.ndarray | None = None, *, max_width: int | None = None,
                 layout: BandLayout | None = None):
        if layout is not None and layout.matches(A):
            if order is not None and order is not layout.order and not np.array_equal(order, layout.order):
                raise ValueError("order differs from the layout's order")
        else:
            if order is None:
                raise ValueError("BandLU needs an order, or a layout that matches A")
            layout = BandLayout(A, order)
            A = canonical_csr(A)
        kl, ku = layout.kl, layout.ku
        if max_width is not None and kl + ku > max_width:
            raise BandTooWide(f"band kl + ku = {kl + ku} wider than max_width={max_width}")
        n = layout.shape[0]
        order = layout.order
        ab = layout.band_storage(A)
        lub, piv, info = lapack.dgbtrf(ab, kl, ku, overwrite_ab=1)
        if info < 0:  # an argument LAPACK rejected: a bug here, not a property of A
            raise ValueError(f"dgbtrf rejected argument {-info}")
        if info > 0:
            raise RuntimeError(f"band LU: exactly singular pivot at position {info - 1} of {n}")
        self.kl, self.ku = kl, ku
        self.order = order
        self.shape = (n, n)
        self.interchanges = int(np.count_nonzero(piv != np.arange(n)))
        self._lub, self._piv = lub, piv
        self._L_U = None  # (L, U) once copied out (_triangles)
        self._solves = 0
        self._lock = threading.Lock()
        # no row interchange (the films' Newton matrices: measured on every one): L is unit
        # lower with kl subdiagonals, U upper with ku superdiagonals (the kl rows kept for the
        # interchanges' fill stay zero; checked, not assumed: a few us), each one triangular
        # band solve (dtbsv) instead of dgbtrs's n rank-one updates. The two triangles are
        # copied out of LAPACK's array at the second solve: for a factorisation solved once
        # (an active-set step) the copies cost about as much as the solve saves
        self._triangular = not (self.interchanges or lub[:kl].any())

    @property
    def nnz(self) -> int:
        """Entries of the band storage of L and U: ``n (2 kl + ku + 1)``, or ``n (kl + ku + 2)``
        where the factorisation interchanged no rows."""
        n = self.shape[0]
        return n * (self.kl + self.ku + 2) if self._triangular else n * (2 * self.kl + self.ku + 1)

    def _triangles(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(L, U) as two triangular bands from the second solve on (None: solve by dgbtrs).
        The copies are made once, under a lock (the columns of a many-column solve may come
        from several threads); LAPACK's array stays, for a thread already in dgbtrs."""
        triangles = self._L_U
        if triangles is not None or not self._triangular:
            return triangles
        with self._lock:
            self._solves += 1
            if self._L_U is None and self._solves > 1:
                kl, ku = self.kl, self.ku
                self._L_U = (np.asfortranarray(self._lub[kl + ku:]),
                             np.asfortranarray(self._lub[kl:kl + ku + 1]))
            return self._L_U

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x = A^-1 b for b of shape (n,) or (n, k)."""
        b = np.asarray(b, dtype=float)
        if b.shape[0] != self.shape[0]:
            raise ValueError(f"b must have {self.shape[0]} rows, got shape {b.shape}")
        if b.size == 0:
            return np.zeros_like(b)
        y = b[self.order]
        triangles = self._triangles()
        if triangles is None:
            y, info = lapack.dgbtrs(self._lub, self.kl, self.ku, y, self._piv, overwrite_b=1)
        elif y.ndim == 1:
            y = blas.dtbsv(self.kl, triangles[0], y, lower=1, diag=1, overwrite_x=1)
            y, info = blas.dtbsv(self.ku, triangles[1], y, lower=0, overwrite_x=1), 0
        else:
            y, info = lapack.dtbtrs(triangles[0], y, uplo="L", diag="U", overwrite_b=1)
            if info == 0:
                y, info = lapack.dtbtrs(triangles[1], y, uplo="U", overwrite_b=1)
        if info != 0:  # an argument LAPACK rejected, or a zero pivot dgbtrf would have refused
            raise ValueError(f"band triangular solve failed: LAPACK info {info}")
        x = np.empty_like(y)
        x[self.order] = y
        return x

