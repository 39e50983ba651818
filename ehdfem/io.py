"""Fields and results to files: VTU (meshio), VTU/XDMF time series, ``.npz`` arrays, JSON.

Points of the film are written on the unwrapped plane, (x, z, 0) in m with
x = R phi (VTU wants 3-D points), or with
``geometry="cylinder"`` on the bearing surface, (R cos phi, R sin phi, z). The
periodic seam's nodes are written twice (at x = 0 and x = 2 pi R) with the same
values. Point data are nodal arrays, SI units.

Time series (:func:`write_vtu_series`, or :func:`write_solution_series` for film
solutions): XDMF with the heavy data in an HDF5 file next to it when h5py is
installed, otherwise numbered VTU files with a ParaView ``.pvd`` collection. Both
open in ParaView as one time series.

Content hashes (:func:`fingerprint` of a canonical JSON document, :func:`file_digest`
of a file) identify a run: the sweep's case folders, running-in checkpoints.

meshio is imported inside the functions that need it.
"""

from __future__ import annotations

import hashlib
import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

__all__ = [
    "file_digest",
    "fingerprint",
    "load_solution_arrays",
    "read_vtu",
    "read_vtu_series",
    "save_solution",
    "to_json_compatible",
    "write_json",
    "write_vtu",
    "write_solution_series",
    "write_vtu_series",
]

SERIES_FORMATS = ("auto", "xdmf", "xdmf-xml", "pvd")
_DEFAULT_FIELDS = ("pressure", "fill_fraction", "gap")


def _film_mesh_of(sol_or_mesh):
    mesh = getattr(sol_or_mesh, "mesh", None)
    # a FilmSolution has .mesh (a FilmMesh); a FilmMesh has .mesh (the skfem mesh)
    if mesh is not None and hasattr(mesh, "to_nodes"):
        return mesh, sol_or_mesh
    if hasattr(sol_or_mesh, "to_nodes"):
        return sol_or_mesh, None
    raise TypeError(f"expected a FilmSolution or a FilmMesh, got {type(sol_or_mesh).__name__}")


def _points(mesh, geometry: str) -> np.ndarray:
    x, z = mesh.mesh.p
    if geometry == "plane":
        return np.column_stack([x, z, np.zeros_like(x)])
    if geometry == "cylinder":
        if mesh.radius is None:
            raise ValueError("geometry='cylinder' needs a bearing film (mesh.radius is None)")
        phi = x / mesh.radius
        return np.column_stack([mesh.radius * np.cos(phi), mesh.radius * np.sin(phi), z])
    raise ValueError(f"geometry must be 'plane' or 'cylinder', got {geometry!r}")


def _nodal_fields(mesh, fields: Mapping) -> dict:
    """name -> new float array on the mesh nodes (dof arrays mapped; inputs never aliased)."""
    n_nodes, n_dofs = mesh.mesh.p.shape[1], mesh.n_dofs
    out = {}
    for name, values in fields.items():
        v = np.asarray(values, dtype=float)
        if v.shape[:1] == (n_nodes,):
            out[name] = np.array(v, dtype=float, copy=True)
        elif v.shape[:1] == (n_dofs,):
            out[name] = np.asarray(mesh.to_nodes(v), dtype=float)
        else:
            raise ValueError(
                f"field {name!r} must have {n_dofs} (dofs) or {n_nodes} (nodes) rows, "
                f"got shape {v.shape}"
            )
        if not np.all(np.isfinite(out[name])):
            raise ValueError(f"field {name!r} has non-finite values")
    return out


def _fields_of(sol, fields):
    base = {} if sol is None else {k: getattr(sol, k) for k in _DEFAULT_FIELDS}
    if fields:
        base.update(fields)
    if not base:
        raise ValueError("no fields to write: pass fields={name: array} with a FilmMesh")
    return base


def _meshio_mesh(mesh, point_data, geometry):
    import meshio

    cells = [("triangle", np.ascontiguousarray(np.asarray(mesh.mesh.t).T, dtype=np.int64))]
    return meshio.Mesh(_points(mesh, geometry), cells, point_data=point_data)


