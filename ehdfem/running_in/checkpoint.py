"""Running-in checkpoints: the state after every step, its file names and its fingerprint.

A checkpoint (``.npz``) holds the records and wear fields of the finished steps,
the current profile, the warm-start film state and where the programme stands; it
is replaced atomically after every step, so a killed run resumes from the last
finished step with the same result. :func:`run_fingerprint` identifies the run
that wrote it (a checkpoint of another run is refused). In a case's output
folder the checkpoint is :data:`CHECKPOINT_NAME`, beside the record
:data:`CHECKPOINT_CASE_NAME` of the per-section fingerprints of the case that
wrote it (:func:`open_case_checkpoint`).

Every fingerprint is :func:`ehdfem.io.fingerprint` of a document that holds what
the result depends on.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..io import fingerprint, write_json

__all__ = [
    "CHECKPOINT_CASE_NAME",
    "CHECKPOINT_NAME",
    "Checkpoint",
    "CheckpointMismatchError",
    "checkpoint_steps",
    "load_checkpoint",
    "open_case_checkpoint",
    "run_fingerprint",
    "save_checkpoint",
    "warm_arrays",
]

#: running-in's checkpoint in a case's output folder, and the record of the case that wrote it
CHECKPOINT_NAME = "running_in_checkpoint.npz"
CHECKPOINT_CASE_NAME = "running_in_checkpoint.json"

# options of the load cycle that do not change the result (the progress bar)
_NEUTRAL_CYCLE_OPTIONS = ("progress",)


class CheckpointMismatchError(ValueError):
    """A checkpoint was written by a different run (or case) than the one resuming it."""


@dataclass(frozen=True)
class Checkpoint:
    """What a checkpoint file holds, as plain data (SI).

    ``records``: the scalars of each finished step (dicts); ``wear_history``, shape
    (n_records, n_dofs): the accumulated wear after each, m; ``profile``, shape
    (n_dofs,): the current profile, m; ``warm``: the ``warm_*`` arrays of the film
    state that warm-starts the next cycle (None before the first step); ``point``
    and ``time_in_point`` (s): where the programme stands.
    """

    records: list
    wear_history: np.ndarray
    profile: np.ndarray
    warm: dict | None
    point: int
    time_in_point: float


def save_checkpoint(path, *, records, profile, warm, point, time_in_point, fingerprint) -> None:
    """Write a checkpoint atomically (a kill never leaves a half-written file).

    ``records`` are running-in records (``.wear`` and ``.scalars()``), ``warm`` the
    warm-start state (``.arrays()``) or None, ``fingerprint`` from :func:`run_fingerprint`.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.npz")
    wear = np.array([r.wear for r in records]) if records else np.zeros((0, profile.size))
    np.savez(tmp, profile=profile, wear_history=wear, point=point, time_in_point=time_in_point,
             records=json.dumps([r.scalars() for r in records]), fingerprint=fingerprint,
             **(warm.arrays() if warm is not None else {}))
    os.replace(tmp, path)


def warm_arrays(a) -> dict | None:
    """The ``warm_*`` arrays of an open checkpoint ``a`` (an ``np.load`` of it), copied;
    None where it holds none (no step finished yet)."""
    return {k: np.array(a[k]) for k in a.files if k.startswith("warm_")} or None


def load_checkpoint(path, fingerprint: str) -> Checkpoint:
    """Read a checkpoint; :class:`CheckpointMismatchError` if another run wrote it."""
    with np.load(path, allow_pickle=False) as a:
        if str(a["fingerprint"]) != fingerprint:
            raise CheckpointMismatchError(
                f"checkpoint {str(path)!r} belongs to a different case (fingerprint "
                f"{str(a['fingerprint'])} != {fingerprint}); remove it or choose another "
                "checkpoint path"
            )
        warm = warm_arrays(a)
        return Checkpoint(
            records=json.loads(str(a["records"])),
            wear_history=np.array(a["wear_history"]),
            profile=np.array(a["profile"]),
            warm=warm,
            point=int(a["point"]),
            time_in_point=float(a["time_in_point"]),
        )


def checkpoint_steps(path) -> int:
    """The number of finished steps a checkpoint holds."""
    with np.load(path, allow_pickle=False) as a:
        return len(json.loads(str(a["records"])))


