"""Generate the structural meshes of ehdfem's housings with gmsh (OCC kernel).

Two parametric families, both in metres, bearing frame of DESIGN.md section 1
(X, Y in the bearing mid-plane, Z along the bearing axis, the bore spanning
z in [-B/2, B/2], centred on the origin):

* ``ring``: a thick-walled ring, inner radius R, outer radius R_o, width B.
  Physical groups: "bore" (r = R), "outer" (r = R_o), "end_neg" (z = -B/2),
  "end_pos" (z = +B/2) surfaces; "ring" volume.
* ``rod``: the test rig's connecting-rod big end with its bearing shell: a
  lining (R .. R + t_lining), a steel back (.. + t_back), the big-end eye
  (.. R_eye) and a rectangular stub of the shank along +Y, ending at
  y = R_eye + shank_length in the face "shank_end". Physical groups: "bore",
  "shank_end" surfaces; "lining", "back", "rod" volumes.

Both meshes are made by meshing the cross-section at z = -B/2 with triangles
and extruding it along Z in ``n_axial`` layers (each prism split into three
tetrahedra). Extrusion keeps the thin lining cheap: it is one element thick
radially, with no need for isotropic elements 0.3 mm across.

Usage (from the repository root; gmsh from PyPI: ``pip install gmsh``)::

    python meshes/make_meshes.py            # writes every shipped mesh
    python meshes/make_meshes.py ring_coarse rod_coarse

Each mesh is written as gmsh MSH 4.1 ASCII, ``meshes/<name>.msh``; meshes/README.md
lists the parameters of each.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: bearing of the test rig (DESIGN.md section 11), m
BORE_RADIUS = 47.8e-3 / 2
WIDTH = 17.2e-3

#: the shipped meshes: name -> (family, parameters)
MESHES = {
    # refinement family: cross-section size and axial layers scaled by about sqrt(2)
    "ring_coarse": ("ring", {"outer_radius": 40e-3, "size": 6.0e-3, "n_axial": 2}),
    "ring_medium": ("ring", {"outer_radius": 40e-3, "size": 4.25e-3, "n_axial": 3}),
    "ring_fine": ("ring", {"outer_radius": 40e-3, "size": 3.0e-3, "n_axial": 4}),
    "rod_coarse": ("rod", {"size": 8.0e-3, "bore_size": 4.0e-3, "n_axial": 2}),
    "rod_fine": ("rod", {"size": 5.0e-3, "bore_size": 2.5e-3, "n_axial": 4}),
    # axially graded family (studies/housing_convergence): the layers clustered towards both
    # bore edges, where the edge contact and the wear sit; layers doubled at a fixed
    # cross-section, then the cross-section refined at 6 layers
    "rod_graded_3": ("rod", {"size": 8.0e-3, "bore_size": 4.0e-3, "n_axial": 3,
                             "axial_grading": 0.6}),
    "rod_graded_6": ("rod", {"size": 8.0e-3, "bore_size": 4.0e-3, "n_axial": 6,
                             "axial_grading": 0.6}),
    "rod_graded_12": ("rod", {"size": 8.0e-3, "bore_size": 4.0e-3, "n_axial": 12,
                              "axial_grading": 0.6}),
    "rod_graded_6_fine": ("rod", {"size": 5.0e-3, "bore_size": 2.5e-3, "n_axial": 6,
                                  "axial_grading": 0.6}),
    # edge-layer family (studies/housing_convergence, paired with the film's edge cell): the
    # rod_coarse cross-section, the first layer at each bore edge 0.6, 0.3, 0.15 mm, each next
    # layer 2.5 times thicker up to about 6 mm, the middle in equal layers (edge_layers)
    "rod_edge_060": ("rod", {"size": 8.0e-3, "bore_size": 4.0e-3, "edge_layer": 0.6e-3}),
    "rod_edge_030": ("rod", {"size": 8.0e-3, "bore_size": 4.0e-3, "edge_layer": 0.3e-3}),
    "rod_edge_015": ("rod", {"size": 8.0e-3, "bore_size": 4.0e-3, "edge_layer": 0.15e-3}),
}

#: the edge-layer family's growth ratio and largest layer (:func:`edge_layers`)
EDGE_RATIO, EDGE_MAX_LAYER = 2.5, 6.0e-3


def _start(name: str):
    import gmsh

    gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add(name)
    # deterministic output: one thread, fixed algorithm, no random perturbation differences
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.Algorithm", 6)  # frontal-Delaunay for the cross-section
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 1)
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.option.setNumber("Mesh.Binary", 0)
    return gmsh


def axial_layers(n_axial: int, axial_grading: float = 0.0) -> list[float]:
    """Cumulative layer heights of the extrusion as fractions of the width (last 1.0).

    ``axial_grading`` g in [0, 1) clusters the layers towards both bore edges by the film
    mesh's rule (``ehdfem.film.mesh``): the node at xi in [-1, 1] sits at
    s = (1 - g) xi + g sin(pi xi / 2), so the edge layers are about (1 - g) times the
    uniform height; g = 0 gives ``n_axial`` equal layers.
    """
    if not (isinstance(n_axial, int) and n_axial >= 1):
        raise ValueError(f"n_axial must be an integer >= 1, got {n_axial!r}")
    if not 0.0 <= axial_grading < 1.0:
        raise ValueError(f"axial_grading must lie in [0, 1), got {axial_grading!r}")
    out = []
    for k in range(1, n_axial + 1):
        xi = -1.0 + 2.0 * k / n_axial
        s = (1.0 - axial_grading) * xi + axial_grading * math.sin(0.5 * math.pi * xi)
        out.append(0.5 * (s + 1.0))
    out[-1] = 1.0
    return out


def edge_layers(first: float, *, width: float = WIDTH, ratio: float = EDGE_RATIO,
                max_layer: float = EDGE_MAX_LAYER) -> list[float]:
    """Cumulative layer heights (fractions of ``width``, last 1.0) with a given edge layer.

    From each bore edge the layers grow geometrically, ``first``, ``first * ratio``, ...,
    while a layer stays within ``max_layer`` and the middle left over is at least as thick
    as the last graded layer; the middle is then split into ``ceil(middle / max_layer)``
    equal layers (fewer, if that made them thinner than the last graded layer). The list is
    symmetric about the mid-plane and the thicknesses never decrease towards it. All lengths
    in m.
    """
    for name, v in (("first", first), ("width", width), ("max_layer", max_layer)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive length in m, got {v!r}")
    if not (isinstance(ratio, (int, float)) and math.isfinite(ratio) and ratio >= 1.0):
        raise ValueError(f"ratio must be a number >= 1, got {ratio!r}")
    if not first <= max_layer:
        raise ValueError(f"first must not exceed max_layer = {max_layer!r}, got {first!r}")
    if not 3.0 * first <= width:
        raise ValueError(f"first must be at most width / 3 = {width / 3!r}, got {first!r}")
    graded = [first]
    while True:
        nxt = graded[-1] * ratio
        if nxt > max_layer or width - 2.0 * (sum(graded) + nxt) < nxt:
            break
        graded.append(nxt)
    middle = width - 2.0 * sum(graded)
    m = max(1, math.ceil(middle / max_layer - 1e-12))
    if middle / m < graded[-1]:
        m = max(1, math.floor(middle / graded[-1]))
    heights = graded + [middle / m] * m + graded[::-1]
    out, acc = [], 0.0
    for h in heights:
        acc += h
        out.append(acc / width)
    out[-1] = 1.0
    return out


def _extrude(gmsh, surfaces, width, n_axial, axial_grading=0.0, heights=None):
    """Extrude cross-section surfaces (dim 2 tags) along +Z; return {surface: volume}.

    Without grading, ``n_axial`` equal layers (the shipped meshes' original call); with it,
    one element per layer at the cumulative heights of :func:`axial_layers`; with
    ``heights`` (cumulative fractions, :func:`edge_layers`), one element per layer there.
    """
    if heights is not None:
        layers = {"numElements": [1] * len(heights), "heights": list(heights)}
    elif axial_grading == 0.0:
        layers = {"numElements": [n_axial]}
    else:
        layers = {"numElements": [1] * n_axial, "heights": axial_layers(n_axial, axial_grading)}
    out = gmsh.model.occ.extrude([(2, s) for s in surfaces], 0.0, 0.0, width,
                                 recombine=False, **layers)
    gmsh.model.occ.synchronize()
    # extrude returns, for each input surface: top surface, volume, lateral surfaces...
    vols = {}
    k = 0
    for s in surfaces:
        top, vol = out[k], out[k + 1]
        assert top[0] == 2 and vol[0] == 3
        vols[s] = vol[1]
        k += 2
        while k < len(out) and out[k][0] == 2 and not (k + 1 < len(out) and out[k + 1][0] == 3):
            k += 1
    return vols


def _surfaces_where(gmsh, predicate):
    tags = []
    for dim, tag in gmsh.model.getEntities(2):
        bb = gmsh.model.getBoundingBox(dim, tag)
        if predicate(bb):
            tags.append(tag)
    return tags


def _on_radius(gmsh, tag, radius, tol):
    """True when sampled points of surface ``tag`` all lie on r = radius."""
    lo, hi = gmsh.model.getParametrizationBounds(2, tag)
    uv = []
    for a in (0.1, 0.5, 0.9):
        for b in (0.1, 0.5, 0.9):
            uv += [lo[0] + a * (hi[0] - lo[0]), lo[1] + b * (hi[1] - lo[1])]
    xyz = gmsh.model.getValue(2, tag, uv)
    return all(abs(math.hypot(xyz[3 * i], xyz[3 * i + 1]) - radius) < tol
               for i in range(len(xyz) // 3))


def _finish(gmsh, path: Path, order: int = 1):
    gmsh.model.mesh.generate(3)
    if order != 1:
        gmsh.model.mesh.setOrder(order)
    path.parent.mkdir(parents=True, exist_ok=True)
    gmsh.write(str(path))
    nodes = gmsh.model.mesh.getNodes()[0].size
    types, tags, _ = gmsh.model.mesh.getElements(3)
    n_tets = sum(t.size for t in tags)
    gmsh.finalize()
    return nodes, n_tets


def ring(path: Path, *, radius: float = BORE_RADIUS, outer_radius: float = 40e-3,
         width: float = WIDTH, size: float = 4e-3, n_axial: int = 3,
         axial_grading: float = 0.0):
    """Thick-walled ring, cross-section triangles of edge ``size`` (m), ``n_axial`` layers
    clustered towards both edges by ``axial_grading`` (:func:`axial_layers`; 0: equal)."""
    gmsh = _start(path.stem)
    occ = gmsh.model.occ
    z0 = -width / 2
    outer = occ.addDisk(0, 0, z0, outer_radius, outer_radius)
    inner = occ.addDisk(0, 0, z0, radius, radius)
    section, _ = occ.cut([(2, outer)], [(2, inner)])
    occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMin", size)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    # the bore circle gets the same nominal size; its exact count is rounded
    _extrude(gmsh, [s for _, s in section], width, n_axial, axial_grading)
    tol = 1e-3 * radius
    bore = [s for _, s in gmsh.model.getEntities(2) if _on_radius(gmsh, s, radius, tol)]
    outer_s = [s for _, s in gmsh.model.getEntities(2) if _on_radius(gmsh, s, outer_radius, tol)]
    end_neg = _surfaces_where(gmsh, lambda bb: abs(bb[2] - z0) < tol and abs(bb[5] - z0) < tol)
    end_pos = _surfaces_where(gmsh, lambda bb: abs(bb[2] + z0) < tol and abs(bb[5] + z0) < tol)
    vols = [v for _, v in gmsh.model.getEntities(3)]
    for name, dim, tags in (("bore", 2, bore), ("outer", 2, outer_s), ("end_neg", 2, end_neg),
                            ("end_pos", 2, end_pos), ("ring", 3, vols)):
        if not tags:
            raise RuntimeError(f"{path.stem}: no entity found for physical group {name!r}")
        gmsh.model.addPhysicalGroup(dim, tags, name=name)
    return _finish(gmsh, path)


def rod(path: Path, *, radius: float = BORE_RADIUS, width: float = WIDTH,
        lining: float = 0.3e-3, back: float = 1.5e-3, eye_radius: float = 40e-3,
        shank_width: float = 30e-3, shank_length: float = 40e-3, size: float = 5e-3,
        bore_size: float = 3e-3, n_axial: int = 3, axial_grading: float = 0.0,
        edge_layer: float | None = None):
    """Connecting-rod big end with a two-layer shell (lining, steel back), shank along +Y.

    ``size`` is the element edge in the rod, ``bore_size`` along the bore and the
    shell (both m); the lining and the back are one element thick radially.
    ``n_axial`` layers across the width, clustered towards both edges by
    ``axial_grading`` (:func:`axial_layers`; 0: equal layers); or, with ``edge_layer``
    (m), the layers of :func:`edge_layers` with that first layer at each edge
    (``n_axial`` and ``axial_grading`` then unused).
    """
    heights = None if edge_layer is None else edge_layers(edge_layer, width=width)
    gmsh = _start(path.stem)
    occ = gmsh.model.occ
    z0 = -width / 2
    r1, r2 = radius + lining, radius + lining + back
    y_end = eye_radius + shank_length
    eye = occ.addDisk(0, 0, z0, eye_radius, eye_radius)
    shank = occ.addRectangle(-shank_width / 2, 0.0, z0, shank_width, y_end)
    body, _ = occ.fuse([(2, eye)], [(2, shank)])
    hole = occ.addDisk(0, 0, z0, r2, r2)
    rod_s, _ = occ.cut(body, [(2, hole)])
    d2 = occ.addDisk(0, 0, z0, r2, r2)
    d1 = occ.addDisk(0, 0, z0, r1, r1)
    back_s, _ = occ.cut([(2, d2)], [(2, d1)])
    d1b = occ.addDisk(0, 0, z0, r1, r1)
    d0 = occ.addDisk(0, 0, z0, radius, radius)
    lin_s, _ = occ.cut([(2, d1b)], [(2, d0)])
    all_s, mapping = occ.fragment(rod_s + back_s + lin_s, [])
    occ.synchronize()
    n_rod = len(rod_s)
    rod_tags = [t for dt in mapping[:n_rod] for _, t in dt]
    back_tags = [t for dt in mapping[n_rod:n_rod + len(back_s)] for _, t in dt]
    lin_tags = [t for dt in mapping[n_rod + len(back_s):] for _, t in dt]
    # sizes: bore_size on the shell circles, size elsewhere; one element across each layer
    n_circ = max(12, int(math.ceil(2 * math.pi * radius / bore_size)))
    tol = 1e-6
    for dim, c in gmsh.model.getEntities(1):
        bb = gmsh.model.getBoundingBox(dim, c)
        rmax = max(abs(bb[0]), abs(bb[3]), abs(bb[1]), abs(bb[4]))
        for r in (radius, r1, r2):
            if abs(rmax - r) < tol and abs(bb[0] + r) < tol:
                gmsh.model.mesh.setTransfiniteCurve(c, n_circ + 1)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
    # grade from bore_size at the shell to size in the rod
    dist = gmsh.model.mesh.field.add("Distance")
    shell_curves = [c for _, c in gmsh.model.getEntities(1)
                    if abs(gmsh.model.getBoundingBox(1, c)[3] - r2) < tol]
    gmsh.model.mesh.field.setNumbers(dist, "CurvesList", shell_curves)
    thr = gmsh.model.mesh.field.add("Threshold")
    gmsh.model.mesh.field.setNumber(thr, "InField", dist)
    gmsh.model.mesh.field.setNumber(thr, "SizeMin", bore_size)
    gmsh.model.mesh.field.setNumber(thr, "SizeMax", size)
    gmsh.model.mesh.field.setNumber(thr, "DistMin", 0.0)
    gmsh.model.mesh.field.setNumber(thr, "DistMax", 4 * size)
    gmsh.model.mesh.field.setAsBackgroundMesh(thr)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    vols = _extrude(gmsh, rod_tags + back_tags + lin_tags, width, n_axial, axial_grading,
                    heights)
    bore = [s for _, s in gmsh.model.getEntities(2) if _on_radius(gmsh, s, radius, 1e-3 * radius)]
    shank_end = _surfaces_where(
        gmsh, lambda bb: abs(bb[1] - y_end) < tol and abs(bb[4] - y_end) < tol)
    groups = (("bore", 2, bore), ("shank_end", 2, shank_end),
              ("lining", 3, [vols[s] for s in lin_tags]), ("back", 3, [vols[s] for s in back_tags]),
              ("rod", 3, [vols[s] for s in rod_tags]))
    for name, dim, tags in groups:
        if not tags:
            raise RuntimeError(f"{path.stem}: no entity found for physical group {name!r}")
        gmsh.model.addPhysicalGroup(dim, tags, name=name)
    return _finish(gmsh, path)


def make(name: str, directory: Path = HERE):
    family, params = MESHES[name]
    fn = {"ring": ring, "rod": rod}[family]
    return fn(directory / f"{name}.msh", **params)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=list(MESHES), help="meshes to make (default: all)")
    ap.add_argument("--out", type=Path, default=HERE, help="output folder (default: meshes/)")
    args = ap.parse_args(argv)
    for name in args.names:
        nodes, tets = make(name, args.out)
        print(f"{name}: {nodes} nodes, {tets} tetrahedra -> {args.out / (name + '.msh')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
