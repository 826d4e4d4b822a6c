"""Contact logs from MuJoCo: an independent cross-validation set (issue 7).

A probe -- a sphere of radius :data:`RADIUS` and mass :data:`MASS` on three
world-aligned slide joints, gravity off -- is pulled by a Cartesian
spring-damper "hand" towards a minimum-jerk reference through waypoints: it
approaches a plane, presses into it, optionally slides along it at constant
commanded depth, and retracts.  MuJoCo (not this project) computes the contact.

Contact model.  MuJoCo's soft contact is made exactly linear: ``solimp`` is flat
(``dmin = dmax = d``, so the impedance does not depend on the penetration) and
``solref`` is given in its direct form ``(-k_s, -b_s)``.  For a single contact
on a body of mass ``m`` the normal force is then

    f = m d / (1 - d) * (d K p + B p' + p''),  K = k_s / d^2,  B = b_s / d,

with ``p`` the penetration: a linear spring ``m k_s / (1 - d)``, a damper
``m b_s / (1 - d)`` and a virtual contact mass ``m d / (1 - d)``.  The nominal
values below are only used to choose ``solref``; the *truth* reported with
every log is measured on MuJoCo itself (:func:`calibrate`: a quasi-static press
to several depths, the force read with ``mj_contactForce`` and the penetration
from the contact's ``dist``, ``k = dF/d(depth)`` by least squares).  Friction
(when present) is Coulomb on an elliptic cone with the no-slip post-solver, so
that the friction force is exact Coulomb and the normal law stays linear.

Log convention (the project's, README "File formats"): columns ``t,x,y,z`` are
the sphere *centre* in the base (world) frame, m; ``fx,fy,fz`` are the force
the probe applies *to the environment*, N, i.e. minus the contact force MuJoCo
applies to the probe.  Since the logged point is the centre, the truth surface
offset is the one the centre sees: ``n . (point on the plane) + RADIUS``.

Truth (:class:`ProbeTruth`): contact start / end = first / last logged sample
with a non-zero contact force reported by MuJoCo (before noise is added);
normal and surface offset from the model's plane geom; stiffness from
:func:`calibrate`; ``mu`` from the model; the noise levels that were added.

Cases (:data:`CASES`), each ~5-6 s, simulated at 0.5 ms and logged at 1 kHz
(one at 500 Hz), seeded and deterministic:

``press_flat``   pure press on a horizontal plane, 1000 N/m
``slide_flat``   press, slide 40 mm along x at constant commanded depth, retract
``tilted``       plane tilted 25 deg about y, press + slide along the plane
``soft``         200 N/m surface, press + slide
``stiff``        10 000 N/m surface, press + slide
``friction``     Coulomb mu = 0.4 (elliptic cone, no-slip solver), press + slide
``noisy``        press, with 0.05 N white F/T noise per axis and 0.05 mm position
                 quantisation added to the log
``slide_500hz``  ``slide_flat`` logged at 500 Hz

Use :func:`case` (cached per session) or :func:`simulate` directly.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from impedance_pbd.logs import DemonstrationLog

__all__ = [
    "PLANE_POINT",
    "RADIUS",
    "MASS",
    "IMPEDANCE",
    "TIMESTEP",
    "ProbeCase",
    "ProbeTruth",
    "CASES",
    "build_model",
    "nominal_stiffness",
    "calibrate",
    "simulate",
    "case",
    "contact_force_world",
]

PLANE_POINT = (0.25, 0.0, -0.40)  # m, a point of the plane (base frame)
RADIUS = 0.01  # m, probe sphere
MASS = 0.2  # kg, probe
IMPEDANCE = 0.5  # solimp dmin = dmax (flat impedance d)
TIMESTEP = 5e-4  # s, MuJoCo integration step
HAND_STIFFNESS = 400.0  # N/m
HAND_DAMPING = 25.0  # N s/m
CONTACT_DAMPING = 10.0  # N s/m, nominal environment damping
TARGET_FORCE = 6.0  # N, steady pressing force the hand aims at


@dataclass(frozen=True)
class ProbeCase:
    """One simulated demonstration.

    Attributes
    ----------
    name : str
    stiffness : float
        Nominal surface stiffness, N/m (sets ``solref``; the truth is calibrated).
    tilt_deg : float
        Rotation of the plane about the world y axis, deg.
    slide : float
        Distance slid along the plane's tangent (in the xz plane), m; 0 = pure press.
    mu : float or None
        Coulomb friction coefficient; None = frictionless (condim 1).
    force_noise : float
        Standard deviation of white noise added to each force component, N.
    position_quantum : float
        Quantisation step of the logged position, m (0 = none).
    log_every : int
        Log every ``log_every``-th simulation step (2 -> 1 kHz, 4 -> 500 Hz).
    seed : int
    """

    name: str
    stiffness: float = 1000.0
    tilt_deg: float = 0.0
    slide: float = 0.0
    mu: float | None = None
    force_noise: float = 0.0
    position_quantum: float = 0.0
    log_every: int = 2
    seed: int = 0


@dataclass(frozen=True)
class ProbeTruth:
    """What MuJoCo says about a case (see the module docstring).

    Attributes
    ----------
    contact_start, contact_end : float
        First / last logged sample with a non-zero contact force, s.
    n_contacts : int
        Number of separate intervals of non-zero contact force.
    normal : ndarray, shape (3,)
        Outward unit normal of the plane, base frame.
    surface_offset : float
        ``normal . point`` of the surface the logged point (the sphere centre)
        touches: plane offset + RADIUS, m.
    stiffness : float
        Normal contact stiffness from :func:`calibrate`, N/m.
    nominal_stiffness : float
        The value implied by ``solref``, ``solimp`` and the mass, N/m.
    mu : float or None
    force_noise : float
        N (per axis standard deviation added to the log).
    position_quantum : float
        m.
    sample_time : float
        s.
    calibration : dict
        The full output of :func:`calibrate` (depths, forces, fit residual).
    """

    contact_start: float
    contact_end: float
    n_contacts: int
    normal: np.ndarray
    surface_offset: float
    stiffness: float
    nominal_stiffness: float
    mu: float | None
    force_noise: float
    position_quantum: float
    sample_time: float
    calibration: dict = field(default_factory=dict, compare=False)


CASES: dict[str, ProbeCase] = {
    c.name: c
    for c in (
        ProbeCase("press_flat", seed=1),
        ProbeCase("slide_flat", slide=0.04, seed=2),
        ProbeCase("tilted", tilt_deg=25.0, slide=0.04, seed=3),
        ProbeCase("soft", stiffness=200.0, slide=0.04, seed=4),
        ProbeCase("stiff", stiffness=10_000.0, slide=0.04, seed=5),
        ProbeCase("friction", mu=0.4, slide=0.04, seed=6),
        ProbeCase("noisy", force_noise=0.05, position_quantum=5e-5, seed=7),
        ProbeCase("slide_500hz", slide=0.04, log_every=4, seed=8),
    )
}


def _solref(stiffness: float, damping: float) -> tuple[float, float]:
    """Direct-form solref giving spring ``stiffness`` and damper ``damping`` (N/m, N s/m)."""
    scale = (1.0 - IMPEDANCE) / MASS
    return (-stiffness * scale, -damping * scale)


def nominal_stiffness(model: mujoco.MjModel) -> float:
    """Normal stiffness implied by the model's contact parameters, N/m.

    ``m k_s / (1 - d)`` with ``k_s = -solref[0]`` of the plane (see the module
    docstring); independent of :func:`calibrate`.
    """
    g = model.geom("plane").id
    k_s = -float(model.geom_solref[g, 0])
    d = float(model.geom_solimp[g, 1])
    return MASS * k_s / (1.0 - d)


def build_model(stiffness: float, tilt_deg: float = 0.0, mu: float | None = None,
                start: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> mujoco.MjModel:
    """MJCF model of the probe on slide joints above a plane through :data:`PLANE_POINT`.

    Parameters
    ----------
    stiffness : float
        Nominal normal stiffness, N/m.
    tilt_deg : float
        Plane rotation about world y, deg (outward normal ``(sin, 0, cos)``).
    mu : float or None
        Coulomb friction; None = frictionless (condim 1).
    start : 3 floats
        Initial centre of the sphere, m.
    """
    k_s, b_s = _solref(stiffness, CONTACT_DAMPING)
    d = IMPEDANCE
    half = math.radians(tilt_deg) / 2.0
    quat = f"{math.cos(half):.17g} 0 {math.sin(half):.17g} 0"
    condim = 1 if mu is None else 3
    plane_pos = " ".join(f"{c:.17g}" for c in PLANE_POINT)
    friction = f"{0.0 if mu is None else mu:.17g} 0 0"
    option = (f'<option timestep="{TIMESTEP}" gravity="0 0 0" integrator="Euler" '
              f'cone="elliptic" noslip_iterations="{0 if mu is None else 50}" '
              'tolerance="1e-12" iterations="200"/>')
    xml = f"""
