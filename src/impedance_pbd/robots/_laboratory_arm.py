"""The thesis's laboratory arm (appendix C, table 6.1)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from impedance_pbd.robots._base import Robot
from impedance_pbd.robots._kernels import LAB_ARM

__all__ = ["LaboratoryArm"]

GRAVITY = 9.81  # m/s^2


@dataclass(frozen=True)
class LaboratoryArm(Robot):
    """2-DOF arm of appendix C.  Dimensions and masses as printed (SI).

    Gravity acts along ``gravity_vector``; the default (0, 0, +g) reproduces
    the printed (C.12)-(C.13) (SPEC 3.3 AMBIGUITY on the sign).  M(q) and C are
    built from the four masses as point masses at their c.o.g. (C.11): the
    thesis gives no inertia matrix for this arm (an assumption).
    The joint stiffness is not given by the thesis; 5000 N m/rad per joint,
    as in the simulation, is assumed.
    """

    l: float = 0.085  # m
    L1: float = 0.4  # m
    L2: float = 0.27  # m
    L3: float = 0.093  # m
    n: float = 0.463  # m, distance to c.o.g. 2
    r: float = 0.5455  # m, distance to c.o.g. 3
    beta: float = 0.3416  # rad
    gamma: float = 0.4785  # rad
    delta: float = 0.4532  # rad
    m1: float = 0.33  # kg
    m2: float = 0.225  # kg
    m3: float = 0.59  # kg
    m4: float = 0.3  # kg
    gravity_vector: tuple[float, float, float] = (0.0, 0.0, GRAVITY)  # m/s^2
    joint_stiffness: np.ndarray = field(default_factory=lambda: np.array([5000.0, 5000.0]))
    rotor_inertia: np.ndarray = field(default_factory=lambda: np.array([0.1592, 0.1592]))

    name = "laboratory"
    arm_id = LAB_ARM

    @property
    def a(self) -> float:
        """a = L3 sin(beta) - L2 cos(beta), m (C.1)."""
        return self.L3 * math.sin(self.beta) - self.L2 * math.cos(self.beta)

    @property
    def b(self) -> float:
        """b = L3 cos(beta) + L2 sin(beta) + L1, m (C.1)."""
        return self.L3 * math.cos(self.beta) + self.L2 * math.sin(self.beta) + self.L1

    def kernel_params(self) -> np.ndarray:
        """Parameter vector, layout documented in :mod:`impedance_pbd.robots._kernels`."""
        a, b = self.a, self.b
        gx, gy, gz = self.gravity_vector
        masses = [
            (self.m1, self.L1 / 2, 0.0, self.l, 0.0),
            (self.m2, self.n, self.gamma / 2, self.l, 0.0),
            (self.m3, self.r, self.delta, self.l, 0.0),
            (self.m4, 0.0, 0.0, 0.0, self.l / 2),
        ]
        vec = [self.l, math.hypot(a, b), math.atan2(-a, b), gx, gy, gz]
        for m in masses:
            vec.extend(m)
        return np.array(vec, dtype=np.float64)