def write_vtu(path, sol_or_mesh, fields: Mapping | None = None, *, geometry: str = "plane") -> Path:
    """Write film fields to a VTU file.

    Parameters
    ----------
    path : str or Path
        Output file, ``.vtu``; parent folders are created.
    sol_or_mesh : FilmSolution or FilmMesh
        A solution writes its ``pressure`` (Pa), ``fill_fraction`` (-) and ``gap``
        (m) plus ``fields``; a mesh writes ``fields`` only.
    fields : dict of str -> ndarray, shape (n_dofs,) or (n_nodes,) (optionally (n, k))
        Further point data, SI.
    geometry : {"plane", "cylinder"}
        Points on the unwrapped plane (x, z, 0) or on the bearing surface.

    Returns
    -------
    Path
    """
    import meshio

    path = Path(path)
    if path.suffix != ".vtu":
        raise ValueError(f"path must end in .vtu, got {str(path)!r}")
    mesh, sol = _film_mesh_of(sol_or_mesh)
    data = _nodal_fields(mesh, _fields_of(sol, fields))
    path.parent.mkdir(parents=True, exist_ok=True)
    meshio.write(path, _meshio_mesh(mesh, data, geometry), file_format="vtu")
    return path


def read_vtu(path):
    """Read a VTU file back: a :class:`meshio.Mesh` (``.points``, ``.cells``, ``.point_data``)."""
    import meshio

    return meshio.read(Path(path), file_format="vtu")


def _h5py_available() -> bool:
    try:
        import h5py  # noqa: F401 - only probing
    except ImportError:
        return False
    return True


def _xdmf_writer(path: Path, data_format: str):
    """meshio's XDMF TimeSeriesWriter with the ``.h5`` file next to the ``.xdmf``.

    meshio 5.3 opens the HDF5 file as ``<stem>.h5`` in the current directory;
    here it goes beside the ``.xdmf``, which refers to it
    by its bare name, so the pair can be moved together.
    """
    from meshio.xdmf import TimeSeriesWriter

    class _Writer(TimeSeriesWriter):
        def __enter__(self):
            if self.data_format == "HDF":
                import h5py

                self.h5_filename = str(self.filename.with_suffix(".h5"))
                self.h5_file = h5py.File(self.h5_filename, "w")
            return self

    return _Writer(path, data_format=data_format)


def _write_pvd(path: Path, entries) -> None:
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, name in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0", file=name)
    ET.indent(root)
    tmp = path.with_suffix(".pvd.tmp")
    ET.ElementTree(root).write(tmp, xml_declaration=True, encoding="utf-8")
    tmp.replace(path)  # the collection on disk is always complete


def _add_field_data(path: Path, scalars: Mapping) -> None:
    """Add ``{name: float}`` to a VTU file as its field data (one Float64 tuple each;
    meshio 5.3 writes none). Non-finite values are written as NaN."""
    tree = ET.parse(path)
    grid = tree.getroot().find("UnstructuredGrid")
    fd = ET.Element("FieldData")
    for key, v in scalars.items():
        da = ET.SubElement(fd, "DataArray", type="Float64", Name=str(key), NumberOfTuples="1",
                           format="ascii")
        v = float(v)
        da.text = repr(v) if math.isfinite(v) else "nan"
    grid.insert(0, fd)
    tree.write(path, xml_declaration=True, encoding="utf-8")


