"""Closed-loop simulation of an n-joint flexible-joint arm (compiled, or Pinocchio in a loop).

Plant (thesis (4.1)-(4.5) for n joints, :mod:`impedance_pbd.robots._flexible`):

* ``tau = K (theta - q) + D (thetad - qd)`` (joint torque, measured);
* ``qdd = ABA(q, qd, tau + J(q)^T (f_contact + f_hand))`` (Pinocchio's
  articulated-body algorithm, i.e. ``M^{-1} (tau + J^T f - C qd - g)``);
* ``thetadd = (tau_m - tau_f(thetad) - tau) / B``, ``|tau_m| <= tau_max``.

Controller: :func:`impedance_pbd.control.cartesian_input_n` around the torque
feedback (4.9), continuous (evaluated at every integrator stage) or sampled
(every ``control_period``, zero-order hold of ``tau_m``).  Contact: an
:class:`impedance_pbd.contact.Environment` (plane, Kelvin-Voigt or
Hunt-Crossley, friction).  Integrator: fixed-step Dormand-Prince (the
thesis's ode5), the tableau of :data:`impedance_pbd.simulation.DORMAND_PRINCE`.

Two engines compute the same trajectory (tests/test_nlink_kernel.py: 1e-9):
``engine="compiled"`` (default) runs the whole loop in numba over the chain
Pinocchio parses (:mod:`impedance_pbd.simulation._nlink_kernel`,
:mod:`impedance_pbd.robots._chain`); ``engine="pinocchio"`` is plain Python
around Pinocchio's C++ algorithms, the reference.  Their speeds are measured by
``benchmarks/bench_nlink.py``.  The thesis's 2-joint arms keep their own
compiled simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike

from impedance_pbd.contact import Environment, HuntCrossley
from impedance_pbd.control._cartesian_n import (
    CartesianGainsN,
    cartesian_input_n,
    motor_torque_n,
    static_link_position_n,
    task_potential_n,
)
from impedance_pbd.defaults import SAMPLE_TIME
from impedance_pbd.errors import InputError
from impedance_pbd.robots._flexible import motor_friction_n
from impedance_pbd.simulation._energy import environment_energy
from impedance_pbd.simulation._plant import HandGuide
from impedance_pbd.simulation._twin import DORMAND_PRINCE

if TYPE_CHECKING:
    from impedance_pbd.robots._urdf import UrdfArm

__all__ = ["NLinkSetup", "NLinkReferences", "NLinkResult", "simulate_nlink",
           "rest_state_nlink", "storage_function_nlink"]


@dataclass(frozen=True)
class NLinkSetup:
    """What an n-joint closed-loop run needs besides the references.

    Parameters
    ----------
    arm : UrdfArm
        With :class:`FlexibleJoints` attached.
    gains : CartesianGainsN
        Controller gains.
    environment : Environment, optional
        The surface (None: free space).
    law : {"cartesian", "gravity"}
        Cartesian impedance or zero-gravity mode (the demonstration).
    timing : {"sampled", "continuous"}
        1 kHz sampled controller with zero-order hold, or the law at every stage.
    dt : float
        Integration step, s.
    control_period : float
        Sampling period of the sampled controller, s (a multiple of ``dt``).
    hand : HandGuide, optional
        Virtual hand on the end-effector (its path in :class:`NLinkReferences`).
    gravity_iterations : int, optional
        Iterations of ``q_bar(theta)`` (None: to convergence).
    """

    arm: UrdfArm
    gains: CartesianGainsN = field(default_factory=CartesianGainsN)
    environment: Environment | None = None
    law: str = "cartesian"
    timing: str = "sampled"
    dt: float = SAMPLE_TIME
    control_period: float = SAMPLE_TIME
    hand: HandGuide | None = None
    gravity_iterations: int | None = None

    def __post_init__(self) -> None:
        if self.arm.joints is None:
            raise InputError("arm: expected flexible-joint data (FlexibleJoints) attached")
        if self.law not in ("cartesian", "gravity"):
            raise InputError(f"law: expected 'cartesian' or 'gravity', got {self.law!r}")
        if self.timing not in ("sampled", "continuous"):
            raise InputError(f"timing: expected 'sampled' or 'continuous', got {self.timing!r}")
        if not (self.dt > 0.0):
            raise InputError(f"dt: expected a number > 0, got {self.dt!r}")
        ratio = self.control_period / self.dt
        if self.timing == "sampled" and (ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6):
            raise InputError("control_period: expected a multiple of dt")


@dataclass(frozen=True)
class NLinkReferences:
    """Reference signals on the integration grid (``n_steps`` samples, step ``dt``).

    Parameters
    ----------
    x : array_like, shape (n_steps, 3)
        Cartesian reference position, m.
    xd : array_like, shape (n_steps, 3), optional
        Reference velocity, m/s (zero).
    rotation : array_like, shape (3, 3), optional
        Reference orientation (constant; needed with rotational gains).
    stiffness, damping : array_like, shape (n_steps, 3, 3), optional
        A K_x / D_x schedule (default: the gains').
    hand_position, hand_velocity : array_like, shape (n_steps, 3), optional
        The virtual hand's path (with ``setup.hand``), m and m/s.
    theta_null : array_like, shape (n,), optional
        Null-space rest configuration, rad.
    """

    x: np.ndarray
    xd: np.ndarray | None = None
    rotation: np.ndarray | None = None
    stiffness: np.ndarray | None = None
    damping: np.ndarray | None = None
    hand_position: np.ndarray | None = None
    hand_velocity: np.ndarray | None = None
    theta_null: np.ndarray | None = None

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 1:
            raise InputError(f"references x: expected shape (n_steps, 3), got {x.shape}")
        object.__setattr__(self, "x", x)
        n = x.shape[0]
        for k, shape in (("xd", (n, 3)), ("hand_position", (n, 3)), ("hand_velocity", (n, 3)),
                         ("stiffness", (n, 3, 3)), ("damping", (n, 3, 3)),
                         ("rotation", (3, 3))):
            v = getattr(self, k)
            if v is not None:
                v = np.asarray(v, dtype=np.float64)
                if v.shape != shape or not np.all(np.isfinite(v)):
                    raise InputError(f"references {k}: expected finite shape {shape}, "
                                     f"got {v.shape}")
                object.__setattr__(self, k, v)

    @property
    def n_steps(self) -> int:
        """Number of samples."""
        return int(self.x.shape[0])


@dataclass
class NLinkResult:
    """Time series of an n-joint run, one row per step (``n_steps`` samples).

    Attributes
    ----------
    t : ndarray, shape (n_steps,)
        s.
    q, qd, theta, thetad : ndarray, shape (n_steps, n)
        Link and motor positions (rad) and velocities (rad/s).
    tau, tau_m : ndarray, shape (n_steps, n)
        Joint and motor torques, N m.
    x, xd : ndarray, shape (n_steps, 3)
        End-effector position (m) and velocity (m/s) at q.
    rotation : ndarray, shape (n_steps, 3, 3)
        End-effector orientation at q.
    f_env : ndarray, shape (n_steps, 3)
        Force the end-effector exerts on the environment, N.
    f_n : ndarray, shape (n_steps,)
        Normal contact force, N.
    f_hand : ndarray, shape (n_steps, 3)
        Force of the virtual hand on the end-effector, N.
    wall_time : float
        Wall-clock seconds of the integration.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    theta: np.ndarray
    thetad: np.ndarray
    tau: np.ndarray
    tau_m: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    rotation: np.ndarray
    f_env: np.ndarray
    f_n: np.ndarray
    f_hand: np.ndarray
    wall_time: float = 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        span = float(self.t[-1] - self.t[0]) if self.t.size > 1 else 0.0
        return span / self.wall_time if self.wall_time > 0 else float("inf")


def rest_state_nlink(arm: UrdfArm, q: ArrayLike) -> np.ndarray:
    """State at rest with the links at ``q``: ``theta = q + K^{-1} g(q)`` (4.14).

    Parameters
    ----------
    arm : UrdfArm
    q : array_like, shape (n,)
        Link positions, rad.

    Returns
    -------
    y0 : ndarray, shape (4 n,)
        ``[q, qd = 0, theta, thetad = 0]``.
    """
    q = np.asarray(q, dtype=np.float64)
    n = arm.dof
    th = q + arm.gravity(q) / arm.joint_stiffness
    return np.concatenate([q, np.zeros(n), th, np.zeros(n)])


class _Loop:
    """The closed-loop derivative with Pinocchio's model and data bound once."""

    def __init__(self, setup: NLinkSetup, refs: NLinkReferences):
        arm = setup.arm
        self.setup, self.refs, self.arm = setup, refs, arm
        self.pin = arm._pin
        self.model, self.data = arm.model, arm.model.createData()
        self.fid = arm.frame_id
        self.n = arm.dof
        j = arm.joints
        assert j is not None  # NLinkSetup.__post_init__ rejects an arm without joints
        self.K, self.B, self.D = j.stiffness, j.rotor_inertia, j.damping
        self.joints = j
        self.friction = j.friction_active
        self.Bt = setup.gains.scaling_for(arm)
        self.limit = j.torque_limit
        env = setup.environment
        self.env = env if env is not None and env.law is not None else None
        if self.env is not None:  # the law's numbers, read once (contact_force checks them)
            law = self.env.law
            assert law is not None  # self.env is None when the law is
            self.c_point, self.c_normal = self.env.plane.point, self.env.plane.normal
            self.c_k, self.c_b = law.stiffness, law.damping
            self.c_e = float(getattr(law, "exponent", 1.0))
            self.c_hc = isinstance(law, HuntCrossley)
            self.c_uni = bool(law.unilateral)
            self.c_mu = self.env.friction.coefficient
            self.c_veps2 = self.env.friction.regularization_velocity ** 2
        self.hand = setup.hand
        self.LWA = self.pin.LOCAL_WORLD_ALIGNED

    def kinematics(self, q, qd):
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, q)
        oMf = pin.updateFramePlacement(self.model, self.data, self.fid)
        x = np.array(oMf.translation)
        J = None
        if self.env is not None or self.hand is not None:
            pin.computeJointJacobians(self.model, self.data, q)
            J = np.array(pin.getFrameJacobian(self.model, self.data, self.fid, self.LWA))[:3]
        return x, J, oMf

    def contact_force(self, x, xd):
        """Reaction on the end-effector (3,) N and normal force, N: ``Environment.force_on_robot``
        for one sample, inlined (tests/test_nlink.py checks the two agree)."""
        n = self.c_normal
        delta = float((self.c_point - x) @ n)
        if delta < 0.0:
            return np.zeros(3), 0.0
        vn = float(xd @ n)
        de = delta ** self.c_e if self.c_hc else delta
        fn = self.c_k * de - self.c_b * de * vn if self.c_hc else self.c_k * delta - self.c_b * vn
        if self.c_uni and fn < 0.0:
            fn = 0.0
        f = fn * n
        if self.c_mu > 0.0:
            vt = xd - vn * n
            f = f - (self.c_mu * fn / np.sqrt(vt @ vt + self.c_veps2)) * vt
        return f, fn

    def external(self, k: int, c: float, x, J, qd):
        """Contact and hand forces on the end-effector (3,), N."""
        f_c = np.zeros(3)
        f_h = np.zeros(3)
        if J is None:
            return f_c, f_h, x, np.zeros(3)
        xd = J @ qd
        env = self.env
        if env is not None:
            f_c = self.contact_force(x, xd)[0]
        if self.hand is not None:
            r = self.refs
            assert r.hand_position is not None  # simulate_nlink requires it with a hand
            hp = r.hand_position[k] if c == 0.0 or k + 1 >= r.n_steps else (
                r.hand_position[k] + c * (r.hand_position[k + 1] - r.hand_position[k]))
            hv = np.zeros(3) if r.hand_velocity is None else r.hand_velocity[k]
            f_h = self.hand.stiffness @ (hp - x) + self.hand.damping @ (hv - xd)
        return f_c, f_h, x, xd

    def control(self, k: int, c: float, th, thd, tau):
        r = self.refs
        kk = min(k + 1, r.n_steps - 1)
        x_ref = r.x[k] + c * (r.x[kk] - r.x[k])
        xd_ref = None if r.xd is None else r.xd[k] + c * (r.xd[kk] - r.xd[k])
        Kx = None if r.stiffness is None else r.stiffness[k] + c * (r.stiffness[kk]
                                                                     - r.stiffness[k])
        Dx = None if r.damping is None else r.damping[k] + c * (r.damping[kk] - r.damping[k])
        u, _ = cartesian_input_n(self.arm, self.setup.gains, th, thd, x_ref, xd_ref,
                                 r.rotation, r.theta_null, self.setup.law,
                                 self.setup.gravity_iterations, Kx, Dx)
        tau_m = motor_torque_n(self.B, self.Bt, u, tau)
        return np.clip(tau_m, -self.limit, self.limit)

    def derivative(self, k: int, c: float, y, held):
        n = self.n
        q, qd, th, thd = y[:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:]
        tau = self.K * (th - q) + self.D * (thd - qd)
        x, J, _ = self.kinematics(q, qd)
        f_c, f_h, _, _ = self.external(k, c, x, J, qd)
        tau_link = tau if J is None else tau + J.T @ (f_c + f_h)
        qdd = np.array(self.pin.aba(self.model, self.data, q, qd, tau_link))
        tau_m = held if held is not None else self.control(k, c, th, thd, tau)
        fr = motor_friction_n(self.joints, thd) if self.friction else 0.0
        thdd = (tau_m - fr - tau) / self.B
        return np.concatenate([qd, qdd, thd, thdd]), tau, tau_m


