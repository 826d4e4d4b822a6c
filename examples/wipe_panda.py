"""A 3-D wiping task on the Franka Panda: demonstrate, identify on xyz, design, replay.

    python examples/wipe_panda.py

1. Demonstration: the Panda (7 flexible joints, robots/arms/panda.toml) with its
   translation free (gravity compensated on motor positions, no Cartesian
   stiffness) and its tool orientation held by a rotational spring (the hand's
   grip, modelled as the controller's rotational stiffness), guided by a
   virtual hand (a 300 N/m spring-damper at the TCP) over a table of 3000 N/m:
   approach, press about 10 N, wipe back and forth along x, a circle, lift off.
   The log holds the TCP position and the force on the table plus 0.05 N of
   Gaussian sensor noise, at 1 kHz.
2. Identification: impedance_pbd.perception.identify on x, y and z.
3. Design: K_x = k_f n n^T + k_p (I - n n^T) and the (F.4) setpoint
   x_ref = x_demo + n n^T F_demo / k_f, faded in and out over 0.2 s.
4. Replay with the 6-D Cartesian impedance law (1 kHz sampled) on the nominal
   table and on one lowered by 2 cm; the force drop is compared with (6.7)-(6.8).

Takes about 15 s on one core (the compiled n-joint simulator); the built-in task
`impedance-pbd demo --scenario wipe-panda` is the tuned version (k_p = 5000 N/m).
"""

from __future__ import annotations

import numpy as np

from impedance_pbd.contact import Environment, KelvinVoigt, Plane
from impedance_pbd.control import CartesianGainsN, apparent_stiffness, quaternion_error
from impedance_pbd.logs import DemonstrationLog
from impedance_pbd.perception import EstimatorParams, identify
from impedance_pbd.perception._design import replay_setpoint, stiffness_design
from impedance_pbd.robots import panda
from impedance_pbd.simulation import HandGuide, NLinkReferences, NLinkSetup, simulate_nlink

DT = 1e-3
K_TABLE, B_TABLE = 3000.0, 20.0  # N/m, N s/m
K_HAND = 300.0  # N/m
F_PRESS = 10.0  # N
K_F, K_P = 200.0, 2000.0  # N/m


def min_jerk(p0, p1, n):
    s = np.linspace(0.0, 1.0, n)[:, None]
    w = 10 * s**3 - 15 * s**4 + 6 * s**5
    return np.asarray(p0) + w * (np.asarray(p1) - np.asarray(p0))


def hand_path(x0, z_table):
    """The virtual hand's path (n, 3), m: approach, press, wipe, circle, lift."""
    depth = F_PRESS / K_TABLE + F_PRESS / K_HAND  # hand below the table for 10 N
    above = np.array([x0[0], x0[1], z_table + 0.03])
    press = np.array([x0[0], x0[1], z_table - depth])
    parts = [min_jerk(x0, above, 1000), min_jerk(above, press, 1000), np.tile(press, (500, 1))]
    for dx in (0.06, -0.12, 0.06):  # back and forth along x
        parts.append(min_jerk(parts[-1][-1], parts[-1][-1] + [dx, 0, 0], 1000))
    c = parts[-1][-1]
    ang = min_jerk([0.0], [2 * np.pi], 2500)[:, 0]  # a circle of 4 cm radius
    parts.append(min_jerk(c, c + [0.04, 0, 0], 500))
    parts.append(c + 0.04 * np.column_stack([np.cos(ang), np.sin(ang), 0 * ang]))
    parts.append(min_jerk(parts[-1][-1], c, 500))
    parts.append(np.tile(c, (300, 1)))
    parts.append(min_jerk(c, [c[0], c[1], z_table + 0.05], 1200))
    return np.vstack(parts)


