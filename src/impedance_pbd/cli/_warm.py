"""Compile the kernels a first ``demo`` needs after the simulator, on a tiny input.

``python -m impedance_pbd.cli._warm`` is what a first ``demo`` (empty numba
cache) starts in the background (:func:`impedance_pbd.cli._output.compile_notice`)
while the main process compiles the simulator: the Cartesian tracker and the
motor-side reference (:mod:`impedance_pbd.simulation._references`) and the
recursive estimator (:mod:`impedance_pbd.perception._kernel`).  Numba's file
cache (``cache=True``) hands the results over (README, Performance / first run).

The kernels are reached through the public calls that a run makes
(:func:`~impedance_pbd.simulation.track_cartesian`,
:func:`~impedance_pbd.simulation.motor_side_reference`,
:class:`~impedance_pbd.perception.RecursiveEstimator`,
:func:`~impedance_pbd.perception.virtual_soft_finger`), which normalise their
inputs to one array type, so what is compiled here is the specialisation a
run loads.  The input values are irrelevant: only the compiled code they reach
matters.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np


def warm_references(n_samples: int = 4) -> None:
    """Run the Cartesian tracker and the motor-side reference on the laboratory arm.

    Parameters
    ----------
    n_samples : int
        Length of the reference (the arm's rest pose, at rest).
    """
    from impedance_pbd.errors import InputError
    from impedance_pbd.robots import LaboratoryArm
    from impedance_pbd.simulation import motor_side_reference, track_cartesian

    robot = LaboratoryArm()
    q0 = np.array([0.3, 0.6])
    x = np.tile(robot.forward_kinematics(q0), (n_samples, 1))
    zeros = np.zeros_like(x)
    try:
        track_cartesian(robot, x, zeros, zeros, ("x", "z"), q0)
    except InputError:  # pragma: no cover - compiled all the same
        pass
    q = np.tile(q0, (n_samples, 1))
    motor_side_reference(robot, q, np.zeros_like(q), np.zeros_like(q))


def warm_estimator(n_samples: int = 8) -> None:
    """Run the recursive estimator (``run`` and ``step``) and the virtual soft finger.

    Parameters
    ----------
    n_samples : int
        Length of the synthetic log (zero position and force, sampled at
        ``EstimatorParams().sample_time``).
    """
    from impedance_pbd.perception._params import EstimatorParams
    from impedance_pbd.perception._recursive import RecursiveEstimator
    from impedance_pbd.perception._vsf import virtual_soft_finger

    params = EstimatorParams()
    t = np.arange(n_samples) * params.sample_time
    zeros = np.zeros((n_samples, 3))
    est = RecursiveEstimator(params)
    est.run(t, zeros, zeros)
    est.step(float(t[-1] + params.sample_time), zeros[0], zeros[0])
    virtual_soft_finger(zeros[:, list(params.axes)], params.K_v, params.B_v, params.sample_time)


# cached module -> what compiles its kernels, in the order a run needs them
_WARM = {"impedance_pbd.simulation._references": warm_references,
         "impedance_pbd.perception._kernel": warm_estimator}


def main(modules: Sequence[str] = tuple(_WARM)) -> None:
    """The background job: compile the kernels of ``modules`` (keys of ``_WARM``).

    Parameters
    ----------
    modules : sequence of str
        Cached modules to fill; the references first (a run needs them
        first), then the estimator, whatever the order given.
    """
    for name, warm in _WARM.items():
        if name in modules:
            warm()


if __name__ == "__main__":  # pragma: no cover - run as a background process
    main(sys.argv[1:])
