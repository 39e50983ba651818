"""The global heat balance (ehdfem.thermal) and the [thermal] section of the case files.

The pure iteration is checked against scalar roots found by brentq; the wired runners
on the test-rig bearing on small films (24 x 6, about a second per film solve).
"""

import json
import math

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

import numpy as np
import pytest
from _cases import RIG_BEARING, SHAFT, mesh_table
from scipy.optimize import brentq

from ehdfem import ConvergenceError
from ehdfem.cases import CaseError, parse_case
from ehdfem.cases.build import SolveError
from ehdfem.cases.runners import run_case
from ehdfem.lubricant import Lubricant
from ehdfem.thermal import HeatBalance, ThermalIterate, solve_heat_balance

RHO, CP = 850.0, 2100.0

# ---------------------------------------------------------------------------------------------
# the pure balance


def _exponential(a, b, Q, t_ref=80.0):
    """P(T) = a exp(-b (T - t_ref)) W at a constant outflow Q m^3/s (viscous friction falling
    with temperature as the viscosity of a Vogel oil does, locally)."""
    return lambda T: (a * math.exp(-b * (T - t_ref)), Q, Q)


@pytest.mark.parametrize("a, b", [(200.0, 0.03), (2000.0, 0.03), (5000.0, 0.05)])
def test_exponential_friction_matches_the_scalar_root(a, b):
    Q, t_in, k = 2.6e-6, 80.0, 0.5
    hb = HeatBalance(supply_temperature=t_in, density=RHO, specific_heat=CP, mixing=k,
                     tolerance=1e-8)
    res = solve_heat_balance(hb, _exponential(a, b, Q), initial_temperature=t_in)

    def balance(T):  # T_eff - T_in - k P(T) / (rho c_p Q) = 0, monotone in T: one root
        return T - t_in - k * a * math.exp(-b * (T - 80.0)) / (RHO * CP * Q)

    root = brentq(balance, t_in, t_in + 1000.0, xtol=1e-12)
    # |g(T) - T| <= 1e-8 K and 1 - g'(T) >= 1 (g falls with T): the root to 1e-8 K
    assert res.effective_temperature == pytest.approx(root, abs=1e-7)
    assert res.outlet_temperature == pytest.approx(t_in + (root - t_in) / k, abs=1e-6)
    # the secant converges superlinearly: a handful of film solves, even where the plain
    # fixed point T <- g(T) oscillates (|g'| = k b dT up to 0.05 * 0.5 * 200 K here)
    assert res.iterations <= 8
    assert abs(res.energy_balance_residual) < 1e-8


def test_the_plain_fixed_point_would_diverge_where_the_secant_converges():
    a, b, Q, t_in = 5000.0, 0.05, 2.6e-6, 80.0
    hb = HeatBalance(supply_temperature=t_in, tolerance=1e-6)
    ev = _exponential(a, b, Q)
    root = solve_heat_balance(hb, ev, initial_temperature=t_in).effective_temperature
    # g'(root) = -b (root - T_in) < -1: the undamped iteration moves away from the root
    assert b * (root - t_in) > 1.0
    T = root + 0.1
    for _ in range(5):
        T = hb.effective_temperature(*ev(T)[:2])
    assert abs(T - root) > 1.0


def test_convective_variant_matches_the_scalar_root():
    a, b, Q, t_in, t_amb, hA, k = 1500.0, 0.03, 2e-6, 80.0, 25.0, 4.0, 0.6
    hb = HeatBalance(supply_temperature=t_in, heat_transfer_coefficient=20.0,
                     heat_transfer_area=0.2, ambient_temperature=t_amb, mixing=k,
                     tolerance=1e-9)
    res = solve_heat_balance(hb, _exponential(a, b, Q))

    def balance(T):  # P(T) = rho c_p Q (T_out - T_in) + k_A A (T - T_amb)
        P = a * math.exp(-b * (T - 80.0))
        return P - RHO * CP * Q * (T - t_in) / k - hA * (T - t_amb)

    root = brentq(balance, 0.0, 500.0, xtol=1e-12)
    assert res.effective_temperature == pytest.approx(root, abs=1e-7)
    P = a * math.exp(-b * (root - 80.0))
    # the conducted heat is k_A A (T_eff - T_amb); both parts add up to P_f
    assert res.heat_conducted == pytest.approx(hA * (root - t_amb), rel=1e-8)
    assert res.heat_to_oil + res.heat_conducted == pytest.approx(P, rel=1e-8)


