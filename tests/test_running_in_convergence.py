"""Mesh convergence of a running-in outcome, and the convergence study's machinery.

The fast test refines the film of a small misaligned bearing (the journal tilted towards
one edge: edge contact and edge wear only) twice and checks the observed orders of the
integral outcomes; the slow one runs the convergence study's circumferential family on the
quick case of the README's main job (docs/running_in_convergence.md).
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import ehdfem as ef
from ehdfem.contact import ContactModel
from ehdfem.ehd.load_cycle import LoadCycle
from ehdfem.running_in.loop import Criteria, OperatingPoint, run_running_in
from ehdfem.running_in.summary import worn_zone
from ehdfem.validation.convergence import richardson
from ehdfem.wear import WearModel

ROOT = Path(__file__).resolve().parents[1]
NO_CRITERIA = Criteria(peak_asperity_pressure=0.0, asperity_load_share=0.0, min_increment=0.0)


def _misaligned_run(n_c: int, n_a: int):
    """300 s at 1000 rpm of a 40 x 16 mm bearing tilted towards +z, 1-6 kN at 80 Hz: one
    wear step (the increment cap far above the wear), so the outcome is the cycle's wear
    rate x 300 s on the new shell."""
    geom = ef.BearingGeometry(diameter=0.04, width=0.016, radial_clearance=20e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=4e-3, pressure=2e5)])
    oil = ef.Lubricant.newtonian(viscosity=0.01)
    contact = ContactModel.from_surfaces(0.13e-6, 0.28e-6, 0.05, 1e-3, 210e9, 0.3, 210e9, 0.3)
    cyc = LoadCycle.pulsating(peak=6e3, minimum=1e3, frequency=80, speed=1000 * np.pi / 30)
    mesh = ef.film_mesh(geom, n_c, n_a, axial_grading=0.5)
    res = run_running_in(mesh, geom, oil, OperatingPoint(cycle=cyc, duration=300.0),
                         WearModel(1e-16, max_depth_increment=10e-6), contact=contact, n_steps=8,
                         options=ef.FilmOptions(tilt=(0.0, 3e-4)), max_steps=2,
                         criteria=NO_CRITERIA)
    return mesh, res


@pytest.mark.filterwarnings("ignore:load cycle. Greenwood-Tripp contact outside its range")
def test_running_in_outcome_converges_at_second_order_under_mesh_refinement():
    levels = [_misaligned_run(n_c, n_a) for n_c, n_a in ((32, 8), (64, 16), (128, 32))]
    volume = richardson([res.records[-1].worn_volume for _, res in levels])
    power = richardson([res.records[0].friction_power for _, res in levels])
    # P1 film: formal order 2 in both directions; measured 2.23 (worn volume) and 2.08
    # (friction power). The band allows the pre-asymptotic drift of a contact zone only a few
    # cells wide on the coarsest film
    assert volume.status == "asymptotic" and 1.5 < volume.observed_order < 3.0
    assert power.status == "asymptotic" and 1.5 < power.observed_order < 3.0
    # the finest film's estimated error: 10 % of the worn volume, 1.6 % of the friction power
    assert volume.relative_error(2) < 0.15 and power.relative_error(2) < 0.03
    for mesh, res in levels:  # wear at the +z edge (the tilt's side) only, at every level
        zone = worn_zone(mesh, res.profile)
        assert zone["worn_zone_axial_extent_per_edge"][0] == 0.0
        assert 0.0 < zone["worn_zone_axial_extent_per_edge"][1] < 0.2 * 0.016
        assert res.profile[mesh.z < 0.0].max() < 0.05 * res.profile.max()
    # the worn zone's extent from the edge (its interpolated 5 % contour) converges as well
    # (2.88, 1.94, 1.60 mm): each refinement moves it by less than the previous one
    ext = [worn_zone(m, r.profile)["worn_zone_axial_extent_per_edge"][1] for m, r in levels]
    assert abs(ext[2] - ext[1]) < abs(ext[1] - ext[0])


@pytest.mark.slow
def test_main_job_circumferential_refinement(tmp_path):
    """The convergence study's circumferential family on the quick case of the README's main job, two levels:
    the base's friction power within 5 % of the extrapolated value, wear at both edges and
    none on the mid-plane at both levels."""
    sys.path.insert(0, str(ROOT / "studies" / "running_in_convergence"))
    import convergence_study as cs

    doc = cs.run(("circumferential",), 2, tmp_path / "res", tmp_path / "work", scheduler="serial",
                 progress=False)
    power = doc["headlines"]["friction_power"]
    assert power["relative_error"] < 0.05
    for fam in doc["headlines"]["worn_zone_z0"]["families"].values():
        assert all(v > 0.0 for v in fam["values"])
    for fam in doc["headlines"]["worn_zone_z1"]["families"].values():
        assert all(v > 0.0 for v in fam["values"])
    h = doc["headlines"]
    for mid, deepest in zip(h["max_wear_depth_mid_plane"]["families"]["circumferential"]["values"],
                            h["max_wear_depth"]["families"]["circumferential"]["values"],
                            strict=True):
        assert mid < 0.05 * deepest
    assert (tmp_path / "res" / "report.md").is_file() and (tmp_path / "res" / "convergence.png").is_file()


def _study():
    sys.path.insert(0, str(ROOT / "studies" / "running_in_convergence"))
    import convergence_study

    return convergence_study


def _summary(wear, power, z0=1e-3):
    return {"max_wear_depth": wear, "max_wear_depth_mid_plane": 0.0,
            "worn_zone_axial_extent_per_edge": [z0, z0], "worn_zone_circumferential_extent": 1.0,
            "peak_asperity_pressure_first": 2e6, "asperity_load_share_cycle_mean_final": 1e-4,
            "friction_power": power, "operating_time": 3600.0,
            "gap_min_edge_z0_cycle_min_first": 3e-7, "gap_min_edge_z1_cycle_min_first": 3e-7}


def test_study_analysis_sums_the_families_errors():
    # synthetic runs: deepest wear = 1 um + 0.1 um (h_c / h0)^2 + 0.05 um (dw / dw0), friction
    # power 400 W + 20 W (h_c / h0)^2; the analysis must give back both limits and orders
    cs = _study()
    rs = cs.runs(("circumferential", "wear"), 3)
    assert [r["family"] for r in rs] == ["base", "circumferential", "circumferential", "wear",
                                         "wear"]
    assert rs[2]["mesh.n_circumferential"] == 4 * rs[0]["mesh.n_circumferential"]
    assert rs[4]["wear.max_depth_increment"] == pytest.approx(rs[0]["wear.max_depth_increment"] / 4)

    def h(r):  # relative circumferential cell and wear increment
        return (rs[0]["mesh.n_circumferential"] / r["mesh.n_circumferential"],
                r["wear.max_depth_increment"] / rs[0]["wear.max_depth_increment"])

    summaries = [_summary(1e-6 + 0.1e-6 * h(r)[0] ** 2 + 0.05e-6 * h(r)[1],
                          400.0 + 20.0 * h(r)[0] ** 2) for r in rs]
    table = cs.analyse(rs, summaries, ("circumferential", "wear"))
    wear = table["max_wear_depth"]
    assert wear["families"]["circumferential"]["observed_order"] == pytest.approx(2.0, rel=1e-9)
    assert wear["families"]["wear"]["observed_order"] == pytest.approx(1.0, rel=1e-9)
    assert wear["extrapolated"] == pytest.approx(1e-6, rel=1e-9)
    assert wear["relative_error"] == pytest.approx(0.15, rel=1e-9)  # 0.15 um of 1 um
    power = table["friction_power"]
    assert power["extrapolated"] == pytest.approx(400.0, rel=1e-12)
    assert power["families"]["wear"]["status"] == "converged"
    v = cs.verdict(table, edge=0.5e-3)
    assert not v["max_wear_depth"]["ok"] and v["friction_power"]["ok"]  # 15 % and 5 %
    assert v["worn_zone_z0"]["ok"] and v["worn_zone_z0"]["tolerance"] == 0.5e-3
    text = cs.report(rs, table, v, 0.5e-3, [1.0] * len(rs), ("circumferential", "wear"))
    assert "| circumferential | 1.15, 1.075, 1.056 | 2.00 | 0.1 |" in text
    assert "| wear | 1.15, 1.125, 1.113 | 1.00 | 0.05 |" in text  # the base holds both errors
    assert "Base 1.15, extrapolated 1 +- " in text and "| max_wear_depth | 15.0 % | 5 % | no |" in text


def test_study_family_ratio_other_than_two():
    # intervals x1, x1.5, x2.25 and wear increments /1.5, /2.25: the levels and Richardson's
    # ratio follow; a synthetic second-order error is extrapolated exactly
    cs = _study()
    ratios = {"circumferential": 1.5, "wear": 1.5}
    rs = cs.runs(("circumferential", "wear"), 3, ratios=ratios)
    n0 = rs[0]["mesh.n_circumferential"]
    assert [r["mesh.n_circumferential"] for r in rs[:3]] == [n0, round(1.5 * n0), round(2.25 * n0)]
    dw0 = rs[0]["wear.max_depth_increment"]
    assert rs[4]["wear.max_depth_increment"] == pytest.approx(dw0 / 2.25, rel=1e-12)
    # the running-in's step limit grows with the wear refinement, the others keep the base's
    m0 = rs[0]["running_in.max_steps"]
    assert [r["running_in.max_steps"] for r in rs] == [m0] * 3 + [math.ceil(1.5 * m0),
                                                                   math.ceil(2.25 * m0)]
    summaries = [_summary(1e-6 + 0.1e-6 * (n0 / r["mesh.n_circumferential"]) ** 2, 400.0)
                 for r in rs]
    table = cs.analyse(rs, summaries, ("circumferential", "wear"), ratios)
    fam = table["max_wear_depth"]["families"]["circumferential"]
    assert fam["ratio"] == 1.5 and fam["observed_order"] == pytest.approx(2.0, rel=1e-9)
    assert table["max_wear_depth"]["extrapolated"] == pytest.approx(1e-6, rel=1e-9)
    with pytest.raises(ValueError, match=r"ratios\['wear'\] must be a finite number > 1"):
        cs.family("wear", {"wear": 0.5})
    with pytest.raises(ValueError, match=r"ratios\['housing'\]: the family has fixed levels"):
        cs.family("housing", {"housing": 2.0})


def test_study_variant_adds_its_difference_to_the_base_error():
    # the study of test_study_analysis_sums_the_families_errors (deepest wear: base 1.15 um,
    # extrapolated 1 um); a variant 0.01 um shallower has an estimated error of 0.14 um, 14 %
    cs = _study()
    rs = cs.runs(("circumferential", "wear"), 3)

    def h(r):
        return (rs[0]["mesh.n_circumferential"] / r["mesh.n_circumferential"],
                r["wear.max_depth_increment"] / rs[0]["wear.max_depth_increment"])

    summaries = [_summary(1e-6 + 0.1e-6 * h(r)[0] ** 2 + 0.05e-6 * h(r)[1],
                          400.0 + 20.0 * h(r)[0] ** 2) for r in rs]
    table = cs.analyse(rs, summaries, ("circumferential", "wear"))
    doc = {"headlines": table, "edge_cell": 0.5e-3}
    var = cs.variant_estimate(doc, _summary(1.14e-6, 421.0))
    wear = var["headlines"]["max_wear_depth"]
    assert wear["difference"] == pytest.approx(-0.01e-6, rel=1e-9)
    assert wear["base_error"] == pytest.approx(0.14e-6, rel=1e-9)
    assert wear["relative_error"] == pytest.approx(0.14, rel=1e-9)
    assert wear["extrapolated"] == table["max_wear_depth"]["extrapolated"]
    power = var["headlines"]["friction_power"]  # 421 W against 400 W: 5.25 %
    assert power["relative_error"] == pytest.approx(21.0 / 400.0, rel=1e-9)
    assert not var["verdict"]["friction_power"]["ok"]
    lines = cs._variant_report({"housing.n_modes = 600": {"wall_time": 12.0, **var}})
    assert "### `housing.n_modes = 600`" in lines
    assert "| deepest wear depth (um) | 1.14 | -0.01 | 0.14 (14.0 %) |" in lines


def test_study_refuses_a_run_stopped_before_running_in():
    cs = _study()
    rows = [{"folder": "a"}, {"folder": "b"}]
    cs.check_run_in(rows, [{"stopped_by": "criteria", "steps": 8}, {"stopped_by": "criteria"}])
    with pytest.raises(RuntimeError, match=r"1 run\(s\) .*max_steps before running in: b \(20 steps\)"):
        cs.check_run_in(rows, [{"stopped_by": "criteria"}, {"stopped_by": "max_steps", "steps": 20}])


def test_filtered_max_removes_the_two_node_mode_and_converges_at_second_order():
    """A smooth edge-wear peak w = exp(-(phi - phi0)^2 / s^2) exp(-(B/2 + z) / l) plus a
    two-node oscillation around of 3 % of it (what the alternating triangulation leaves on
    the lumped projection at an edge): the nodal maximum keeps an error of about the
    oscillation's amplitude at every resolution, the filtered one (the (1, 2, 1) / 4 average
    around) converges to the peak at second order (its error h^2 / (4 s^2) at the crest)."""
    from ehdfem.running_in import filtered_max

    geom = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6)
    phi0, s = 1.66, 0.35
    raw, filt = [], []
    for n in (96, 192, 384):
        mesh = ef.film_mesh(geom, n, 8)
        phi = np.mod(mesh.phi, 2 * np.pi)
        smooth = np.exp(-((phi - phi0) / s) ** 2) * np.exp(-(mesh.z - mesh.z_min) / 2e-3)
        k = np.rint(phi / (2 * np.pi / n)).astype(int)  # the node's index around
        w = smooth * (1.0 + 0.03 * (-1.0) ** k)
        raw.append(abs(w.max() - 1.0))
        filt.append(abs(filtered_max(mesh, w) - 1.0))
    # the crests: towards the oscillation's 3 % (measured 1.5, 2.5, 2.9 %), not towards 0
    assert min(raw) > 0.015 and raw[-1] > raw[0]
    # measured 2.2, 0.51, 0.16 %: orders 2.1 and 1.7 (the peak lies between nodes, and the
    # sampled crest adds an O(h^2) error of its own that is not monotone)
    orders = np.log2(np.array(filt[:-1]) / np.array(filt[1:]))
    assert np.all(orders > 1.5) and filt[-1] < 2e-3
