"""The memory a solve will need, estimated before it starts, and the refusal when it is not there.

:func:`estimate_memory` adds up, in bytes, what a film solve (and its structure) holds at
its peak: the film mesh with its cached operators, the Newton's fields and sparse
matrices, the sparse LU's fill (or the AMG hierarchy), the dense housing compliance and
the shaft. The constants are measured (docs/performance.md, "Memory before the solve";
``studies/benchmarks/bench_memory.py``): the estimate is within 0.8 to 1.3 times the
measured peak resident memory of steady film solves from 4e3 to 5e5 nodes (SuperLU
1.0 to 1.1, AMG 0.8 to 1.3, on the high side from 5e4 nodes).
:func:`housing_memory` estimates a 3-D housing's sparse factors, which
:func:`ehdfem.structure.compliance.compliance_matrix` checks before it factorises the
housing (``bench_memory.py``'s housing rows: 1.10 to 1.68 times the measured peak on the
shipped rods from 2.4e4 free dofs).
:func:`check_memory` compares it with :func:`available_memory` (times
``MemorySettings.fraction``) and raises :class:`InsufficientMemoryError` before the
expensive set-up, unless ``MemorySettings.check`` is False.
"""

from __future__ import annotations

import ctypes
import logging
import math
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass, fields

from .._validation import count
from .settings import AMGSettings, MemorySettings

logger = logging.getLogger(__name__)

#: bytes per film quadrature point (elements x points per element) of the mesh, its basis
#: and the operators and fields cached on it (P1 gradients, quadrature coordinates, trig
#: tables, force weights, the nested start's coarser meshes): measured 194 to 233 B on
#: test-rig films of 1.5e4 to 2.1e5 nodes (6 points per element), kept on the high side
MESH_BYTES_PER_QUADRATURE_POINT = 230.0
#: bytes per quadrature point of the solve's own fields and matrices (gap, viscosity,
#: element matrices, the Newton matrices and vectors, the solution): the measured peak
#: less the mesh and the factors, 120 to 160 B per point on the same films
FIELD_BYTES_PER_QUADRATURE_POINT = 150.0
#: the nonzeros of L + U of the Newton matrix in the nested-dissection order,
#: ``n (FILL_CONSTANT log2 n - FILL_LINEAR)``: the n log n of the separators of a 2-D
#: grid and its linear term, fitted to the fill measured on test-rig films of 3.5e3 to
#: 4.6e5 free dofs (nonzeros per dof over log2 n: 2.77, 2.90, 3.04, 3.17, 3.30; the fit
#: gives 0.97 to 1.01 of each)
FILL_CONSTANT = 4.2
FILL_LINEAR = 16.5
#: bytes per nonzero of the factors at the peak: 8 for the value, the row index and the
#: supernodal structure, and the previous factor alive while the next one is built (the
#: peak less mesh and fields over the nonzeros: 30 to 36 B measured from 5e4 dofs up)
LU_BYTES_PER_NONZERO = 36.0
#: nonzeros per row of a film matrix (the P1 pattern of a triangulated grid)
NONZEROS_PER_ROW = 7.0
#: bytes per nonzero of the film matrix that the AMG path adds: the hierarchy (operator
#: complexity about 1.6, with its interpolation and restriction), the rupture strip and
#: the BiCGStab vectors (measured 10 to 40 B per matrix nonzero; 40 the upper end)
AMG_BYTES_PER_NONZERO = 40.0
#: dense n x n float arrays alive at the peak of a full compliance, its eigen-decomposition
#: (``Compliance.low_rank``): the matrix, LAPACK dsyevd's workspace (2 n^2 + 6 n + 1), the
#: eigenvectors and their copy in descending order (the build itself holds up to 4: the
#: solved block, its transpose sum, the symmetrised matrix and its Cholesky factor)
COMPLIANCE_DENSE_COPIES = 5.0
#: n_film x n_bore arrays of a factored compliance at its eigen-decomposition
#: (``FactoredCompliance._range_eig``) by the dense QR it falls back to: P made dense, its
#: QR's Q and LAPACK's copy, the eigenvectors Q U, and the kept modes' copy (the Cholesky
#: route holds two: P X and the copy)
COMPLIANCE_FACTORED_COPIES = 5.0
#: dense (2 stations)^2 arrays of the shaft: its compliance at the film's axial stations and
#: the coupled solve's copy (:func:`ehdfem.structure.coupling.shaft_elastic`)
SHAFT_COPIES = 2.0
#: the nonzeros of L + U of a housing's stiffness (quadratic tetrahedra, three dofs per
#: node) in the nested-dissection order, ``HOUSING_FILL_CONSTANT n^1.5`` for n free dofs:
#: measured 3.8 to 5.5 n^1.5 on the shipped rod and ring meshes of 7.7e3 to 9.2e4 free
#: dofs, the rods graded or layered towards the bore (the running-in cases') the highest;
#: the model takes the top of that range
HOUSING_FILL_CONSTANT = 5.5
HOUSING_FILL_EXPONENT = 1.5
#: with the b loaded dofs ordered last (the compliance's trailing route) the factors gain
#: about HOUSING_TRAILING_FILL b^2 nonzeros: the dense trailing block and the interior's
#: separators' couplings to it (measured 3.19 to 3.36 b^2 on eight rods of 760 to 3 800
#: loaded dofs)
HOUSING_TRAILING_FILL = 3.3
#: bytes per nonzero of a housing's factors at the compliance's peak: SuperLU's supernodal
#: storage, the CSC copies of L and U the trailing route reads its block from, and the
#: dense b x b blocks (the build's peak over the peak of the assembly before it: 11.5 to
#: 20.5 B measured on 1.1e7 to 1.9e8 nonzeros; kept above the top)
HOUSING_LU_BYTES_PER_NONZERO = 22.0

