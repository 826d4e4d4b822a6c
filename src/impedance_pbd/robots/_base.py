"""The robot interface shared by the controllers and the simulator."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["Robot"]


class Robot(ABC):
    """A 2-DOF flexible-joint arm.

    Subclasses provide the plain numpy models (forward and inverse kinematics,
    Jacobian, M, C, g) and, for the compiled simulator, an ``arm_id`` that the
    kernels in :mod:`impedance_pbd.robots._kernels` dispatch on together with a
    flat parameter vector from :meth:`kernel_params`.

    Attributes
    ----------
    name : str
        Short name used in scenario files (``"simulation"``, ``"laboratory"``).
    arm_id : int
        Kernel dispatch id.
    joint_stiffness : ndarray, shape (2,)
        K, N m/rad.
    rotor_inertia : ndarray, shape (2,)
        B reflected to the link side, kg m^2.
    """

    name: str
    arm_id: int
    dof: int = 2

    @abstractmethod
    def kernel_params(self) -> np.ndarray:
        """Flat float64 parameter vector for the compiled kernels."""