<mujoco model="probe">
  {option}
  <worldbody>
    <geom name="plane" type="plane" size="0 0 1" pos="{plane_pos}" quat="{quat}"
          condim="{condim}" friction="{friction}" priority="1"
          solref="{k_s:.17g} {b_s:.17g}" solimp="{d} {d} 0.001 0.5 2" margin="0"/>
    <body name="probe" pos="{start[0]:.17g} {start[1]:.17g} {start[2]:.17g}">
      <joint name="jx" type="slide" axis="1 0 0"/>
      <joint name="jy" type="slide" axis="0 1 0"/>
      <joint name="jz" type="slide" axis="0 0 1"/>
      <geom name="ball" type="sphere" size="{RADIUS}" mass="{MASS}" condim="{condim}"
            friction="{friction}"/>
    </body>
  </worldbody>
</mujoco>
"""
    return mujoco.MjModel.from_xml_string(xml)


def _plane_frame(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Outward normal, in-plane tangent (in the xz plane) and a point of the plane."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    g = model.geom("plane").id
    R = data.geom_xmat[g].reshape(3, 3)
    n = R[:, 2].copy()
    tangent = R[:, 0].copy()
    return n, tangent, data.geom_xpos[g].copy()


def contact_force_world(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, float]:
    """Total contact force on the probe (world frame, N) and the smallest contact dist (m).

    Uses ``mj_contactForce`` (contact frame) rotated by the contact frame; the
    sign is chosen so that the result acts on the probe's geom.
    """
    ball = model.geom("ball").id
    total = np.zeros(3)
    dist = math.inf
    buf = np.zeros(6)
    for i in range(data.ncon):
        con = data.contact[i]
        mujoco.mj_contactForce(model, data, i, buf)
        frame = con.frame.reshape(3, 3)  # rows: normal, tangent1, tangent2
        f = frame.T @ buf[:3]  # force of geom1 on geom2, world frame
        total += f if con.geom2 == ball else -f
        dist = min(dist, float(con.dist))
    return total, dist


def _min_jerk(waypoints: list[tuple[float, np.ndarray]], t: np.ndarray) -> tuple[np.ndarray,
                                                                                np.ndarray]:
    """Rest-to-rest minimum-jerk reference through ``(duration, point)`` waypoints."""
    pos = np.empty((t.size, 3))
    vel = np.zeros((t.size, 3))
    t0 = 0.0
    prev = waypoints[0][1]
    pos[:] = prev
    for dur, pt in waypoints[1:]:
        sel = (t >= t0) & (t < t0 + dur)
        s = (t[sel] - t0) / dur
        h = 10 * s**3 - 15 * s**4 + 6 * s**5
        hd = (30 * s**2 - 60 * s**3 + 30 * s**4) / dur
        pos[sel] = prev + h[:, None] * (pt - prev)
        vel[sel] = hd[:, None] * (pt - prev)
        pos[t >= t0 + dur] = pt
        t0 += dur
        prev = pt
    return pos, vel


def _run_hand(model: mujoco.MjModel, ref_pos: np.ndarray, ref_vel: np.ndarray,
              stiffness: float = HAND_STIFFNESS, damping: float = HAND_DAMPING
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simulate with the hand; per step the centre, the contact force on the probe, dist."""
    data = mujoco.MjData(model)
    base = model.body("probe").pos.copy()
    n = ref_pos.shape[0]
    centre = np.empty((n, 3))
    force = np.empty((n, 3))
    dist = np.empty(n)
    for k in range(n):
        p = base + data.qpos[:3]
        v = data.qvel[:3]
        data.qfrc_applied[:3] = stiffness * (ref_pos[k] - p) + damping * (ref_vel[k] - v)
        mujoco.mj_step(model, data)
        # after mj_step the contacts and efc_force are those of the pre-step state p, v
        centre[k] = p
        force[k], dist[k] = contact_force_world(model, data)
    return centre, force, dist