def simulate_nlink(setup: NLinkSetup, refs: NLinkReferences, y0: ArrayLike | None = None,
                   engine: str = "compiled") -> NLinkResult:
    """Simulate the n-joint flexible-joint arm in closed loop.

    Parameters
    ----------
    setup : NLinkSetup
    refs : NLinkReferences
        ``n_steps`` samples on the grid ``k dt``.
    y0 : array_like, shape (4 n,), optional
        Initial ``[q, qd, theta, thetad]``; default the rest state
        (:func:`rest_state_nlink`) at the arm's ``home``.
    engine : {"compiled", "pinocchio"}
        The numba kernel (revolute serial chains) or Pinocchio in a numpy loop.

    Returns
    -------
    NLinkResult
    """
    import time

    if engine not in ("compiled", "pinocchio"):
        raise InputError(f"engine: expected 'compiled' or 'pinocchio', got {engine!r}")

    arm = setup.arm
    n = arm.dof
    if y0 is None:
        home = getattr(arm, "home", None)
        if home is None:
            raise InputError("y0: expected an initial state (the arm has no home pose)")
        y0 = rest_state_nlink(arm, home)
    y = np.asarray(y0, dtype=np.float64).copy()
    if y.shape != (4 * n,):
        raise InputError(f"y0: expected shape ({4 * n},), got {y.shape}")
    if setup.hand is not None and refs.hand_position is None:
        raise InputError("references hand_position: expected the hand's path with a hand")
    if engine == "compiled":
        return _simulate_compiled(setup, refs, y)
    loop = _Loop(setup, refs)
    N, dt = refs.n_steps, setup.dt
    ratio = max(1, int(round(setup.control_period / dt)))
    sampled = setup.timing == "sampled"
    c_, a_, b_ = DORMAND_PRINCE["c"], DORMAND_PRINCE["a"], DORMAND_PRINCE["b"]
    a_ = [np.asarray(row, dtype=np.float64) for row in a_]
    out = {k: np.zeros((N, n)) for k in ("q", "qd", "theta", "thetad", "tau", "tau_m")}
    for key in ("x", "xd", "f_env", "f_hand"):
        out[key] = np.zeros((N, 3))
    rot = np.zeros((N, 3, 3))
    f_n = np.zeros(N)
    held = None
    t0 = time.perf_counter()
    for k in range(N):
        q, qd = y[:n], y[n:2 * n]
        if sampled and k % ratio == 0:
            tau_meas = loop.K * (y[2 * n:3 * n] - q) + loop.D * (y[3 * n:] - qd)
            held = loop.control(k, 0.0, y[2 * n:3 * n], y[3 * n:], tau_meas)
        k1, tau, tau_m = loop.derivative(k, 0.0, y, held if sampled else None)
        x, J, oMf = loop.kinematics(q, qd)
        rot[k] = oMf.rotation
        f_c, f_h, _, xd = loop.external(k, 0.0, x, J, qd)
        out["q"][k], out["qd"][k] = q, qd
        out["theta"][k], out["thetad"][k] = y[2 * n:3 * n], y[3 * n:]
        out["tau"][k], out["tau_m"][k] = tau, tau_m
        out["x"][k], out["xd"][k] = x, (xd if J is not None else arm.jacobian(q) @ qd)
        out["f_env"][k], out["f_hand"][k] = -f_c, f_h
        if loop.env is not None:
            f_n[k] = loop.contact_force(x, out["xd"][k])[1]
        if k == N - 1:
            break
        ks = [k1]
        for i in range(1, 6):
            yi = y + dt * sum(a_[i][j] * ks[j] for j in range(i))
            ks.append(loop.derivative(k, float(c_[i]), yi, held if sampled else None)[0])
        y = y + dt * sum(b_[i] * ks[i] for i in range(6))
        if not np.all(np.isfinite(y)):
            raise InputError(f"simulate_nlink: the state diverged at t = {(k + 1) * dt:.4f} s "
                             f"(step too large for the stiffest mode?)")
    wall = time.perf_counter() - t0
    return NLinkResult(t=np.arange(N) * dt, rotation=rot, f_n=f_n, wall_time=wall, **out)


