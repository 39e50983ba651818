"""Pictures of film fields: filled contour maps over the unwrapped film.

matplotlib is imported inside the functions (an optional dependency at the edge),
and only through :class:`matplotlib.figure.Figure`: no pyplot, no global figure
state, no ``show()``; files are rendered with the Agg canvas whatever backend the
caller has selected.

Axes: bearing films are drawn over (phi in deg, z in mm); plain rectangles over
(x in mm, z in mm). Load cycles: :func:`plot_orbit` draws the journal orbit inside
the clearance circle (um), :func:`plot_cycle_history` the histories over the cycle
(from the arrays of ``summary.json``'s ``history``, SI), :func:`plot_load_diagram`
the polar load diagram and :func:`plot_cycle_extremes` the smallest gap and the
peak pressures over the cycle with where they are, :func:`plot_polar_load` a
polar load diagram (a crank train's bearing load). Elastic bearings:
:func:`plot_shaft_deflection`. Running-in: :func:`plot_wear_map`, the wear profiles
along a line (:func:`plot_axial_wear_profile`, :func:`plot_circumferential_wear_profile`)
and :func:`plot_running_in_history` over the running-in steps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .film.prolong import barycentric

__all__ = [
    "draw_field",
    "plot_axial_wear_profile",
    "plot_circumferential_wear_profile",
    "plot_cycle_extremes",
    "plot_cycle_history",
    "plot_field",
    "plot_film_maps",
    "plot_load_diagram",
    "plot_orbit",
    "plot_polar_load",
    "plot_running_in_history",
    "plot_shaft_deflection",
    "plot_wear_map",
]


def _nodal(mesh, values, name: str = "values") -> np.ndarray:
    """Values on every mesh node from a dof array (or a nodal array, returned as is)."""
    v = np.asarray(values, dtype=float)
    n_nodes = mesh.mesh.p.shape[1]
    if v.shape == (n_nodes,):
        return v
    if v.shape == (mesh.n_dofs,):
        return np.asarray(mesh.to_nodes(v), dtype=float)
    raise ValueError(
        f"{name} must have shape ({mesh.n_dofs},) (dofs) or ({n_nodes},) (nodes), got {v.shape}"
    )


def _plane(mesh, x, z):
    """Plot coordinates of film points (x, z in m) and the axis labels."""
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    if mesh.radius is not None:
        return np.degrees(x / mesh.radius), 1e3 * z, r"circumferential angle $\varphi$ (deg)"
    return 1e3 * x, 1e3 * z, "x (mm)"


def _levels(v, levels, vmin, vmax):
    """Band edges: given, or about ``levels`` bands on round numbers covering [vmin, vmax]."""
    from matplotlib.ticker import MaxNLocator

    if not np.isscalar(levels):
        return np.asarray(levels, dtype=float)
    lo = float(np.min(v)) if vmin is None else float(vmin)
    hi = float(np.max(v)) if vmax is None else float(vmax)
    if not hi > lo:  # a constant field: one band around its value
        d = max(abs(lo), 1.0) * 1e-6
        return np.array([lo - d, hi + d])
    edges = MaxNLocator(nbins=int(levels), steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    # keep the bands inside the requested range when it was given, and covering it
    if vmin is not None:
        edges = edges[edges >= lo]
        if edges.size == 0 or edges[0] > lo + 1e-9 * (hi - lo):
            edges = np.concatenate([[lo], edges])
    if vmax is not None:
        edges = edges[edges <= hi]
        if edges[-1] < hi - 1e-9 * (hi - lo):
            edges = np.concatenate([edges, [hi]])
    return edges


def _outline_supply(ax, mesh):
    """Dashed outlines of the supply regions (convex hulls of their dofs)."""

    for reg in mesh.supply:
        x, z = mesh.x[reg.dofs], mesh.z[reg.dofs]
        if mesh.radius is not None and np.ptp(x) > 0.5 * mesh.length:
            continue  # straddles the seam: a hull in the unwrapped plane would be wrong
        u, w, _ = _plane(mesh, x, z)
        pts = np.column_stack([u, w])
        try:
            hull = ConvexHull(pts)
        except (QhullError, ValueError):  # fewer than three points or all on a line
            ax.plot(u, w, ls="--", color="0.6", lw=1.0)
            continue
        ring = np.append(hull.vertices, hull.vertices[0])
        ax.plot(pts[ring, 0], pts[ring, 1], ls="--", color="0.6", lw=1.0)


def draw_field(
    ax,
    mesh,
    values,
    *,
    scale: float = 1.0,
    levels=20,
    cmap: str = "viridis",
    vmin=None,
    vmax=None,
    colorbar_label: str | None = None,
    supply: bool = True,
):
    """Draw a filled contour map of a film field into a matplotlib ``Axes``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    mesh : FilmMesh
    values : ndarray, shape (n_dofs,) or (n_nodes,)
        The field in SI units (dof arrays are mapped to the nodes, the periodic
        seam duplicated).
    scale : float
        Factor from SI to the plotted unit (1e-6 for MPa, 1e6 for um).
    levels : int or sequence of float
        About this many colour bands on round numbers, or their edges in the plotted unit.
    vmin, vmax : float, optional
        Range of the bands in the plotted unit (default: the data range).
    colorbar_label : str, optional
        Adds a colour bar with this label.
    supply : bool
        Outline the supply holes and grooves (dashed grey).

    Returns
    -------
    matplotlib.tri.TriContourSet
    """
    from matplotlib.tri import Triangulation

    v = scale * _nodal(mesh, values)
    p = mesh.mesh.p
    u, w, xlabel = _plane(mesh, p[0], p[1])
    tri = Triangulation(u, w, np.asarray(mesh.mesh.t).T)
    cs = ax.tricontourf(tri, v, levels=_levels(v, levels, vmin, vmax), cmap=cmap, extend="both")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("axial position z (mm)")
    if mesh.radius is not None:
        ax.set_xlim(0.0, 360.0)
        ax.set_xticks(np.arange(0.0, 361.0, 45.0))
    if supply:
        _outline_supply(ax, mesh)
    if colorbar_label is not None:
        ax.figure.colorbar(cs, ax=ax, label=colorbar_label)
    return cs


def plot_field(
    mesh,
    nodal_values,
    label: str,
    path,
    *,
    scale: float = 1.0,
    title: str | None = None,
    levels=20,
    cmap: str = "viridis",
    vmin=None,
    vmax=None,
    mark=None,
    figsize=(9.0, 3.6),
    dpi: int = 150,
) -> Path:
    """Write a PNG contour map of one film field.

    Parameters
    ----------
    mesh : FilmMesh
    nodal_values : ndarray, shape (n_dofs,) or (n_nodes,)
        The field, SI.
    label : str
        Colour-bar label with the plotted unit, e.g. ``"pressure (MPa)"``.
    path : str or Path
        Output file (``.png``); parent folders are created.
    scale, levels, cmap, vmin, vmax :
        See :func:`draw_field`.
    title : str, optional
    mark : (float, float), optional
        A point (x, z) in m to mark with a cross (e.g. the smallest gap).
    figsize : (float, float)
        Inches.
    dpi : int

    Returns
    -------
    Path
        The written file.
    """
    from matplotlib.figure import Figure

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot()
    draw_field(
        ax,
        mesh,
        nodal_values,
        scale=scale,
        levels=levels,
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
        colorbar_label=label,
    )
    if mark is not None:
        u, w, _ = _plane(mesh, mark[0], mark[1])
        for colour, size, edge in (("white", 9, 2.5), ("black", 8, 1.2)):
            ax.plot(
                [u],
                [w],
                marker="x",
                color=colour,
                markersize=size,
                markeredgewidth=edge,
                clip_on=False,
            )
    if title:
        ax.set_title(title)
    fig.savefig(path, dpi=dpi)
    return path


def plot_film_maps(
    sol,
    out_dir,
    *,
    prefix: str = "",
    title: str | None = None,
    dpi: int = 150,
    limits=None,
    asperity: bool = False,
) -> list[Path]:
    """Write the pressure, fill-fraction and gap maps of a film solution (and the asperity pressure).

    Parameters
    ----------
    sol : FilmSolution
    out_dir : str or Path
        Folder for the files (created if missing).
    prefix : str
        Prepended to the file names.
    title : str, optional
        Prepended to each map's title (e.g. the case name).
    limits : dict, optional
        ``{"pressure": (vmin, vmax), "gap": (vmin, vmax)}`` in SI: a common colour
        range (e.g. over the snapshots of a load cycle), so that maps compare.
    asperity : bool
        Also write ``{prefix}asperity_pressure.png`` (MPa, the largest marked), the
        nodal Greenwood-Tripp pressure of a mixed-lubrication film.

    Returns
    -------
    list of Path
        ``{prefix}pressure.png`` (MPa, the largest pressure marked),
        ``{prefix}fill_fraction.png`` (theta, 0 to 1) and ``{prefix}gap.png``
        (um, the smallest gap marked), in that order, then
        ``{prefix}asperity_pressure.png`` with ``asperity=True``.
    """
    out_dir = Path(out_dir)
    mesh = sol.mesh
    head = f"{title}: " if title else ""
    k = int(np.argmax(sol.pressure))
    p_at = (float(mesh.x[k]), float(mesh.z[k]))
    maps = [
        (
            "pressure",
            sol.pressure,
            "pressure $p$ (MPa)",
            1e-6,
            "magma",
            None,
            None,
            20,
            p_at,
            f"{head}film pressure, max {sol.p_max * 1e-6:.3g} MPa",
        ),
        (
            "fill_fraction",
            sol.fill_fraction,
            r"fill fraction $\theta$ (-)",
            1.0,
            "Blues",
            0.0,
            1.0,
            10,
            None,
            f"{head}fill fraction (1: full film, below 1: cavitated)",
        ),
        (
            "gap",
            sol.gap,
            "film thickness (µm)",
            1e6,
            "viridis",
            None,
            None,
            20,
            sol.gap_min_location,
            f"{head}film thickness, min {sol.gap_min * 1e6:.3g} µm",
        ),
    ]
    if asperity:
        pc = np.asarray(sol.asperity_pressure, dtype=float)
        j = int(np.argmax(pc))
        maps.append(
            (
                "asperity_pressure",
                pc,
                "asperity pressure $p_c$ (MPa)",
                1e-6,
                "inferno",
                0.0,
                None,
                20,
                (float(mesh.x[j]), float(mesh.z[j])) if pc[j] > 0 else None,
                f"{head}asperity contact pressure (nodal), max {pc.max() * 1e-6:.3g} MPa",
            )
        )
    written = []
    limits = dict(limits or {})
    for name, values, label, scale, cmap, vmin, vmax, levels, mark, ttl in maps:
        if name in limits:
            vmin, vmax = (None if v is None else scale * float(v) for v in limits[name])
        written.append(
            plot_field(
                mesh,
                values,
                label,
                out_dir / f"{prefix}{name}.png",
                scale=scale,
                cmap=cmap,
                vmin=vmin,
                vmax=vmax,
                levels=levels,
                mark=mark,
                title=ttl,
                dpi=dpi,
            )
        )
    return written


# ---------------------------------------------------------------------------------------------
# load cycles


def _draw_orbit(ax, e, c, frac, marks, cmap="viridis"):
    """The orbit (um) as a line coloured by t/T, with the marks; returns the LineCollection."""
    from matplotlib.collections import LineCollection

    a = np.linspace(0.0, 2 * np.pi, 721)
    ax.plot(c * np.cos(a), c * np.sin(a), color="0.35", lw=1.2)
    seg = np.stack([e[:-1], e[1:]], axis=1)
    lc = LineCollection(seg, cmap=cmap, lw=2.4)
    lc.set_array(0.5 * (frac[1:] + frac[:-1]))
    lc.set_clim(0.0, 1.0)
    ax.add_collection(lc)
    marked = {i for _, i in marks}
    if 0 not in marked:
        ax.plot([e[0, 0]], [e[0, 1]], "o", color="black", ms=5)
    for _label, i in marks:
        ax.plot([e[i, 0]], [e[i, 1]], "s", mfc="white", mec="black", ms=5, zorder=3)
    r = np.linalg.norm(e, axis=1)
    k = int(np.argmax(r))
    ax.plot([e[k, 0]], [e[k, 1]], "x", color="tab:red", ms=8, mew=2, zorder=4)
    ax.set_aspect("equal")
    return lc


def plot_orbit(
    eccentricity,
    clearance: float,
    path,
    *,
    time=None,
    marks=None,
    load=None,
    title: str | None = None,
    figsize=(11.0, 5.4),
    dpi: int = 150,
) -> Path:
    """Write a PNG of the journal orbit: (eX, eY) in um inside the clearance circle.

    Two panels: the whole clearance circle (with the direction of the largest
    load), and a close-up of the orbit with the clearance arc. The orbit is
    coloured by the time in the cycle; the largest eccentricity is marked with a
    red cross.

    Parameters
    ----------
    eccentricity : array, shape (n, 2)
        Journal centre (eX, eY) over the cycle, m.
    clearance : float
        Radial clearance c, m: the circle of radius c that the rigid journal stays in.
    path : str or Path
        Output ``.png``.
    time : array, shape (n,), optional
        s; the colour is t / (t[-1] - t[0]) (default: the step index over n - 1).
    marks : sequence of (label, index), optional
        Points of the orbit to mark (white squares) and label (e.g. the snapshot instants).
    load : array, shape (n, 2), optional
        N; an arrow in the direction of the largest load, from the bearing centre.
    title : str, optional

    Returns
    -------
    Path
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    e = 1e6 * np.asarray(eccentricity, dtype=float)
    if e.ndim != 2 or e.shape[1] != 2 or len(e) < 2:
        raise ValueError(f"eccentricity must have shape (n >= 2, 2), got {e.shape}")
    c = 1e6 * float(clearance)
    if time is None:
        frac = np.linspace(0.0, 1.0, len(e))
    else:
        t = np.asarray(time, dtype=float)
        frac = (t - t[0]) / max(t[-1] - t[0], 1e-300)
    marks = list(marks or ())
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    full, zoom = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.0, 1.25]})

    _draw_orbit(full, e, c, frac, marks)
    full.axhline(0.0, color="0.85", lw=0.8, zorder=0)
    full.axvline(0.0, color="0.85", lw=0.8, zorder=0)
    if load is not None:
        W = np.asarray(load, dtype=float)
        k = int(np.argmax(np.linalg.norm(W, axis=1)))
        d = W[k] / max(np.linalg.norm(W[k]), 1e-300)
        full.annotate(
            "",
            xy=(0.5 * c * d[0], 0.5 * c * d[1]),
            xytext=(0.0, 0.0),
            arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 1.5},
        )
        full.annotate(
            f"largest load\n{np.linalg.norm(W[k]) * 1e-3:.3g} kN",
            (0.25 * c * d[0], 0.25 * c * d[1]),
            xytext=(8, 0),
            textcoords="offset points",
            color="tab:red",
            fontsize=8,
            va="center",
        )
    lim = 1.08 * c
    full.set_xlim(-lim, lim)
    full.set_ylim(-lim, lim)
    full.set_title(f"within the clearance circle, c = {c:.3g} µm", fontsize=10)
    full.set_xlabel("journal centre $e_X$ (µm)")
    full.set_ylabel("journal centre $e_Y$ (µm)")
    # the close-up box, drawn on the full view
    lo, hi = e.min(axis=0), e.max(axis=0)
    span = max(hi - lo) if max(hi - lo) > 0 else 0.05 * c
    mid = 0.5 * (lo + hi)
    half = 0.5 * span * 1.25 + 0.02 * c
    full.add_patch(
        Rectangle(
            (mid[0] - half, mid[1] - half),
            2 * half,
            2 * half,
            fill=False,
            ls="--",
            lw=0.8,
            color="0.4",
        )
    )

    lc = _draw_orbit(zoom, e, c, frac, marks)
    centre = e.mean(axis=0)
    for label, i in marks:
        # labels on the outside of the orbit, away from its centre
        d = e[i] - centre
        d = d / max(np.linalg.norm(d), 1e-300)
        zoom.annotate(
            label,
            (e[i, 0], e[i, 1]),
            xytext=(12 * d[0], 12 * d[1]),
            textcoords="offset points",
            fontsize=8,
            ha="left" if d[0] >= 0 else "right",
            va="bottom" if d[1] >= 0 else "top",
        )
    r = np.linalg.norm(e, axis=1)
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], color="0.35", lw=1.2, label="clearance circle"),
        Line2D(
            [],
            [],
            ls="",
            marker="x",
            color="tab:red",
            ms=8,
            mew=2,
            label=f"largest eccentricity, {r.max() / c:.3f} c",
        ),
    ]
    if marks:
        handles.append(
            Line2D(
                [], [], ls="", marker="s", mfc="white", mec="black", ms=5, label="saved film maps"
            )
        )
    zoom.legend(handles=handles, loc="best", fontsize=8, framealpha=0.9)
    zoom.set_xlim(mid[0] - half, mid[0] + half)
    zoom.set_ylim(mid[1] - half, mid[1] + half)
    zoom.grid(True, color="0.9", lw=0.6)
    zoom.set_title("close-up of the orbit (grey: clearance circle)", fontsize=10)
    zoom.set_xlabel("journal centre $e_X$ (µm)")
    zoom.set_ylabel("journal centre $e_Y$ (µm)")
    fig.colorbar(lc, ax=zoom, label="time in the cycle t / T (-)", shrink=0.85)
    fig.suptitle(title or "journal orbit over the load cycle")
    fig.savefig(path, dpi=dpi)
    return path