@functools.cache
def calibrate(stiffness: float, tilt_deg: float = 0.0, mu: float | None = None) -> dict:
    """Quasi-static calibration of the normal contact stiffness on MuJoCo itself.

    The hand presses the probe along the normal to five depths; at each it holds
    until the probe is at rest (speed below 1 nm/s), and the normal component of the contact force
    (``mj_contactForce``) and the penetration ``-dist`` of the contact are read.
    ``k = dF/d(depth)`` is the least-squares slope through them.

    Returns
    -------
    dict
        ``stiffness`` (N/m), ``depths`` (m), ``forces`` (N), ``intercept`` (N),
        ``max_residual`` (N) of the linear fit.
    """
    n, _, point = _plane_frame(build_model(stiffness, tilt_deg, mu))
    surface_centre = point + RADIUS * n
    model = build_model(stiffness, tilt_deg, mu, start=tuple(surface_centre + 0.005 * n))
    base = model.body("probe").pos.copy()
    k_series = HAND_STIFFNESS * stiffness / (HAND_STIFFNESS + stiffness)
    # reference depths (below the surface, for the centre) giving 1..5 N at rest
    targets = np.array([1.0, 2.0, 3.0, 4.0, 5.0]) * TARGET_FORCE / 5.0
    chunk = int(round(0.1 / TIMESTEP))
    depths, forces = [], []
    data = mujoco.MjData(model)
    for f_target in targets:
        ref = surface_centre - n * (f_target / k_series)
        for _ in range(200):  # up to 20 s per depth; stops when at rest
            for _ in range(chunk):
                p = base + data.qpos[:3]
                v = data.qvel[:3].copy()
                # extra damping settles faster and does not move the static equilibrium
                data.qfrc_applied[:3] = HAND_STIFFNESS * (ref - p) - 60.0 * v
                mujoco.mj_step(model, data)
            if float(np.linalg.norm(data.qvel[:3])) < 1e-9:
                break
        else:
            raise RuntimeError(f"calibration did not settle (|v| = {np.linalg.norm(data.qvel)})")
        data.qfrc_applied[:3] = HAND_STIFFNESS * (ref - base - data.qpos[:3])
        mujoco.mj_forward(model, data)
        f, dist = contact_force_world(model, data)
        depths.append(-dist)
        forces.append(float(f @ n))
    A = np.column_stack([depths, np.ones(len(depths))])
    (k, c), *_ = np.linalg.lstsq(A, np.array(forces), rcond=None)
    res = np.array(forces) - A @ np.array([k, c])
    return {"stiffness": float(k), "intercept": float(c), "depths": np.array(depths),
            "forces": np.array(forces), "max_residual": float(np.abs(res).max())}


