"""The closed-loop simulator: compiled vs plain Python, integrator, options, results, I/O."""

import dataclasses

import numpy as np
import pytest
from scipy.signal import lsim

from impedance_pbd import InputError
from impedance_pbd.contact import CoulombFriction, Environment, HuntCrossley, KelvinVoigt, Plane
from impedance_pbd.control import ControllerConfig, ImpedanceGains, Transition
from impedance_pbd.robots import LaboratoryArm, SimulationArm
from impedance_pbd.scenarios import build_simulation, load_scenario, parse_scenario, run_scenario
from impedance_pbd.simulation import (
    DORMAND_PRINCE,
    FlexibleJointPlant,
    GainSchedule,
    HandGuide,
    InitialState,
    MotorFriction,
    ReferenceInputs,
    SimResult,
    SimulationSetup,
    dormand_prince_step,
    simulate,
    simulate_python,
    static_motor_position,
)

Q_SURF = np.array([np.pi / 4, -0.38028])  # tip on the surface y_E = 0.49497 (docs/theory.md §6.1)


def _press_refs(robot, n, dt=1e-3, depth=0.05, t_ramp=0.05):
    t = np.arange(n) * dt
    x0 = robot.forward_kinematics(Q_SURF)
    x = np.tile(x0, (n, 1))
    x[:, 1] -= depth * np.minimum(t / t_ramp, 1.0)
    xd = np.zeros((n, 3))
    xd[t < t_ramp, 1] = -depth / t_ramp
    return ReferenceInputs(t=t, x=x, xd=xd, theta=np.tile(static_motor_position(robot, Q_SURF),
                                                         (n, 1)))


def _cases():
    robot = SimulationArm()
    env = Environment(law=KelvinVoigt(5e4, 25.0))
    g = ImpedanceGains(stiffness_x=np.diag([6000, 200, 0.0]), damping_x=np.diag([400, 200, 0]),
                       stiffness_theta=np.diag([900.0, 900]), damping_theta=np.diag([60.0, 60]),
                       inertia_scaling=0.1)
    cart = ControllerConfig(law="cartesian", axes=("x", "y"), free=g)
    yield "cartesian-link", SimulationSetup(robot, cart, env)
    yield "cartesian-motor-plain-g", SimulationSetup(
        robot, dataclasses.replace(cart, error_at="motor", gravity="plain"), env)
    yield "joint-approx-link-plain", SimulationSetup(
        robot, dataclasses.replace(cart, law="joint-approximation", error_at="link-plain"), env)
    yield "joint-sampled-2ms", SimulationSetup(
        robot, ControllerConfig(law="joint", free=g, timing="sampled", sample_time=2e-3), env)
    con = dataclasses.replace(g, stiffness_x=np.diag([6000, 50, 0.0]))
    yield "transition+friction+damping+limit", SimulationSetup(
        robot, dataclasses.replace(cart, constrained=con,
                                   transition=Transition(2.5, 0.5, 30.0, 1.0)),
        Environment(Plane(robot.forward_kinematics(Q_SURF), np.array([0.1, 1.0, 0.0])),
                    HuntCrossley(5e4, 25.0, 1.2), CoulombFriction(0.4, 1e-3)),
        FlexibleJointPlant(joint_damping=np.array([2.0, 1.0]),
                           friction=MotorFriction(viscous=[0.1, 0.1], coulomb=[0.2, 0.1],
                                                  static=[0.3, 0.2]),
                           torque_limit=np.array([30.0, 25.0])))
    yield "gravity+hand-laboratory", SimulationSetup(
        LaboratoryArm(), ControllerConfig(law="gravity", free=g), Environment(law=None),
        hand=HandGuide(300.0 * np.eye(3), 20.0 * np.eye(3)))


@pytest.mark.parametrize("name, setup", list(_cases()), ids=[c[0] for c in _cases()])
def test_compiled_simulator_matches_plain_python_twin(name, setup):
    n = 121
    refs = _press_refs(setup.robot, n)
    q0 = Q_SURF if setup.robot.name == "simulation" else np.array([0.2, 0.3])
    if setup.hand is not None:
        x0 = setup.robot.forward_kinematics(q0)
        hp = x0 + np.outer(np.minimum(refs.t / 0.1, 1), [0.02, -0.01, 0.015])
        refs = dataclasses.replace(refs, hand_position=hp, hand_velocity=np.gradient(
            hp, refs.t, axis=0))
    init = InitialState(q=q0, qd=np.array([0.05, -0.02]))
    a = simulate(setup, init, refs)
    b = simulate_python(setup, init, refs)
    ca, cb = a.columns(), b.columns()
    for k in ca:
        scale = max(1.0, float(np.abs(cb[k]).max()))
        np.testing.assert_allclose(ca[k], cb[k], atol=1e-8 * scale, err_msg=k)
    if setup.controller.timing == "sampled":  # zero-order hold over 2 steps
        tm = a.motor_torque
        np.testing.assert_array_equal(tm[0::2][:60], tm[1::2][:60])
    if name.startswith("transition"):
        assert a.normal_force.max() > 2.5
        assert set(np.unique(a.phase)) == {0.0, 1.0}
        assert np.all(np.abs(a.motor_torque) <= np.array([30.0, 25.0]) + 1e-12)


