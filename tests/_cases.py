"""TOML fragments shared by the case-file tests: the test-rig bearing on small films.

The tests edit these texts with ``str.replace`` on whole lines
(``"speed_rpm = 3000.0"``, ``"viscosity = 8e-3"``, ``"radial_clearance = 24e-6"``),
so keep those lines as they are.
"""

#: the test-rig bearing (docs/theory.md, the test-rig reference data) with its supply hole and a Newtonian oil
RIG_BEARING = """
[geometry]
diameter = 47.8e-3
width = 17.2e-3
radial_clearance = 24e-6

[[geometry.supply]]
type = "hole"
angle_deg = -90.0
diameter = 5e-3
pressure = 3e5

[lubricant]
viscosity = 8e-3
"""


def mesh_table(n_circumferential: int = 24, n_axial: int = 6, axial_grading: float | None = None) -> str:
    """The ``[mesh]`` table (24 x 6: about a second per static run)."""
    text = f"\n[mesh]\nn_circumferential = {n_circumferential}\nn_axial = {n_axial}\n"
    if axial_grading is not None:
        text += f"axial_grading = {axial_grading}\n"
    return text


#: 8 kN towards the upper shell at 3000 rpm
STATIC_OPERATING = """
[operating]
speed_rpm = 3000.0
load_N = [0.0, 8000.0]
"""


#: the test rig's steel shaft: the 47.8 mm test journal between two 54 mm support journals on
#: rigid supports at their centres
SHAFT = """
[shaft]
supports = [-23.1e-3, 23.1e-3]

[[shaft.sections]]
z_start = -35.6e-3
z_end = -10.6e-3
diameter = 54e-3
E = 210e9
nu = 0.3

[[shaft.sections]]
z_start = -10.6e-3
z_end = 10.6e-3
diameter = 47.8e-3
E = 210e9
nu = 0.3

[[shaft.sections]]
z_start = 10.6e-3
z_end = 35.6e-3
diameter = 54e-3
E = 210e9
nu = 0.3
"""