def _plain(v, mesh):
    """A value of the run as fingerprint data: arrays as they are, a profile function by
    its values on the film dofs (its repr holds its address), objects by their repr."""
    if isinstance(v, np.ndarray):
        return np.asarray(v, dtype=float)
    if callable(v):
        return np.asarray(v(mesh.phi, mesh.z), dtype=float)
    if isinstance(v, list | tuple) and np.ndim(v):
        return np.asarray(v, dtype=float)
    if v is None or isinstance(v, bool | int | float | str):
        return v
    if isinstance(v, Mapping):
        return {str(k): _plain(x, mesh) for k, x in v.items()}
    return repr(v)


#: how the steps are taken (part of the fingerprint, so a checkpoint of other stepping rules
#: is not resumed): 2 = the criteria checked before the wear, a step landing on their crossing
STEPPING = 2


def run_fingerprint(mesh, programme, wear, n_steps, profile0, *, geom=None, oil=None,
                    contact=None, elastic=None, criteria=None, film_kwargs=None,
                    cycle_options=None) -> str:
    """The fingerprint (16 hex digits) of everything that decides a running-in run's result.

    The programme counts by each point's duration, temperature, period, name and its
    load and speed at 9 instants of the cycle; the elastic model by its compliance
    arrays; the progress bar not at all.
    """
    points = []
    for p in programme:
        t = np.linspace(0.0, p.cycle.period, 9)
        points.append({
            "duration": p.duration, "temperature": p.temperature, "period": p.cycle.period,
            "name": p.name, "load": np.round(np.array([p.cycle.load(x) for x in t]), 9),
            "speed": [round(float(p.cycle.speed(x)), 12) for x in t],
        })
    doc = {
        "mesh": np.asarray(mesh.mesh.p, dtype=float),
        "programme": points,
        "wear": [wear.coefficient, wear.max_depth_increment],
        "stepping": STEPPING,
        "n_steps": n_steps,
        "geometry": None if geom is None else {
            "size": [geom.diameter, geom.width, geom.radial_clearance],
            "supply": repr(geom.supply), "profile": _plain(geom.profile, mesh)},
        "oil": _plain(oil, mesh),
        "contact": _plain(contact, mesh),
        "criteria": None if criteria is None else dataclasses.asdict(criteria),
        "film": {k: _plain(v, mesh) for k, v in (film_kwargs or {}).items()},
        "cycle": {k: _plain(v, mesh) for k, v in (cycle_options or {}).items()
                  if k not in _NEUTRAL_CYCLE_OPTIONS},
        "elastic": None if elastic is None else {
            name: getattr(elastic, name)
            for name in ("shaft_compliance", "housing_modes", "housing_values",
                         "housing_diagonal", "housing_residual")
            if getattr(elastic, name) is not None},
        "profile0": None if profile0 is None else np.asarray(profile0, dtype=float),
    }
    return fingerprint(doc)[:16]


def _changed_sections(new: Mapping, old: Mapping | None) -> str:
    if old is None:
        return "unknown: no readable record of it"
    return ", ".join(sorted(k for k in set(new) | set(old) if new.get(k) != old.get(k)))


def open_case_checkpoint(out_dir, sections: Mapping) -> tuple[Path, int]:
    """(checkpoint path in ``out_dir``, steps already in it) for a case's run.

    ``sections``: the case's per-section fingerprints (section -> hex digest). A new
    checkpoint gets the record :data:`CHECKPOINT_CASE_NAME` of them; an existing one
    whose record differs raises :class:`CheckpointMismatchError` naming the changed
    sections.
    """
    out_dir = Path(out_dir)
    path = out_dir / CHECKPOINT_NAME
    record = out_dir / CHECKPOINT_CASE_NAME
    sections = dict(sections)
    if not path.exists():
        write_json(record, {"ehdfem_version": __version__, "sections": sections})
        return path, 0
    try:
        old = json.loads(record.read_text(encoding="utf-8"))["sections"]
    except (OSError, ValueError, KeyError, TypeError):
        old = None
    if old != sections:
        raise CheckpointMismatchError(
            f"the checkpoint {str(path)!r} was written by a different case (changed: "
            f"{_changed_sections(sections, old)}); delete it and {record.name} to start afresh, "
            "or run into another --out folder"
        )
    return path, checkpoint_steps(path)