def main() -> None:
    arm = panda()
    x0, R0 = arm.end_effector_pose(arm.home)
    z_table = x0[2] - 0.06
    table = Environment(Plane(point=[0.4, 0.0, z_table], normal=[0, 0, 1]),
                        KelvinVoigt(K_TABLE, B_TABLE))
    xh = hand_path(x0, z_table)
    n = xh.shape[0]
    hold_orientation = CartesianGainsN(stiffness=0.0, damping=0.0, rotational_stiffness=150.0,
                                       rotational_damping=8.0, nullspace_damping=0.5)
    demo_setup = NLinkSetup(arm, hold_orientation, table, hand=HandGuide(K_HAND * np.eye(3),
                                                                           25.0 * np.eye(3)))
    refs = NLinkReferences(x=np.tile(x0, (n, 1)), rotation=R0, hand_position=xh,
                           hand_velocity=np.gradient(xh, DT, axis=0))
    demo = simulate_nlink(demo_setup, refs)
    rng = np.random.default_rng(0)
    f_meas = demo.f_env + rng.normal(0.0, 0.05, demo.f_env.shape)
    contact = demo.f_n > 0.5
    print(f"demonstration: {n * DT:.1f} s in {demo.wall_time:.1f} s wall "
          f"({demo.real_time_factor:.2f}x real time), mean normal force in contact "
          f"{demo.f_n[contact].mean():.2f} N")

    log = DemonstrationLog(t=demo.t, position=demo.x, force=f_meas, source="wipe-panda")
    ident = identify(log, EstimatorParams(axes="xyz"), k_f=K_F, k_p=K_P)
    seg = max((s for s in ident.segments if s.in_contact and s.normal is not None),
              key=lambda s: s.end_index - s.start_index)
    normal = seg.normal / np.linalg.norm(seg.normal)
    angle = np.degrees(np.arccos(min(1.0, abs(normal @ table.plane.normal))))
    dist = abs(float((seg.surface_point - table.plane.point) @ table.plane.normal))
    print(f"identified: normal {np.round(normal, 4).tolist()} ({angle:.3f} deg off), surface "
          f"{1e3 * dist:.3f} mm off, contact {seg.start_time:.2f}-{seg.end_time:.2f} s")

    # design (F.3)-(F.4): offset faded in and out over 0.2 s at the segment's ends
    Kx = stiffness_design(normal, K_F, K_P)
    P = np.outer(normal, normal)
    Dx = 2 * 0.8 * (np.sqrt(K_F * 3.0) * P + np.sqrt(K_P * 3.0) * (np.eye(3) - P))
    t = demo.t
    w = np.clip(np.minimum(t - seg.start_time, seg.end_time - t) / 0.2, 0.0, 1.0)
    x_ref = demo.x + w[:, None] * (replay_setpoint(demo.x, f_meas, normal, K_F) - demo.x)
    gains = CartesianGainsN(stiffness=Kx, damping=Dx, rotational_stiffness=150.0,
                            rotational_damping=8.0, nullspace_damping=0.5)
    plan = NLinkReferences(x=x_ref, xd=np.gradient(demo.x, DT, axis=0), rotation=R0)
    in_seg = (t > seg.start_time + 0.5) & (t < seg.end_time - 0.5)
    means = {}
    for name, dz in (("nominal", 0.0), ("lowered 2 cm", -0.02)):
        env = Environment(Plane(point=table.plane.point + [0, 0, dz], normal=[0, 0, 1]),
                          table.law)
        r = simulate_nlink(NLinkSetup(arm, gains, env), plan)
        tang = (r.x - demo.x)[:, :2]
        ori = max(np.degrees(2 * np.arcsin(min(1.0, np.linalg.norm(
            quaternion_error(R, R0)[1])))) for R in r.rotation[in_seg])
        losses = int(np.sum(np.diff((r.f_n[in_seg] > 0).astype(int)) < 0))
        means[name] = r.f_n[in_seg].mean()
        print(f"replay {name:12s}: mean normal force {means[name]:.2f} N (demonstrated "
              f"{demo.f_n[in_seg].mean():.2f} N), tangential error max "
              f"{1e3 * np.abs(tang[in_seg]).max():.2f} mm, orientation error max {ori:.3f} deg, "
              f"contact losses {losses}, peak |tau_m|/limit "
              f"{np.max(np.abs(r.tau_m) / arm.joints.torque_limit):.2f}, "
              f"{r.real_time_factor:.2f}x real time")
    drop = means["nominal"] - means["lowered 2 cm"]
    predicted = apparent_stiffness(K_TABLE, K_F) * 0.02
    print(f"force drop on the lowered table {drop:.2f} N, (6.8) predicts {predicted:.2f} N "
          f"({100 * (drop - predicted) / predicted:+.1f} %)")


if __name__ == "__main__":
    main()
