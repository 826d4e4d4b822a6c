"""Closed-loop simulation of the flexible-joint arm (docs/theory.md §3.1, (4.1)-(4.5)).

The plant is the link side (4.1), the motor side (4.2) and the joint springs
(4.3) (optional joint damping (4.5)), with the environment's force and a
virtual hand entering through ``J(q)^T`` (4.4).  The controller
(:mod:`impedance_pbd.control`) runs continuously (at every integrator stage,
like the thesis's Simulink model) or sampled with zero-order hold.  The
integrator is the 5th-order Dormand-Prince formula at a fixed step (Simulink
ode5), 1 ms by default, compiled with numba together with the models and the
controller (the time loop runs inside one compiled function).

State: ``q, qd, theta, thetad`` (rad, rad/s) and the gain filter ``s, sd``.

Main entry points
-----------------
simulate(setup, initial, refs) -> SimResult      compiled simulator
simulate_python(setup, initial, refs)            plain-Python twin (oracle)
track_cartesian, motor_side_reference            reference construction
storage_function(setup, result)                  passivity storage (4.21)/(A.1)-(A.5)
"""

from impedance_pbd.simulation._energy import storage_function
from impedance_pbd.simulation._nlink import (
    NLinkReferences,
    NLinkResult,
    NLinkSetup,
    rest_state_nlink,
    simulate_nlink,
    storage_function_nlink,
)
from impedance_pbd.simulation._plant import (
    FlexibleJointPlant,
    HandGuide,
    MotorFriction,
    friction_torque,
)
from impedance_pbd.simulation._references import (
    LinkReference,
    motor_side_reference,
    track_cartesian,
)
from impedance_pbd.simulation._result import SimResult
from impedance_pbd.simulation._runner import (
    GainSchedule,
    InitialState,
    ReferenceInputs,
    SimulationSetup,
    simulate,
    static_motor_position,
)
from impedance_pbd.simulation._twin import (
    DORMAND_PRINCE,
    closed_loop_derivative,
    dormand_prince_step,
    simulate_python,
)

__all__ = [
    "NLinkReferences",
    "NLinkResult",
    "NLinkSetup",
    "rest_state_nlink",
    "simulate_nlink",
    "storage_function_nlink",
    "DORMAND_PRINCE",
    "FlexibleJointPlant",
    "GainSchedule",
    "HandGuide",
    "InitialState",
    "LinkReference",
    "MotorFriction",
    "ReferenceInputs",
    "SimResult",
    "SimulationSetup",
    "closed_loop_derivative",
    "dormand_prince_step",
    "friction_torque",
    "motor_side_reference",
    "simulate",
    "simulate_python",
    "static_motor_position",
    "storage_function",
    "track_cartesian",
]