#: set-up phases of at least this many film dofs (or right-hand sides) are logged at INFO
#: (below, at DEBUG): on 1e5 dofs a phase takes about a second
PHASE_LOG_MIN_SIZE = 100_000

_GB = 1e9


@contextmanager
def setup_phase(log: logging.Logger, phase: str, size: int, unit: str = "dofs"):
    """Log the start and the end (with its time) of a set-up phase of ``size`` ``unit``:
    at INFO from :data:`PHASE_LOG_MIN_SIZE` up, else at DEBUG (the library never prints)."""
    level = logging.INFO if size >= PHASE_LOG_MIN_SIZE else logging.DEBUG
    if not log.isEnabledFor(level):
        yield
        return
    log.log(level, "%s: %d %s ...", phase, size, unit)
    t0 = time.perf_counter()
    yield
    log.log(level, "%s: %d %s, done in %.2f s", phase, size, unit, time.perf_counter() - t0)


@dataclass(frozen=True)
class MemoryEstimate:
    """What a solve will hold at its peak, bytes (0 for a part that is not there).

    Attributes
    ----------
    n_nodes : int
        Film nodes (dofs) of the case.
    n_modes : int
        Housing compliance modes (0: no housing, or a full compliance: see ``dense_compliance``).
    film_mesh : float
        The mesh, its basis and the operators cached on it.
    film_fields : float
        The solve's fields, element matrices, Newton matrices and vectors.
    factorization : float
        The sparse LU's factors (direct path; 0 on the AMG path).
    amg : float
        The AMG hierarchy and Krylov vectors (AMG path; 0 on the direct path).
    compliance : float
        The housing compliance: dense n x n while it is built and decomposed, and its
        n x n_modes modes with the coupled Newton's solves on them (two n x n_modes).
    shaft : float
        The shaft's compliance at the film's axial stations.
    housing_factorization : float
        The housing stiffness's sparse factors while its compliance is built (0 when the
        compliance is read from its cache, or when there is no housing).
    """

    n_nodes: int
    n_modes: int
    film_mesh: float
    film_fields: float
    factorization: float
    amg: float
    compliance: float
    shaft: float
    housing_factorization: float = 0.0

    @property
    def parts(self) -> dict:
        """Part name -> bytes."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("n_nodes", "n_modes")}

    @property
    def total(self) -> float:
        """The sum of the parts, bytes."""
        return float(sum(self.parts.values()))

    def describe(self) -> str:
        """The parts above 1 MB in GB, largest first: ``"factorization 3.1 GB, film_mesh 2.2 GB"``."""
        big = sorted(((v, k) for k, v in self.parts.items() if v >= 1e6), reverse=True)
        return ", ".join(f"{k} {v / _GB:.3g} GB" for v, k in big) or "all parts below 1 MB"


def lu_nonzeros(n: int) -> float:
    """The fill model: nonzeros of L + U of a film's Newton matrix of ``n`` unknowns in the
    nested-dissection order, ``n (FILL_CONSTANT log2 n - FILL_LINEAR)`` (at least the
    matrix's own ``NONZEROS_PER_ROW n``)."""
    n = count("n", n, 1)
    return max(n * (FILL_CONSTANT * math.log2(n) - FILL_LINEAR), NONZEROS_PER_ROW * n)


def estimate_memory(n_nodes: int, *, n_elements: int | None = None, n_quadrature: int = 6,
                    linear_solver: str = "direct", n_modes: int = 0,
                    dense_compliance: bool = False, n_shaft_dofs: int = 0) -> MemoryEstimate:
    """The bytes a film solve (and its structure) will hold at its peak, before it starts.

    Parameters
    ----------
    n_nodes : int
        Film dofs (a periodic bearing film: ``n_circumferential x (n_axial + 1)``).
    n_elements : int, optional
        Film triangles; default ``2 n_nodes`` (a triangulated grid).
    n_quadrature : int
        Quadrature points per triangle (6 for the film meshes' default ``intorder=4``).
    linear_solver : {"direct", "amg", "auto"}
        The Newton systems' solver; "auto" counts as AMG from ``AMGSettings.min_dofs``
        (200 000) nodes, as the solver takes it.
    n_modes : int
        Housing compliance modes kept (two n_nodes x n_modes floats: the modes and the
        coupled Newton's solves on them); 0 for none.
    dense_compliance : bool
        The full housing compliance (n_nodes x n_nodes) is built (and decomposed) first,
        as :func:`ehdfem.structure.compliance.compliance_matrix` does.
    n_shaft_dofs : int
        The shaft compliance's size: 2 per axial station of the film (0: no shaft).

    Returns
    -------
    MemoryEstimate

    Notes
    -----
    The film terms are linear in the quadrature points but for the LU's fill, which grows
    as ``n log2 n`` under the nested-dissection order (the separators of a 2-D grid,
    :func:`lu_nonzeros`); the
    constants and the measurements behind them are the module's (docs/performance.md).
    Not counted: the interpreter and the imported libraries (in use already, so not in
    the available memory either), the housing's own 3-D factorisation.
    """
    n = count("n_nodes", n_nodes, 1)
    ne = 2 * n if n_elements is None else count("n_elements", n_elements, 1)
    nq = count("n_quadrature", n_quadrature, 1)
    if linear_solver not in ("direct", "amg", "auto"):
        raise ValueError(f"linear_solver must be one of 'direct', 'amg', 'auto', got {linear_solver!r}")
    m = count("n_modes", n_modes, 0)
    ns = count("n_shaft_dofs", n_shaft_dofs, 0)
    if not isinstance(dense_compliance, bool):
        raise TypeError(f"dense_compliance must be a bool, got {dense_compliance!r}")
    amg = linear_solver == "amg" or (linear_solver == "auto" and n >= AMGSettings().min_dofs)
    q = float(ne) * nq
    nnz = NONZEROS_PER_ROW * n
    compliance = compliance_memory(n, m).compliance if dense_compliance else 16.0 * n * m
    return MemoryEstimate(
        n_nodes=n, n_modes=m,
        film_mesh=MESH_BYTES_PER_QUADRATURE_POINT * q,
        film_fields=FIELD_BYTES_PER_QUADRATURE_POINT * q,
        factorization=0.0 if amg else LU_BYTES_PER_NONZERO * lu_nonzeros(n),
        amg=AMG_BYTES_PER_NONZERO * nnz if amg else 0.0,
        compliance=compliance,
        shaft=SHAFT_COPIES * 8.0 * ns * ns,
    )


def compliance_memory(n_film_dofs: int, n_modes: int = 0,
                      n_bore: int | None = None) -> MemoryEstimate:
    """The bytes of a full housing compliance on ``n_film_dofs`` film dofs at its peak (its
    eigen-decomposition), and of ``n_modes`` kept modes: the compliance part of
    :func:`estimate_memory` alone, for the compliance build before any film solve. With
    ``n_bore`` (the bore's nodes, fewer than the film dofs) the compliance is kept factored
    (:class:`ehdfem.structure.compliance.FactoredCompliance`): n_film x n_bore arrays
    (:data:`COMPLIANCE_FACTORED_COPIES`) and n_bore^2 ones instead of n_film^2."""
    n = count("n_film_dofs", n_film_dofs, 1)
    m = count("n_modes", n_modes, 0)
    if n_bore is None:
        dense = COMPLIANCE_DENSE_COPIES * 8.0 * n * n
    else:
        b = count("n_bore", n_bore, 1)
        dense = COMPLIANCE_FACTORED_COPIES * 8.0 * n * b + COMPLIANCE_DENSE_COPIES * 8.0 * b * b
    return MemoryEstimate(n_nodes=n, n_modes=m, film_mesh=0.0, film_fields=0.0, factorization=0.0,
                          amg=0.0, compliance=dense + 16.0 * n * m, shaft=0.0)


def housing_lu_nonzeros(n_free_dofs: int, n_trailing: int = 0) -> float:
    """The fill model of a housing: nonzeros of L + U of its stiffness on ``n_free_dofs``
    free dofs in the nested-dissection order, ``HOUSING_FILL_CONSTANT n^1.5``, and
    ``HOUSING_TRAILING_FILL b^2`` more with ``n_trailing`` = b loaded dofs ordered last."""
    n = count("n_free_dofs", n_free_dofs, 1)
    b = count("n_trailing", n_trailing, 0)
    if b > n:
        raise ValueError(f"n_trailing: {b} loaded dofs exceed the {n} free dofs")
    return HOUSING_FILL_CONSTANT * float(n) ** HOUSING_FILL_EXPONENT + HOUSING_TRAILING_FILL * float(b) ** 2


def housing_memory(n_free_dofs: int, n_trailing: int = 0, *, n_columns: int = 0) -> float:
    """The bytes a housing's factorisation holds at the peak of its compliance build:
    :func:`housing_lu_nonzeros` times :data:`HOUSING_LU_BYTES_PER_NONZERO`, and where the
    compliance is built by solves, their ``n_columns`` dense right-hand sides and solutions
    in flight (two n_free_dofs-long float columns each)."""
    cols = count("n_columns", n_columns, 0)
    return (HOUSING_LU_BYTES_PER_NONZERO * housing_lu_nonzeros(n_free_dofs, n_trailing)
            + 2 * 8.0 * float(n_free_dofs) * cols)


def _meminfo(path: str = "/proc/meminfo") -> int | None:
    """MemAvailable of ``path`` in bytes (None: no such file or line)."""
    try:
        with open(path, encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def available_memory() -> int | None:
    """The memory the system can give a process now, bytes: ``MemAvailable`` of
    /proc/meminfo (Linux), else the free physical pages of ``os.sysconf``; None when
    neither is known (then nothing is refused)."""
    b = _meminfo()
    if b is not None:
        return b
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


#: glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_M_ARENA_MAX = -8
#: the allocator settings of :func:`tune_allocator`: blocks up to 256 MiB come from the
#: heap (glibc's default is a threshold that grows from 128 KiB to at most 32 MiB) and the
#: heap's top is given back to the kernel once 1 GiB of it is free. A refined running-in
#: load cycle (256 x 96 film) allocates and frees 10 to 200 MB temporaries at every Newton
#: step; with glibc's defaults each is a fresh mapping whose pages the kernel zeroes and
#: faults in again, a seventh of the run's wall time as system time
ALLOCATOR_MMAP_THRESHOLD = 256 * 2**20
ALLOCATOR_TRIM_THRESHOLD = 2**30
#: and one arena for every thread: a thread's own arena grows in heaps of at most 64 MiB,
#: which a larger block cannot use, so the threads of the multi-column solves (``--threads``)
#: would map and unmap their blocks again (measured in a thread, twenty 61 MB temporaries:
#: 16 141 minor page faults with the two thresholds alone, 387 with one arena)
ALLOCATOR_ARENA_MAX = 1
#: the environment variables by which glibc reads the same settings; when any is set,
#: :func:`tune_allocator` leaves the allocator as the user set it
ALLOCATOR_ENVIRON = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_ARENA_MAX")


def _allocator_environ_held() -> list:
    """The variables of :data:`ALLOCATOR_ENVIRON` the environment sets (the user's choice)."""
    return [name for name in ALLOCATOR_ENVIRON if name in os.environ]


def tuned_allocator_environ() -> dict:
    """The environment that gives a new process the settings of :func:`tune_allocator`
    (glibc reads them at its start): {} where the present environment sets any of
    :data:`ALLOCATOR_ENVIRON`, which the new process then inherits."""
    if _allocator_environ_held():
        return {}
    return dict(zip(ALLOCATOR_ENVIRON, (str(ALLOCATOR_MMAP_THRESHOLD),
                                        str(ALLOCATOR_TRIM_THRESHOLD),
                                        str(ALLOCATOR_ARENA_MAX)), strict=True))


def tune_allocator(mmap_threshold: int = ALLOCATOR_MMAP_THRESHOLD,
                   trim_threshold: int = ALLOCATOR_TRIM_THRESHOLD) -> bool:
    """Keep the large temporaries of the load cycles in glibc's heap (``mallopt``): the
    thresholds below and one arena for all threads (:data:`ALLOCATOR_ARENA_MAX`).

    A process setting, not a library one: ``ehdfem run`` calls it for the process it
    owns (``--allocator system`` leaves glibc's defaults), and a script that runs long
    load cycles may call it once at its start. The peak resident memory can grow by
    up to the trim threshold (freed heap kept for reuse).

    Parameters
    ----------
    mmap_threshold, trim_threshold : int
        Bytes: blocks from ``mmap_threshold`` on get their own mapping; the heap's
        free top is returned to the kernel beyond ``trim_threshold``. Positive, and
        ``mmap_threshold`` at most 2**31 - 1 (glibc's limit on 64-bit).

    Returns
    -------
    bool
        True when the settings were applied; False where the C library is not glibc
        or where one of :data:`ALLOCATOR_ENVIRON` is set in the environment (the user's
        choice is kept).
    """
    for name, value in (("mmap_threshold", mmap_threshold), ("trim_threshold", trim_threshold)):
        if count(name, value) > 2**31 - 1:
            raise ValueError(f"{name} must be an integer <= 2**31 - 1 (bytes), got {value!r}")
    held = _allocator_environ_held()
    if held:
        logger.info("allocator left as the environment sets it (%s)", ", ".join(held))
        return False
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        logger.info("allocator not tuned: no mallopt in this process's C library")
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    ok = (mallopt(_M_MMAP_THRESHOLD, int(mmap_threshold)) == 1
          and mallopt(_M_TRIM_THRESHOLD, int(trim_threshold)) == 1
          and mallopt(_M_ARENA_MAX, ALLOCATOR_ARENA_MAX) == 1)
    if ok:
        logger.info("allocator: blocks below %d MiB from the heap, trimmed beyond %d MiB, "
                    "one arena", int(mmap_threshold) // 2**20, int(trim_threshold) // 2**20)
    else:
        logger.info("mallopt refused the allocator settings (mmap threshold %d, trim "
                    "threshold %d): the C library's defaults stay", mmap_threshold,
                    trim_threshold)
    return ok


class InsufficientMemoryError(MemoryError):
    """A solve that would need more memory than there is, refused before it starts.

    Attributes
    ----------
    estimate : MemoryEstimate
        The estimate (``estimate.total`` bytes; ``parts`` the parts).
    available : int
        The available memory, bytes.
    fraction : float
        The fraction of it a solve may take (``MemorySettings.fraction``).
    what : str
        What was refused (e.g. "film solve").
    """

    def __init__(self, estimate: MemoryEstimate, available: int, fraction: float, what: str):
        self.estimate = estimate
        self.available = int(available)
        self.fraction = float(fraction)
        self.what = what
        modes = f", {estimate.n_modes} housing modes" if estimate.n_modes else ""
        parts = estimate.parts
        if parts["housing_factorization"] > 0.0 and max(parts, key=parts.get) == "housing_factorization":
            advice = "use a coarser housing mesh (its factorisation is the largest part)"
        else:
            advice = "use a coarser mesh, fewer housing modes or the iterative solver (linear_solver='amg')"
        super().__init__(
            f"{what} on {estimate.n_nodes} film nodes{modes} needs about "
            f"{estimate.total / _GB:.3g} GB ({estimate.describe()}), more than "
            f"{fraction:.0%} of the {self.available / _GB:.3g} GB available: {advice}, or switch "
            "the check off (MemorySettings(check=False); a case file's [mesh] memory_check = false)")

    @property
    def parts(self) -> dict:
        """Part name -> bytes of the estimate."""
        return self.estimate.parts


def check_memory(estimate: MemoryEstimate, settings: MemorySettings | None = None, *,
                 what: str = "the solve") -> MemoryEstimate:
    """``estimate`` when it fits in ``settings.fraction`` of :func:`available_memory`
    (or the check is off, or the available memory is unknown); logs it at DEBUG.

    Raises
    ------
    InsufficientMemoryError
        When it does not fit.
    """
    s = MemorySettings() if settings is None else settings
    if not isinstance(s, MemorySettings):
        raise TypeError(f"settings must be a MemorySettings, got {type(s).__name__}")
    if not s.check:
        return estimate
    avail = available_memory()
    logger.debug("%s: %d film nodes, estimated %.3g GB (%s); available %s", what, estimate.n_nodes,
                estimate.total / _GB, estimate.describe(),
                "unknown" if avail is None else f"{avail / _GB:.3g} GB")
    if avail is not None and estimate.total > s.fraction * avail:
        raise InsufficientMemoryError(estimate, avail, s.fraction, what)
    return estimate