def _compiled_inputs(setup: NLinkSetup, refs: NLinkReferences):
    """The kernel's packed arguments (one numba specialisation: fixed types and ranks)."""
    from impedance_pbd.robots._chain import chain_from_arm
    from impedance_pbd.simulation._nlink_kernel import FLAG_INDEX

    arm, gains = setup.arm, setup.gains
    n = arm.dof
    j = arm.joints
    assert j is not None  # NLinkSetup checks that the arm has flexible joints
    cache = getattr(arm, "_compiled_chain", None)
    if cache is None:
        cache = chain_from_arm(arm)
        setattr(arm, "_compiled_chain", cache)  # noqa: B010  # parsed once per arm
    one = np.ones(n)
    jp = np.array([j.stiffness * one, j.damping * one, j.rotor_inertia * one,
                   j.rotor_inertia / gains.scaling_for(arm), j.torque_limit * one,
                   j.viscous_friction * one, j.coulomb_friction * one,
                   j.smoothing_velocity * one, one / j.stiffness], dtype=np.float64)
    hand = setup.hand
    g33 = np.array([gains.stiffness, gains.damping, gains.rotational_stiffness,
                    gains.rotational_damping,
                    hand.stiffness if hand is not None else np.zeros((3, 3)),
                    hand.damping if hand is not None else np.zeros((3, 3))], dtype=np.float64)
    thn = np.zeros(n) if refs.theta_null is None else np.asarray(refs.theta_null, float) * one
    gn = np.array([gains.nullspace_stiffness * one, gains.nullspace_damping * one, thn])
    env = setup.environment
    env = env if env is not None and env.law is not None else None
    ep = np.zeros(11)
    fl = np.zeros(len(FLAG_INDEX), dtype=np.int64)
    if env is not None:
        law = env.law
        assert law is not None  # env is None without a law (above)
        ep[:3], ep[3:6] = env.plane.point, env.plane.normal
        ep[6], ep[7] = law.stiffness, law.damping
        ep[8] = float(getattr(law, "exponent", 1.0))
        ep[9] = env.friction.coefficient
        ep[10] = env.friction.regularization_velocity ** 2
        fl[FLAG_INDEX["env"]] = 1
        fl[FLAG_INDEX["hunt_crossley"]] = int(isinstance(law, HuntCrossley))
        fl[FLAG_INDEX["unilateral"]] = int(bool(law.unilateral))
    if gains.orientation and setup.law == "cartesian" and refs.rotation is None:
        raise InputError("R_ref: expected a reference orientation with rotational gains")
    if gains._null_k and setup.law == "cartesian" and refs.theta_null is None:
        raise InputError("theta_null: expected a null-space rest configuration")
    flags = {"cartesian": setup.law == "cartesian", "sampled": setup.timing == "sampled",
             "ratio": max(1, int(round(setup.control_period / setup.dt))),
             "iterations": -1 if setup.gravity_iterations is None
             else int(setup.gravity_iterations),
             "orientation": gains.orientation, "nullspace": gains.nullspace,
             "null_k": gains._null_k, "hand": hand is not None,
             "has_xd": refs.xd is not None, "has_stiffness": refs.stiffness is not None,
             "has_damping": refs.damping is not None,
             "has_hand_velocity": refs.hand_velocity is not None,
             "friction": bool(j.friction_active)}
    for k, v in flags.items():
        fl[FLAG_INDEX[k]] = int(v)
    d3, d33 = np.zeros((1, 3)), np.zeros((1, 3, 3))

    def arr(v, dummy):
        return dummy if v is None else np.ascontiguousarray(v, dtype=np.float64)

    return (cache, n, fl, jp, g33, gn, ep, np.ascontiguousarray(refs.x), arr(refs.xd, d3),
            arr(refs.stiffness, d33), arr(refs.damping, d33),
            np.eye(3) if refs.rotation is None else arr(refs.rotation, None),
            arr(refs.hand_position, d3), arr(refs.hand_velocity, d3))


