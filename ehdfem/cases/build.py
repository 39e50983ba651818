"""The objects of the pipeline a case describes: bearing, contact, shell profile, elasticity.

The runners (:mod:`ehdfem.cases.runners`) build their solves from these; a study
script gets the objects a case file describes and runs its own solves. Problems
of the case's files raise :class:`ehdfem.cases.schema.CaseError` at their key; a
computation that fails raises :class:`SolveError`.
"""

from __future__ import annotations

import logging
import time

from ..ehd.options import FilmOptions
from ..linalg.memory import MemoryEstimate, check_memory, estimate_memory
from ..running_in.loop import load_profile
from ..structure.compliance import compliance_matrix, residual_compliance
from ..structure.coupling import ElasticModel, shaft_elastic
from .kinds import Case, case_path
from .schema import CaseError

logger = logging.getLogger(__name__)

__all__ = [
    "SolveError",
    "bearing_from_case",
    "case_memory",
    "contact_from_case",
    "elastic_from_case",
    "film_options_from_case",
    "profile_from_case",
]


class SolveError(RuntimeError):
    """The case is valid but its computation failed (no convergence, contact in a rigid solve)."""


def bearing_from_case(case: Case):
    """(geometry, lubricant, film mesh) of a bearing case, as the runners build them.

    The lubricant is evaluated at the case's ``operating.temperature_C``. A mesh
    that cannot be built (a supply hole it does not resolve) raises CaseError at
    key ``mesh``. With :func:`contact_from_case`, :func:`elastic_from_case` and
    :func:`film_options_from_case` a study script gets the objects a case file
    describes and runs its own solves (``studies/testrig_running_in/``).

    Before the mesh is built, the run's memory (:func:`case_memory`) is checked against
    the available memory (``[mesh] memory_check``, ``memory_fraction``): a run that would
    not fit raises :class:`ehdfem.linalg.memory.InsufficientMemoryError`.
    """
    geom = case.geometry.build()
    oil = case.lubricant.build(case.operating.temperature_C)
    settings = case.mesh.memory_settings()
    estimate = check_memory(case_memory(case), settings, what=f"case {case.name!r}")
    logger.info("case %r: %d film nodes, memory estimated %.3g GB (%s)", case.name,
                estimate.n_nodes, estimate.total / 1e9, estimate.describe())
    try:
        mesh = case.mesh.build(geom)
    except ValueError as err:  # e.g. a supply hole the mesh does not resolve
        raise CaseError("mesh", str(err)) from None
    mesh.check_memory("direct", settings, what=f"case {case.name!r}")  # decided: once per mesh
    return geom, oil, mesh


def case_memory(case: Case) -> MemoryEstimate:
    """The memory a case's run will hold at its peak, from its sections alone (before the
    mesh is built): the film of ``[mesh]`` with the direct solver the runners use, the
    housing's modes (``[housing]``; at most one per film node), the shaft (``[shaft]``);
    see :func:`ehdfem.linalg.memory.estimate_memory`. The housing compliance itself is
    checked when it is built, once its route is known
    (:func:`ehdfem.structure.compliance.compliance_matrix`: n_film^2 dense, or n_film x
    n_bore kept factored on a film finer than the bore)."""
    sec = case.mesh
    housing = case.sections.get("housing")
    n = sec.nodes
    modes = 0 if housing is None else (n if housing.n_modes is None else min(housing.n_modes, n))
    shaft = 0 if case.sections.get("shaft") is None else 2 * (sec.n_axial + 1)
    return estimate_memory(n, linear_solver="direct", n_modes=modes, n_shaft_dofs=shaft)


def contact_from_case(case: Case):
    """The case's :class:`ehdfem.contact.ContactModel`, or None (no [contact] section)."""
    sec = case.sections.get("contact")
    return None if sec is None else sec.build()


