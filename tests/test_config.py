"""Case files: validation names the dotted key and the value; good files resolve with defaults."""

import math
from pathlib import Path

import pytest

import ehdfem as ef
from ehdfem.cases import CASE_KINDS, CaseError, load_case, parse_case, schema_reference

ROOT = Path(__file__).resolve().parents[1]

GOOD = """
[case]
kind = "static"

[geometry]
diameter = 0.0478
width = 0.0172
radial_clearance = 24e-6

[[geometry.supply]]
type = "hole"
angle_deg = -90
diameter = 5e-3
pressure = 3e5

[[geometry.supply]]
type = "groove"
angle_deg = 180.0
arc_width_deg = 10.0

[lubricant]
viscosity = 8e-3

[operating]
speed_rpm = 3000
load_N = [0, 8000]

[assumptions]
clearance = "24 um, assumed"
"""


def _write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _edit(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


def test_good_file_resolves_with_defaults(tmp_path):
    case = load_case(_write(tmp_path, GOOD, "rig.toml"))
    assert case.kind == "static"
    assert case.name == "rig"  # the file stem when [case] name is absent
    hole, groove = case.geometry.supply
    assert hole.angle == pytest.approx(-math.pi / 2, rel=1e-15)
    assert (hole.z, groove.pressure, groove.axial_length) == (0.0, 0.0, None)
    assert case.lubricant.density == 850.0 and case.lubricant.pressure_law == "none"
    assert (case.mesh.n_circumferential, case.mesh.n_axial, case.mesh.axial_grading) == (
        120,
        30,
        0.0,
    )
    op = case.operating
    assert op.speed == pytest.approx(3000 * 2 * math.pi / 60, rel=1e-15)
    assert (op.cavitation, op.ambient_pressure, op.shell_speed_rpm, op.temperature_C) == (
        "jfo",
        0.0,
        0.0,
        None,
    )
    assert op.load == (0.0, 8000.0)
    assert dict(case.assumptions) == {"clearance": "24 um, assumed"}

    d = case.to_dict()
    assert d["mesh"] == {"n_circumferential": 120, "n_axial": 30, "axial_grading": 0.0,
                         "circumferential_zone_deg": None, "circumferential_refinement": 1.0,
                         "memory_check": True, "memory_fraction": 0.8}
    assert d["geometry"]["supply"][0] == {
        "type": "hole",
        "angle_deg": -90.0,
        "diameter": 5e-3,
        "pressure": 3e5,
        "z": 0.0,
        "rotates_with": "shell",
    }
    assert d["lubricant"]["model"] == "newtonian"
    assert d["assumptions"] == {"clearance": "24 um, assumed"}
    # the resolved dict is itself a valid case, equal to the original
    assert parse_case(d) == case

    geom = case.geometry.build()
    assert isinstance(geom, ef.BearingGeometry)
    assert isinstance(geom.supply[0], ef.SupplyHole) and isinstance(geom.supply[1], ef.SupplyGroove)
    assert geom.supply[1].arc_width == pytest.approx(math.radians(10.0), rel=1e-15)
    assert case.lubricant.build().eta0 == 8e-3


def test_load_by_magnitude_and_direction_resolves_to_a_vector(tmp_path):
    text = _edit(GOOD, "load_N = [0, 8000]", "load_magnitude_N = 8000\nload_direction_deg = 90")
    case = load_case(_write(tmp_path, text))
    assert case.operating.load_N == (0.0, 8000.0)  # exact at multiples of 90 deg
    assert case.to_dict()["operating"]["load_magnitude_N"] is None
    text = _edit(GOOD, "load_N = [0, 8000]", "load_magnitude_N = 1000\nload_direction_deg = 30")
    wx, wy = load_case(_write(tmp_path, text)).operating.load_N
    assert (wx, wy) == pytest.approx((1000 * math.cos(math.pi / 6), 500.0), rel=1e-14)


def test_reference_case_file_is_valid():
    case = load_case(ROOT / "studies" / "testrig" / "static.toml")
    assert case.geometry.diameter == 47.8e-3 and case.geometry.width == 17.2e-3
    assert case.geometry.supply[0].angle_deg == -90.0
    assert case.operating.load_N == (0.0, 8000.0)
    # every assumed value is named in [assumptions]
    assert {"radial_clearance", "supply_hole", "supply_pressure", "viscosity"} <= set(
        case.assumptions
    )


@pytest.mark.parametrize(
    ("old", "new", "key", "shown"),
    [
        # unknown keys, with a suggestion
        (
            "radial_clearance = 24e-6",
            "radial_clearence = 24e-6",
            "geometry.radial_clearence",
            "radial_clearance",
        ),
        (
            "viscosity = 8e-3",
            "viscosity = 8e-3\ncolour = 'amber'",
            "lubricant.colour",
            "unknown key",
        ),
        ("[assumptions]", "[solver]\ntol = 1e-9\n[assumptions]", "solver", "unknown section"),
        ("pressure = 3e5", "pressure = 3e5\nangle = 1.0", "geometry.supply[0].angle", "angle_deg"),
        # wrong types
        ("width = 0.0172", 'width = "17.2 mm"', "geometry.width", "'17.2 mm'"),
        ("speed_rpm = 3000", "speed_rpm = true", "operating.speed_rpm", "True"),
        ("load_N = [0, 8000]", "load_N = [0, 8000, 1]", "operating.load_N", "[0, 8000, 1]"),
        ("load_N = [0, 8000]", 'load_N = [0, "8 kN"]', "operating.load_N[1]", "'8 kN'"),
        ("[operating]", "[mesh]\nn_axial = 12.0\n[operating]", "mesh.n_axial", "12.0"),
        ('clearance = "24 um, assumed"', "clearance = 24e-6", "assumptions.clearance", "2.4e-05"),
        # out of range
        (
            "radial_clearance = 24e-6",
            "radial_clearance = -24e-6",
            "geometry.radial_clearance",
            "-2.4e-05",
        ),
        (
            "radial_clearance = 24e-6",
            "radial_clearance = 3e-3",
            "geometry.radial_clearance",
            "0.003",
        ),
        (
            "arc_width_deg = 10.0",
            "arc_width_deg = 360.5",
            "geometry.supply[1].arc_width_deg",
            "360.5",
        ),
        (  # 360 deg is a full circumferential groove: it needs its axial width
            "arc_width_deg = 10.0",
            "arc_width_deg = 360.0",
            "geometry.supply[1].axial_length",
            "is required",
        ),
        ("pressure = 3e5", "pressure = -1.0", "geometry.supply[0].pressure", "-1.0"),
        ("diameter = 5e-3", "diameter = 20e-3", "geometry.supply[0].diameter", "0.02"),
        (
            "[operating]",
            "[mesh]\nn_circumferential = 2\n[operating]",
            "mesh.n_circumferential",
            "2",
        ),
        ("[operating]", "[mesh]\naxial_grading = 1.0\n[operating]", "mesh.axial_grading", "1.0"),
        ("speed_rpm = 3000", "speed_rpm = 0", "operating.speed_rpm", "0"),
        ("load_N = [0, 8000]", "load_N = [0, 0]", "operating.load_N", "[0, 0]"),
        (
            "speed_rpm = 3000",
            "speed_rpm = 3000\ntemperature_C = -300",
            "operating.temperature_C",
            "-300",
        ),
        (
            "speed_rpm = 3000",
            "speed_rpm = 3000\nambient_pressure = inf",
            "operating.ambient_pressure",
            "inf",
        ),
        (
            "speed_rpm = 3000",
            'speed_rpm = 3000\ncavitation = "half-sommerfeld"',
            "operating.cavitation",
            "'half-sommerfeld'",
        ),
        # bad variants and missing or conflicting keys
        ('type = "hole"', 'type = "slot"', "geometry.supply[0].type", "'slot'"),
        ('type = "hole"\n', "", "geometry.supply[0].type", "is required"),
        ("viscosity = 8e-3", 'model = "walther"\nviscosity = 8e-3', "lubricant.model", "'walther'"),
        ("viscosity = 8e-3", "density = 850.0", "lubricant.viscosity", "is required"),
        ("load_N = [0, 8000]", "", "operating.load_N", "is required"),
        (
            "load_N = [0, 8000]",
            "load_N = [0, 8000]\nload_magnitude_N = 8000",
            "operating.load_N",
            "not both",
        ),
        (
            "load_N = [0, 8000]",
            "load_magnitude_N = 8000",
            "operating.load_direction_deg",
            "is required",
        ),
        ('kind = "static"', 'kind = "dynamic"', "case.kind", "'dynamic'"),
    ],
)
def test_invalid_entries_name_the_dotted_key_and_value(tmp_path, old, new, key, shown):
    with pytest.raises(CaseError) as info:
        load_case(_write(tmp_path, _edit(GOOD, old, new)))
    msg = str(info.value)
    assert info.value.key == key
    assert msg.startswith(f"{key}: ")
    assert shown in msg
    assert isinstance(info.value, ValueError)


def test_temperature_dependent_oils_need_the_temperature(tmp_path):
    oil = 'model = "vogel"\na = 6e-5\nb = 1000.0\nc = 100.0'
    with pytest.raises(CaseError, match=r"^operating\.temperature_C: is required"):
        load_case(_write(tmp_path, _edit(GOOD, "viscosity = 8e-3", oil)))
    text = _edit(
        _edit(GOOD, "viscosity = 8e-3", oil),
        "speed_rpm = 3000",
        "speed_rpm = 3000\ntemperature_C = 100.0",
    )
    case = load_case(_write(tmp_path, text))
    eta = case.lubricant.build(case.operating.temperature_C).viscosity(temperature=100.0)
    assert float(eta) == pytest.approx(6e-5 * math.exp(1000.0 / 200.0), rel=1e-12)
    with pytest.raises(CaseError, match=r"^lubricant\.cross_m: is required"):
        load_case(
            _write(
                tmp_path,
                _edit(text, "c = 100.0", "c = 100.0\ncross_K = 1e-6\ncross_eta_inf_ratio = 0.8"),
            )
        )


def test_pressure_law_keys_are_checked_together(tmp_path):
    with pytest.raises(
        CaseError, match=r"^lubricant\.alpha: is required with pressure_law = 'barus'"
    ):
        load_case(
            _write(
                tmp_path,
                _edit(GOOD, "viscosity = 8e-3", 'viscosity = 8e-3\npressure_law = "barus"'),
            )
        )
    with pytest.raises(CaseError, match=r"^lubricant\.alpha: is only used"):
        load_case(
            _write(tmp_path, _edit(GOOD, "viscosity = 8e-3", "viscosity = 8e-3\nalpha = 1.5e-8"))
        )


def test_file_level_problems(tmp_path):
    with pytest.raises(CaseError, match="cannot read case file"):
        load_case(tmp_path / "missing.toml")
    with pytest.raises(CaseError, match=r"invalid TOML .*line"):
        load_case(_write(tmp_path, "[case]\nkind = \n"))
    with pytest.raises(CaseError, match=r"^case: section \[case\] is required"):
        load_case(_write(tmp_path, GOOD.replace('[case]\nkind = "static"\n', "")))
    with pytest.raises(CaseError, match=r"^geometry: section \[geometry\] is required"):
        parse_case({"case": {"kind": "static"}})


def test_sections_are_frozen(tmp_path):
    case = load_case(_write(tmp_path, GOOD))
    with pytest.raises(AttributeError):
        case.geometry.diameter = 1.0
    with pytest.raises(TypeError):
        case.sections["mesh"] = None


def test_every_key_is_documented():
    """docs/cli.md lists every key of every kind (it embeds schema_reference())."""
    text = (ROOT / "docs" / "cli.md").read_text()
    for kind in CASE_KINDS:
        for line in schema_reference(kind).splitlines():
            if line.startswith("| `"):
                assert line.split("|")[1].strip() in text, line


def test_subnormal_speed_is_zero():
    """speed_rpm = 5e-324 is not zero as a float but becomes 0 rad/s: refused like 0."""
    import tomllib

    data = tomllib.loads((ROOT / "studies" / "testrig" / "static.toml").read_text())
    data["operating"]["speed_rpm"] = 5e-324
    with pytest.raises(CaseError, match="non-zero") as err:
        parse_case(data)
    assert err.value.key == "operating.speed_rpm"
