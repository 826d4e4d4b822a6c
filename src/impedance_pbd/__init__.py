"""impedance-pbd: programming contact tasks by demonstration.

From one recorded demonstration (end-effector position and force) impedance-pbd
perceives the environment's contact impedance (Kikuuwe & Yoshikawa 2002), finds
where contact begins and ends and which directions are constrained, designs a
passivity-based impedance controller for a flexible-joint arm (Ott,
Albu-Schaeffer et al. 2004) and replays the task, in simulation and as an
exported plan.  The reference is A. Denasi, "Programming of Robotic
Manipulation Tasks by Demonstration", TU Eindhoven, 2009 (DCT 2009.034).

Conventions (all SI): positions in m, forces in N, angles in rad, time in s.
Time series are arrays of shape ``(n_samples, n_dims)``.  The identification
force ``f`` is the force the end-effector applies *to* the environment; the
reaction on the robot is ``f_ext = -f`` (thesis (4.31)).

Subpackages
-----------
robots      the robot interface and the thesis's two 2-DOF arms
contact     planar surfaces with Kelvin-Voigt / Hunt-Crossley force and friction
control     gravity compensation, joint and Cartesian impedance, transitions
trajectory  point-to-point filter, trapezoid, constrained setpoint design
simulation  flexible-joint dynamics, fixed-step Dormand-Prince, closed loop
perception  virtual soft finger, recursive/batch estimation, detection, design
pipeline    demonstrate, identify, design, replay, evaluate
logs        demonstration logs: type, readers, writers, validation
scenarios   scenario schema and the built-in TOML files
report      figures and the self-contained HTML report (matplotlib, lazily)
"""

from impedance_pbd.errors import InputError

__version__ = "0.1.0"
__all__ = ["InputError", "__version__"]
