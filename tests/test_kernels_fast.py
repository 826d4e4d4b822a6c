"""The simulator's fast path: sines and cosines by angle addition, the ``*_cs``
kernels, the rotated fixed-point iteration (5.10)-(5.11), and the compiled
simulator against references that call libm for every angle."""

import dataclasses
import math
from decimal import Decimal, getcontext

import numpy as np
import pytest

from impedance_pbd.control import _kernels as ck
from impedance_pbd.control import static_link_position
from impedance_pbd.control._gains import ControllerConfig, ImpedanceGains
from impedance_pbd.robots import LaboratoryArm, SimulationArm
from impedance_pbd.robots import _kernels as rk
from impedance_pbd.scenarios import build_simulation, load_scenario
from impedance_pbd.simulation import ReferenceInputs, simulate, simulate_python

ULP1 = 2.0 ** -52  # spacing of doubles at 1


def _sin_omc_exact(d: float) -> tuple[float, float]:
    """sin d and 1 - cos d from their Taylor series in 60-digit decimal arithmetic."""
    getcontext().prec = 60
    x = Decimal(d)  # exact value of the double
    s = Decimal(0)
    omc = Decimal(0)
    term = x  # x^(2k+1) / (2k+1)!
    k = 0
    while abs(term) > Decimal(10) ** -58:
        s += term if k % 2 == 0 else -term
        term = term * x / (2 * k + 2)  # x^(2k+2) / (2k+2)!
        omc += term if k % 2 == 0 else -term
        term = term * x / (2 * k + 3)
        k += 1
    return float(s), float(omc)


def test_sin_omc_series_exact_to_round_off_up_to_the_thresholds():
    # The series' truncation errors stay under 1e-17 (SHORT: |d|^7/5040, LONG:
    # |d|^9/9!) up to the switch points; with rounding a few 1e-19 at most
    # relative to the sine of order one they are added to.
    ds = [1e-12, 1e-6, 3.4e-3, 0.0125 * (1 - 1e-15), 0.0125, 0.03, 0.05 * (1 - 1e-15), 0.05,
          0.2, 1.0]
    for d in ds + [-v for v in ds]:
        sd, omc = rk.sin_omc(d)
        sd_x, omc_x = _sin_omc_exact(d)
        assert abs(sd - sd_x) <= 2.0 * np.spacing(abs(sd_x)), d
        # 1 - cos d: libm's cos beyond 0.05 rad leaves an absolute error of an ulp of 1
        tol = 2.0 * np.spacing(omc_x) if abs(d) < 0.05 else ULP1
        assert abs(omc - omc_x) <= tol, d


def test_sincos_near_equals_libm_to_an_ulp():
    rng = np.random.default_rng(3)
    qb = rng.uniform(-math.pi, math.pi, 400)
    # differences across the three branches (series 5/6, series 7/8, libm)
    d = rng.choice([1e-9, 1e-4, 3e-3, 0.012, 0.03, 0.049, 0.2], 400) * rng.choice([-1, 1], 400)
    worst = 0.0
    for b, dd in zip(qb, d, strict=True):
        q = b + dd
        c, s = rk.sincos_near(q, b, math.cos(b), math.sin(b))
        worst = max(worst, abs(c - math.cos(q)), abs(s - math.sin(q)))
    assert worst <= 2.0 * ULP1
    # the same angle returns the given values exactly
    assert rk.sincos_near(0.7, 0.7, 0.25, -0.5) == (0.25, -0.5)


ARMS = [SimulationArm(), LaboratoryArm(), SimulationArm(gravity_vector=(3.0, 1.0, -9.0)),
        LaboratoryArm(gravity_vector=(1.0, -2.0, 9.0))]