def write_vtu_series(
    path, mesh, steps: Iterable, *, file_format: str = "auto", geometry: str = "plane"
) -> Path:
    """Write a time series of film fields on one mesh (a load cycle, running-in steps).

    Parameters
    ----------
    path : str or Path
        The series' index file; its suffix is set by the format (``.xdmf`` or ``.pvd``).
    mesh : FilmMesh
    steps : iterable of (float, dict) or (float, dict, dict)
        ``(t, {name: array})`` per step, arrays of shape (n_dofs,) or (n_nodes,), SI;
        consumed lazily (a generator of solutions works). A third entry
        ``{name: float}`` is written as the step's VTU field data (one value per
        file: where the smallest gap is, ...); the XDMF formats have no field data
        and leave it out.
    file_format : {"auto", "xdmf", "xdmf-xml", "pvd"}
        "xdmf": XDMF + HDF5 (needs h5py); "xdmf-xml": XDMF with the data inline as
        text (no h5py; exact, but large); "pvd": ``<stem>_NNNN.vtu`` files and a
        ``<stem>.pvd`` collection, rewritten after every step so an interrupted
        run leaves a valid series; "auto": "xdmf" when h5py imports, else "pvd".
    geometry : {"plane", "cylinder"}

    Returns
    -------
    Path
        The index file (``.xdmf`` or ``.pvd``).
    """
    import meshio

    fmt = file_format
    if fmt not in SERIES_FORMATS:
        raise ValueError(f"file_format must be one of {SERIES_FORMATS}, got {fmt!r}")
    if fmt == "auto":
        fmt = "xdmf" if _h5py_available() else "pvd"
    mesh, _ = _film_mesh_of(mesh)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    points = _points(mesh, geometry)
    cells = [("triangle", np.ascontiguousarray(np.asarray(mesh.mesh.t).T, dtype=np.int64))]
    if fmt in ("xdmf", "xdmf-xml"):
        if fmt == "xdmf" and not _h5py_available():
            raise ImportError(
                "file_format='xdmf' needs h5py (pip install h5py); use 'pvd' or 'xdmf-xml'"
            )
        path = path.with_suffix(".xdmf")
        with _xdmf_writer(path, "HDF" if fmt == "xdmf" else "XML") as writer:
            writer.write_points_cells(points, cells)
            for t, fields, *_ in steps:
                writer.write_data(float(t), point_data=_nodal_fields(mesh, fields))
        return path
    path = path.with_suffix(".pvd")
    entries = []
    for k, (t, fields, *extra) in enumerate(steps):
        name = f"{path.stem}_{k:04d}.vtu"
        meshio.write(
            path.parent / name,
            meshio.Mesh(points, cells, point_data=_nodal_fields(mesh, fields)),
            file_format="vtu",
        )
        if extra and extra[0]:
            _add_field_data(path.parent / name, extra[0])
        entries.append((float(t), name))
        _write_pvd(path, entries)
    if not entries:
        _write_pvd(path, entries)
    return path


def write_solution_series(
    path,
    solutions: Iterable,
    *,
    fields=_DEFAULT_FIELDS,
    file_format: str = "auto",
    geometry: str = "plane",
    field_data=None,
) -> Path:
    """Write film solutions at several instants (one mesh) as a time series.

    Parameters
    ----------
    path : str or Path
        The series' index file (suffix set by the format, as for :func:`write_vtu_series`).
    solutions : iterable of (float, FilmSolution)
        ``(t, sol)`` per step, t in s; all on the same mesh. An empty iterable
        is an error (there is no mesh to write).
    fields : sequence of str
        Dof-array attributes of the solutions to write (``"pressure"``,
        ``"fill_fraction"``, ``"gap"``, ``"asperity_pressure"``, ...), SI.
    file_format, geometry :
        As for :func:`write_vtu_series`.
    field_data : callable, optional
        ``sol -> {name: float}``, written as each step's field data (VTU series only,
        e.g. :func:`ehdfem.film.results.film_metrics`: where the extremes are).

    Returns
    -------
    Path
    """
    steps = [(float(t), sol) for t, sol in solutions]
    if not steps:
        raise ValueError("no solutions to write")
    mesh = steps[0][1].mesh
    for t, sol in steps:
        if sol.mesh is not mesh:
            raise ValueError(f"the solution at t = {t!r} is on another mesh")
    return write_vtu_series(
        path,
        mesh,
        ((t, {name: getattr(sol, name) for name in fields},
          {} if field_data is None else field_data(sol)) for t, sol in steps),
        file_format=file_format,
        geometry=geometry,
    )


def read_vtu_series(path) -> list:
    """Read a series from :func:`write_vtu_series`: a list of ``(t, {name: nodal array})``."""
    import meshio

    path = Path(path)
    if path.suffix == ".pvd":
        root = ET.parse(path).getroot()
        out = []
        for ds in root.iter("DataSet"):
            m = meshio.read(path.parent / ds.get("file"), file_format="vtu")
            out.append((float(ds.get("timestep")), dict(m.point_data)))
        return out
    if path.suffix == ".xdmf":
        with meshio.xdmf.TimeSeriesReader(path) as reader:
            reader.read_points_cells()
            out = []
            for k in range(reader.num_steps):
                t, point_data, _ = reader.read_data(k)
                out.append((float(t), {n: np.array(v) for n, v in point_data.items()}))
        return out
    raise ValueError(f"expected a .pvd or .xdmf file, got {str(path)!r}")


