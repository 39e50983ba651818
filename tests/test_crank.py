"""The crank train (ehdfem.crank) and its load cycles in the rod and block frames.

References: the closed-form slider crank at the dead centres and at 90 deg, the
momentum and energy balances of the rigid bodies, the two-mass equivalence of a rod,
and the analytic motion of a free mass seen from a turning frame.
"""

from dataclasses import replace

import numpy as np
import pytest

import ehdfem as ef
from ehdfem.crank import (
    CrankTrain,
    big_end_load,
    crank_forces,
    cylinder_pressure,
    kinematics,
    lever_share,
    main_bearing_load,
    to_frame,
)
from ehdfem.ehd.load_cycle import LoadCycle, frame_force, run_load_cycle

R, L, BORE, W = 0.045, 0.145, 0.082, 4000 * np.pi / 30  # passenger-car engine, 4000 rpm
LAM = R / L
ANG = np.arange(0.0, 720.0, 5.0)
P_PEAK = 100e5


def pressure_table():
    """Motored-like baseline plus a combustion peak of 100 bar at 370 deg (table point)."""
    p = 1e5 + 20e5 * np.exp(-((ANG - 360.0) / 40.0) ** 2) + (P_PEAK - 1e5) * np.exp(
        -((ANG - 370.0) / 22.0) ** 2)
    p[ANG == 370.0] = P_PEAK  # exactly the peak at a table point
    return p


def train(**kw):
    args = dict(crank_radius=R, rod_length=L, bore=BORE, speed=W, reciprocating_mass=0.45,
                rod_mass=0.55, rod_cg=0.040, rod_inertia=0.8 * 0.55 * 0.040 * (L - 0.040),
                pressure_angles_deg=ANG, pressure=pressure_table(), crank_mass=0.9,
                counterweight=0.03)
    args.update(kw)
    return CrankTrain(**args)


def test_kinematics_at_the_dead_centres():
    k = kinematics(train(), np.array([0.0, np.pi, 2 * np.pi]))
    assert k.x == pytest.approx([R + L, L - R, R + L], rel=1e-15)
    assert np.abs(k.velocity).max() < 1e-12
    # x is measured towards the head: the stroke s = r + l - x has s'' = r w^2 (1 + r/l) at TDC
    assert k.acceleration == pytest.approx(
        [-R * W**2 * (1 + LAM), R * W**2 * (1 - LAM), -R * W**2 * (1 + LAM)], rel=1e-13)
    assert np.abs(k.beta).max() < 1e-15
    assert k.beta_dot == pytest.approx([-LAM * W, LAM * W, -LAM * W], rel=1e-14)


def test_kinematics_at_90_degrees():
    k = kinematics(train(), np.pi / 2)
    root = np.sqrt(L**2 - R**2)
    assert float(k.x) == pytest.approx(root, rel=1e-15)
    assert float(k.velocity) == pytest.approx(-R * W, rel=1e-14)
    assert float(k.acceleration) == pytest.approx(R**2 * W**2 / root, rel=1e-13)
    assert float(k.beta) == pytest.approx(-np.arcsin(LAM), rel=1e-15)
    assert abs(float(k.beta_dot)) < 1e-12
    assert float(k.beta_ddot) == pytest.approx(LAM * W**2 / np.sqrt(1 - LAM**2), rel=1e-13)


def test_kinematics_derivatives_are_consistent():
    tr = train()
    th = np.linspace(0.1, 6.2, 23)
    h = 1e-5  # rad; central differences: error ~ h^2 f''' / 6 ~ 1e-10 relative
    kp, km, k = kinematics(tr, th + h), kinematics(tr, th - h), kinematics(tr, th)
    d = lambda a, b: (a - b) / (2 * h / W)  # noqa: E731  (d/dt = w d/dtheta)
    assert d(kp.x, km.x) == pytest.approx(k.velocity, rel=1e-8, abs=1e-8 * R * W)
    assert d(kp.velocity, km.velocity) == pytest.approx(k.acceleration, rel=1e-8, abs=1e-8 * R * W**2)
    assert d(kp.beta, km.beta) == pytest.approx(k.beta_dot, rel=1e-8, abs=1e-8 * W)
    assert d(kp.beta_dot, km.beta_dot) == pytest.approx(k.beta_ddot, rel=1e-8, abs=1e-8 * W**2)
    # the rod closes the loop: the crankpin plus l (cos beta, sin beta) lies on the X axis
    assert R * np.sin(th) + L * np.sin(k.beta) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("model", ["exact", "two_mass"])