IDS = ["sim", "lab", "sim-g", "lab-g"]


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_cs_kernels_equal_the_angle_kernels(arm):
    # the angle forms call the *_cs forms: identical numbers
    rng = np.random.default_rng(11)
    prm = arm.kernel_params()
    for q1, q2, qd1, qd2 in rng.uniform(-2.0, 2.0, (20, 4)):
        cs = (math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2))
        a = arm.arm_id
        assert rk.kinematics_cs(a, prm, *cs) == rk.kinematics(a, prm, q1, q2)
        assert rk.dynamics_cs(a, prm, *cs, qd1, qd2) == rk.dynamics(a, prm, q1, q2, qd1, qd2)
        assert rk.gravity_cs(a, prm, *cs) == rk.gravity(a, prm, q1, q2)
        assert rk.gravity_jacobian_cs(a, prm, *cs) == rk.gravity_jacobian(a, prm, q1, q2)


def _fixed_point_libm(arm, prm, k, theta, n):
    """(5.10)-(5.11) with libm at every iterate (the thesis's iteration as written)."""
    q = np.array(theta, dtype=float)
    for _ in range(n):
        g = rk.gravity(arm.arm_id, prm, float(q[0]), float(q[1]))
        q = np.asarray(theta) - np.asarray(g) / k
    return q


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
@pytest.mark.parametrize("stiffness", [5000.0, 500.0, 40.0])
def test_fast_fixed_point_equals_the_libm_iteration(arm, stiffness):
    # K = 5000 N m/rad (table B.2): iterates within milliradians of theta (short
    # series); 500: a few hundredths (long series); 40: tenths (libm fallback)
    rng = np.random.default_rng(7)
    prm = arm.kernel_params()
    k = np.array([stiffness, 1.3 * stiffness])
    for _ in range(15):
        theta = rng.uniform(-1.5, 1.5, 2)
        base = theta + rng.uniform(-0.02, 0.02, 2)  # e.g. the angles at the start of the step
        for n in (0, 1, 2, 5, 7):
            want = _fixed_point_libm(arm, prm, k, theta, n)
            got = ck.static_link_position_cs(
                arm.arm_id, prm, k[0], k[1], theta[0], theta[1], math.cos(theta[0]),
                math.sin(theta[0]), math.cos(theta[1]), math.sin(theta[1]), base[0], base[1],
                math.cos(base[0]), math.sin(base[0]), math.cos(base[1]), math.sin(base[1]), n,
                0.0)
            np.testing.assert_allclose(got[:2], want, rtol=0, atol=8 * ULP1)
            np.testing.assert_allclose(got[2:], [math.cos(got[0]), math.sin(got[0]),
                                                 math.cos(got[1]), math.sin(got[1])],
                                       rtol=0, atol=4 * ULP1)
    # and the thesis arm's n = 5 equals the numpy reference of control._laws
    robot = SimulationArm()
    theta = np.array([0.8, -0.4])
    got = ck.static_link_position(robot.arm_id, robot.kernel_params(), 5000.0, 5000.0,
                                  theta[0], theta[1], 5, 0.0)
    np.testing.assert_allclose(got, static_link_position(robot, theta, 5), rtol=0,
                               atol=4 * ULP1)


