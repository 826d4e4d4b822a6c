"""The compiled chain dynamics and n-joint simulator against Pinocchio.

Truth is Pinocchio (its CRBA, RNEA, ABA, frame kinematics, gravity
derivatives) on the Panda and on a UR5 (another serial arm from
example-robot-data), and the Pinocchio-in-the-loop simulator
(``engine="pinocchio"``), which evaluates the same closed loop with
Pinocchio's algorithms: the compiled trajectory must agree to 1e-9.
"""

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from impedance_pbd.contact import (  # noqa: E402
    CoulombFriction,
    Environment,
    HuntCrossley,
    KelvinVoigt,
    Plane,
)
from impedance_pbd.control import CartesianGainsN  # noqa: E402
from impedance_pbd.robots import UrdfArm, panda  # noqa: E402
from impedance_pbd.robots._chain import ChainDynamics  # noqa: E402
from impedance_pbd.robots._panda import example_robot_data_file  # noqa: E402
from impedance_pbd.simulation import (  # noqa: E402
    HandGuide,
    NLinkReferences,
    NLinkSetup,
    simulate_nlink,
)


@pytest.fixture(scope="module")
def arm():
    return panda()


@pytest.fixture(scope="module")
def ur5():
    return UrdfArm(example_robot_data_file("ur_description/urdf/ur5_robot.urdf"), "tool0")