def plot_cycle_history(
    history,
    path,
    *,
    marks=(),
    title: str | None = None,
    figsize=(10.0, 9.0),
    dpi: int = 150,
) -> Path:
    """Write a PNG of the histories over one load cycle (six panels against time in ms).

    Load (magnitude and components, kN), eccentricity ratio, minimum gap (um),
    peak pressure (MPa), friction torque (N m) with the friction power (W) on a
    second axis, supply and side flow (l/min); the peak asperity pressure is added
    to the pressure panel when the history has it.

    Parameters
    ----------
    history : mapping
        SI arrays over the cycle, as in ``summary.json``'s ``history``: ``time``
        (s), ``load`` (n, 2) N, ``eccentricity_ratio``, ``gap_min`` (m), ``p_max`` (Pa),
        ``friction_torque`` (N m), ``friction_power`` (W), ``supply_flow`` and
        ``side_flow`` (m^3/s), optionally ``peak_asperity_pressure`` (Pa).
    path : str or Path
        Output ``.png``.
    marks : sequence of float
        Times (s) to mark with dotted vertical lines (e.g. the snapshot instants).
    title : str, optional

    Returns
    -------
    Path
    """
    from matplotlib.figure import Figure

    h = {k: np.asarray(v, dtype=float) for k, v in history.items()}
    t = 1e3 * h["time"]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    W = h["load"]
    ax = axes[0, 0]
    ax.plot(t, 1e-3 * np.linalg.norm(W, axis=1), color="black", lw=1.8, label="|W|")
    ax.plot(t, 1e-3 * W[:, 0], color="tab:blue", lw=1.0, ls="--", label="$W_X$")
    ax.plot(t, 1e-3 * W[:, 1], color="tab:orange", lw=1.0, ls="--", label="$W_Y$")
    ax.set_ylabel("load on the journal (kN)")
    ax.legend(fontsize=8, ncol=3, loc="lower left", bbox_to_anchor=(0.0, 1.0), frameon=False)
    ax = axes[0, 1]
    ax.plot(t, h["eccentricity_ratio"], color="tab:blue", lw=1.8)
    ax.set_ylabel(r"eccentricity ratio $\varepsilon$ (-)")
    ax = axes[1, 0]
    ax.plot(t, 1e6 * h["gap_min"], color="tab:green", lw=1.8)
    ax.set_ylabel("minimum film thickness (µm)")
    ax.set_ylim(bottom=0.0)
    ax = axes[1, 1]
    ax.plot(t, 1e-6 * h["p_max"], color="tab:red", lw=1.8, label="film $p_{max}$")
    if "peak_asperity_pressure" in h and np.any(h["peak_asperity_pressure"] > 0):
        ax.plot(
            t,
            1e-6 * h["peak_asperity_pressure"],
            color="tab:purple",
            lw=1.2,
            ls="--",
            label="asperity $p_{c,max}$",
        )
        ax.legend(fontsize=8)
    ax.set_ylabel("peak pressure (MPa)")
    ax.set_ylim(bottom=0.0)
    ax = axes[2, 0]
    torque, power = h["friction_torque"], h["friction_power"]
    ax.plot(t, torque, color="tab:brown", lw=1.8)
    ax.set_ylabel("friction torque (N m)")
    ratio = power / np.where(torque != 0, torque, np.nan)
    if np.all(np.isfinite(ratio)) and np.ptp(ratio) <= 1e-9 * np.abs(ratio).max():
        # constant speed: the power is the torque times it, shown as a second scale
        om = float(ratio[0])
        sec = ax.secondary_yaxis("right", functions=(lambda x: x * om, lambda y: y / om))
        sec.set_ylabel("friction power (W)")
    else:
        ax2 = ax.twinx()
        ax2.plot(t, power, color="tab:gray", lw=1.0, ls="--")
        ax2.set_ylabel("friction power (W), dashed")
    ax = axes[2, 1]
    ax.plot(t, 6e4 * h["supply_flow"], color="tab:blue", lw=1.8, label="supply (in)")
    ax.plot(t, 6e4 * h["side_flow"], color="tab:cyan", lw=1.4, ls="--", label="side (out)")
    ax.set_ylabel("oil flow (l/min)")
    ax.legend(fontsize=8)
    for ax in axes.flat:
        ax.grid(True, color="0.9", lw=0.6)
        ax.set_xlim(t[0], t[-1])
        for m in marks:
            ax.axvline(1e3 * m, color="0.5", lw=0.8, ls=":")
    for ax in axes[-1]:
        ax.set_xlabel("time in the cycle t (ms)")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=dpi)
    return path