def test_dormand_prince_tableau_and_fifth_order_convergence():
    c, a, b = DORMAND_PRINCE["c"], DORMAND_PRINCE["a"], DORMAND_PRINCE["b"]
    assert sum(b) == pytest.approx(1.0)
    for i in range(1, 6):
        assert sum(a[i]) == pytest.approx(c[i])  # row-sum condition
    for k in range(1, 5):  # quadrature conditions up to order 5
        assert b @ c**k == pytest.approx(1.0 / (k + 1))

    def f(t, y, stage=0):
        return np.array([y[1], -y[0] - 0.1 * y[1] + np.sin(2 * t)])

    def run(h):
        y, t = np.array([1.0, 0.0]), 0.0
        for _ in range(int(round(2.0 / h))):
            y = dormand_prince_step(f, t, y, h)
            t += h
        return y

    ref = run(1e-4)
    e1 = np.abs(run(0.1) - ref).max()
    e2 = np.abs(run(0.05) - ref).max()
    assert 24 < e1 / e2 < 40  # ~2^5


def _stability(z):
    A = np.zeros((6, 6))
    for i, row in enumerate(DORMAND_PRINCE["a"]):
        A[i, :len(row)] = row
    return abs(1 + z * DORMAND_PRINCE["b"] @ np.linalg.solve(np.eye(6) - z * A, np.ones(6)))


def test_press_with_the_thesis_gains_needs_a_step_below_1ms():
    # The Dormand-Prince real stability interval is [-3.306, 0]; the press's fastest mode
    # -eig(J^T D_x J)/B_theta ~ -3550 1/s makes h lambda = -3.55 at 1 ms (scenario notes).
    assert _stability(-3.30) < 1.0 < _stability(-3.32)
    sc = load_scenario("thesis-5.2-press")
    setup, init, refs = build_simulation(sc)
    robot = setup.robot
    q = robot.inverse_kinematics(robot.forward_kinematics(Q_SURF), 1)
    J = robot.jacobian(q)[:2]
    gains, _ = setup.controller.gain_sets()
    lam = np.linalg.eigvalsh(J.T @ gains.damping_x[:2, :2] @ J).max() / 0.0796
    assert 3.4e3 < lam < 3.7e3
    assert _stability(-lam * 1e-3) > 1.0 > _stability(-lam * 5e-4)
    fast = dataclasses.replace(sc, scenario=dataclasses.replace(sc.scenario, time_step=1e-3,
                                                               duration=1.0))
    # at 1 ms the numerical instability throws the arm into the other IK branch
    bad = run_scenario(fast)
    assert np.abs(bad.q - bad.q[0]).max() > 0.1
    good = run_scenario(dataclasses.replace(fast, scenario=dataclasses.replace(
        fast.scenario, time_step=5e-4)))
    assert np.abs(good.q - good.q[0]).max() < 0.01


def test_determinism_and_file_round_trips(tmp_path):
    a = run_scenario("thesis-5.1")
    b = run_scenario("thesis-5.1")
    assert a.equals(b)  # bit for bit
    a.to_csv(tmp_path / "r.csv")
    a.to_parquet(tmp_path / "r.parquet")
    c = SimResult.from_csv(tmp_path / "r.csv")
    d = SimResult.from_parquet(tmp_path / "r.parquet")
    assert a.equals(c) and a.equals(d)
    assert c.metadata["scenario"] == "thesis-5.1" == d.metadata["scenario"]
    assert (tmp_path / "r.csv").read_bytes() == _rewrite(c, tmp_path / "again.csv")


def _rewrite(result, path):
    result.to_csv(path)
    return path.read_bytes()


def test_contact_force_sign_and_unilaterality():
    r = run_scenario("thesis-5.1")
    n = np.array([0.0, 1.0, 0.0])
    assert np.all(r.normal_force >= 0.0)  # never pulls
    assert np.all(r.force @ n <= 0.0)  # the tip pushes into the environment (-n)
    np.testing.assert_allclose(-(r.force @ n), r.normal_force, atol=1e-12)
    iv = r.contact_intervals()
    assert len(iv) == 1 and abs(iv[0][0] - 1.96) < 0.02 and abs(iv[0][1] - 8.03) < 0.02