def test_conduction_share_takes_its_part():
    P, Q, s = 300.0, 3e-6, 0.25
    hb = HeatBalance(supply_temperature=70.0, conduction_share=s, tolerance=1e-10)
    res = solve_heat_balance(hb, lambda T: (P, Q, Q))
    # constant P and Q: T_out - T_in = (1 - s) P / (rho c_p Q) in closed form
    assert res.outlet_temperature - 70.0 == pytest.approx((1 - s) * P / (RHO * CP * Q), rel=1e-12)
    assert res.heat_conducted == pytest.approx(s * P, rel=1e-12)
    assert res.heat_to_oil == pytest.approx((1 - s) * P, rel=1e-9)


def test_non_convergence_raises_with_the_history():
    # g jumps across its diagonal at 100 degC: no fixed point; the iteration must not return
    hb = HeatBalance(supply_temperature=60.0, max_iterations=12)

    def ev(T):
        P = 2 * RHO * CP * 1e-6 * (50.0 if T < 100.0 else 30.0)  # g = 110 or 90 degC
        return P, 1e-6, 1e-6

    with pytest.raises(ConvergenceError, match="did not converge in 12 film solves") as info:
        solve_heat_balance(hb, ev)
    hist = info.value.history
    assert len(hist) == 12 and all(isinstance(h, ThermalIterate) for h in hist)
    assert all(abs(h.residual) > hb.tolerance for h in hist)
    # the bracket closes on the jump at 100 degC
    assert hist[-1].temperature == pytest.approx(100.0, abs=1.0)


def test_too_few_iterations_raise_with_the_history():
    hb = HeatBalance(supply_temperature=80.0, max_iterations=2, tolerance=1e-12)
    with pytest.raises(ConvergenceError) as info:
        solve_heat_balance(hb, _exponential(2000.0, 0.03, 2.6e-6))
    assert len(info.value.history) == 2
    assert "degC" in str(info.value)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"supply_temperature": float("nan")}, "supply_temperature"),
        ({"supply_temperature": -300.0}, "supply_temperature"),
        ({"density": 0.0}, "density"),
        ({"specific_heat": -1.0}, "specific_heat"),
        ({"conduction_share": 1.0}, "conduction_share"),
        ({"conduction_share": -0.1}, "conduction_share"),
        ({"mixing": 0.0}, "mixing"),
        ({"mixing": 1.5}, "mixing"),
        ({"tolerance": 0.0}, "tolerance"),
        ({"max_iterations": 1}, "max_iterations"),
        ({"relaxation": 2.0}, "relaxation"),
        ({"heat_transfer_coefficient": 10.0}, "heat_transfer_area"),
        ({"heat_transfer_coefficient": 10.0, "heat_transfer_area": 0.1,
          "ambient_temperature": 20.0, "conduction_share": 0.1}, "conduction_share"),
    ],
)
def test_bad_coefficients_name_the_parameter(kw, match):
    args = {"supply_temperature": 80.0, **kw}
    with pytest.raises(ValueError, match=match):
        HeatBalance(**args)