def plot_load_diagram(
    load,
    path,
    *,
    time=None,
    title: str | None = None,
    figsize=(6.4, 6.0),
    dpi: int = 150,
) -> Path:
    """Write a PNG of the polar load diagram: the load vector on the journal over the cycle.

    The tip of (WX, WY) in the bearing frame (angle from +X towards +Y, the
    orbit's frame; magnitude in kN), coloured by the time in the cycle, with an
    arrow to the largest load.

    Parameters
    ----------
    load : array, shape (n, 2)
        (WX, WY) over the cycle, N.
    path : str or Path
        Output ``.png``.
    time : array, shape (n,), optional
        s; the colour is t / (t[-1] - t[0]) (default: the step index over n - 1).
    title : str, optional

    Returns
    -------
    Path
    """
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    W = np.asarray(load, dtype=float)
    if W.ndim != 2 or W.shape[1] != 2 or len(W) < 2:
        raise ValueError(f"load must have shape (n >= 2, 2), got {W.shape}")
    if time is None:
        frac = np.linspace(0.0, 1.0, len(W))
    else:
        t = np.asarray(time, dtype=float)
        frac = (t - t[0]) / max(t[-1] - t[0], 1e-300)
    mag = 1e-3 * np.linalg.norm(W, axis=1)
    ang = np.unwrap(np.arctan2(W[:, 1], W[:, 0]))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot(projection="polar")
    pts = np.column_stack([ang, mag])
    lc = LineCollection(np.stack([pts[:-1], pts[1:]], axis=1), cmap="viridis", lw=2.4)
    lc.set_array(0.5 * (frac[1:] + frac[:-1]))
    lc.set_clim(0.0, 1.0)
    ax.add_collection(lc)
    k = int(np.argmax(mag))
    ax.annotate("", xy=(ang[k], mag[k]), xytext=(0.0, 0.0),
                arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 1.5})
    ax.plot([ang[0]], [mag[0]], "o", color="black", ms=5, label="t = 0")
    ax.plot([ang[k]], [mag[k]], "x", color="tab:red", ms=8, mew=2,
            label=f"largest load {mag[k]:.3g} kN")
    ax.set_rmax(1.1 * max(mag.max(), 1e-12))
    ax.set_rlabel_position(135)
    ax.grid(True, color="0.85", lw=0.6)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.12), fontsize=8, frameon=False)
    fig.colorbar(lc, ax=ax, label="time in the cycle t / T (-)", shrink=0.7, pad=0.1)
    ax.set_title("load on the journal (kN), bearing frame: angle from +X towards +Y", fontsize=9)
    fig.suptitle(title or "load diagram over the cycle")
    fig.savefig(path, dpi=dpi)
    return path


