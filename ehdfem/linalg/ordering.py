"""Fill-reducing elimination orders for the sparse direct solves of the film.

SuperLU's default column ordering (COLAMD) does not see the film's geometry. On the
structured, circumferentially periodic film meshes a geometric nested dissection
gives the Newton matrices 20 to 28 % less fill than COLAMD from 5e4 dofs, and
factorisations 1.33 (3.5e3 dofs) to 2.0 (2.1e5 dofs) times faster
(docs/linear_solvers.md, "The direct solver"). The 3-D
housing stiffness factorises 7.8 times faster than with minimum degree at 6.3e4
dofs (docs/structures.md).

:func:`nested_dissection` is recursive coordinate bisection with vertex separators:
every box of nodes is cut across its longer side (measured in edge lengths, so
stretched cells are cut where the separator has the fewest nodes) at the median
node; the nodes of one half that have a graph neighbour in the other form the
separator; both halves are ordered recursively, the separator after them.
Because the separator is read off the graph, it is a true vertex separator on any
mesh, periodic ones included (the first cut of a periodic film separates both the
middle and the seam). On a tensor-product film (the caller's grid coordinates) the
separator is one grid line, the lower half's; on any other mesh it is thinned
(:func:`_thin_separator`): the separator nodes without a neighbour in the rest of
their half cross over, and the thinner of the two sides' separators is kept. On
quadratic tetrahedra that cuts the LU's fill by a third. The order is a permutation
only: any order gives the same solution, a poor one just more fill.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

__all__ = ["nested_dissection", "cavity_last", "cavity_coupling_pairs", "OrderedLU", "PermutedPattern",
           "fill_in"]

#: boxes of at most this many nodes are not cut further (their nodes keep their
#: numbering). On the test rig's Newton matrix at 2.1e5 dofs leaves of 16, 32 and 64
#: gave LU factorisations of 0.75, 0.53 and 0.51 s (16 has the least fill but the
#: smallest supernodes); at 5.2e4 and 4.6e3 dofs 32 and 64 were within the noise
LEAF_SIZE = 64
#: the bisection stops at this depth (the postorder key has base-3 digits in an int64)
_MAX_DEPTH = 38


def nested_dissection(graph: sp.spmatrix, coords: np.ndarray, *, leaf_size: int = LEAF_SIZE,
                      cut_coordinates: np.ndarray | None = None, symmetric: bool = False) -> np.ndarray:
    """Nested-dissection elimination order of a mesh graph.

    Parameters
    ----------
    graph : sparse (n, n)
        Its pattern is the graph (a matrix on the nodes; values and the diagonal are
        ignored, the pattern is symmetrised).
    coords : ndarray, shape (n, d)
        Node coordinates (d >= 1). Periodic coordinates are fine: the separators come
        from the graph.
    leaf_size : int
        Boxes with at most this many nodes are not cut.
    cut_coordinates : ndarray, shape (n, d), optional
        The coordinates the boxes are cut in, where the caller knows them (a
        tensor-product mesh: :meth:`ehdfem.film.mesh.FilmMesh.elimination_order`); by
        default derived from ``coords`` and the graph (:func:`_grid_coordinates`).
    symmetric : bool
        The graph's pattern is symmetric already (skips symmetrising it).

    Returns
    -------
    order : ndarray of int, shape (n,)
        ``order[k]`` is the node eliminated k-th: ``A[order][:, order]`` has the
        nested-dissection structure (separators last, the first cut at the very end).
    """
    coords = np.asarray(coords, dtype=float)
    if coords.ndim == 1:
        coords = coords[:, None]
    n = coords.shape[0]
    if graph.shape != (n, n):
        raise ValueError(f"graph: shape {graph.shape} does not match {n} node coordinates")
    if not np.all(np.isfinite(coords)):
        raise ValueError("coords: not finite")
    if int(leaf_size) < 1:
        raise ValueError(f"leaf_size must be at least 1, got {leaf_size!r}")
    leaf_size = int(leaf_size)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    g = sp.csr_matrix(graph, dtype=float, copy=True)
    g.data[:] = 1.0
    if not symmetric:
        g = (g + g.T).tocsr()  # symmetric pattern; the diagonal does not matter below
    if cut_coordinates is None:
        u = _grid_coordinates(g, coords)
    else:
        u = np.asarray(cut_coordinates, dtype=float)
        if u.ndim == 1:
            u = u[:, None]
        if u.shape[0] != n or not np.all(np.isfinite(u)):
            raise ValueError(f"cut_coordinates: shape {u.shape} (finite values) for {n} nodes expected")

    # level by level: box b of this level has heap number heap[b] (root 1, children
    # 2h and 2h + 1) and the bounds lo[b], hi[b] in grid coordinates
    final = np.zeros(n, dtype=np.int64)  # the tree node each node is ordered with
    active = np.arange(n)
    box = np.zeros(n, dtype=np.int64)
    heap = np.ones(1, dtype=np.int64)
    lo, hi = u.min(axis=0)[None, :], u.max(axis=0)[None, :]
    upper_f = np.zeros(n)
    # a grid's cut is a grid line, a separator as thin as it gets; elsewhere thin it
    thin = cut_coordinates is None
    for depth in range(_MAX_DEPTH + 1):
        counts = np.bincount(box[active], minlength=heap.size)
        small = counts[box[active]] <= leaf_size
        if depth == _MAX_DEPTH:
            small[:] = True
        final[active[small]] = heap[box[active[small]]]
        active = active[~small]
        if active.size == 0:
            break
        # cut every box across its longer side, at the middle
        axis = np.argmax(hi - lo, axis=1)
        cut = 0.5 * (lo[np.arange(heap.size), axis] + hi[np.arange(heap.size), axis])
        b = box[active]
        up = u[active, axis[b]] >= cut[b]
        if thin:
            sep, up = _thin_separator(g, active, up, b, heap.size, upper_f)
        else:
            # the separator: lower-half nodes with an upper-half neighbour (nodes of other
            # boxes are never neighbours of active ones: the separators in between are out)
            sep = ~up & _touches(g, active, up, upper_f)
        final[active[sep]] = heap[b[sep]]
        keep = ~sep
        active, b, up = active[keep], b[keep], up[keep]
        # the children: 2 b + up, renumbered to the boxes that still have nodes
        child = 2 * b + up
        used = np.zeros(2 * heap.size, dtype=bool)
        used[child] = True
        ids = np.cumsum(used) - 1
        box[active] = ids[child]
        kids = np.flatnonzero(used)
        parent, is_up = kids // 2, kids % 2 == 1
        ax = axis[parent]
        lo, hi = lo[parent].copy(), hi[parent].copy()
        k = np.arange(kids.size)
        lo[k[is_up], ax[is_up]] = cut[parent[is_up]]
        hi[k[~is_up], ax[~is_up]] = cut[parent[~is_up]]
        heap = 2 * heap[parent] + is_up
    # the key of every tree node once (a few hundred), not of every mesh node
    tree, which = np.unique(final, return_inverse=True)
    return np.lexsort((np.arange(n), _postorder_key(tree)[which.ravel()]))


def _touches(g: sp.csr_matrix, active: np.ndarray, mask: np.ndarray, work: np.ndarray) -> np.ndarray:
    """Which of the ``active`` nodes have a graph neighbour among ``active[mask]``
    (``work``: a float scratch array of the graph's size)."""
    work[:] = 0.0
    work[active[mask]] = 1.0
    return (g @ work)[active] > 0.0


def _thin_separator(g: sp.csr_matrix, active: np.ndarray, up: np.ndarray, b: np.ndarray,
                    n_boxes: int, work: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The thinner of two vertex separators of every box cut into halves (``up`` and not):
    (separator mask, the halves with the separator's dropped nodes moved) over ``active``.

    On either side, the nodes with a neighbour in the other half separate the halves.
    Those of them without a neighbour in the rest of their own half are not needed: they
    join the other half, and the rest of their own half still has no neighbour across.
    Per box the side with fewer separator nodes is kept (the lower one on a tie; a side
    with no node beyond its separator is not eligible, and where neither is, the lower
    side's separator stays whole, as in the plain bisection). On the
    quadratic tetrahedra of a housing the plain separator (the lower side's, unthinned)
    is about two node layers deep; thinned, the main job's rod factorises with a third
    less fill in half the time (docs/structures.md, "The compliance")."""
    sides = []
    for own in (~up, up):  # the lower side's separator, then the upper side's
        wide = own & _touches(g, active, ~own, work)
        rest = own & ~wide
        sep = wide & _touches(g, active, rest, work)
        # a side that is all separator would cut nothing once thinned: not eligible
        size = np.where(np.bincount(b[rest], minlength=n_boxes) > 0,
                        np.bincount(b[sep], minlength=n_boxes), np.inf)
        sides.append((wide, sep, size))
    (wide_lo, sep_lo, n_lo), (wide_up, sep_up, n_up) = sides
    use_up = (n_up < n_lo)[b]
    plain = (np.isinf(n_lo) & np.isinf(n_up))[b]  # neither: the lower side's, unthinned
    sep = np.where(use_up, sep_up, np.where(plain, wide_lo, sep_lo))
    # the dropped nodes cross over (the kept ones leave the box, whichever half they are in)
    return sep, np.where(use_up, up & ~wide_up, np.where(plain, up, up | wide_lo))


def _grid_coordinates(g: sp.csr_matrix, coords: np.ndarray) -> np.ndarray:
    """Coordinates in which the boxes are cut: along every axis the empirical
    distribution of the node coordinates (so a cut at the middle is a cut at the
    median node) times the axis' length in typical edge lengths (so a box's extent
    counts its cells). On a tensor-product grid, graded or not, these are the grid
    line indices."""
    n, d = coords.shape
    gc = g.tocoo()
    u = np.empty((n, d))
    for k in range(d):
        c = coords[:, k]
        span = float(np.ptp(c))
        if span == 0.0:
            u[:, k] = 0.0
            continue
        vals, inv = np.unique(np.round((c - c.min()) / span, 9), return_inverse=True)
        cdf = (inv.astype(float) + 0.5) / vals.size
        de = np.abs(c[gc.row] - c[gc.col])
        de = de[de > 1e-9 * span]
        cells = span / np.median(de) if de.size else float(vals.size)
        u[:, k] = cdf * cells
    return u


def _postorder_key(node: np.ndarray) -> np.ndarray:
    """A sort key of heap-numbered tree nodes in postorder (left subtree, right
    subtree, then the node): the path's bits as base-3 digits, closed by a 2."""
    node = np.asarray(node, dtype=np.int64)
    depth = np.zeros(node.shape, dtype=np.int64)
    t = node.copy()
    while np.any(t > 1):
        depth += t > 1
        t = np.where(t > 1, t >> 1, t)
    key = np.zeros(node.shape, dtype=np.int64)
    for k in range(_MAX_DEPTH + 1):
        # digit k: the k-th branch of the path (0 left, 1 right) or 2 past its end
        shift = depth - 1 - k
        bit = np.where(shift >= 0, (node >> np.maximum(shift, 0)) & 1, 2)
        key = key * 3 + bit
    return key


def cavity_last(order: np.ndarray, cavity: np.ndarray, position: np.ndarray,
                period: float | None = None) -> np.ndarray:
    """``order`` with the unknowns ``cavity`` moved behind all others, in the order of
    ``position`` along the sliding direction.

    In a JFO Newton matrix the cavitated unknowns (void fractions) couple among
    themselves only through the upwinded Couette transport, from a node to its
    neighbours downstream: in the flow order that block is triangular and its LU has
    no fill, in either direction. The pressure unknowns in ``order`` are eliminated
    first; the transport block then picks up only the products of the few
    rupture-boundary and reformation-boundary couplings. On the L/D = 1 bearing at 180
    x 60 (10 561 free dofs, 4 692 cavitated) the fine Newton matrix's LU has 363 k
    instead of 415 k nonzeros in the mesh's nested dissection (that of the pressure
    block alone: 338 k), docs/linear_solvers.md.

    Parameters
    ----------
    order : ndarray of int, shape (n,)
        Elimination order of all n unknowns (e.g. :func:`nested_dissection`).
    cavity : ndarray of bool, shape (n,)
        The cavitated unknowns.
    position : ndarray, shape (n,)
        Each unknown's coordinate along the sliding direction.
    period : float, optional
        The film's period along it (None: not periodic). The flow order is cut at the
        widest stretch of ``position`` without a cavitated unknown, so that a cavity
        across a periodic seam is not split into two ends that feed each other.

    Returns
    -------
    ndarray of int, shape (n,)
        The new order (a permutation, like ``order``).
    """
    order = np.asarray(order)
    cavity = np.asarray(cavity, dtype=bool)
    if not cavity.any():
        return order
    idx = np.flatnonzero(cavity)
    x = np.asarray(position, dtype=float)[idx]
    if period is not None and period > 0:
        x = np.mod(x, period)
        xs = np.unique(x)
        gaps = np.diff(np.append(xs, xs[0] + period))
        x = np.mod(x - xs[(int(np.argmax(gaps)) + 1) % xs.size], period)
    return np.concatenate([order[~cavity[order]], idx[np.argsort(x, kind="stable")]])


def cavity_coupling_pairs(A: sp.spmatrix, cavity: np.ndarray) -> int:
    """The pairs (rupture row, reformation column) of cavitated unknowns that the
    pressure block couples in :func:`cavity_last`: the fill predictor of that order.

    With the pressure unknowns F eliminated first, the cavitated block becomes
    ``A_CC - A_CF A_FF^-1 A_FC``. ``A_FF^-1`` couples every pressure node with every
    other of its connected component of the pressure graph (components are separated by
    cavitated or prescribed nodes), so the product is nonzero at every pair of a
    cavitated row fed by a component (an ``A_CF`` entry: the rupture boundary) and a
    cavitated column feeding the same component (an ``A_FC`` entry: the reformation
    boundary). That block fills the triangular transport block further downstream.
    Returns the number of such pairs, summed over the components.
    """
    A = sp.csr_matrix(A)
    n = A.shape[0]
    cavity = np.asarray(cavity, dtype=bool)
    counts = np.diff(A.indptr)
    row_cav = np.repeat(cavity, counts)
    col_cav = cavity[A.indices]
    fc = ~row_cav & col_cav  # reformation: a cavitated column in a pressure row
    cf = row_cav & ~col_cav  # rupture: a pressure column in a cavitated row
    if not (fc.any() and cf.any()):
        return 0
    rows = np.repeat(np.arange(n), counts)
    # the pressure graph (copies: eliminate_zeros works in place, and csgraph takes
    # stored zeros for edges)
    graph = sp.csr_matrix((~(row_cav | col_cav), A.indices.copy(), A.indptr.copy()), shape=(n, n))
    graph.eliminate_zeros()
    n_comp, label = connected_components(graph, directed=False)
    feeding = np.bincount(np.unique(label[rows[fc]].astype(np.int64) * n + A.indices[fc]) // n,
                          minlength=n_comp)
    fed = np.bincount(np.unique(label[A.indices[cf]].astype(np.int64) * n + rows[cf]) // n,
                      minlength=n_comp)
    return int(np.dot(feeding, fed))


def permuted(A: sp.spmatrix, order: np.ndarray) -> sp.csc_matrix:
    """``A[order][:, order]`` in CSC (rows permuted, columns relabelled: one pass)."""
    order = np.asarray(order)
    if order.shape != (A.shape[0],):
        raise ValueError(f"order: {order.shape[0]} entries for a {A.shape[0]}-dof matrix")
    inv = np.empty_like(order)
    inv[order] = np.arange(order.size)
    Ar = sp.csr_matrix(A)[order]
    return sp.csr_matrix((Ar.data, inv[Ar.indices], Ar.indptr), shape=A.shape).tocsc()


class PermutedPattern:
    """``A[order][:, order]`` in CSC for a fixed CSR pattern of A and a fixed order: the
    permuted index arrays and the map of A's stored values into them, built once, so that
    every later matrix on the same pattern is permuted by one gather of its values.

    Parameters
    ----------
    A : csr_matrix (n, n)
        The pattern (its values are not used).
    order : ndarray of int, shape (n,)
    """

    def __init__(self, A: sp.csr_matrix, order: np.ndarray):
        order = np.asarray(order)
        n = A.shape[0]
        if order.shape != (n,):
            raise ValueError(f"order: {order.shape[0]} entries for a {n}-dof matrix")
        # the permutation of the entries' positions, by scipy's own (compiled) row gather
        # and CSR -> CSC conversion of their numbers (exact in float64 below 2^53)
        numbered = sp.csr_matrix((np.arange(A.indices.size, dtype=float), A.indices, A.indptr), shape=A.shape)
        P = permuted(numbered, order)
        self.src = P.data.astype(np.int64)
        self.indices, self.indptr = P.indices, P.indptr
        self.order = order.copy()
        self.shape = A.shape
        self._pattern = (A.indptr.copy(), A.indices.copy())

    def matches(self, A: sp.csr_matrix, order: np.ndarray) -> bool:
        """Whether A has this pattern and ``order`` is this order."""
        return (A.shape == self.shape and np.array_equal(order, self.order)
                and np.array_equal(A.indptr, self._pattern[0])
                and np.array_equal(A.indices, self._pattern[1]))

    def permute(self, A: sp.csr_matrix) -> sp.csc_matrix:
        """``A[order][:, order]`` in CSC, for A on this pattern."""
        return sp.csc_matrix((A.data[self.src], self.indices, self.indptr), shape=self.shape)


class OrderedLU:
    """SuperLU factors of ``A[order][:, order]`` in SuperLU's natural column order, so
    that the order's fill survives; :meth:`solve` takes and returns A's numbering.

    Parameters
    ----------
    A : sparse (n, n)
    order : ndarray of int, shape (n,)
        E.g. :func:`nested_dissection`.
    diag_pivot_thresh : float
        SuperLU's threshold for keeping the diagonal pivot (0: always).
    drop_zeros : bool
        Drop stored zeros before factorising.
    pattern : PermutedPattern, optional
        The permutation of A's pattern in ``order``, built beforehand (A must be a CSR
        matrix on it): A is then permuted by one gather of its values.

    Raises
    ------
    RuntimeError
        SuperLU's, for an exactly singular pivot.
    """

    def __init__(self, A: sp.spmatrix, order: np.ndarray, *, diag_pivot_thresh: float = 0.1,
                 drop_zeros: bool = False, pattern: PermutedPattern | None = None):
        Ap = permuted(A, order) if pattern is None else pattern.permute(A)
        if drop_zeros:
            Ap.eliminate_zeros()
        self.order = np.asarray(order)
        self.lu = splu(Ap, permc_spec="NATURAL", diag_pivot_thresh=diag_pivot_thresh,
                       options={"SymmetricMode": True})

    @property
    def nnz(self) -> int:
        """Nonzeros of L + U."""
        return int(self.lu.L.nnz + self.lu.U.nnz)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x = A^-1 b for b of shape (n,) or (n, k)."""
        y = self.lu.solve(np.ascontiguousarray(np.asarray(b, dtype=float)[self.order]))
        x = np.empty_like(y)
        x[self.order] = y
        return x


def fill_in(A: sp.spmatrix, order: np.ndarray | None = None, **splu_options) -> int:
    """Nonzeros of SuperLU's L + U for A, in the given order (natural column order
    then) or with SuperLU's own ordering (``order=None``): a measure of an order."""

    if order is None:
        lu = splu(sp.csc_matrix(A), **splu_options)
    else:
        lu = splu(permuted(A, order), permc_spec="NATURAL", **splu_options)
    return int(lu.L.nnz + lu.U.nnz)