def film_options_from_case(case, mesh, contact) -> FilmOptions:
    """The :class:`ehdfem.FilmOptions` of a single operating point (static and ehd kinds):
    temperature, ambient pressure, shell speed, the contact model and the shell profile
    (``geometry.profile_file``, loaded on ``mesh``) for :func:`ehdfem.ehd.instant.solve_film` and
    :func:`ehdfem.ehd.instant.static_equilibrium`; the cavitation model is
    ``case.operating.cavitation``."""
    op = case.operating
    return FilmOptions(temperature=op.temperature_C, ambient_pressure=op.ambient_pressure,
                       shell_speed=op.shell_speed, contact=contact,
                       profile=profile_from_case(case, mesh))


def profile_from_case(case: Case, mesh):
    """The initial shell profile from ``[geometry] profile_file`` on ``mesh`` (None without), m.

    A missing file, or one that is not a :func:`ehdfem.running_in.loop.save_profile` file
    of this bearing, raises CaseError at key ``geometry.profile_file``.
    """
    name = case.geometry.profile_file
    if name is None:
        return None
    path = case_path(case, name)
    if not path.is_file():
        raise CaseError(
            "geometry.profile_file", f"file not found (looked for {str(path)!r})", name
        )
    try:
        return load_profile(path, mesh)
    except (OSError, KeyError, ValueError) as err:  # not a save_profile file, or off the mesh
        raise CaseError(
            "geometry.profile_file", f"cannot use {str(path)!r} as a profile: {err}", name
        ) from None


#: the full housing compliance keeps the modes whose eigenvalue exceeds this fraction of the
#: largest (its numerical rank; the rest is round-off)
FULL_RANK_RTOL = 1e-12


def elastic_from_case(case: Case, mesh) -> tuple:
    """The case's :class:`ehdfem.structure.coupling.ElasticModel` from [shaft] and [housing] and facts
    about it for the results (None, {} when both are absent: rigid).

    The housing's compliance on ``mesh`` is computed (or read from its disk cache) and
    truncated to ``housing.n_modes`` modes (omitted: its numerical rank, every mode above
    :data:`FULL_RANK_RTOL` of the largest), with the residual compliance of the dropped
    modes ``housing.residual`` (:func:`ehdfem.structure.compliance.residual_compliance`,
    on the film's nodal areas) next to them; a missing or unreadable housing mesh raises
    CaseError at key ``housing.mesh`` / ``housing``."""
    shaft_sec = case.sections.get("shaft")
    housing_sec = case.sections.get("housing")
    if shaft_sec is None and housing_sec is None:
        return None, {}
    info = {}
    low = residual = None
    if housing_sec is not None:
        path = case_path(case, housing_sec.mesh)
        if not path.is_file():
            raise CaseError("housing.mesh", f"file not found (looked for {str(path)!r})",
                            housing_sec.mesh)
        try:
            housing = housing_sec.build(path)
        except Exception as err:  # noqa: BLE001 - meshio raises its own types for bad files
            msg = f"cannot build the housing from {str(path)!r}: {err}"
            raise CaseError("housing", msg) from None
        t0 = time.perf_counter()
        try:
            C = compliance_matrix(housing, mesh, memory=case.mesh.memory_settings())
        except ValueError as err:  # e.g. supports that leave the housing free
            raise SolveError(f"housing compliance failed: {err}") from err
        # all modes: the film's dofs outnumber the bore's trace on a fine film, and the modes
        # beyond its rank (eigenvalues at round-off) carry nothing (the coupling leaves them
        # out of its unknowns; here they are not even stored, and housing_modes is the rank)
        n = C.modes_for(FULL_RANK_RTOL) if housing_sec.n_modes is None else housing_sec.n_modes
        if n > C.n:
            raise CaseError(
                "housing.n_modes", f"exceeds the {C.n} film dofs of this mesh", housing_sec.n_modes
            )
        low = C.low_rank(n)
        residual = residual_compliance(C, low, housing_sec.residual, areas=mesh.lumped_mass())
        info = {
            "housing_modes": n,
            "housing_residual": housing_sec.residual,
            "housing_compliance_error": float(low.error),
            "housing_compliance_time": time.perf_counter() - t0,
        }
    if shaft_sec is not None:
        elastic = shaft_elastic(mesh, shaft_sec.build(), housing=low, residual=residual)
    else:
        elastic = ElasticModel.from_compliance(low, residual=residual)
    return elastic, info