def plot_cycle_extremes(
    history,
    path,
    *,
    marks=(),
    title: str | None = None,
    figsize=(10.0, 7.0),
    dpi: int = 150,
) -> Path:
    """Write a PNG of the extremes over a load cycle and where they are (four panels).

    Top: the smallest film thickness over the film, on the mid-plane and on each
    edge (um); the peak film pressure and the peak asperity pressure (MPa). Bottom:
    their circumferential position phi (deg, 0 to 360) and axial position z (mm).
    Against the time in the cycle (ms), with the cycle angle 360 t / T on top.

    Parameters
    ----------
    history : mapping
        SI arrays over the cycle, as in ``summary.json``'s ``history``: ``time``,
        ``gap_min``, ``p_max``, and when recorded ``gap_min_mid_plane``,
        ``gap_min_edge_z0``, ``gap_min_edge_z1``, ``peak_asperity_pressure``, and the
        positions ``gap_min_phi``, ``gap_min_z``, ``p_max_phi``, ``p_max_z``,
        ``peak_asperity_pressure_phi``, ``peak_asperity_pressure_z`` (rad, m).
    path : str or Path
        Output ``.png``.
    marks : sequence of float
        Times (s) to mark with dotted vertical lines.
    title : str, optional

    Returns
    -------
    Path
    """
    from matplotlib.figure import Figure

    h = {k: np.asarray(v, dtype=float) for k, v in history.items()
         if k != "load" and k != "eccentricity"}
    t = 1e3 * h["time"]
    T = max(t[-1] - t[0], 1e-300)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    ax = axes[0, 0]
    ax.plot(t, 1e6 * h["gap_min"], color="black", lw=1.8, label="over the film")
    for key, label, style in (("gap_min_mid_plane", "mid-plane z = 0", "-"),
                              ("gap_min_edge_z0", "edge z = -B/2", "--"),
                              ("gap_min_edge_z1", "edge z = +B/2", ":")):
        if key in h:
            ax.plot(t, 1e6 * h[key], lw=1.2, ls=style, label=label)
    ax.set_ylabel("smallest film thickness (µm)")
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    ax.plot(t, 1e-6 * h["p_max"], color="tab:red", lw=1.8, label="film $p_{max}$")
    has_pc = "peak_asperity_pressure" in h and np.any(h["peak_asperity_pressure"] > 0)
    if has_pc:
        ax.plot(t, 1e-6 * h["peak_asperity_pressure"], color="tab:purple", lw=1.2, ls="--",
                label="asperity $p_{c,max}$")
    ax.set_ylabel("peak pressure (MPa)")
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize=8)
    series = [("gap_min", "smallest gap", "black", "o"), ("p_max", "film $p_{max}$", "tab:red", "s")]
    if has_pc:
        series.append(("peak_asperity_pressure", "asperity $p_{c,max}$", "tab:purple", "^"))
    for ax, where, factor, label in ((axes[1, 0], "phi", 180.0 / np.pi, "position phi (deg)"),
                                     (axes[1, 1], "z", 1e3, "position z (mm)")):
        for key, name, color, marker in series:
            loc = h.get(f"{key}_{where}")
            if loc is not None:
                ax.plot(t, factor * loc, ls="", marker=marker, ms=3, color=color, label=name)
        ax.set_ylabel(f"where: {label}")
        ax.legend(fontsize=8)
    axes[1, 0].set_ylim(0.0, 360.0)
    axes[1, 0].set_yticks(np.arange(0, 361, 90))
    for ax in axes.flat:
        ax.grid(True, color="0.9", lw=0.6)
        ax.set_xlim(t[0], t[-1])
        for m in marks:
            ax.axvline(1e3 * m, color="0.5", lw=0.8, ls=":")
    for ax in axes[-1]:
        ax.set_xlabel("time in the cycle t (ms)")
    for ax in axes[0]:
        ax.secondary_xaxis("top", functions=(lambda x: 360.0 * (x - t[0]) / T,
                                             lambda a: t[0] + a * T / 360.0)).set_xlabel(
            "cycle angle 360 t / T (deg)", fontsize=8)
    fig.suptitle(title or "extremes over the load cycle and where they are")
    fig.savefig(path, dpi=dpi)
    return path