def simulate(spec: ProbeCase) -> tuple[DemonstrationLog, ProbeTruth]:
    """Simulate one case; return its log and MuJoCo's truth."""
    model0 = build_model(spec.stiffness, spec.tilt_deg, spec.mu)
    n, tangent, point = _plane_frame(model0)
    surface = float(n @ point) + RADIUS  # n . centre when the sphere just touches
    k_series = HAND_STIFFNESS * spec.stiffness / (HAND_STIFFNESS + spec.stiffness)
    press = TARGET_FORCE / k_series  # reference depth of the centre below the surface
    o = point + RADIUS * n  # centre of the sphere touching the plane at ``point``
    start = o + 0.02 * n
    model = build_model(spec.stiffness, spec.tilt_deg, spec.mu, start=tuple(start))

    def at(h: float, s: float) -> np.ndarray:
        return o + h * n + s * tangent

    wp: list[tuple[float, np.ndarray]] = [
        (0.0, at(0.02, 0.0)),
        (0.5, at(0.02, 0.0)),  # rest
        (1.0, at(0.002, 0.0)),  # approach
        (1.0, at(-press, 0.0)),  # press
        (0.5, at(-press, 0.0)),  # hold
    ]
    if spec.slide:
        wp += [(1.5, at(-press, spec.slide)), (0.3, at(-press, spec.slide))]
    last_s = spec.slide
    wp += [(1.0, at(0.02, last_s)), (0.5, at(0.02, last_s))]  # retract, rest
    duration = sum(d for d, _ in wp)
    n_steps = int(round(duration / TIMESTEP)) + 1
    t_sim = np.arange(n_steps) * TIMESTEP
    ref_pos, ref_vel = _min_jerk(wp, t_sim)
    centre, f_on_probe, _ = _run_hand(model, ref_pos, ref_vel)

    sel = slice(0, None, spec.log_every)
    t = t_sim[sel]
    pos = centre[sel]
    frc = -f_on_probe[sel]  # force the probe applies to the environment
    touching = np.linalg.norm(frc, axis=1) > 0.0
    idx = np.flatnonzero(touching)
    if idx.size == 0:
        raise RuntimeError(f"{spec.name}: the probe never touched the plane")
    n_contacts = int(np.count_nonzero(np.diff(touching.astype(int)) == 1) + (touching[0]))
    rng = np.random.default_rng(spec.seed)
    if spec.force_noise:
        frc = frc + rng.normal(0.0, spec.force_noise, frc.shape)
    if spec.position_quantum:
        pos = np.round(pos / spec.position_quantum) * spec.position_quantum
    cal = calibrate(spec.stiffness, spec.tilt_deg, spec.mu)
    truth = ProbeTruth(
        contact_start=float(t[idx[0]]),
        contact_end=float(t[idx[-1]]),
        n_contacts=n_contacts,
        normal=n,
        surface_offset=float(surface),
        stiffness=cal["stiffness"],
        nominal_stiffness=nominal_stiffness(model),
        mu=spec.mu,
        force_noise=spec.force_noise,
        position_quantum=spec.position_quantum,
        sample_time=float(TIMESTEP * spec.log_every),
        calibration=cal,
    )
    log = DemonstrationLog(t=t, position=pos, force=frc, source=f"mujoco:{spec.name}")
    return log, truth


@functools.cache
def case(name: str) -> tuple[DemonstrationLog, ProbeTruth]:
    """Log and truth of the case ``name`` of :data:`CASES` (cached per session)."""
    return simulate(CASES[name])