def test_reciprocating_inertia_at_the_dead_centres(model):
    """No gas: the rod pulls the piston at TDC, m r w^2 (1 + r/l), and pushes it at BDC,
    m r w^2 (1 - r/l), plus the rod's rotating part's centrifugal force."""
    tr = train(pressure=np.zeros(ANG.size), rod_model=model)
    m1, m2 = tr.rod_masses
    mosc = tr.reciprocating_mass + m2
    F = big_end_load(tr, np.array([0.0, np.pi]), frame="rod")
    # at both dead centres beta = 0: the rod frame's x is the block's +X
    tdc = -(mosc * R * W**2 * (1 + LAM) + m1 * R * W**2)
    bdc = mosc * R * W**2 * (1 - LAM) + m1 * R * W**2  # the centrifugal force points to -X at BDC
    # the same for the exact rod: beta'' = 0 at the dead centres, so its inertia couple vanishes
    assert F[:, 0] == pytest.approx([tdc, bdc], rel=1e-13)
    assert np.abs(F[:, 1]).max() < 1e-9 * abs(tdc)
    # piston alone (massless rod): exactly m_p a_p
    tr0 = train(pressure=np.zeros(ANG.size), rod_mass=0.0, rod_inertia=0.0, rod_model=model)
    F0 = big_end_load(tr0, np.array([0.0, np.pi]), frame="block")
    mp = tr0.reciprocating_mass
    assert F0[:, 0] == pytest.approx([-mp * R * W**2 * (1 + LAM), mp * R * W**2 * (1 - LAM)],
                                     rel=1e-13)


def test_gas_force_at_peak_pressure_enters_the_big_end_load():
    tr = train()
    th = np.deg2rad(370.0)
    assert float(cylinder_pressure(tr, th)) == pytest.approx(P_PEAK, rel=1e-15)
    gas = P_PEAK * np.pi * BORE**2 / 4  # 52.8 kN
    assert gas == pytest.approx(52.81e3, rel=1e-3)
    F = big_end_load(tr, th, frame="rod")[0]
    F0 = big_end_load(train(pressure=np.zeros(ANG.size)), th, frame="rod")[0]
    beta = float(kinematics(tr, th).beta)
    # the forces are linear in p: the gas adds p A / cos(beta) along the rod, nothing across
    assert F[0] - F0[0] == pytest.approx(gas / np.cos(beta), rel=1e-12)
    assert abs(F[1] - F0[1]) < 1e-9 * gas
    # periodic table: 370 deg and 370 + 720 deg are the same instant
    assert big_end_load(tr, th + 4 * np.pi)[0] == pytest.approx(F, rel=1e-12)


@pytest.mark.parametrize("model", ["exact", "two_mass"])
def test_power_balance_at_every_angle(model):
    """T w + p A x' = -dE/dt: the crank's power and the gas's power change the kinetic
    energy of the piston and the rod (the wall force does no work)."""
    tr = train(rod_model=model)
    th = np.linspace(0.0, 4 * np.pi, 97)
    f = crank_forces(tr, th)

    def energy(theta):
        k = kinematics(tr, theta)
        if model == "two_mass":
            m1, m2 = tr.rod_masses
            return 0.5 * (tr.reciprocating_mass + m2) * k.velocity**2 + 0.5 * m1 * (R * W) ** 2
        a = tr.rod_cg
        vB = R * W * np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
        un = np.stack([-np.sin(k.beta), np.cos(k.beta)], axis=-1)
        vG = vB + a * k.beta_dot[:, None] * un
        return (0.5 * tr.reciprocating_mass * k.velocity**2 + 0.5 * tr.rod_mass * np.sum(vG**2, axis=-1)
                + 0.5 * tr.rod_inertia * k.beta_dot**2)

    h = 1e-5  # rad; central difference ~1e-10 relative
    dEdt = (energy(th + h) - energy(th - h)) / (2 * h / W)
    power = f.torque * W + f.gas_force * f.kinematics.velocity
    scale = np.abs(f.torque * W).max()  # ~ 150 kW peak
    assert np.abs(power + dEdt).max() < 1e-8 * scale