def _simulate_compiled(setup: NLinkSetup, refs: NLinkReferences, y: np.ndarray) -> NLinkResult:
    import time

    from impedance_pbd.simulation._nlink_kernel import run_nlink_kernel

    args = _compiled_inputs(setup, refs)
    n, N, dt = setup.arm.dof, refs.n_steps, float(setup.dt)
    ca = np.zeros((6, 6))
    for i, row in enumerate(DORMAND_PRINCE["a"]):
        ca[i, :len(row)] = row
    cb = np.array([DORMAND_PRINCE["b"], DORMAND_PRINCE["c"]], dtype=np.float64)
    out_n, out_3 = np.zeros((6, N, n)), np.zeros((4, N, 3))
    rot, f_n = np.zeros((N, 3, 3)), np.zeros(N)
    t0 = time.perf_counter()
    status = run_nlink_kernel(*args, y, dt, ca, cb, out_n, out_3, rot, f_n)
    wall = time.perf_counter() - t0
    if status >= 0:
        raise InputError(f"simulate_nlink: the state diverged at t = {status * dt:.4f} s "
                         f"(step too large for the stiffest mode?)")
    return NLinkResult(t=np.arange(N) * dt, q=out_n[0], qd=out_n[1], theta=out_n[2],
                       thetad=out_n[3], tau=out_n[4], tau_m=out_n[5], x=out_3[0], xd=out_3[1],
                       rotation=rot, f_env=out_3[2], f_n=f_n, f_hand=out_3[3],
                       wall_time=wall)


