"""ehdfem: finite-element elasto-hydrodynamics of dynamically loaded journal bearings.

The package in the order the data flows through it (read
``docs/architecture.md`` first):

======================  ========================================================
module or subpackage    responsibility
======================  ========================================================
``geometry``            bearing dimensions, supply holes and grooves
``lubricant``           viscosity and density laws (pure functions)
``contact``             Greenwood-Tripp asperity contact (pure functions)
``friction``            shear stress laws of the film and the asperities
``wear``                Archard wear at quadrature points, nodal projection
``nondim``              Sommerfeld number and the other dimensionless groups
``thermal``             the global heat balance: an effective film temperature
``crank``               slider-crank kinematics, big-end and main-bearing loads
``film``                film mesh, gap, Reynolds forms, flow factors, the JFO
                        complementarity and its Newton driver, results
``linalg``              the solvers' settings, sparse LU and AMG solves,
                        elimination orders
``structure``           housing (3-D elasticity), compliance, Timoshenko shaft,
                        the film-structure coupling
``ehd``                 the bearing at one instant, equilibrium, load cycles
``running_in``          the operating programme and the running-in loop
``cases``               TOML case files: schema, sections, kinds, runners,
                        summary.json, parameter sweeps (dask)
``validation``          closed-form reference solutions
``io``, ``plot``        fields (meshio, VTU/XDMF) and PNG pictures (matplotlib)
``cli``                 the ``ehdfem`` command (argument parsing)
======================  ========================================================

The names below are the public API; the subpackages and modules above are
reachable as ``ehdfem.<name>`` and load on first use.
"""

from . import nondim
from ._validation import ConvergenceError
from .ehd.instant import Equilibrium, solve_film, static_equilibrium
from .ehd.options import FilmOptions
from .film.gap import JournalPosition
from .film.mesh import FilmMesh, film_mesh, rectangle_mesh
from .film.results import FilmSolution
from .film.reynolds import solve_reynolds
from .geometry import BearingGeometry, SupplyGroove, SupplyHole
from .linalg.memory import InsufficientMemoryError, estimate_memory
from .linalg.settings import MemorySettings, SolverSettings
from .lubricant import Lubricant

__version__ = "0.1.0"

__all__ = [
    "BearingGeometry",
    "ConvergenceError",
    "Equilibrium",
    "FilmMesh",
    "FilmOptions",
    "FilmSolution",
    "InsufficientMemoryError",
    "JournalPosition",
    "Lubricant",
    "MemorySettings",
    "SolverSettings",
    "SupplyGroove",
    "SupplyHole",
    "film_mesh",
    "estimate_memory",
    "nondim",
    "rectangle_mesh",
    "solve_film",
    "solve_reynolds",
    "static_equilibrium",
]

#: Modules and subpackages that load on first attribute access (``ehdfem.cases``).
SUBMODULES = (
    "geometry", "lubricant", "contact", "friction", "wear", "nondim", "thermal", "crank", "film", "linalg",
    "structure", "ehd", "running_in", "cases", "validation", "io", "plot", "cli",
)


def __getattr__(name):
    import importlib

    if name in SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