def test_cycle_work_of_the_gas_equals_the_crank_work():
    """int T dtheta over 720 deg = closed integral of p dV (the inertia does no net work)."""
    tr = train()
    th = np.linspace(0.0, 4 * np.pi, 144001)
    f = crank_forces(tr, th)
    crank_work = np.trapezoid(f.torque, th)
    V = tr.piston_area * (R + L - f.kinematics.x)  # swept volume from TDC
    p = cylinder_pressure(tr, th)
    gas_work = np.trapezoid(p, V)
    # both are trapezoid rules on one grid of 2e-3 deg; the pressure table's kinks limit
    # them to O(h^2) ~ 1e-8 relative
    assert crank_work == pytest.approx(gas_work, rel=1e-6)
    imep = gas_work / (tr.piston_area * 2 * R)  # the indicated mean effective pressure
    assert 3e5 < imep < 25e5  # a firing passenger-car cycle (here ~7 bar)


def test_two_mass_rod_against_the_exact_rod():
    tr_eq = train(rod_inertia=train().equivalent_rod_inertia)
    tr2 = train(rod_model="two_mass")
    th = np.linspace(0.0, 4 * np.pi, 73)
    F_eq, F2 = crank_forces(tr_eq, th), crank_forces(tr2, th)
    scale = np.abs(F_eq.big_end).max()
    # the same mass, CG and inertia: the same rigid body, to round-off
    assert np.abs(F_eq.big_end - F2.big_end).max() < 1e-12 * scale
    assert np.abs(F_eq.small_end - F2.small_end).max() < 1e-12 * scale
    assert np.abs(F_eq.torque - F2.torque).max() < 1e-12 * scale * R
    # a real rod (J = 0.8 of the two-mass value): the difference is the inertia couple,
    # -(J - m a (l - a)) beta'' / (l cos beta) across the cylinder axis (Y), exactly
    tr = train()
    Fx = crank_forces(tr, th)
    k = Fx.kinematics
    dJ = tr.rod_inertia - tr.equivalent_rod_inertia
    dF = Fx.big_end - F2.big_end
    assert dF[:, 1] == pytest.approx(-dJ * k.beta_ddot / (L * np.cos(k.beta)), rel=1e-9, abs=1e-9 * scale)
    assert np.abs(dF[:, 0]).max() < 1e-9 * scale
    assert 0.001 < np.abs(dF).max() / scale < 0.05  # small, but there (measured 0.37 %)


def test_momentum_balance_of_the_whole_mechanism():
    """Gas, wall and main-bearing forces accelerate piston, rod and crank (exact rod)."""
    tr = train()
    th = np.linspace(0.0, 4 * np.pi, 61)
    f = crank_forces(tr, th)
    k = f.kinematics
    W_M = main_bearing_load(tr, th)  # load on the main journal; its film pushes with -W_M
    ext = -W_M.copy()
    ext[:, 0] -= f.gas_force
    ext[:, 1] += f.side_force
    e_th = np.stack([np.cos(th), np.sin(th)], axis=-1)
    u = np.stack([np.cos(k.beta), np.sin(k.beta)], axis=-1)
    un = np.stack([-np.sin(k.beta), np.cos(k.beta)], axis=-1)
    a = tr.rod_cg
    a_G = -R * W**2 * e_th + a * (k.beta_ddot[:, None] * un - (k.beta_dot**2)[:, None] * u)
    mom = tr.rod_mass * a_G - W**2 * (tr.crank_mass * R - tr.counterweight) * e_th
    mom[:, 0] += tr.reciprocating_mass * k.acceleration
    assert np.abs(ext - mom).max() < 1e-11 * np.abs(W_M).max()