def test_gain_filter_state_follows_5_1():
    r = run_scenario("thesis-5.1")
    wn = 30.0
    _, s, _ = lsim(([wn * wn], [1, 2 * wn, wn * wn]), r.phase, r.t)
    # Q changes at steps only, the filter is integrated exactly up to O(dt^5)
    np.testing.assert_allclose(r.gain_blend[1:], s[:-1], atol=0.05)  # one-sample delay
    assert r.gain_blend[np.searchsorted(r.t, 5.0)] == pytest.approx(1.0, abs=1e-9)


def test_constant_schedule_equals_constant_gains():
    sc = load_scenario("thesis-5.2-press")
    setup, init, refs = build_simulation(sc)
    n = refs.t.shape[0]
    g, _ = setup.controller.gain_sets()
    sched = GainSchedule(stiffness_x=np.tile(g.stiffness_x, (n, 1, 1)),
                         damping_x=np.tile(g.damping_x, (n, 1, 1)))
    a = simulate(setup, init, refs)
    b = simulate(setup, init, dataclasses.replace(refs, schedule=sched))
    assert a.equals(b)
    # a stiffer schedule along y presses harder
    K2 = sched.stiffness_x.copy()
    K2[:, 1, 1] = 200.0
    c = simulate(setup, init, dataclasses.replace(refs, schedule=dataclasses.replace(
        sched, stiffness_x=K2)))
    assert -c.force[-1, 1] == pytest.approx(2 * -a.force[-1, 1], rel=0.02)


def test_zero_gravity_mode_floats_and_follows_the_hand():
    robot = SimulationArm()
    q0 = np.array([0.5, -0.6])
    setup = SimulationSetup(robot, ControllerConfig(law="gravity"), Environment(law=None),
                            hand=HandGuide(400.0 * np.eye(3), 30.0 * np.eye(3)))
    n = 3001
    t = np.arange(n) * 1e-3
    x0 = robot.forward_kinematics(q0)
    # hand holding still: the arm floats at rest (gravity fully compensated)
    r = simulate(setup, InitialState(q=q0), ReferenceInputs(t=t, hand_position=np.tile(x0, (n, 1))))
    assert np.abs(r.q - q0).max() < 1e-10
    # the hand moves the tip along a reachable path (a joint-space arc mapped by the FK)
    qh = q0 + np.outer(np.minimum(t / 1.5, 1.0), [0.3, 0.2])
    hp = np.array([robot.forward_kinematics(q) for q in qh])
    r = simulate(setup, InitialState(q=q0), ReferenceInputs(
        t=t, hand_position=hp, hand_velocity=np.gradient(hp, t, axis=0)))
    assert np.linalg.norm(r.x[-1] - hp[-1]) < 2e-3
    assert np.abs(r.hand_force).max() > 0.1
    np.testing.assert_allclose(r.hand_position, hp)


def test_joint_damping_and_friction_dissipate():
    sc = load_scenario("thesis-5.2-setpoint")
    setup, init, refs = build_simulation(sc)
    base = simulate(setup, init, refs)
    fr = dataclasses.replace(setup, plant=FlexibleJointPlant(
        friction=MotorFriction(coulomb=[0.5, 0.5])))
    r = simulate(fr, init, refs)
    # Coulomb friction on the motors leaves a static error (thesis 6.5: "static friction")
    assert np.abs(r.q[-1] - r.q_ref[-1]).max() > 100 * np.abs(base.q[-1] - base.q_ref[-1]).max()


def test_bad_inputs_are_one_line_input_errors():
    setup = SimulationSetup()
    t = np.arange(10) * 1e-3
    with pytest.raises(InputError, match="references.x"):
        simulate(setup, InitialState(q=np.zeros(2)), ReferenceInputs(t=t, x=np.zeros((9, 3))))
    with pytest.raises(InputError, match="uniform grid"):
        simulate(setup, InitialState(q=np.zeros(2)), ReferenceInputs(t=t * 2))
    with pytest.raises(InputError, match="initial q"):
        simulate(setup, InitialState(q=np.zeros(3)), ReferenceInputs(t=t))
    with pytest.raises(InputError, match="B_theta <= B"):
        SimulationSetup(controller=ControllerConfig(free=ImpedanceGains(inertia_scaling=1.0)))
    with pytest.raises(InputError, match="time_step"):
        SimulationSetup(time_step=0.0)
    with pytest.raises(InputError, match="integer multiple"):
        simulate(SimulationSetup(controller=ControllerConfig(timing="sampled",
                                                             sample_time=1.5e-3)),
                 InitialState(q=np.zeros(2)), ReferenceInputs(t=t))


def test_unreachable_reference_is_reported():
    text = load_scenario.__globals__["builtin_text"]("thesis-5.2-press").replace(
        "value = [0.42426, 0.39497]", "value = [0.9, 0.39497]")
    # refused when the file is parsed (every reference step is checked against the reach),
    # naming the step, the distance and the reach
    with pytest.raises(InputError, match=r"step\]\] 1 .* beyond the simulation arm's reach"):
        run_scenario(parse_scenario(text, "far.toml"))