@pytest.mark.parametrize("which", ["panda", "ur5"])
def test_chain_dynamics_equal_pinocchio(which, arm, ur5):
    a = arm if which == "panda" else ur5
    cd = ChainDynamics(a)
    rng = np.random.default_rng(3)
    n = a.dof
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, n)
        qd, qdd, tau = rng.normal(0, 1.5, n), rng.normal(0, 3, n), rng.normal(0, 20, n)
        x, R = a.end_effector_pose(q)
        xc, Rc = cd.pose(q)
        np.testing.assert_allclose(xc, x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(Rc, R, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cd.jacobian(q), a.geometric_jacobian(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(cd.mass_matrix(q), a.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(cd.gravity(q), a.gravity(q), rtol=0, atol=1e-10)
        np.testing.assert_allclose(cd.gravity_jacobian(q), a.gravity_jacobian(q), rtol=0,
                                   atol=1e-10)
        np.testing.assert_allclose(cd.rnea(q, qd, qdd),
                                   np.array(pin.rnea(a.model, a.data, q, qd, qdd)), rtol=0,
                                   atol=1e-10)
        # C(q, qd) qd = RNEA(q, qd, 0) - g
        np.testing.assert_allclose(cd.rnea(q, qd, np.zeros(n)) - cd.gravity(q),
                                   a.velocity_product(q, qd), rtol=0, atol=1e-10)
        # ABA: relative to the size of the accelerations (M is ill-conditioned at the wrist)
        qa = a.forward_dynamics(q, qd, tau)
        for fd in (cd.forward_dynamics, cd.aba):  # CRBA + Cholesky, articulated-body
            np.testing.assert_allclose(fd(q, qd, tau), qa, rtol=0,
                                       atol=1e-12 * max(1.0, np.abs(qa).max()))


def _compare(setup, refs, steps_tol=1e-9):
    rc = simulate_nlink(setup, refs)
    rp = simulate_nlink(setup, refs, engine="pinocchio")
    for k in ("q", "qd", "theta", "thetad", "x", "xd", "rotation"):
        np.testing.assert_allclose(getattr(rc, k), getattr(rp, k), rtol=0, atol=steps_tol,
                                   err_msg=k)
    for k in ("tau", "tau_m", "f_env", "f_n", "f_hand"):  # newtons: 1e-9 of their scale
        scale = max(1.0, np.abs(getattr(rp, k)).max())
        np.testing.assert_allclose(getattr(rc, k), getattr(rp, k), rtol=0,
                                   atol=steps_tol * scale, err_msg=k)
    return rc, rp


def test_compiled_press_equals_pinocchio_loop(arm):
    """Panda press: 6-D law with null space, 1 kHz sampled, Kelvin-Voigt table."""
    x0, R0 = arm.end_effector_pose(arm.home)
    gains = CartesianGainsN(stiffness=2000.0, damping=80.0, rotational_stiffness=50.0,
                            rotational_damping=5.0, nullspace_stiffness=2.0,
                            nullspace_damping=1.0)
    env = Environment(Plane(point=x0 - [0, 0, 0.004], normal=[0, 0, 1]),
                      KelvinVoigt(1e4, 50.0))
    n = 151
    ramp = np.linspace(0.0, 1.0, n)[:, None]
    refs = NLinkReferences(x=x0 - ramp * [0.0, 0.0, 0.01], xd=np.tile([0, 0, -0.066], (n, 1)),
                           rotation=R0, theta_null=arm.home)
    rc, _ = _compare(NLinkSetup(arm, gains, env, dt=1e-3), refs)
    assert rc.f_n.max() > 5.0  # the press reaches the table


def test_compiled_continuous_hand_friction_equals_pinocchio_loop(arm):
    """Zero-gravity demonstration with the hand on a Hunt-Crossley table with Coulomb
    friction, motor friction on; and the continuous Cartesian law with a K/D schedule."""
    from dataclasses import replace

    j = arm.joints
    fric = replace(j, viscous_friction=0.5 * np.ones(7), coulomb_friction=0.8 * np.ones(7),
                   smoothing_velocity=0.01 * np.ones(7))
    a2 = panda()
    a2.attach_joints(fric)
    x0, R0 = a2.end_effector_pose(a2.home)
    env = Environment(Plane(point=x0 - [0, 0, 0.002], normal=[0, 0.0, 1.0]),
                      HuntCrossley(2e4, 0.3, exponent=1.2), CoulombFriction(0.3, 0.01))
    n = 121
    t = np.arange(n) * 1e-3
    hp = x0 + np.column_stack([0.05 * t, 0 * t, -0.01 - 0 * t])
    hand = HandGuide(300.0 * np.eye(3), 20.0 * np.eye(3))
    gains = CartesianGainsN(stiffness=0.0, damping=0.0, rotational_stiffness=100.0,
                            rotational_damping=6.0, nullspace_damping=0.5)
    refs = NLinkReferences(x=np.tile(x0, (n, 1)), rotation=R0, hand_position=hp,
                           hand_velocity=np.gradient(hp, 1e-3, axis=0))
    _compare(NLinkSetup(a2, gains, env, hand=hand), refs)
    Ks = np.array([np.diag([1500.0, 1500.0, 300.0 + 2000 * s]) for s in t / t[-1]])
    refs = NLinkReferences(x=np.tile(x0 - [0, 0, 0.005], (n, 1)), rotation=R0, stiffness=Ks,
                           damping=np.sqrt(Ks) * 2.0)
    gains = CartesianGainsN(stiffness=1000.0, damping=60.0, rotational_stiffness=40.0,
                            rotational_damping=4.0, inertia_scaling=0.05)
    _compare(NLinkSetup(a2, gains, env, timing="continuous", gravity_iterations=5), refs)


def test_kernel_cache_keyed_on_chain_source(tmp_path):
    """numba stamps a cache with its own file's hash only; the n-joint kernel's cache is
    stamped with the chain's source too, so an edit of robots/_chain.py (compiled into
    the kernel) invalidates it (no compilation here: the stamps are compared)."""
    import os

    from impedance_pbd.robots import _chain
    from impedance_pbd.simulation import _nlink_kernel as K
    from impedance_pbd.simulation._nlink_cache import key_cache_on, sources_stamp

    for f in (K._steps, K._control, K.run_nlink_kernel, K._lu_factor):
        loc = f._cache._impl.locator
        assert type(loc).__name__.startswith("Keyed"), type(loc)
        own, deps = loc.get_source_stamp()
        assert deps == sources_stamp((os.path.realpath(_chain.__file__),))
    # another module's functions keep numba's own locator
    assert not type(_chain.chain_aba._cache._impl.locator).__name__.startswith("Keyed")
    # a locator keyed on a scratch dependency: its stamp follows the file's content
    from numba import njit

    owner, dep = tmp_path / "owner_mod.py", tmp_path / "dep.py"
    owner.write_text("def f(x):\n    return x + 1\n")
    dep.write_text("a = 1\n")
    assert key_cache_on(str(owner), (str(dep),))
    ns: dict = {}
    exec(compile(owner.read_text(), str(owner), "exec"), ns)
    loc = njit(cache=True)(ns["f"])._cache._impl.locator
    before = loc.get_source_stamp()
    dep.write_text("a = 2  # edited\n")
    os.utime(dep, (1.0, 1.0))  # a new time stamp even on a coarse clock
    after = loc.get_source_stamp()
    assert before[0] == after[0] and before[1] != after[1]
