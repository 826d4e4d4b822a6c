"""Signal processing and sensor models (thesis sections 5.3-5.6, appendix D).

filters        Butterworth low-pass (causal or zero-phase), downsampling, hold
differentiate  the moving-average velocity estimate (6.2) and smooth derivatives
sensors        encoder quantisation, force/torque-sensor noise and bias, tool-weight
               removal (appendix D.1), joint-torque-sensor calibration (table D.1),
               motor voltage command (6.1)
"""

from impedance_pbd.signals._differentiate import derivative, moving_average_velocity
from impedance_pbd.signals._filters import butter_lowpass, downsample, hold_upsample
from impedance_pbd.signals._sensors import (
    EncoderModel,
    ForceSensorModel,
    fit_torque_sensor_calibration,
    motor_voltage,
    remove_tool_weight,
)

__all__ = [
    "butter_lowpass",
    "downsample",
    "hold_upsample",
    "moving_average_velocity",
    "derivative",
    "EncoderModel",
    "ForceSensorModel",
    "remove_tool_weight",
    "fit_torque_sensor_calibration",
    "motor_voltage",
]