def test_main_bearings_share_the_throw_by_the_lever_rule():
    tr = train()
    th = np.linspace(0.0, 4 * np.pi, 9)
    assert lever_share(0.03, 0.01) == pytest.approx(0.25)
    a, b = lever_share(0.03, 0.01), lever_share(0.01, 0.03)
    assert a + b == pytest.approx(1.0)
    total = main_bearing_load(tr, th)
    assert main_bearing_load(tr, th, a) + main_bearing_load(tr, th, b) == pytest.approx(total, rel=1e-14)
    # a counterweight balancing the crank and the rod's rotating part (two-mass rod), no gas:
    # only the reciprocating inertia -(m_p + m_2) x'' remains along X
    tr2 = train(rod_model="two_mass", pressure=np.zeros(ANG.size))
    m1, m2 = tr2.rod_masses
    bal = train(rod_model="two_mass", pressure=np.zeros(ANG.size), counterweight=(tr2.crank_mass + m1) * R)
    Wm = main_bearing_load(bal, th)
    k = kinematics(bal, th)
    assert Wm[:, 0] == pytest.approx(-(bal.reciprocating_mass + m2) * k.acceleration, rel=1e-12)


def test_frames_of_the_big_end_load():
    tr = train()
    th = np.deg2rad(np.array([30.0, 200.0, 370.0]))
    blk = big_end_load(tr, th, frame="block")
    k = kinematics(tr, th)
    rod = big_end_load(tr, th, frame="rod")
    crank = big_end_load(tr, th, frame="crank")
    for v_frame, ang in ((rod, k.beta), (crank, th)):
        back = to_frame(v_frame, -ang)  # rotate back into the block frame
        assert back == pytest.approx(blk, rel=1e-13, abs=1e-9)
        assert np.linalg.norm(v_frame, axis=1) == pytest.approx(np.linalg.norm(blk, axis=1), rel=1e-14)
    # at 370 deg the gas load is along the rod: the rod frame's x carries nearly all of it
    assert rod[2, 0] > 0.99 * np.linalg.norm(rod[2])


def test_load_cycle_constructors():
    tr = train()
    cyc = LoadCycle.big_end(tr, start_deg=30.0)
    assert cyc.period == pytest.approx(4 * np.pi / W, rel=1e-15)  # 720 deg: 30 ms at 4000 rpm
    t = np.linspace(0.0, cyc.period, 11)
    th = np.deg2rad(30.0) + W * t
    k = kinematics(tr, th)
    for i, ti in enumerate(t):
        assert cyc.load(ti) == pytest.approx(big_end_load(tr, th[i], frame="rod")[0], rel=1e-14)
        assert cyc.speed(ti) == pytest.approx(W - k.beta_dot[i], rel=1e-14)
        assert cyc.shell_speed(ti) == 0.0
        assert cyc.frame_speed(ti) == pytest.approx(k.beta_dot[i], rel=1e-14)
        assert cyc.frame_acceleration_at(ti) == pytest.approx(k.beta_ddot[i], rel=1e-14)
    # the frame speed's default derivative (central difference) agrees with beta''
    num = LoadCycle(period=cyc.period, load=cyc.load, speed=cyc.speed, frame_speed=cyc.frame_speed)
    for ti in t[1:-1]:
        assert num.frame_acceleration_at(ti) == pytest.approx(cyc.frame_acceleration_at(ti),
                                                              rel=1e-6, abs=1e-6 * W**2)
    # a replaced frame speed brings its own default derivative
    spun = replace(num, frame_speed=lambda t: 50.0 * t)
    assert spun.frame_acceleration_at(0.01) == pytest.approx(50.0, rel=1e-8)
    main = LoadCycle.main_bearing(tr, share=0.5)
    assert main.load(0.01) == pytest.approx(main_bearing_load(tr, W * 0.01, 0.5)[0], rel=1e-14)
    assert (main.speed(0.01), main.shell_speed(0.01), main.frame_speed(0.01)) == (W, 0.0, 0.0)
    assert main.frame_acceleration_at(0.01) == 0.0


