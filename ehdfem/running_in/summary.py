"""Summaries of a running-in run: the worn zone, why it stopped, the per-step history.

Plain functions on a film mesh, the nodal wear and the records of
:func:`ehdfem.running_in.loop.running_in`, usable from a script as from the
``ehdfem`` command (whose summary.json holds exactly these numbers). SI units.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..structure.coupling import axial_stations
from .loop import Criteria, OperatingPoint, RunningInRecord

__all__ = [
    "RECORD_KEYS",
    "STEP_METRICS",
    "WORN_ZONE_THRESHOLD",
    "filtered_max",
    "is_run_in",
    "step_history",
    "stopped_by",
    "summarize",
    "worn_zone",
]

#: the worn zone: the film dofs whose wear depth exceeds this fraction of the largest
WORN_ZONE_THRESHOLD = 0.05

#: the record scalars of each step in :func:`step_history`
RECORD_KEYS = (
    "step",
    "point",
    "point_name",
    "operating_time",
    "duration",
    "peak_asperity_pressure",
    "asperity_load_share",
    "gap_min",
    "p_max",
    "friction_power",
    "friction_torque",
    "max_wear_depth",
    "max_increment",
    "worn_volume",
    "cycles",
)


#: the load-cycle scalars of each step in :func:`step_history` (from the record's
#: ``metrics``; the suffix says whether it is the cycle's maximum, minimum, mean or integral)
STEP_METRICS = (
    "eccentricity_ratio_cycle_max",
    "gap_min_ratio_cycle_min",
    "gap_min_cycle_min_phi",
    "gap_min_cycle_min_z",
    "gap_min_mid_plane_cycle_min",
    "gap_min_mid_plane_cycle_min_phi",
    "gap_min_edge_z0_cycle_min",
    "gap_min_edge_z1_cycle_min",
    "peak_asperity_pressure_cycle_max_phi",
    "peak_asperity_pressure_cycle_max_z",
    "contact_area_cycle_max",
    "contact_area_cycle_mean",
    "asperity_area_cycle_max",
    "asperity_area_cycle_mean",
    "asperity_load_share_cycle_mean",
    "supply_flow_cycle_mean",
    "side_flow_z0_cycle_mean",
    "side_flow_z1_cycle_mean",
    "flow_balance_cycle_integral",
    "mass_balance_cycle_integral",
    "friction_torque_hydrodynamic_cycle_mean",
    "friction_torque_asperity_cycle_mean",
)

#: what the record scalars of a step are over its load cycle (the summary's ``kinds``;
#: ``_first`` and unsuffixed keys of :func:`summarize` are the first and the final step's)
RECORD_KINDS = {
    "peak_asperity_pressure": "cycle_max",
    "asperity_load_share": "cycle_max",
    "gap_min": "cycle_min",
    "p_max": "cycle_max",
    "friction_power": "cycle_mean",
    "friction_torque": "cycle_mean",
}


def _above(pos, f, thr, lo, hi, periodic=False):
    """Length of {x : f(x) > thr} for the piecewise-linear interpolant of ``f`` on the
    sorted positions ``pos``; on [lo, hi] (constant beyond the first and last position), or
    on the circle [lo, hi) for ``periodic``."""
    a = np.asarray(f, dtype=float) - thr
    x = np.asarray(pos, dtype=float)
    if periodic:
        x, a = np.append(x, x[0] + (hi - lo)), np.append(a, a[0])
    else:
        total = (x[0] - lo) * (a[0] > 0) + (hi - x[-1]) * (a[-1] > 0)
    d = np.diff(x)
    a0, a1 = a[:-1], a[1:]
    both = (a0 > 0) & (a1 > 0)
    cross = (a0 > 0) != (a1 > 0)
    part = np.where(cross, np.maximum(a0, a1) / np.where(cross, np.abs(a0 - a1), 1.0), 0.0)
    inside = float(np.sum(d * both) + np.sum(d * part))
    return inside if periodic else float(total + inside)


def _from_edge(pos, f, thr, lo):
    """Distance from ``lo`` (pos[0] == lo) to where the piecewise-linear interpolant of ``f``
    first falls to ``thr``; 0 where f(lo) <= thr, pos[-1] - lo where it never does."""
    if not f[0] > thr:
        return 0.0
    below = np.flatnonzero(np.asarray(f) <= thr)
    if below.size == 0:
        return float(pos[-1] - lo)
    k = int(below[0])
    s = (f[k - 1] - thr) / (f[k - 1] - f[k])
    return float(pos[k - 1] + s * (pos[k] - pos[k - 1]) - lo)


def filtered_max(mesh, field) -> float:
    """The largest value of a nodal field filtered along the circumference: on each axial
    station's ring of nodes (in the order around, periodic) the (1, 2, 1) / 4 average of
    each node and its two neighbours.

    The film's triangulation alternates its split diagonal from cell to cell around, so
    the nodes of an edge row alternately touch two and four triangles, and a lumped
    projection of a field that falls steeply across the edge cell (the wear at an edge)
    carries a two-node oscillation around. The filter removes that mode exactly (its
    response at the two-node wavelength is zero) and changes a smooth field by
    h^2 / 4 times its second derivative: its maximum converges under circumferential
    refinement where the nodal maximum, which picks the oscillation's crests, does not.
    """
    f = np.asarray(field, dtype=float)
    _, station = axial_stations(mesh)
    phi = np.mod(mesh.phi, 2 * np.pi)
    best = -np.inf
    for k in np.unique(station):
        ring = np.flatnonzero(station == k)
        v = f[ring[np.argsort(phi[ring], kind="stable")]]
        if v.size >= 3:
            v = 0.25 * (np.roll(v, 1) + 2.0 * v + np.roll(v, -1))
        best = max(best, float(v.max()))
    return best


def worn_zone(mesh, wear, threshold: float = WORN_ZONE_THRESHOLD) -> dict:
    """The deepest wear and the extent of the worn zone of a nodal wear field.

    The worn zone is where the wear depth exceeds ``threshold`` times the largest depth.
    Its extents are measured on two profiles of the field, linearly interpolated between
    the nodes: the axial profile (at every axial node position, the deepest wear around
    the circumference) and the circumferential profile (at every circumferential node
    position, the deepest wear across the width). The axial extent is the length over
    which the axial profile exceeds the threshold; per edge, the distance from that edge
    to where the axial profile first falls to the threshold (the worn zone's contour);
    the circumferential extent is the angle over which the circumferential profile
    exceeds it (periodic). Interpolated contours move continuously with the field, so
    they converge under mesh refinement instead of jumping by whole cells.

    Parameters
    ----------
    mesh : FilmMesh
        A bearing film.
    wear : ndarray, shape (n_dofs,)
        Wear depth, m.

    Returns
    -------
    dict
        ``max_wear_depth`` (m), ``max_wear_location`` ([phi in [0, 2 pi), z], rad and
        m), ``worn_zone_axial_extent`` (m), ``worn_zone_axial_extent_per_edge``
        ([from z = -B/2, from z = +B/2], m), ``worn_zone_circumferential_extent`` (rad),
        ``worn_area`` (m^2: the lumped nodal areas of the nodes above the threshold),
        ``worn_zone_threshold`` (-), ``max_wear_depth_mid_plane`` (m, the deepest wear at
        the axial station nearest z = 0: edge wear has it well below ``max_wear_depth``),
        ``max_wear_depth_filtered`` (m, :func:`filtered_max`).
    """
    w = np.asarray(wear, dtype=float)
    phi = np.mod(mesh.phi, 2 * np.pi)
    j = int(np.argmax(w))
    wmax = float(w[j])
    out = {
        "max_wear_depth": wmax,
        "max_wear_location": [float(phi[j]), float(mesh.z[j])],
        "worn_zone_axial_extent": 0.0,
        "worn_zone_axial_extent_per_edge": [0.0, 0.0],
        "worn_zone_circumferential_extent": 0.0,
        "worn_area": 0.0,
        "worn_zone_threshold": threshold,
    }
    zs, station = axial_stations(mesh)
    mid = station == int(np.argmin(np.abs(zs)))
    out["max_wear_depth_mid_plane"] = float(w[mid].max())
    out["max_wear_depth_filtered"] = filtered_max(mesh, w)
    if not wmax > 0:
        return out
    thr = threshold * wmax
    lo, hi = mesh.z_min, mesh.z_min + mesh.width
    axial = np.full(zs.size, -np.inf)
    np.maximum.at(axial, station, w)
    # circumferential node positions (the grid lines and the nodes snapped to hole circles)
    ph, inv = np.unique(np.round(phi, 12), return_inverse=True)
    around = np.full(ph.size, -np.inf)
    np.maximum.at(around, inv, w)
    out.update(
        {
            "worn_zone_axial_extent": _above(zs, axial, thr, lo, hi),
            "worn_zone_axial_extent_per_edge": [
                _from_edge(zs - lo, axial, thr, 0.0),
                _from_edge((hi - zs)[::-1], axial[::-1], thr, 0.0),
            ],
            "worn_zone_circumferential_extent": _above(ph, around, thr, 0.0, 2 * np.pi,
                                                       periodic=True),
            "worn_area": float(mesh.lumped_mass()[w > thr].sum()),
        }
    )
    return out


def is_run_in(record: RunningInRecord, criteria: Criteria) -> bool:
    """Whether the step ``record`` meets the ``criteria`` (contact has become insignificant)."""
    return criteria.met(record.peak_asperity_pressure, record.asperity_load_share,
                        record.max_increment)


def stopped_by(records: Sequence[RunningInRecord], programme: Sequence[OperatingPoint],
               criteria: Criteria) -> str:
    """Why a run ended: ``"criteria"`` (the last point run in), ``"duration"`` (the last
    point's operating time used up) or ``"max_steps"`` (the step limit came first)."""
    last = records[-1]
    here = [r for r in records if r.point == last.point]
    dur = programme[last.point].duration
    used_up = dur is not None and sum(r.duration for r in here) >= dur * (1 - 1e-12)
    met = is_run_in(last, criteria)
    if last.point == len(programme) - 1 and (met or used_up):
        return "criteria" if met else "duration"
    return "max_steps"


def step_history(mesh, records: Sequence[RunningInRecord]) -> dict:
    """Per-step lists: the :data:`RECORD_KEYS` scalars and the place of the deepest wear
    (``max_wear_phi``, rad; ``max_wear_z``, m)."""
    history = {k: [getattr(r, k) for r in records] for k in RECORD_KEYS}
    locations = [worn_zone(mesh, r.wear)["max_wear_location"] for r in records]
    history["max_wear_phi"] = [loc[0] for loc in locations]
    history["max_wear_z"] = [loc[1] for loc in locations]
    for k in STEP_METRICS:  # None for a step of a checkpoint written before they were kept
        history[k] = [(r.metrics or {}).get(k) for r in records]
    return history


def _step_metric_scalars(first: RunningInRecord, last: RunningInRecord) -> dict:
    """The :data:`STEP_METRICS` of the first (``_first``) and last (``_final``) step, and the
    kinds of the summary's scalars."""
    out = {}
    for k in STEP_METRICS:
        out[f"{k}_first"] = (first.metrics or {}).get(k)
        out[f"{k}_final"] = (last.metrics or {}).get(k)
    kinds = {k: f"final step, {kind}" for k, kind in RECORD_KINDS.items()}
    kinds.update({f"{k}_first": f"first step, {kind}" for k, kind in RECORD_KINDS.items()})
    for k in STEP_METRICS:
        kind = next(s for s in ("cycle_max", "cycle_min", "cycle_mean", "cycle_integral") if s in k)
        kinds[f"{k}_first"] = f"first step, {kind}"
        kinds[f"{k}_final"] = f"final step, {kind}"
    kinds.update({"max_wear_depth": "final", "worn_volume": "final", "operating_time": "final"})
    out["kinds"] = kinds
    return out


def summarize(mesh, records: Sequence[RunningInRecord], programme: Sequence[OperatingPoint],
              criteria: Criteria, *, steps_resumed: int = 0) -> dict:
    """The scalars of a run (as in summary.json): steps, operating time, whether and why it
    ended, the worn zone of the last step's wear (:func:`worn_zone`), the worn volume and
    the first and last step's contact, film and friction scalars and (``_first``,
    ``_final``) their :data:`STEP_METRICS`, and ``kinds`` (key -> what kind of number it
    is: ``"final step, cycle_max"``, ...), SI."""
    first, last = records[0], records[-1]
    return {
        "steps": len(records),
        "steps_resumed": steps_resumed,
        "operating_points": len(programme),
        "operating_time": last.operating_time,
        "run_in": is_run_in(last, criteria),
        "stopped_by": stopped_by(records, programme, criteria),
        **worn_zone(mesh, np.asarray(last.wear, dtype=float)),
        "worn_volume": last.worn_volume,
        "peak_asperity_pressure": last.peak_asperity_pressure,
        "peak_asperity_pressure_first": first.peak_asperity_pressure,
        "asperity_load_share": last.asperity_load_share,
        "asperity_load_share_first": first.asperity_load_share,
        "gap_min": last.gap_min,
        "gap_min_first": first.gap_min,
        "p_max": last.p_max,
        "p_max_first": first.p_max,
        "friction_power": last.friction_power,
        "friction_power_first": first.friction_power,
        "friction_torque": last.friction_torque,
        "friction_torque_first": first.friction_torque,
        **_step_metric_scalars(first, last),
    }