# ---------------------------------------------------------------------------------------------
# elastic bearings and running-in


def plot_shaft_deflection(
    z_stations,
    deflection,
    path,
    *,
    width: float | None = None,
    title: str | None = None,
    figsize=(7.0, 4.0),
    dpi: int = 150,
) -> Path:
    """Write a PNG of the shaft axis deflection across the bearing: wX, wY (um) against z (mm).

    Parameters
    ----------
    z_stations : array, shape (n,)
        The film's axial stations, m.
    deflection : (array, array)
        (wX, wY) at the stations, m.
    width : float, optional
        Bearing width B, m: the edges z = +-B/2 are drawn as dotted lines.
    title : str, optional

    Returns
    -------
    Path
    """
    from matplotlib.figure import Figure

    z = 1e3 * np.asarray(z_stations, dtype=float)
    wx, wy = (1e6 * np.asarray(w, dtype=float) for w in deflection)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot()
    ax.plot(z, wy, "o-", color="tab:red", ms=3, lw=1.8, label="$w_Y$")
    ax.plot(z, wx, "s--", color="tab:blue", ms=3, lw=1.2, label="$w_X$")
    ax.axhline(0.0, color="0.6", lw=0.8)
    if width is not None:
        for e in (-0.5e3 * width, 0.5e3 * width):
            ax.axvline(e, color="0.5", lw=0.8, ls=":")
    k = int(np.argmin(np.abs(z)))
    ax.annotate(
        f"centre {wy[k]:.3g} µm, edges {wy[0]:.3g} / {wy[-1]:.3g} µm",
        (0.02, 0.04),
        xycoords="axes fraction",
        fontsize=8,
    )
    ax.set_xlabel("axial position z (mm)")
    ax.set_ylabel("shaft axis deflection (µm)")
    ax.grid(True, color="0.9", lw=0.6)
    ax.legend(fontsize=8)
    ax.set_title(title or "shaft deflection at the film's axial stations")
    fig.savefig(path, dpi=dpi)
    return path