def _free_mass(omega, alpha, n_per_rev, revs=1.0, m=2.0):
    """Integrate m e'' = F_frame with the load cycle's mass step, no film and no load:
    m (e_{n+1} - 2 e_n + e_{n-1}) / h^2 = frame_force(...). The mass moves uniformly in
    the inertial frame, p(t) = p0 + v0 t; seen from the frame turned by alpha(t):
    e(t) = R(-alpha(t)) p(t). Returns the largest error over the run, m."""
    T = 2 * np.pi / 300.0
    cyc = LoadCycle(period=T, load=(0.0, 0.0), speed=0.0, frame_speed=omega)
    p0, v0 = np.array([10e-6, 0.0]), np.array([0.0, 2e-3])
    exact = lambda t: to_frame(p0 + v0 * t, alpha(t))[0]  # noqa: E731
    h = T / n_per_rev
    e2, e1 = exact(-h), exact(0.0)
    err = 0.0
    for n in range(int(revs * n_per_rev)):
        t = (n + 1) * h
        e = 2 * e1 - e2 + h**2 / m * frame_force(cyc, m, t, h, (e1, e2))
        e2, e1 = e1, e
        err = max(err, float(np.linalg.norm(e - exact(t))))
    return err


@pytest.mark.parametrize("case", ["constant", "varying"])
def test_a_free_mass_seen_from_a_turning_frame(case):
    """A mass at rest (or in uniform motion) in the inertial frame turns at -Omega in the
    turning frame: the Coriolis, centrifugal and Euler forces of frame_force make that
    motion, to the first order in time of the load cycle's step."""
    if case == "constant":
        omega, alpha = (lambda t: 300.0), (lambda t: 300.0 * t)
    else:  # Omega = 300 + 150 sin(600 t): alpha = 300 t + 0.25 (1 - cos 600 t)
        omega = lambda t: 300.0 + 150.0 * np.sin(600.0 * t)  # noqa: E731
        alpha = lambda t: 300.0 * t + 0.25 * (1 - np.cos(600.0 * t))  # noqa: E731
    errs = [_free_mass(omega, alpha, n) for n in (400, 800, 1600)]
    size = 10e-6 + 2e-3 * 2 * np.pi / 300.0  # the largest |e| over the revolution, m
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # the step is first order (measured rates 1.02-1.06): the error halves with the step
    assert np.all(np.abs(rates - 1.0) < 0.15), rates
    # and is O(Omega h) of the orbit: 1600 steps per revolution, measured 2.2 % / 3.0 %
    assert errs[-1] < 0.05 * size


def plain_bearing(n=(24, 6), viscosity=0.02):
    geom = ef.BearingGeometry(diameter=0.048, width=0.020, radial_clearance=25e-6)
    oil = ef.Lubricant.newtonian(viscosity=viscosity)
    return geom, oil, ef.film_mesh(geom, *n)


def test_centrifugal_term_in_a_load_cycle_steady_state():
    """A constant load in a frame turning at a constant Omega, with a journal mass: the
    periodic state is a fixed point e*, where the film balances W + m Omega^2 e* (the
    journal circles at Omega in the inertial frame)."""
    geom, oil, mesh = plain_bearing(viscosity=0.002)  # a soft film: m Omega^2 ~ 0.1 of its stiffness
    om_j, om_f, m, Wl = 400.0, 150.0, 20.0, np.array([0.0, -40.0])
    cyc = LoadCycle(period=2 * np.pi / om_f, load=Wl, speed=om_j - om_f, shell_speed=-om_f,
                    frame_speed=om_f, frame_acceleration=0.0)
    res = run_load_cycle(mesh, geom, oil, cyc, n_steps=12, max_cycles=40, periodic_tol=1e-7,
                         mass=m, scheme="euler")
    e = res.eccentricity[-1]
    assert np.ptp(res.eccentricity, axis=0).max() < 1e-5 * geom.radial_clearance  # at rest
    cen = m * om_f**2 * e
    assert np.linalg.norm(cen) > 0.1 * np.linalg.norm(Wl)  # the term matters (measured 16 %)
    opts = ef.FilmOptions(shell_speed=-om_f)
    eq = ef.static_equilibrium(mesh, geom, oil, load=Wl + cen, speed=om_j - om_f, options=opts,
                               tol=1e-10)
    # both solved to ~1e-9 of the load: the positions agree to 1e-5 c (measured 1.3e-9 c)
    assert np.linalg.norm(eq.eccentricity - e) < 1e-5 * geom.radial_clearance
    # without the centrifugal force the journal would sit elsewhere (measured 0.046 c)
    eq0 = ef.static_equilibrium(mesh, geom, oil, load=Wl, speed=om_j - om_f, options=opts, tol=1e-10)
    assert np.linalg.norm(eq0.eccentricity - e) > 0.02 * geom.radial_clearance