def test_bad_types_and_flows():
    with pytest.raises(TypeError, match="max_iterations"):
        HeatBalance(supply_temperature=80.0, max_iterations=3.0)
    with pytest.raises(TypeError, match="supply_temperature"):
        HeatBalance(supply_temperature="hot")
    with pytest.raises(TypeError, match="balance"):
        solve_heat_balance({"supply_temperature": 80.0}, lambda T: (1.0, 1.0, 1.0))
    hb = HeatBalance(supply_temperature=80.0)
    with pytest.raises(ValueError, match="side_flow"):
        solve_heat_balance(hb, lambda T: (100.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="friction_power"):
        solve_heat_balance(hb, lambda T: (float("inf"), 1e-6, 1e-6))


# ---------------------------------------------------------------------------------------------
# the [thermal] section and the runners

OIL = RIG_BEARING.replace("viscosity = 8e-3", 'model = "sae_0w20"')

THERMAL = """
[thermal]
enabled = true
supply_temperature_C = 90.0
"""


def _static(speed_rpm=3000.0, thermal=THERMAL, temperature=100.0, mesh=(24, 6)):
    text = f"""
[case]
kind = "static"
name = "thermal_rig"
{OIL}
{mesh_table(*mesh)}
[operating]
speed_rpm = {speed_rpm}
load_N = [0.0, 8000.0]
temperature_C = {temperature}
{thermal}
"""
    return parse_case(tomllib.loads(text))


def test_the_balance_closes_on_the_returned_solution(tmp_path):
    case = _static(thermal=THERMAL + "conduction_share = 0.2\n")
    s = run_case(case, tmp_path)
    T, t_in, t_out = s["effective_temperature"], s["supply_temperature"], s["outlet_temperature"]
    assert t_in == 90.0
    assert T == pytest.approx(t_in + 0.5 * (t_out - t_in), rel=1e-12)
    # the film was solved at T_eff: its viscosity is the oil's at T_eff
    oil = Lubricant.sae_0w20(100.0, shear_thinning=True)
    assert s["viscosity"] == pytest.approx(float(oil.viscosity(temperature=T)), rel=1e-12)
    # energy from the solution's own friction power and side flow: P_f = oil + conducted
    rho = float(oil.density)
    to_oil = rho * 2100.0 * s["side_flow"] * (t_out - t_in)
    conducted = 0.2 * s["friction_power"]
    # 1 %: the balance is converged to 0.01 K of a 10-20 K rise, i.e. to about 0.1 %
    assert to_oil + conducted == pytest.approx(s["friction_power"], rel=0.01)
    assert s["heat_to_oil"] == pytest.approx(to_oil, rel=1e-9)
    assert s["heat_conducted"] == pytest.approx(conducted, rel=1e-9)
    assert abs(s["energy_balance_residual"]) < 1e-3
    # steady film: what enters through the hole leaves at the edges (mass balance)
    assert s["supply_flow"] == pytest.approx(s["side_flow"], rel=1e-6)
    hist = s["thermal_history"]
    assert len(hist) == s["thermal_iterations"] <= 6
    assert hist[-1]["temperature"] == T
    assert s["units"]["effective_temperature"] == "degC"
    assert s["units"]["thermal_history"]["residual"] == "K"


def test_temperature_rises_with_speed(tmp_path):
    out = {}
    for rpm in (1000.0, 4000.0, 7000.0):
        s = run_case(_static(speed_rpm=rpm), tmp_path / f"n{rpm:.0f}")
        out[rpm] = s
    T = [out[r]["effective_temperature"] for r in (1000.0, 4000.0, 7000.0)]
    P = [out[r]["friction_power"] for r in (1000.0, 4000.0, 7000.0)]
    assert T[0] < T[1] < T[2]
    assert P[0] < P[1] < P[2]
    assert all(t > 90.0 for t in T)  # friction heats the oil above its supply temperature
    # the rig's 7000 rpm: a few film solves
    assert out[7000.0]["thermal_iterations"] <= 6


def test_off_by_default_is_byte_identical(tmp_path):
    plain = run_case(_static(thermal=""), tmp_path / "plain")
    off = run_case(_static(thermal="[thermal]\nenabled = false\nsupply_temperature_C = 40.0\n"),
                   tmp_path / "off")
    assert json.dumps(plain["results"]) == json.dumps(off["results"])
    assert (tmp_path / "plain" / "film.npz").read_bytes() == (tmp_path / "off" / "film.npz").read_bytes()
    assert "effective_temperature" not in plain
    assert plain["case"]["thermal"] is None


def test_solution_at_the_effective_temperature_equals_an_isothermal_run(tmp_path):
    hot = run_case(_static(), tmp_path / "hot")
    T = hot["effective_temperature"]
    iso = run_case(_static(thermal="", temperature=T), tmp_path / "iso")
    # the same film at the same temperature; only the start of the equilibrium Newton
    # differs (warm vs short-bearing estimate), converged to |F + W| / |W| < 1e-8
    assert iso["gap_min"] == pytest.approx(hot["gap_min"], rel=1e-6)
    assert iso["friction_power"] == pytest.approx(hot["friction_power"], rel=1e-6)


def test_thermal_that_does_not_converge_is_a_solve_error(tmp_path):
    case = _static(thermal=THERMAL + "max_iterations = 2\ntolerance = 1e-9\n")
    with pytest.raises(SolveError, match="heat balance") as info:
        run_case(case, tmp_path)
    cause = info.value.__cause__
    assert isinstance(cause, ConvergenceError) and len(cause.history) == 2


@pytest.mark.parametrize(
    "table, key",
    [
        ("[thermal]\nenabled = true\n", "thermal.supply_temperature_C"),
        (THERMAL + "heat_transfer_coefficient = 20.0\n", "thermal.heat_transfer_area"),
        (THERMAL + "heat_transfer_coefficient = 20.0\nheat_transfer_area = 0.1\n"
         "ambient_temperature_C = 20.0\nconduction_share = 0.1\n", "thermal.conduction_share"),
        (THERMAL + "mixing_coefficient = 1.5\n", "thermal.mixing_coefficient"),
        (THERMAL + "mixing_coefficient = 0.0\n", "thermal.mixing_coefficient"),
        (THERMAL + "conduction_share = 1.0\n", "thermal.conduction_share"),
        (THERMAL + "specific_heat = -2.0\n", "thermal.specific_heat"),
        (THERMAL + "max_iterations = 1\n", "thermal.max_iterations"),
        (THERMAL + "enabled_ = true\n", "thermal.enabled_"),
        (THERMAL.replace("true", '"yes"'), "thermal.enabled"),
    ],
)
def test_bad_thermal_keys_are_named(table, key):
    with pytest.raises(CaseError) as info:
        _static(thermal=table)
    assert str(info.value).startswith(key), str(info.value)


def test_the_study_case_file_parses():
    from pathlib import Path

    from ehdfem.cases import load_case

    case = load_case(Path(__file__).resolve().parents[1] / "studies/testrig/static_thermal.toml")
    assert case.thermal.enabled and case.thermal.supply_temperature_C == 90.0
    assert case.lubricant.temperature_dependent


@pytest.mark.slow  # about 25 s: each of the balance's evaluations runs the cycles to periodicity
def test_load_cycle_sets_one_temperature_per_cycle(tmp_path):
    text = f"""
[case]
kind = "load_cycle"
{OIL}
{mesh_table()}
[operating]
speed_rpm = 3000.0
temperature_C = 100.0
[load_cycle]
type = "pulsating"
peak_N = 12e3
minimum_N = 2e3
frequency_Hz = 50.0
n_steps = 16
{THERMAL}
"""
    s = run_case(parse_case(tomllib.loads(text)), tmp_path)
    # the cycle means of the last run close the balance at its temperature
    rho = float(Lubricant.sae_0w20(100.0).density)
    to_oil = rho * 2100.0 * s["side_flow"] * (s["outlet_temperature"] - 90.0)
    assert to_oil == pytest.approx(s["friction_power"], rel=0.01)  # as the static case
    # the same cycle mean, summed in another order by the load-cycle results: round-off
    assert s["thermal_history"][-1]["friction_power"] == pytest.approx(s["friction_power"], rel=1e-12)
    assert s["effective_temperature"] > 90.0
    assert s["viscosity"] == pytest.approx(
        float(Lubricant.sae_0w20(100.0).viscosity(temperature=s["effective_temperature"])),
        rel=1e-12)
    assert np.isfinite(s["energy_balance_residual"])




def test_ehd_kind_iterates_the_temperature(tmp_path):
    text = f"""
[case]
kind = "ehd"
{OIL}
{mesh_table()}
{SHAFT}
[operating]
speed_rpm = 5000.0
load_N = [0.0, 8000.0]
temperature_C = 100.0
{THERMAL}
conduction_share = 0.1
"""
    s = run_case(parse_case(tomllib.loads(text)), tmp_path)
    T, t_out = s["effective_temperature"], s["outlet_temperature"]
    rho = float(Lubricant.sae_0w20(100.0).density)
    to_oil = rho * 2100.0 * s["side_flow"] * (t_out - 90.0)
    # the elastic film's own P_f and Q close the balance (1 %, as the static case)
    assert to_oil + 0.1 * s["friction_power"] == pytest.approx(s["friction_power"], rel=0.01)
    assert s["viscosity"] == pytest.approx(
        float(Lubricant.sae_0w20(100.0).viscosity(temperature=T)), rel=1e-12)
    assert 90.0 < T < t_out
    assert s["equilibrium_residual"] < 1e-6


def test_the_study_case_sweeps_over_speed(tmp_path):
    from pathlib import Path

    from ehdfem.cases import load_case
    from ehdfem.cases.sweep import sweep

    case = load_case(Path(__file__).resolve().parents[1] / "studies/testrig/static_thermal.toml")
    result = sweep(case, ["speed=2000,6000", "mesh.n_circumferential=24", "mesh.n_axial=6"],
                   out_dir=tmp_path, scheduler="serial", progress=False)
    rows = result.rows
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert rows[0]["effective_temperature"] < rows[1]["effective_temperature"]
    assert result.units["effective_temperature"] == "degC"
    assert "thermal_iterations" in result.columns