def storage_function_nlink(setup: NLinkSetup, refs: NLinkReferences,
                           result: NLinkResult) -> dict[str, np.ndarray]:
    """Storage function of the n-joint closed loop for a constant setpoint, J.

    ``V = 1/2 qd^T M qd + V_g(q) + U_E + 1/2 thd^T B_th thd
    + 1/2 (theta - q)^T K (theta - q) + U_c(q_bar(theta)) - Vbar_g(theta)``
    with the task springs' potential ``U_c`` (:func:`task_potential_n`) and
    ``Vbar_g = V_g(q_bar) + 1/2 g(q_bar)^T K^{-1} g(q_bar)``, whose gradient is
    ``g(q_bar(theta))`` (docs/theory.md §4.2, for n joints).  With the
    continuous controller ``dV/dt = -(losses) <= 0``; with every damping zero
    ``V`` is conserved (the null-space stiffness, not a gradient, must be zero).

    Parameters
    ----------
    setup : NLinkSetup
    refs : NLinkReferences
        Constant setpoint (the first sample's is used).
    result : NLinkResult

    Returns
    -------
    dict of ndarray, shape (n_steps,)
        ``link_kinetic``, ``link_gravity``, ``environment``, ``motor_kinetic``,
        ``spring``, ``controller``, ``compensation`` and ``total``.
    """
    arm, gains = setup.arm, setup.gains
    if np.any(gains.nullspace_stiffness):
        raise InputError("storage_function_nlink: the null-space stiffness has no potential")
    K = arm.joint_stiffness
    Bt = gains.scaling_for(arm)
    N = result.t.size
    out = {k: np.zeros(N) for k in ("link_kinetic", "link_gravity", "environment",
                                    "motor_kinetic", "spring", "controller", "compensation")}
    env = setup.environment
    for i in range(N):
        q, qd, th, thd = result.q[i], result.qd[i], result.theta[i], result.thetad[i]
        out["link_kinetic"][i] = 0.5 * qd @ arm.mass_matrix(q) @ qd
        out["link_gravity"][i] = arm.potential_energy(q)
        if env is not None:
            out["environment"][i] = environment_energy(env, result.x[i])
        out["motor_kinetic"][i] = 0.5 * thd @ (Bt * thd)
        out["spring"][i] = 0.5 * (th - q) @ (K * (th - q))
        if setup.law == "cartesian":
            out["controller"][i] = task_potential_n(arm, gains, th, refs.x[0], refs.rotation,
                                                    setup.gravity_iterations)
        qb = static_link_position_n(arm, th, setup.gravity_iterations)
        gb = arm.gravity(qb)
        out["compensation"][i] = -(arm.potential_energy(qb) + 0.5 * gb @ (gb / K))
    out["total"] = cast(np.ndarray, sum(out[k] for k in list(out)))
    return out