def plot_wear_map(
    mesh,
    wear,
    path,
    *,
    threshold: float = 0.05,
    title: str | None = None,
    figsize=(9.0, 3.6),
    dpi: int = 150,
) -> Path:
    """Write a PNG map of the wear depth (um) over the unwrapped shell (phi in deg, z in mm).

    The deepest point is marked with a cross; a dashed white line outlines the worn
    zone, where the depth exceeds ``threshold`` times the largest.

    Parameters
    ----------
    mesh : FilmMesh
    wear : ndarray, shape (n_dofs,) or (n_nodes,)
        Wear depth, m (>= 0).
    threshold : float
        Fraction of the largest depth that bounds the worn zone.

    Returns
    -------
    Path
    """
    from matplotlib.figure import Figure
    from matplotlib.tri import Triangulation

    v = _nodal(mesh, wear, "wear")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot()
    vmax = float(v.max())
    draw_field(
        ax,
        mesh,
        v,
        scale=1e6,
        levels=20,
        cmap="YlOrRd",
        vmin=0.0,
        vmax=vmax * 1e6 if vmax > 0 else None,
        colorbar_label="wear depth (µm)",
    )
    if vmax > 0:
        p = mesh.mesh.p
        u, w, _ = _plane(mesh, p[0], p[1])
        tri = Triangulation(u, w, np.asarray(mesh.mesh.t).T)
        ax.tricontour(
            tri, 1e6 * v, levels=[1e6 * threshold * vmax], colors="white", linestyles="--",
            linewidths=1.0,
        )
        j = int(np.argmax(v))
        uj, wj, _ = _plane(mesh, p[0, j], p[1, j])
        for colour, size, edge in (("white", 9, 2.5), ("black", 8, 1.2)):
            ax.plot([uj], [wj], marker="x", color=colour, markersize=size,
                    markeredgewidth=edge, clip_on=False)
    ax.set_title(
        title or f"wear depth, max {vmax * 1e6:.3g} µm (dashed: {100 * threshold:g} % of max)"
    )
    fig.savefig(path, dpi=dpi)
    return path


def _line_weights(mesh, x, z):
    """P1 interpolation at film points (x, z), m: (nodes, weights), each of shape (3, P).

    The points are clipped into the film (z by 1e-9 of the width off the edges) and found
    by scikit-fem's element finder (a KD-tree of the elements: 15 ms on a 5e4-triangle
    film, where matplotlib's TriFinder takes 0.4 to 0.8 s), the weights are the points'
    barycentric coordinates in their triangles. A field sampled at the points is
    ``(weights * nodal[nodes]).sum(0)``, the linear interpolant.
    """
    eps = 1e-9 * mesh.width
    zc = np.clip(np.asarray(z, dtype=float), mesh.z_min + eps, mesh.z_min + mesh.width - eps)
    xc = np.clip(np.asarray(x, dtype=float), 0.0, mesh.length)
    m = mesh.mesh
    t = np.asarray(m.t)
    tri = m.element_finder()(xc, zc)
    return t[:, tri], barycentric(m.p, t, tri, xc, zc)


