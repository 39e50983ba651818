"""Sparse helpers: graph rings, row gathers and principal blocks (the local active-set rounds),
fixed-pattern sums of column-scaled matrices (the Newton matrices), and the border's dense
blocks as products (:class:`GeneratedColumns`, :class:`RowScaled`, :class:`ColumnScaled`,
:class:`ProductTerms`), and dense blocks kept as a sparse times a small dense factor
(:class:`FactoredColumns`, :class:`FactoredRows`, :class:`RowStack`: the housing modes through
the bore nodes)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def rings(graph: sp.csr_matrix, seeds: np.ndarray, n_rings: int) -> np.ndarray:
    """The nodes within ``n_rings`` graph steps of the nodes ``seeds`` (bool mask), sorted;
    breadth first over the rows of the front only (not a product with the whole graph)."""
    band = np.array(seeds, dtype=bool)
    front = np.flatnonzero(band)
    for _ in range(n_rings):
        if front.size == 0:
            break
        nb = np.unique(row_indices(graph, front))
        front = nb[~band[nb]]
        band[front] = True
    return np.flatnonzero(band)


def row_indices(A: sp.csr_matrix, rows: np.ndarray) -> np.ndarray:
    """The column indices of the rows ``rows`` of a CSR matrix, concatenated: ``A[rows].indices``
    gathered from A's arrays (scipy's row indexing builds a whole matrix, 5 times slower
    on the film's fronts)."""
    starts = A.indptr[rows]
    counts = A.indptr[rows + 1] - starts
    offsets = np.repeat(starts - (np.cumsum(counts) - counts), counts) + np.arange(counts.sum())
    return A.indices[offsets]


def principal_block(B: sp.csr_matrix, idx: np.ndarray) -> sp.csc_matrix:
    """The columns ``idx`` of B = X[idx] (rows already the band's): X[idx][:, idx] in CSC,
    without a column index over the whole film."""
    pos = np.full(B.shape[1], -1, dtype=np.int64)
    pos[idx] = np.arange(idx.size)
    col = pos[B.indices]
    keep = col >= 0
    rows = np.repeat(np.arange(B.shape[0]), np.diff(B.indptr))
    return sp.csc_matrix((B.data[keep], (rows[keep], col[keep])), shape=(B.shape[0], idx.size))


def col_scaled_csc(B: sp.csc_matrix, v: np.ndarray) -> sp.csc_matrix:
    """B diag(v) for a CSC B (a new matrix)."""
    return sp.csc_matrix((B.data * np.repeat(v, np.diff(B.indptr)), B.indices, B.indptr), shape=B.shape)



def col_scaled_csr(B: sp.csr_matrix, v: np.ndarray) -> sp.csr_matrix:
    """B diag(v) for a CSR B (a new matrix, B unchanged)."""
    return sp.csr_matrix((B.data * v[B.indices], B.indices, B.indptr), shape=B.shape)


def _pattern_rows(B: sp.csr_matrix) -> np.ndarray:
    """The row of every stored entry of a CSR matrix."""
    return np.repeat(np.arange(B.shape[0]), np.diff(B.indptr))