# ---------------------------------------------------------------------------------------------
# arrays and JSON


def save_solution(path, sol) -> Path:
    """Save a :class:`~ehdfem.FilmSolution`'s arrays and scalars to a ``.npz`` file.

    Stored: the dof fields ``pressure`` (Pa), ``fill_fraction`` (-), ``gap`` (m) and
    their coordinates ``x``, ``z`` (m) (and ``phi``, rad, for bearing films); the
    mesh as ``node_points`` (2, n_nodes), m, ``triangles`` (3, n_elements) and
    ``node_dof`` (n_nodes,) (the dof carried by every node: nodal values are
    ``field[node_dof]``); ``force``, ``moment``, ``gap_min_location``,
    ``newton_residuals``; and every scalar of ``sol.summary()``.

    Returns
    -------
    Path
    """
    path = Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"path must end in .npz, got {str(path)!r}")
    mesh = sol.mesh
    T = mesh.T.tocoo()
    node_dof = np.empty(mesh.mesh.p.shape[1], dtype=np.int64)
    node_dof[T.row] = T.col
    arrays = {
        "pressure": sol.pressure,
        "fill_fraction": sol.fill_fraction,
        "gap": sol.gap,
        "x": mesh.x,
        "z": mesh.z,
        "node_points": mesh.mesh.p,
        "triangles": mesh.mesh.t,
        "node_dof": node_dof,
        "force": sol.force,
        "moment": sol.moment,
        "gap_min_location": np.asarray(sol.gap_min_location, dtype=float),
        "newton_residuals": np.asarray(sol.history.residuals, dtype=float),
    }
    if mesh.radius is not None:
        arrays["phi"] = mesh.phi
    for k, v in sol.summary().items():
        if k not in arrays and np.isscalar(v):
            arrays[k] = np.asarray(v)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **{k: np.array(v, copy=True) for k, v in arrays.items()})
    return path


def load_solution_arrays(path) -> dict:
    """Load a file from :func:`save_solution`: name -> ndarray (0-d entries as Python floats)."""
    with np.load(Path(path), allow_pickle=False) as data:
        return {k: (float(data[k]) if data[k].ndim == 0 else np.array(data[k])) for k in data.files}


def to_json_compatible(obj):
    """Plain JSON types from numpy scalars/arrays, tuples and Paths; non-finite floats -> None."""
    if isinstance(obj, Mapping):
        return {str(k): to_json_compatible(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | np.ndarray):
        return [
            to_json_compatible(v) for v in (obj.tolist() if isinstance(obj, np.ndarray) else obj)
        ]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Path):
        return obj.as_posix()
    if obj is None or isinstance(obj, str):
        return obj
    raise TypeError(f"cannot write {type(obj).__name__} to JSON: {obj!r}")


def write_json(path, data) -> Path:
    """Write ``data`` as strict JSON (non-finite floats as null), indented, UTF-8."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(to_json_compatible(data), indent=2, allow_nan=False, ensure_ascii=False)
    path.write_text(text + "\n", encoding="utf-8")
    return path


def _canonical(obj):
    """:func:`to_json_compatible`, with each ndarray replaced by its dtype, shape and sha256."""
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        return {"ndarray": a.dtype.str, "shape": list(a.shape),
                "sha256": hashlib.sha256(a.tobytes()).hexdigest()}
    if isinstance(obj, Mapping):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_canonical(v) for v in obj]
    return to_json_compatible(obj)


def fingerprint(doc) -> str:
    """The sha256 (hex) of a document's canonical JSON (sorted keys, ASCII, strict).

    ``doc`` holds what :func:`to_json_compatible` writes (dicts, lists, numbers, strings,
    None, Paths; non-finite floats count as None) and ndarrays, which count by their
    dtype, shape and bytes. A caller puts into ``doc`` everything its result depends
    on, and nothing else.
    """
    text = json.dumps(_canonical(doc), sort_keys=True, allow_nan=False, ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def file_digest(path) -> str:
    """The sha256 (hex) of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