def _sample_line(mesh, values, line):
    """A film field at the points of ``line`` (their :func:`_line_weights`), linear inside
    the triangles."""
    nodes, w = line
    return (w * _nodal(mesh, values)[nodes]).sum(axis=0)


def plot_axial_wear_profile(
    mesh,
    profiles,
    phi: float,
    path,
    *,
    title: str | None = None,
    figsize=(7.5, 4.2),
    dpi: int = 150,
) -> Path:
    """Write a PNG of wear depth (um) against z (mm) along the axial line at angle ``phi``.

    Parameters
    ----------
    mesh : FilmMesh
        A bearing film.
    profiles : sequence of (str, ndarray)
        Labelled wear fields (m, shape (n_dofs,)), e.g. after each running-in step; the
        last is drawn bold, the others thin and coloured by their order.
    phi : float
        Circumferential position of the line, rad (e.g. where the wear is deepest).

    Returns
    -------
    Path
    """
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    profiles = list(profiles)
    if not profiles:
        raise ValueError("profiles must hold at least one (label, wear) pair")
    z = np.linspace(mesh.z_min, mesh.z_min + mesh.width, 401)
    x = np.full_like(z, float(np.mod(phi, 2 * np.pi)) * mesh.radius)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot()
    cmap = colormaps["viridis"]
    n = len(profiles)
    line = _line_weights(mesh, x, z)
    for i, (label, w) in enumerate(profiles):
        last = i == n - 1
        ax.plot(
            1e3 * z,
            1e6 * _sample_line(mesh, w, line),
            color="black" if last else cmap(i / max(n - 1, 1)),
            lw=2.0 if last else 0.9,
            label=label,
        )
    ax.set_xlabel("axial position z (mm)")
    ax.set_ylabel("wear depth (µm)")
    ax.set_xlim(1e3 * z[0], 1e3 * z[-1])
    ax.set_ylim(bottom=0.0)
    ax.grid(True, color="0.9", lw=0.6)
    if n <= 12:
        ax.legend(fontsize=7, ncol=2)
    ax.set_title(
        title or f"axial wear profile at phi = {np.degrees(np.mod(phi, 2 * np.pi)):.1f} deg"
    )
    fig.savefig(path, dpi=dpi)
    return path


def plot_circumferential_wear_profile(
    mesh,
    wear,
    path,
    *,
    z=None,
    title: str | None = None,
    figsize=(8.0, 4.2),
    dpi: int = 150,
) -> Path:
    """Write a PNG of wear depth (um) against phi (deg) along circumferential lines.

    Parameters
    ----------
    mesh : FilmMesh
        A bearing film.
    wear : ndarray, shape (n_dofs,)
        Wear depth, m.
    z : sequence of float, optional
        Axial positions of the lines, m; default both axial edges (-B/2 and +B/2).

    Returns
    -------
    Path
    """
    from matplotlib.figure import Figure

    zs = (mesh.z_min, mesh.z_min + mesh.width) if z is None else tuple(z)
    phi = np.linspace(0.0, 2 * np.pi, 721)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot()
    styles = [("tab:red", "-"), ("tab:blue", "--"), ("tab:green", "-."), ("tab:purple", ":")]
    for i, zz in enumerate(zs):
        colour, ls = styles[i % len(styles)]
        vals = _sample_line(mesh, wear, _line_weights(mesh, phi * mesh.radius, np.full_like(phi, zz)))
        ax.plot(np.degrees(phi), 1e6 * vals, color=colour, ls=ls, lw=1.6,
                label=f"z = {1e3 * zz:.2f} mm")
    ax.set_xlabel(r"circumferential angle $\varphi$ (deg)")
    ax.set_ylabel("wear depth (µm)")
    ax.set_xlim(0.0, 360.0)
    ax.set_xticks(np.arange(0.0, 361.0, 45.0))
    ax.set_ylim(bottom=0.0)
    ax.grid(True, color="0.9", lw=0.6)
    ax.legend(fontsize=8)
    ax.set_title(title or "circumferential wear profile at the axial edges")
    fig.savefig(path, dpi=dpi)
    return path


def _log_or_linear(ax, values):
    """Log scale when every value is positive and they span more than a decade."""
    v = np.asarray(values, dtype=float)
    if v.size and np.all(v > 0) and v.max() > 10 * v.min():
        ax.set_yscale("log")


