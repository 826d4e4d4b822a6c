"""The flat parameter layouts: one table per layout, used by packers and kernels alike."""

from __future__ import annotations

import numpy as np
import pytest

from impedance_pbd._flat import FlatLayout
from impedance_pbd.contact import Environment
from impedance_pbd.contact._models import ENV, ENV_NPARAM
from impedance_pbd.control import ControllerConfig, ImpedanceGains, Transition
from impedance_pbd.control._layouts import CTRL, GAIN, REF, REF_NPARAM
from impedance_pbd.robots import LaboratoryArm, SimulationArm
from impedance_pbd.robots._kernels import LAB_ARM_LAYOUT, SIM_ARM_LAYOUT
from impedance_pbd.simulation._plant import PLANT, FlexibleJointPlant


def test_layout_table_pack_unpack():
    lay = FlatLayout("demo", (("a", 1, "scalar"), ("b", 4, "2x2"), ("c", 2, "pair")))
    assert lay.size == 7 and lay.offsets("a", "b", "c") == (0, 1, 5)
    v = lay.pack(a=3.0, b=[[1.0, 2.0], [3.0, 4.0]], c=(5.0, 6.0))
    np.testing.assert_array_equal(v, [3, 1, 2, 3, 4, 5, 6])
    assert {k: x.tolist() for k, x in lay.unpack(v).items()} == {
        "a": [3.0], "b": [1.0, 2.0, 3.0, 4.0], "c": [5.0, 6.0]}
    with pytest.raises(KeyError):
        lay.pack(a=1.0, b=np.zeros(4))
    with pytest.raises(ValueError):
        lay.pack(a=1.0, b=np.zeros(3), c=np.zeros(2))
    assert "1-4  b: 2x2" in lay.table()


def test_gain_set_round_trip_by_field():
    g = ImpedanceGains(stiffness_x=np.diag([1.0, 2.0, 3.0]), damping_x=4.0,
                       stiffness_theta=[5.0, 6.0], damping_theta=7.0,
                       inertia_scaling=[0.1, 0.05])
    v = g.flat()
    assert v.shape == (GAIN.size,)
    assert v[GAIN.slice("K_x")].tolist() == [1, 0, 0, 0, 2, 0, 0, 0, 3]
    assert v[GAIN.slice("B_theta")].tolist() == [0.1, 0.05]
    back = ImpedanceGains.from_flat(v)
    np.testing.assert_array_equal(back.flat(), v)


def test_controller_and_environment_fields_by_name():
    c = ControllerConfig(constrained=ImpedanceGains(), transition=Transition(force_high=3.0))
    f = CTRL.unpack(c.kernel_params(1e-3, 1.0))
    assert f["force_high"][0] == 3.0 and f["initial_q"][0] == 1.0 and f["law"][0] == 1.0
    env = Environment()
    e = ENV.unpack(env.kernel_params())
    assert ENV.size == ENV_NPARAM
    np.testing.assert_array_equal(e["normal"], env.plane.normal)
    np.testing.assert_array_equal(e["point"], env.plane.point)
    assert REF.size == REF_NPARAM == 18


def test_robot_and_plant_layouts():
    sim = SimulationArm()
    f = SIM_ARM_LAYOUT.unpack(sim.kernel_params())
    assert f["L"][0] == sim.L and f["m2"][0] == sim.m2
    np.testing.assert_array_equal(f["g"], sim.gravity_vector)
    assert LaboratoryArm().kernel_params().shape == (LAB_ARM_LAYOUT.size,)
    p = PLANT.unpack(FlexibleJointPlant().kernel_params(sim))
    np.testing.assert_array_equal(p["K"], sim.joint_stiffness)
    assert p["hand"][0] == 0.0