def test_big_end_load_cycle_runs():
    geom, oil, mesh = plain_bearing()
    tr = train()
    cyc = LoadCycle.big_end(tr)
    res = run_load_cycle(mesh, geom, oil, cyc, n_steps=36, max_cycles=8, periodic_tol=1e-3,
                         mass=0.5, scheme="euler")
    assert res.periodic and res.cycles <= 8
    th = tr.angle(res.time)
    assert res.load == pytest.approx(big_end_load(tr, th, frame="rod"), rel=1e-12, abs=1e-9)
    assert np.all(res.gap_min > 0) and res.eccentricity_ratio.max() < 1.0
    # the firing load (370 deg, 48 kN) pushes the crankpin towards the small end (+x):
    k = int(np.argmin(np.abs(np.rad2deg(th) - 370.0)))
    assert res.eccentricity[k, 0] > 0.5 * geom.radial_clearance
    # the frame's forces are small here (m Omega^2 c ~ 0.2 N): the orbit is the
    # quasi-static one with the same time steps, to much less than c
    qs = run_load_cycle(mesh, geom, oil, cyc, n_steps=36, max_cycles=8, periodic_tol=1e-3,
                        scheme="euler")
    assert np.abs(res.eccentricity - qs.eccentricity).max() < 0.05 * geom.radial_clearance


@pytest.mark.parametrize(("kw", "match"), [
    ({"crank_radius": -0.01}, "crank_radius"),
    ({"rod_length": 0.04}, "rod_length"),
    ({"bore": 0.0}, "bore"),
    ({"speed": np.nan}, "speed"),
    ({"rod_cg": 0.2}, "rod_cg"),
    ({"rod_inertia": None}, "rod_inertia"),
    ({"rod_model": "three_mass"}, "rod_model"),
    ({"cycle_deg": 540.0}, "cycle_deg"),
    ({"pressure_angles_deg": [0.0, 0.0]}, "pressure_angles_deg"),
    ({"pressure_angles_deg": [0.0, 720.0], "pressure": [0.0, 1.0]}, "pressure_angles_deg"),
    ({"pressure": [1.0, 2.0]}, "pressure"),
    ({"counterweight": -1.0}, "counterweight"),
    ({"reciprocating_mass": "heavy"}, "reciprocating_mass"),
])
def test_bad_crank_train_input(kw, match):
    with pytest.raises((ValueError, TypeError), match=match):
        train(**kw)


def test_bad_load_cycle_input():
    tr = train()
    with pytest.raises(TypeError, match="train"):
        LoadCycle.big_end("not a crank train")
    with pytest.raises(ValueError, match="share"):
        LoadCycle.main_bearing(tr, share=1.5)
    with pytest.raises(ValueError, match="frame"):
        big_end_load(tr, 0.0, frame="piston")
    with pytest.raises(ValueError, match="frame_speed"):
        LoadCycle(period=1.0, load=(1.0, 0.0), speed=1.0, frame_speed=lambda t: np.inf)
    with pytest.raises(ValueError, match="theta"):
        kinematics(tr, np.nan)
    with pytest.raises(ValueError, match="distance_this"):
        lever_share(-1.0, 1.0)


def test_polar_load_picture(tmp_path):
    pytest.importorskip("matplotlib")
    from ehdfem.plot import plot_polar_load

    th = np.deg2rad(np.arange(0.0, 721.0, 10.0))
    path = plot_polar_load(big_end_load(train(), th), tmp_path / "polar.png",
                           angle_deg=np.rad2deg(th))
    assert path.exists() and path.stat().st_size > 10_000
    with pytest.raises(ValueError, match="load"):
        plot_polar_load(np.zeros((5, 3)), tmp_path / "bad.png")
    with pytest.raises(ValueError, match="angle_deg"):
        plot_polar_load(np.zeros((5, 2)), tmp_path / "bad.png", angle_deg=np.zeros(4))
