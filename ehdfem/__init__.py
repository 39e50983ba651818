"""ehdfem: finite-element elasto-hydrodynamics of dynamically loaded journal bearings.

The modules, in the order the data flows through them:

====================  ==========================================================
module                responsibility
====================  ==========================================================
``geometry``          bearing dimensions, supply holes and grooves, shell profile
``lubricant``         viscosity and density laws (pure functions)
``mesh``              periodic unwrapped film mesh, plain rectangles, supply regions
``film``              the gap: clearance, profile, wear, journal position
``reynolds``          weak forms, assembly and the low-level ``solve_reynolds``
``cavitation``        JFO / Swift-Stieber complementarity by semismooth Newton
``results``           frozen result objects (``FilmSolution``)
``contact``           Greenwood-Tripp asperity contact (pure functions)
``ehd``               the bearing at one instant: ``solve_film``, ``static_equilibrium``
``nondim``            Sommerfeld number and the other dimensionless groups
``analytic``          closed-form reference solutions used for validation
``config``, ``cli``   TOML case files and the ``ehdfem`` command
``sweep``             parameter studies of a case file on dask.distributed
``plot``, ``io``      PNG maps (matplotlib) and VTU fields (meshio), imported lazily
====================  ==========================================================
"""

from . import nondim
from ._validation import ConvergenceError
from .ehd import Equilibrium, solve_film, static_equilibrium
from .film import JournalPosition
from .geometry import BearingGeometry, SupplyGroove, SupplyHole
from .lubricant import Lubricant
from .mesh import FilmMesh, film_mesh, rectangle_mesh
from .results import FilmSolution
from .reynolds import solve_reynolds

__version__ = "0.1.0"

__all__ = [
    "BearingGeometry",
    "ConvergenceError",
    "Equilibrium",
    "FilmMesh",
    "FilmSolution",
    "JournalPosition",
    "Lubricant",
    "SupplyGroove",
    "SupplyHole",
    "film_mesh",
    "nondim",
    "rectangle_mesh",
    "solve_film",
    "solve_reynolds",
    "static_equilibrium",
]


def __getattr__(name):
    # submodules with optional or heavier dependencies load on first use
    import importlib

    if name in ("contact", "analytic", "plot", "io", "config", "cli", "lubricant", "sweep"):
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