class ColumnScaledSum:
    """``B1 diag(v1) + B2 diag(v2)`` on the fixed union pattern of two CSR matrices.

    The Newton matrices of the JFO film are this sum of the two Jacobian blocks with the
    elimination's column factors; the blocks' patterns are fixed during a solve (and on
    one mesh), only the factors change. The union pattern and the scatter of either
    block's entries into it are built once (and not changed after: one object can serve
    several solves); :meth:`fill` then only computes the values.

    Parameters
    ----------
    B1, B2 : csr_matrix, same shape
        The patterns (stored zeros included; duplicate entries are summed by :meth:`fill`).
    """

    def __init__(self, B1: sp.csr_matrix, B2: sp.csr_matrix):
        if B1.shape != B2.shape:
            raise ValueError(f"B2: shape {B2.shape} differs from B1's {B1.shape}")
        n, m = B1.shape
        self.shape = B1.shape
        self._patterns = tuple((B.indptr.copy(), B.indices.copy()) for B in (B1, B2))
        k1 = _pattern_rows(B1).astype(np.int64) * m + B1.indices
        k2 = _pattern_rows(B2).astype(np.int64) * m + B2.indices
        keys = np.sort(np.concatenate((k1, k2)))  # row-major with sorted columns: CSR's canonical order
        keys = keys[np.concatenate(([True], keys[1:] != keys[:-1]))]  # (np.union1d hashes: 10x slower)
        self._pos = (np.searchsorted(keys, k1), np.searchsorted(keys, k2))
        self._cols = (B1.indices.copy(), B2.indices.copy())
        # B1's pattern is the union (the film's K holds C_up's pattern): its values go straight in
        self._first_is_union = keys.size == k1.size and np.array_equal(self._pos[0], np.arange(keys.size))
        indptr = np.concatenate(([0], np.cumsum(np.bincount(keys // m, minlength=n))))
        self.indices = (keys % m).astype(B1.indices.dtype)
        self.indptr = indptr.astype(B1.indptr.dtype)

    def matches(self, B1: sp.csr_matrix, B2: sp.csr_matrix) -> bool:
        """Whether B1 and B2 have the patterns this sum was built for."""
        return all(B.shape == self.shape and np.array_equal(B.indptr, ip) and np.array_equal(B.indices, ix)
                   for B, (ip, ix) in zip((B1, B2), self._patterns, strict=True))

    def new_matrix(self) -> sp.csr_matrix:
        """A matrix on the union pattern (zero values), for :meth:`fill`'s ``out``."""
        M = sp.csr_matrix((np.zeros(self.indices.size), self.indices.copy(), self.indptr.copy()),
                          shape=self.shape)
        M.has_sorted_indices = True
        return M

    def fill(self, B1: sp.csr_matrix, v1: np.ndarray, B2: sp.csr_matrix, v2: np.ndarray, *,
             out: sp.csr_matrix | None = None) -> sp.csr_matrix:
        """``B1 diag(v1) + B2 diag(v2)`` for B1, B2 on the patterns of :meth:`matches`.

        ``out``: a matrix of :meth:`new_matrix` whose values are overwritten in place (and
        returned); None: a new matrix."""
        size = self.indices.size
        if self._first_is_union:
            data = B1.data * v1[self._cols[0]]
        else:
            data = np.bincount(self._pos[0], weights=B1.data * v1[self._cols[0]], minlength=size)
        data += np.bincount(self._pos[1], weights=B2.data * v2[self._cols[1]], minlength=size)
        if out is None:
            out = self.new_matrix()
        out.data = data
        return out


def dense(X) -> np.ndarray:
    """``X`` as an array: itself if it is one, else ``X.toarray()`` (the border's blocks
    kept as products)."""
    return X if isinstance(X, np.ndarray) else X.toarray()


def premultiplied(J, G) -> np.ndarray:
    """``J @ G`` as a dense array for a sparse ``J`` and a dense or factored ``G``
    (:class:`FactoredColumns`: ``(J P) X``)."""
    if isinstance(G, FactoredColumns):
        return G.premultiplied(J)
    return np.asarray(J @ G)


def is_zero(D) -> bool:
    """Whether a dense or factored block is zero."""
    return not D.any() if hasattr(D, "any") else not np.any(D)


class FactoredColumns:
    """An n x k dense matrix kept as ``P X``: a sparse n x b ``P`` times a dense b x k ``X``
    with b much smaller than n.

    The housing modes on the film's dofs are this where the compliance comes through the
    bore nodes (C = P S_b P^T, :class:`~ehdfem.structure.compliance.FactoredCompliance`):
    their range is P's, so V = P X with X = R^-1 U from the QR of P. A product with a
    vector then reads the b x k factor (on the rod's bore 1 140 x 600, 5.5 MB, held in the
    cache) and P's nnz instead of the n x k array (6 272 x 600, 30 MB, from memory): about
    8 times faster on the main job's film.

    Parameters
    ----------
    P : sparse matrix, shape (n, b)
    X : ndarray, shape (b, k)
    """

    __array_ufunc__ = None  # ``ndarray @ self`` calls __rmatmul__

    def __init__(self, P, X):
        self.P = sp.csr_matrix(P)
        self.X = np.ascontiguousarray(X, dtype=float)
        if self.P.shape[1] != self.X.shape[0]:
            raise ValueError(f"X has {self.X.shape[0]} rows, P {self.P.shape[1]} columns")
        self.shape = (self.P.shape[0], self.X.shape[1])
        self._PT = None

    def __matmul__(self, v):
        return self.P @ (self.X @ np.asarray(v, dtype=float))

    def __rmatmul__(self, w):
        """``w @ (P X)`` for w of shape (n,) or (r, n)."""
        w = np.asarray(w, dtype=float)
        return (self.PT @ w.T).T @ self.X

    @property
    def PT(self) -> sp.csr_matrix:
        """P^T in CSR (built once)."""
        if self._PT is None:
            self._PT = self.P.T.tocsr()
        return self._PT

    def rmatvec(self, w) -> np.ndarray:
        """``(P X)^T w``."""
        return self.X.T @ (self.PT @ np.asarray(w, dtype=float))

    def __getitem__(self, rows) -> np.ndarray:
        """The rows ``rows`` (an index array) as a dense array."""
        return np.asarray(self.P[rows] @ self.X)

    def premultiplied(self, J) -> np.ndarray:
        """``J (P X)`` as a dense array, as ``(J P) X``."""
        return np.asarray((J @ self.P) @ self.X)

    def scaled(self, a: float) -> FactoredColumns:
        """``a P X``."""
        return FactoredColumns(self.P, a * self.X)

    def hstack(self, other: FactoredColumns) -> FactoredColumns:
        """``[self, other]`` side by side: ``[P1 P2] diag(X1, X2)``."""
        X = np.zeros((self.X.shape[0] + other.X.shape[0], self.shape[1] + other.shape[1]))
        X[:self.X.shape[0], :self.shape[1]] = self.X
        X[self.X.shape[0]:, self.shape[1]:] = other.X
        return FactoredColumns(sp.hstack([self.P, other.P], format="csr"), X)

    def toarray(self) -> np.ndarray:
        return np.asarray(self.P @ self.X)


class FactoredRows:
    """An m x n dense matrix kept as ``L S``: a dense m x b ``L`` times a sparse b x n ``S``.

    The housing modes' rows of the structural residual in the film pressure,
    -(lam / c) V^T M = -(lam / c) X^T (P^T M) with the modes V = P X (:class:`FactoredColumns`).

    Parameters
    ----------
    L : ndarray, shape (m, b)
    S : sparse matrix, shape (b, n)
    """

    __array_ufunc__ = None

    def __init__(self, L, S):
        self.L = np.ascontiguousarray(L, dtype=float)
        self.S = sp.csr_matrix(S)
        if self.L.shape[1] != self.S.shape[0]:
            raise ValueError(f"L has {self.L.shape[1]} columns, S {self.S.shape[0]} rows")
        self.shape = (self.L.shape[0], self.S.shape[1])

    def __matmul__(self, v):
        v = np.asarray(v, dtype=float)
        return self.L @ np.asarray(self.S @ v)

    def __getitem__(self, key) -> FactoredRows:
        """``self[:, cols]`` (the only indexing the border uses)."""
        if not (isinstance(key, tuple) and len(key) == 2 and key[0] == slice(None)):
            raise IndexError("FactoredRows supports [:, columns] only")
        return FactoredRows(self.L, self.S[:, key[1]])

    def any(self) -> bool:
        return bool(np.any(self.L)) and self.S.count_nonzero() > 0

    def toarray(self) -> np.ndarray:
        return np.asarray((self.S.T @ self.L.T).T)


def stack_rows(blocks):
    """Row blocks stacked: one dense array where every block is one, else a :class:`RowStack`
    (the factored blocks stay factored)."""
    blocks = list(blocks)
    if all(isinstance(b, np.ndarray) for b in blocks):
        return np.vstack(blocks)
    return RowStack(blocks)


class RowStack:
    """Blocks of rows, dense arrays or :class:`FactoredRows`, stacked: the border's global rows
    in the film pressure (the journal's and the shaft's dense rows, the housing modes'
    factored ones)."""

    __array_ufunc__ = None

    def __init__(self, blocks):
        self.blocks = tuple(b for b in blocks if b.shape[0])
        n = {b.shape[1] for b in self.blocks}
        if len(n) != 1:
            raise ValueError(f"the blocks have different numbers of columns: {sorted(n)}")
        self.shape = (sum(b.shape[0] for b in self.blocks), n.pop())

    def __matmul__(self, v):
        v = np.asarray(v, dtype=float)
        return np.concatenate([np.asarray(b @ v) for b in self.blocks], axis=0)

    def __getitem__(self, key) -> RowStack:
        """``self[:, cols]``."""
        if not (isinstance(key, tuple) and len(key) == 2 and key[0] == slice(None)):
            raise IndexError("RowStack supports [:, columns] only")
        return RowStack([b[:, key[1]] for b in self.blocks])

    def any(self) -> bool:
        return any(not is_zero(b) for b in self.blocks)

    def toarray(self) -> np.ndarray:
        return np.vstack([dense(b) for b in self.blocks])


class GeneratedColumns:
    """An n x m dense matrix kept as the sum of products ``J_g G_g`` placed in the columns
    ``cols_g``: sparse n x n matrices ``J_g`` times dense n x k_g generators ``G_g``.

    The coupled film's border ``dR/dq`` is this: per group of global unknowns (journal and
    shaft in X, in Y, housing modes), the sparse Jacobian of the film residual with respect to
    a gap field of the group's weight, times the unknowns' nodal gap fields. A product with a
    vector, ``J_g (G_g v_g)``, costs n k_g + nnz(J_g) operations; forming the matrix costs
    nnz(J_g) k_g and writes n m values. Newton steps that solve their Schur system on kept
    factors need only products.

    Parameters
    ----------
    n, m : int
        The shape.
    terms : sequence of (sparse matrix, ndarray of int, ndarray or FactoredColumns)
        ``(J_g, cols_g, G_g)``; columns in no term are zero. A factored ``G_g = P X``
        (:class:`FactoredColumns`) costs b k_g + nnz(P) + nnz(J_g) per product.
    """

    def __init__(self, n: int, m: int, terms):
        self.shape = (int(n), int(m))
        self.terms = tuple(terms)

    def __matmul__(self, v):
        v = np.asarray(v, dtype=float)
        n = self.shape[0]
        out = np.zeros((n,) + v.shape[1:])
        for J, cols, G in self.terms:
            out += J @ (G @ v[cols])
        return out

    def toarray(self, rows: np.ndarray | None = None, weights: np.ndarray | None = None) -> np.ndarray:
        """The dense matrix, or ``diag(weights) self[rows]`` (the rows taken from the sparse
        J_g before the products, the scaling in place: one n x m array written instead of
        three). Fortran-ordered: the multi-column solves read it column by column."""
        n = self.shape[0] if rows is None else len(rows)
        out = np.zeros((n, self.shape[1]), order="F")
        for J, cols, G in self.terms:
            out[:, cols] = premultiplied(J if rows is None else J[rows], G)
        if weights is not None:
            out *= np.asarray(weights, dtype=float)[:, None]
        return out


class RowScaled:
    """``diag(w) A[rows]`` of a matrix ``A`` given as an operator with ``@`` and ``toarray()``
    (or a dense array): the border's columns on the free rows of a Newton system, scaled."""

    def __init__(self, A, rows: np.ndarray, w: np.ndarray):
        self.A, self.rows, self.w = A, rows, np.asarray(w, dtype=float)
        self.shape = (rows.size, A.shape[1])

    def __matmul__(self, v):
        v = np.asarray(v, dtype=float)
        out = (self.A @ v)[self.rows]
        return out * (self.w if v.ndim == 1 else self.w[:, None])

    def toarray(self) -> np.ndarray:
        if isinstance(self.A, GeneratedColumns):
            return self.A.toarray(self.rows, self.w)
        return dense(self.A)[self.rows] * self.w[:, None]


#: ColumnScaled's matrix products leave out the columns of zero scale where fewer than this
#: share of the columns are non-zero: the copy of the kept columns costs about a tenth of
#: the product (measured on the edge-resolved rig's Schur complement, 1248 x 4477 by 4477 x
#: 1248 with 45 % of the columns in the cavity: 0.34 -> 0.21 s)
ZERO_COLUMNS_SKIPPED = 0.9


def scaled_product(D, sc: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``D diag(sc) X`` for a factored ``D`` (:class:`FactoredRows`, or a :class:`RowStack` of
    them and dense blocks) and an n x k ``X`` in C order, the scale folded into the sparse
    factors' values: no scaled n x k copy of X is written, and the sparse products read X's
    rows in place (scipy copies an operand that is not in C order, once per block).
    Measured on the main job refined by two (24 221 free dofs, k = 804, X Fortran-ordered
    from the fresh Schur complement's solves): 0.23 to 0.26 s against 0.32 to 0.35 s for
    the scaled copy (0.56 to 1.2 s where the copies' memory was touched for the first time)."""
    if isinstance(D, RowStack):
        return np.concatenate([scaled_product(b, sc, X) for b in D.blocks], axis=0)
    if isinstance(D, FactoredRows):
        return D.L @ np.asarray(col_scaled_csr(D.S, sc) @ X)
    return (np.asarray(D) * sc) @ X


class ColumnScaled:
    """``sum_i D_i diag(s_i)`` of dense matrices ``D_i`` and vectors ``s_i``, kept as its
    factors: a product costs what a product with the ``D_i`` costs, and no m x n matrix is
    written (the border's rows in the eliminated unknowns, whose scaling changes with the
    active set at every Newton step while the ``D_i`` stay).

    Parameters
    ----------
    parts : sequence of (ndarray, ndarray)
        ``(D_i, s_i)`` with ``D_i`` of shape (m, n) and ``s_i`` of shape (n,).
    """

    def __init__(self, parts):
        self.parts = tuple((D, np.asarray(sc, dtype=float)) for D, sc in parts)
        self.shape = self.parts[0][0].shape

    def __matmul__(self, X):
        X = np.asarray(X, dtype=float)
        out = None
        Xc = None  # a block of columns in C order, for the factored parts (made once)
        for D, sc in self.parts:
            if X.ndim == 1:
                term = D @ (sc * X)
            elif not isinstance(D, np.ndarray):  # factored: its product costs nnz, not m n
                if Xc is None:
                    Xc = np.ascontiguousarray(X)
                term = scaled_product(D, sc, Xc)
            else:  # a matrix product: the columns of zero scale (a film's cavity) left out
                nz = np.flatnonzero(sc)
                if nz.size < ZERO_COLUMNS_SKIPPED * sc.size:
                    term = D[:, nz] @ (sc[nz, None] * X[nz])
                else:
                    term = D @ (sc[:, None] * X)
            out = term if out is None else out + term
        return out

    def toarray(self) -> np.ndarray:
        """The dense matrix."""
        out = None
        for D, sc in self.parts:
            term = dense(D) * sc
            out = term if out is None else out + term
        return out


class ProductTerms:
    """An m x k matrix kept as a sparse base plus products ``U_t (M_t W_t)`` added in the
    rows ``rows_t`` and columns ``cols_t``: U_t (r_t x d_t) dense or :class:`FactoredRows`,
    sparse M_t (d_t x d_t), W_t (d_t x c_t) dense or :class:`FactoredColumns`.

    The coupled film's global rows in the global unknowns, ``dQ/dq``, are this: the identity of
    the structure's rows (and the journal's few dense rows) plus the asperity contact's
    rows, which are the structure's load functionals on the d dofs in contact (U), the
    contact's weighted mass matrix there (M) and the unknowns' gap fields on those dofs (W).
    A product with a vector costs nnz(base) + sum (r_t + c_t) d_t + nnz(M_t) operations
    instead of the dense m k; forming the matrix costs the gemms ``U_t (M_t W_t)``. Terms
    that share their rows and U (the same arrays) are summed before U is applied,
    ``U (sum_t M_t W_t v_t)``: the contact's rows of the shaft and housing modes serve the
    three column groups (journal and shaft in X, in Y, housing modes), so each U is read
    once per product instead of three times. Housing modes kept as their factors through
    the bore nodes, V = P X, give the modes' U and W as factors too, ``-(lam / c) X^T
    P[d]^T`` and ``P[d] (c X)``: a product then reads the b x k X (which the border's other
    products read as well) and P's rows on the d dofs, instead of two d x k arrays.

    Parameters
    ----------
    base : scipy sparse matrix, shape (m, k)
    terms : sequence of (ndarray of int, U, sparse matrix, ndarray of int, W)
        ``(rows_t, U_t, M_t, cols_t, W_t)``.
    """

    def __init__(self, base, terms=()):
        self.base = sp.csr_matrix(base)
        self.shape = self.base.shape
        self.terms = tuple(terms)

    def __matmul__(self, v):
        v = np.asarray(v, dtype=float)
        out = np.asarray(self.base @ v, dtype=float)
        gathered = {}  # W v[cols] once per generator: a group's W serves every block of rows
        summed = {}  # per block of rows (rows, U): sum of M W v[cols], U applied once
        for rows, U, M, cols, W in self.terms:
            key = (id(W), id(cols))
            if key not in gathered:
                gathered[key] = W @ v[cols]
            y = np.asarray(M @ gathered[key], dtype=float)  # a new array: summed into in place
            block = (id(rows), id(U))
            if block in summed:
                summed[block][2] += y
            else:
                summed[block] = [rows, U, y]
        for rows, U, y in summed.values():
            out[rows] += U @ y
        return out

    def toarray(self) -> np.ndarray:
        """The dense matrix."""
        out = self.base.toarray()
        for rows, U, M, cols, W in self.terms:
            out[np.ix_(rows, cols)] += np.asarray(U @ premultiplied(M, W))
        return out