@pytest.mark.parametrize("arm", ARMS[:2], ids=IDS[:2])
@pytest.mark.parametrize("law, gravity, error_at, solver", [
    ("cartesian", "motor", "link", "fixed-point"),
    ("cartesian", "motor", "link", "newton"),
    ("cartesian", "plain", "motor", "fixed-point"),
    ("cartesian", "motor", "link-plain", "fixed-point"),
    ("joint-approximation", "motor", "link", "fixed-point"),
    ("joint", "motor", "link", "fixed-point"),
    ("gravity", "motor", "link", "fixed-point"),
])
def test_controller_with_a_nearby_base_equals_the_plain_controller(arm, law, gravity, error_at,
                                                                   solver):
    # controller_torque_cs with theta's own sines/cosines at a base 0.01 rad away
    # gives controller_torque (libm at theta) to round-off
    g = ImpedanceGains(stiffness_x=np.diag([3e4, 100.0, 500.0]),
                       damping_x=np.diag([1000.0, 25.0, 30.0]),
                       stiffness_theta=np.diag([900.0, 700.0]),
                       damping_theta=np.diag([60.0, 50.0]), inertia_scaling=0.0796)
    cfg = ControllerConfig(law=law, gravity=gravity, error_at=error_at, gravity_solver=solver,
                           gravity_iterations=5 if solver == "fixed-point" else 2, free=g)
    ctrl = cfg.kernel_params(1e-3)
    gn = g.flat()
    rng = np.random.default_rng(2)
    k1, k2 = arm.joint_stiffness
    b1, b2 = arm.rotor_inertia
    prm = arm.kernel_params()
    for _ in range(10):
        th1, th2, thd1, thd2 = rng.uniform(-1.2, 1.2, 4)
        tau1, tau2 = rng.uniform(-5, 5, 2)
        r = rng.normal(size=18)
        a1, a2 = th1 + 0.01, th2 - 0.007
        want = ck.controller_torque(arm.arm_id, prm, k1, k2, b1, b2, ctrl, gn, r, th1, th2,
                                    thd1, thd2, tau1, tau2)
        got = ck.controller_torque_cs(
            arm.arm_id, prm, k1, k2, b1, b2, ctrl, gn, r, th1, th2, thd1, thd2, tau1, tau2,
            math.cos(th1), math.sin(th1), math.cos(th2), math.sin(th2), a1, a2, math.cos(a1),
            math.sin(a1), math.cos(a2), math.sin(a2))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-11)


def test_fast_simulator_equals_the_libm_twin_on_the_sliding_scenario():
    # thesis-5.2-slide (fixed-point n = 5, continuous controller, 0.5 ms), first
    # 0.1 s, against the plain-Python twin (libm for every sine and cosine):
    # agreement to round-off, far tighter than test_simulation's 1e-8
    setup, init, refs = build_simulation(load_scenario("thesis-5.2-slide"))
    m = 201
    short = ReferenceInputs(t=refs.t[:m], x=refs.x[:m], xd=refs.xd[:m],
                            theta=refs.theta[:m], thetad=refs.thetad[:m],
                            thetadd=refs.thetadd[:m], q=refs.q[:m])
    init = dataclasses.replace(init, qd=np.array([0.3, -0.2]), thetad=np.array([0.3, -0.2]))
    a = simulate(setup, init, short).columns()
    b = simulate_python(setup, init, short).columns()
    for key in a:
        scale = max(float(np.abs(b[key]).max()), 1e-3)
        np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-11 * scale, err_msg=key)


@pytest.mark.parametrize("name", ["thesis-5.2-slide", "thesis-5.1"])
def test_time_loop_allocates_nothing(name):
    # numba runtime allocation counters: the same count for 10 and 2000 steps
    nrt = pytest.importorskip("numba.core.runtime._nrt_python")
    from numba.core.runtime import rtsys

    from impedance_pbd.simulation._kernel import simulate_kernel
    from impedance_pbd.simulation._runner import pack_inputs

    p = pack_inputs(*build_simulation(load_scenario(name)))

    def run(n):
        simulate_kernel(p["arm"], p["prm"], p["plant"], p["env"], p["ctrl"], p["gains"],
                        p["refs"], p["y0"], p["dt"], n)

    run(10)
    was = nrt.memsys_stats_enabled()
    nrt.memsys_enable_stats()
    try:
        counts = []
        for n in (10, 2000):
            s0 = rtsys.get_allocation_stats()
            run(n)
            s1 = rtsys.get_allocation_stats()
            counts.append((s1.alloc - s0.alloc, s1.free - s0.free))
    finally:
        if not was:
            nrt.memsys_disable_stats()
    assert counts[0] == counts[1]
    assert counts[0][0] > 0  # the counters do count (output and work arrays)