def plot_running_in_history(
    history,
    path,
    *,
    criteria=None,
    title: str | None = None,
    figsize=(10.0, 9.0),
    dpi: int = 150,
) -> Path:
    """Write a PNG of the histories over the running-in steps (six panels against the step).

    Peak asperity pressure (MPa) and the asperity share of the load (log scales when
    they span more than a decade, with the run-in thresholds dashed), minimum film
    thickness (um), peak film pressure (MPa), friction power (W), and the deepest wear
    (um) with the operating time (h, right-hand log scale).

    Parameters
    ----------
    history : mapping
        SI arrays over the steps, as ``summary.json``'s ``history`` of a running-in run:
        ``step``, ``peak_asperity_pressure`` (Pa), ``asperity_load_share``, ``gap_min``
        (m), ``p_max`` (Pa), ``friction_power`` (W), ``max_wear_depth`` (m),
        ``operating_time`` (s).
    criteria : mapping, optional
        ``{"peak_asperity_pressure": Pa, "asperity_load_share": -}``: thresholds to draw.
    title : str, optional

    Returns
    -------
    Path
    """
    from matplotlib.figure import Figure

    h = {k: np.asarray(v) for k, v in history.items()}
    s = h["step"].astype(float)
    crit = dict(criteria or {})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    kw = {"marker": "o", "ms": 4, "lw": 1.6}
    ax = axes[0, 0]
    pc = 1e-6 * h["peak_asperity_pressure"].astype(float)
    ax.plot(s, pc, color="tab:purple", **kw)
    _log_or_linear(ax, pc)
    if crit.get("peak_asperity_pressure"):
        ax.axhline(1e-6 * crit["peak_asperity_pressure"], color="0.4", ls="--", lw=1.0,
                   label="run-in threshold")
        ax.legend(fontsize=8)
    ax.set_ylabel("peak asperity pressure (MPa)")
    ax = axes[0, 1]
    share = h["asperity_load_share"].astype(float)
    ax.plot(s, share, color="tab:orange", **kw)
    _log_or_linear(ax, share)
    if crit.get("asperity_load_share"):
        ax.axhline(crit["asperity_load_share"], color="0.4", ls="--", lw=1.0,
                   label="run-in threshold")
        ax.legend(fontsize=8)
    ax.set_ylabel("asperity share of the load (-)")
    ax = axes[1, 0]
    ax.plot(s, 1e6 * h["gap_min"].astype(float), color="tab:green", **kw)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_ylabel("minimum nominal gap (µm)")
    ax = axes[1, 1]
    ax.plot(s, 1e-6 * h["p_max"].astype(float), color="tab:red", **kw)
    ax.set_ylabel("peak film pressure (MPa)")
    ax = axes[2, 0]
    ax.plot(s, h["friction_power"].astype(float), color="tab:brown", **kw)
    ax.set_ylabel("friction power, cycle mean (W)")
    ax = axes[2, 1]
    ax.plot(s, 1e6 * h["max_wear_depth"].astype(float), color="black", **kw)
    ax.set_ylabel("deepest wear (µm)")
    ax.set_ylim(bottom=0.0)
    t = h["operating_time"].astype(float) / 3600.0
    ax2 = ax.twinx()
    ax2.plot(s, t, color="tab:gray", ls="--", marker="s", ms=3, lw=1.0)
    _log_or_linear(ax2, t)
    ax2.set_ylabel("operating time (h), dashed")
    for ax in axes.flat:
        ax.grid(True, color="0.9", lw=0.6)
    for ax in axes[-1]:
        ax.set_xlabel("running-in step")
        if s.size <= 30:
            ax.set_xticks(s)
    fig.suptitle(title or "running-in: the load cycle of each step")
    fig.savefig(path, dpi=dpi)
    return path


def plot_polar_load(
    load,
    path,
    *,
    angle_deg=None,
    frame: str = "rod frame",
    title: str | None = None,
    figsize=(8.0, 5.0),
    dpi: int = 150,
) -> Path:
    """Write a PNG of a polar load diagram: the tip of the load vector (kN) over a cycle.

    Parameters
    ----------
    load : array, shape (n, 2)
        The load's components in the frame named by ``frame``, N.
    path : str or Path
        Output ``.png``.
    angle_deg : array, shape (n,), optional
        Crank angle of each row, deg; the curve is coloured by it and every 90 deg
        is labelled (default: the row index).
    frame : str
        Axis label: the frame the components are in.
    title : str, optional

    Returns
    -------
    Path
    """
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    W = 1e-3 * np.asarray(load, dtype=float)
    if W.ndim != 2 or W.shape[1] != 2 or len(W) < 2:
        raise ValueError(f"load must have shape (n >= 2, 2), got {W.shape}")
    ang = np.arange(len(W), dtype=float) if angle_deg is None else np.asarray(angle_deg, dtype=float)
    if ang.shape != (len(W),):
        raise ValueError(f"angle_deg must have shape ({len(W)},), got {ang.shape}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.subplots()
    ax.axhline(0.0, color="0.8", lw=0.8, zorder=0)
    ax.axvline(0.0, color="0.8", lw=0.8, zorder=0)
    lc = LineCollection(np.stack([W[:-1], W[1:]], axis=1), cmap="viridis", lw=2.0)
    lc.set_array(0.5 * (ang[1:] + ang[:-1]))
    ax.add_collection(lc)
    fig.colorbar(lc, ax=ax, label="crank angle (deg)" if angle_deg is not None else "row",
                 orientation="horizontal", shrink=0.6)
    if angle_deg is not None:
        closed = np.allclose(W[0], W[-1], rtol=1e-9, atol=1e-12)  # the end repeats the start
        last = ang.max() - (1e-9 if closed else -1e-9)
        for a in np.arange(np.ceil(ang.min() / 90.0) * 90.0, last, 90.0):
            i = int(np.argmin(np.abs(ang - a)))
            ax.plot([W[i, 0]], [W[i, 1]], "o", color="black", ms=3)
            ax.annotate(f"{a:.0f}°", (W[i, 0], W[i, 1]), xytext=(4, 4), textcoords="offset points",
                        fontsize=7)
    k = int(np.argmax(np.linalg.norm(W, axis=1)))
    ax.annotate("", xy=(W[k, 0], W[k, 1]), xytext=(0.0, 0.0),
                arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 1.2})
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")  # true directions; the limits grow, not the box
    ax.set_xlabel(f"load x, {frame} (kN)")
    ax.set_ylabel(f"load y, {frame} (kN)")
    ax.grid(True, color="0.92", lw=0.6)
    ax.set_title(title or f"polar load diagram ({frame}); largest {np.linalg.norm(W[k]):.3g} kN")
    fig.savefig(path, dpi=dpi)
    return path
