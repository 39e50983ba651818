"""The gap: clearance, shell profile, wear, elastic displacement and journal position.

    gap(phi, z) = c + s(phi, z) + u(phi, z) - [eX(z) cos phi + eY(z) sin phi]

with e(z) = e0 + z t (+ w(z), the shaft's elastic deflection) (docs/theory.md, "The gap").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validation import finite_array
from ..geometry import BearingGeometry
from .mesh import FilmMesh


@dataclass(frozen=True)
class JournalPosition:
    """Journal centre position in the bearing frame.

    Parameters
    ----------
    eccentricity : (float, float)
        Mid-plane eccentricity (eX, eY), m.
    tilt : (float, float)
        Slope of the journal axis (tX, tY), dimensionless (m/m).
    """

    eccentricity: tuple = (0.0, 0.0)
    tilt: tuple = (0.0, 0.0)

    def __post_init__(self):
        e = finite_array("eccentricity", self.eccentricity, shape=(2,))
        t = finite_array("tilt", self.tilt, shape=(2,))
        object.__setattr__(self, "eccentricity", tuple(float(v) for v in e))
        object.__setattr__(self, "tilt", tuple(float(v) for v in t))


def rigid_gap(geom: BearingGeometry, phi, z, position: JournalPosition,
              deflection: Callable | None = None) -> np.ndarray:
    """Gap of the rigid bearing with its manufactured profile at (phi, z), m.

    Parameters
    ----------
    phi, z : ndarray
        Angle (rad) and axial position (m), broadcast together.
    deflection : callable, optional
        Shaft axis deflection w(z) -> (wX, wY) arrays, m.
    """
    phi = np.asarray(phi, dtype=float)
    z = np.asarray(z, dtype=float)
    eX = position.eccentricity[0] + z * position.tilt[0]
    eY = position.eccentricity[1] + z * position.tilt[1]
    if deflection is not None:
        wX, wY = deflection(z)
        eX = eX + wX
        eY = eY + wY
    return geom.radial_clearance + geom.profile_at(phi, z) - (eX * np.cos(phi) + eY * np.sin(phi))


def quadrature_trig(fm: FilmMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(phi, cos phi, sin phi) at the quadrature points of a bearing film, each of shape
    (n_elements, n_quad): computed once and kept on the mesh, read-only."""
    if fm._cache.trig_q is None:
        if fm.radius is None:
            raise ValueError("quadrature_trig needs a bearing film mesh (from film_mesh)")
        phiq = fm._quadrature_xz()[0] / fm.radius
        out = (phiq, *_cos_sin(fm, phiq))
        for a in out:
            a.flags.writeable = False
        fm._cache.trig_q = out
    return fm._cache.trig_q


def _cos_sin(fm: FilmMesh, phiq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of the quadrature points' angles ``phiq`` (n_elements, n_quad).

    On a tensor-product film mesh (:func:`~ehdfem.film.mesh.film_mesh` without holes) the
    angle of a quadrature point depends on its cell's column and on the cell's diagonal,
    which differs only between the two axial halves: every cell row repeats the first
    row's angles (below the mid-plane) or the last row's (above it). There cos and sin are
    evaluated on those two rows and copied, after checking that the angles are those
    rows' copies to the bit (so the values are exactly the direct evaluation's); a 120 x 20
    film evaluates 2 880 points instead of 28 800. Any other mesh evaluates them all.
    """
    lines = fm._cache.grid_lines
    if lines is not None and phiq.ndim == 2:
        nxc, z = lines[0].size, lines[1]
        nzc = z.size - 1
        if nzc > 2 and phiq.shape[0] == 2 * nxc * nzc:
            p4 = phiq.reshape(2, nxc, nzc, phiq.shape[1])
            upper = (0.5 * (z[:-1] + z[1:]) > 0.5 * (z[0] + z[-1])).astype(np.intp)
            rows = p4[:, :, [0, -1], :]
            if np.array_equal(rows[:, :, upper, :], p4):
                return (np.cos(rows)[:, :, upper, :].reshape(phiq.shape),
                        np.sin(rows)[:, :, upper, :].reshape(phiq.shape))
    return np.cos(phiq), np.sin(phiq)


def _trig(fm: FilmMesh):
    """(cos, sin) of phi at the dofs and the quadrature points, kept on the mesh: every
    Newton trial of a load-cycle step needs them (6 % of a step when recomputed)."""
    if fm._cache.trig is None:
        phin = fm.phi
        _, cq, sq = quadrature_trig(fm)
        cn, sn = np.cos(phin), np.sin(phin)
        cn.flags.writeable = False
        sn.flags.writeable = False
        fm._cache.trig = (cn, sn, cq, sq)
    return fm._cache.trig


def bearing_gap(fm: FilmMesh, geom: BearingGeometry, position: JournalPosition, *,
                profile: np.ndarray | None = None, displacement: np.ndarray | None = None,
                deflection: Callable | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Gap at the dofs and at the quadrature points.

    The rigid part is evaluated exactly at the quadrature points
    (interpolating it from the nodes biases integrals such as the asperity load);
    nodal fields are interpolated.

    Parameters
    ----------
    profile : ndarray, shape (n_dofs,), optional
        Nodal profile deviation (e.g. accumulated wear), m, added to ``geom.profile``.
    displacement : ndarray, shape (n_dofs,), optional
        Elastic radial displacement of the shell surface, positive outwards, m.

    Returns
    -------
    gap_dofs : ndarray, shape (n_dofs,)
    gap_quad : ndarray, shape (n_elements, n_quad)
    """
    if fm.radius is None:
        raise ValueError("bearing_gap needs a bearing film mesh (from film_mesh)")
    xq, zq = fm._quadrature_xz()  # read-only: callables below get copies
    # rigid_gap with the cached cos and sin (the journal position changes, phi does not)
    cn, sn, cq, sq = _trig(fm)
    (eX, eY), (tX, tY) = position.eccentricity, position.tilt
    c = geom.radial_clearance
    zn = fm.z
    eXn, eYn = eX + zn * tX, eY + zn * tY
    eXq, eYq = eX + zq * tX, eY + zq * tY
    if deflection is not None:
        wX, wY = deflection(zn)
        eXn, eYn = eXn + wX, eYn + wY
        wX, wY = deflection(zq.copy())
        eXq, eYq = eXq + wX, eYq + wY
    if geom.profile is None:
        gn = c - (eXn * cn + eYn * sn)
        gq = c - (eXq * cq + eYq * sq)
    else:  # the profile callable is evaluated every time (it is the user's function)
        gn = c + geom.profile_at(fm.phi, zn) - (eXn * cn + eYn * sn)
        gq = c + geom.profile_at(xq / fm.radius, zq.copy()) - (eXq * cq + eYq * sq)
    for name, field in (("profile", profile), ("displacement", displacement)):
        if field is None:
            continue
        f = finite_array(name, field, shape=(fm.n_dofs,))
        gn = gn + f
        gq = gq + fm.ops.interpolate(f)
    return gn, gq
