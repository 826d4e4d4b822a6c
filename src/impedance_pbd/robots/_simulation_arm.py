"""The thesis's simulation arm (appendix B, tables B.1-B.2)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance_pbd.robots._base import Robot
from impedance_pbd.robots._kernels import SIM_ARM

__all__ = ["SimulationArm"]

GRAVITY = 9.81  # m/s^2, SPEC section 0 (the thesis gives no value)


@dataclass(frozen=True)
class SimulationArm(Robot):
    """2-DOF arm of appendix B.  All values SI, from table B.2.

    Gravity acts along ``gravity_vector`` in the base frame; the default
    (0, -g, 0) reproduces the printed gravity torque (B.19) (SPEC 3.2).
    """

    l: float = 0.05  # m, offset along z1 (DH d_2)
    L: float = 0.7  # m, link-2 length (DH a_2)
    l1cz: float = 0.025  # m, link-1 c.o.g. along z1
    l2cx: float = 0.4667  # m, link-2 c.o.g. offset along -x2
    l2cy: float = 0.803  # m, link-2 c.o.g. offset along -y2 (as printed, SPEC AMBIGUITY)
    m1: float = 0.6  # kg
    m2: float = 2.0  # kg
    I1xx: float = 0.00035  # kg m^2
    I1yy: float = 0.00035  # kg m^2
    I1zz: float = 0.0006375  # kg m^2
    I2xx: float = 0.0031875  # kg m^2
    I2yy: float = 0.0019125  # kg m^2
    I2zz: float = 0.00105  # kg m^2
    gravity_vector: tuple[float, float, float] = (0.0, -GRAVITY, 0.0)  # m/s^2
    joint_stiffness: np.ndarray = field(default_factory=lambda: np.array([5000.0, 5000.0]))
    rotor_inertia: np.ndarray = field(default_factory=lambda: np.array([0.1592, 0.1592]))

    name = "simulation"
    arm_id = SIM_ARM

    def kernel_params(self) -> np.ndarray:
        """Parameter vector, layout documented in :mod:`impedance_pbd.robots._kernels`."""
        gx, gy, gz = self.gravity_vector
        return np.array(
            [self.l, self.L, self.l1cz, self.l2cx, self.l2cy, self.m1, self.m2, self.I1yy,
             self.I2xx, self.I2yy, self.I2zz, gx, gy, gz],
            dtype=np.float64,
        )
