"""P1 interpolation from a coarser film mesh of the same bearing (the nested start).

Film meshes are tensor grids in (x, z), grid lines moved onto supply edges and
nodes near hole circles snapped onto them (:func:`ehdfem.film.mesh.film_mesh`). A fine
node is located in the coarse grid by two binary searches on the coarse grid lines
and then in one of the cell's two triangles by its barycentric coordinates. Nodes
that the snapping moved out of their tensor cell (near a hole) are located among the
triangles of the 3 x 3 neighbouring cells. All of it is vectorised: O(n log n) with a
small constant, where a general point locator (Qhull's Delaunay in
``scipy.interpolate.LinearNDInterpolator``) took 0.6 s at 5e4 nodes, a quarter of the
whole solve.
"""

from __future__ import annotations

import numpy as np


def _grid_lines(fm, nx: int, nz: int):
    """The x and z grid lines of a tensor film mesh (medians over the snapped nodes)."""
    p = fm.mesh.p
    if p.shape[1] != nx * nz or fm.mesh.t.shape[1] != 2 * (nx - 1) * (nz - 1):
        return None
    X = p[0].reshape(nx, nz)
    Z = p[1].reshape(nx, nz)
    return np.median(X, axis=1), np.median(Z, axis=0)


def barycentric(p, t, tri, x, z):
    """Barycentric coordinates (3, n) of points (x, z) in triangles ``tri`` (n,) of the mesh
    with nodes ``p`` (2, N) and triangles ``t`` (3, M); the P1 interpolant at the points is
    the sum of the three nodal values weighted by them."""
    a, b, c = (p[:, t[k, tri]] for k in range(3))
    det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
    l1 = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (z - a[1])) / det
    l2 = ((b[0] - a[0]) * (z - a[1]) - (x - a[0]) * (b[1] - a[1])) / det
    return np.vstack([1.0 - l1 - l2, l1, l2])


def prolongate(coarse, fine, values: np.ndarray, shape: tuple[int, int]) -> np.ndarray | None:
    """Interpolate coarse dof values (n_coarse, k) to the fine mesh's dofs (n_fine, k).

    Parameters
    ----------
    coarse, fine : FilmMesh
        Of the same bearing; ``coarse`` built by ``film_mesh`` with ``shape`` =
        (n_circumferential + 1, n_axial + 1) grid lines.
    values : ndarray, shape (n_coarse_dofs, k)
    shape : (int, int)

    Returns
    -------
    ndarray, shape (n_fine_dofs, k), or None if the coarse mesh is not a tensor grid
    of that shape (the caller then starts cold).

    Notes
    -----
    Where each fine dof lies in the coarse mesh (its triangle's nodes and barycentric
    weights) depends on the two meshes alone: it is kept on ``fine`` for the coarse mesh
    and shape of the last call, so that every later nested start on a kept mesh only
    applies the weights.
    """
    located = _located(coarse, fine, shape)
    if located is None:
        return None
    nodes, lam = located
    nodal = coarse.T @ np.asarray(values, dtype=float).reshape(coarse.n_dofs, -1)
    return sum(lam[k][:, None] * nodal[nodes[k]] for k in range(3))


def _located(coarse, fine, shape: tuple[int, int]):
    """(coarse nodes (3, n_fine_dofs), their weights (3, n_fine_dofs)) of the fine dofs, or
    None (not a tensor grid of ``shape``, or a dof outside the coarse film); kept on
    ``fine`` for the last (coarse, shape)."""
    kept = fine._cache.prolongation
    if kept is not None and kept[0] is coarse and kept[1] == tuple(shape):
        return kept[2]
    located = _locate(coarse, fine, shape)
    if located is not None:
        for a in located:
            a.flags.writeable = False
    fine._cache.prolongation = (coarse, tuple(shape), located)
    return located


def _locate(coarse, fine, shape: tuple[int, int]):
    """The search behind :func:`_located`."""
    nx, nz = shape
    lines = _grid_lines(coarse, nx, nz)
    if lines is None:
        return None
    xl, zl = lines
    p, t = coarse.mesh.p, coarse.mesh.t
    ncell = (nx - 1) * (nz - 1)
    x, z = fine.x, fine.z
    L = coarse.length
    if coarse.periodic:
        x = np.where(x >= xl[-1], x - L, x)
        x = np.where(x < xl[0], x + L, x)
    ci = np.clip(np.searchsorted(xl, x, side="right") - 1, 0, nx - 2)
    cj = np.clip(np.searchsorted(zl, z, side="right") - 1, 0, nz - 2)
    n = x.size
    best_tri = np.zeros(n, dtype=int)
    best_lam = np.full((3, n), np.nan)
    best_min = np.full(n, -np.inf)

    def consider(idx, cell, xs=None):
        """Keep, per point, the triangle of ``cell`` (either half) it lies deepest in."""
        for tri in (cell, cell + ncell):
            lam = barycentric(p, t, tri, x[idx] if xs is None else xs, z[idx])
            mn = lam.min(axis=0)
            better = mn > best_min[idx]
            sel = idx[better]
            best_min[sel] = mn[better]
            best_tri[sel] = tri[better]
            best_lam[:, sel] = lam[:, better]

    every = np.arange(n)
    consider(every, ci * (nz - 1) + cj)
    tol = -1e-9
    out = np.flatnonzero(best_min < tol)
    if out.size:  # moved by the hole snapping: search the neighbouring cells
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di == 0 and dj == 0:
                    continue
                ii = ci[out] + di
                if coarse.periodic:
                    ii = ii % (nx - 1)
                jj = cj[out] + dj
                ok = (ii >= 0) & (ii <= nx - 2) & (jj >= 0) & (jj <= nz - 2)
                if np.any(ok):
                    consider(out[ok], ii[ok] * (nz - 1) + jj[ok])
        still = np.flatnonzero(best_min < tol)
        if still.size:
            # periodic wrap: a point near x = 0 may sit in a cell at x = L (or back)
            for shift in (L, -L):
                xs = x[still] + shift
                ii = np.clip(np.searchsorted(xl, xs, side="right") - 1, 0, nx - 2)
                for di in (-1, 0, 1):
                    iw = np.clip(ii + di, 0, nx - 2)
                    for dj in (-1, 0, 1):
                        consider(still, iw * (nz - 1) + np.clip(cj[still] + dj, 0, nz - 2), xs)
    if np.any(best_min < -1e-6):  # outside the coarse film: no reliable start
        return None
    lam = np.clip(best_lam, 0.0, None)
    lam /= lam.sum(axis=0)
    return t[:, best_tri], lam
