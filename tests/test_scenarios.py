"""Scenario files: schema, validation messages, building, the built-in thesis scenarios."""

from dataclasses import dataclass, field

import numpy as np
import pytest

from impedance_pbd import InputError
from impedance_pbd.scenarios import (
    build_simulation,
    builtin_names,
    builtin_text,
    load_scenario,
    parse_scenario,
    parse_table,
    spec,
)
from impedance_pbd.scenarios._build import _steps, cartesian_gain
from impedance_pbd.scenarios._schema import StepSpec

MINIMAL = """
[scenario]
name = "mini"
duration = 0.1
[initial]
q = [0.5, -0.5]
"""

THESIS = {"thesis-5.1", "thesis-5.2-setpoint", "thesis-5.2-cartesian",
          "thesis-5.2-joint-approx", "thesis-5.2-press", "thesis-5.2-slide"}


def test_builtin_scenarios_load_and_carry_the_thesis_parameters():
    assert THESIS <= set(builtin_names())
    for name in builtin_names():
        sc = load_scenario(name)
        assert sc.name == name
        build_simulation(sc)
    # docs/theory.md §6.1 table 5.1 and 6.2 parameters are the built-in defaults
    s51 = load_scenario("thesis-5.1")
    assert s51.environment.stiffness == 5e4 and s51.environment.damping == 25.0
    assert s51.environment.point[1] == 0.49497
    assert s51.controller.free.stiffness == (6000.0, 6000.0)
    assert s51.controller.constrained.stiffness == (6000.0, 200.0)
    assert s51.controller.constrained.damping == (400.0, 200.0)
    assert (s51.controller.transition.force_high, s51.controller.transition.force_low) == (2.5,
                                                                                           0.0)
    press = load_scenario("thesis-5.2-press")
    assert press.environment.stiffness == 1e5
    assert press.controller.free.stiffness == (30000.0, 100.0)
    assert press.controller.free.damping == (1000.0, 25.0)
    assert press.controller.free.inertia_scaling == (0.0796, 0.0796)
    sp = load_scenario("thesis-5.2-setpoint")
    assert (sp.controller.free.joint_stiffness, sp.controller.free.joint_damping) == (900.0, 60.0)
    assert sp.controller.gravity_iterations == 5
    assert load_scenario("thesis-5.2-joint-approx").controller.free.joint_damping == 500.0


@pytest.mark.parametrize("edit, key", [
    ('[scenario]\nname = "mini"\nduration = 0.1\ncolour = "red"', "colour"),
    ('[scenario]\nname = "mini"\nduration = "long"', "duration"),
    ('[scenario]\nname = "mini"\nduration = 0.1\ntime_step = 0.0', "time_step"),
    ('[scenario]\nname = "mini"\nduration = -1.0', "duration"),
])
def test_scenario_errors_name_file_and_key(edit, key):
    text = MINIMAL.replace('[scenario]\nname = "mini"\nduration = 0.1', edit)
    with pytest.raises(InputError) as exc:
        parse_scenario(text, "mini.toml")
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith("mini.toml: [scenario]")
    assert key in msg


@pytest.mark.parametrize("extra, where, key", [
    ("[environment]\nstiffness = -5.0", "[environment]", "stiffness"),
    ("[environment]\nnormal = [0.0, 0.0, 0.0]", "[environment]", "normal"),
    ("[controller]\nlaw = \"pid\"", "[controller]", "law"),
    ("[controller.free]\ndamping = [1.0, -2.0, 3.0]", "[controller.free]", "damping"),
    ("[controller.free]\ninertia_scaling = 0.5", "[controller.free]", "B_theta"),
    ("[plant]\njoint_stiffness = [5000.0]", "[plant]", "joint_stiffness"),
    ("[initial]\nq = [0.5, -0.5]\nqd = [true, 0.0]", "[initial]", "qd"),
    ("[[reference.step]]\ntime = 0.1\nvalue = [1.0]", "[reference]", "step[0].value"),
    ("[controller.transition]\nforce_high = 2.5", "[controller]", "constrained"),
    ("[bogus]\nx = 1", "", "bogus"),
])
def test_more_validation_errors(extra, where, key):
    text = MINIMAL + "\n" + extra
    if extra.startswith("[initial]"):
        text = MINIMAL.replace("[initial]\nq = [0.5, -0.5]", extra)
    with pytest.raises(InputError) as exc:
        sc = parse_scenario(text, "f.toml")
        build_simulation(sc)
    msg = str(exc.value)
    assert "\n" not in msg and key in msg and where in msg, msg
    assert msg.startswith("f.toml:"), msg


def test_invalid_toml_is_an_input_error(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[scenario\nname = 1\n")
    with pytest.raises(InputError, match="broken.toml: invalid TOML"):
        load_scenario(p)
    with pytest.raises(InputError, match="no such scenario"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(InputError, match="unknown scenario"):
        builtin_text("nope")


def test_validator_is_reusable_for_other_tables():
    @dataclass(frozen=True)
    class Wall:
        stiffness: float = field(metadata=spec("float", minimum=0.0, unit="N/m"))
        normal: tuple = field(default=(0.0, 1.0, 0.0), metadata=spec("vector", length=3))
        mode: str = field(default="a", metadata=spec("str", choices=("a", "b")))

    w = parse_table(Wall, {"stiffness": 10, "normal": [1, 0, 0]}, "pipe.toml", "wall")
    assert w == Wall(10.0, (1.0, 0.0, 0.0), "a")
    with pytest.raises(InputError, match=r"pipe.toml: \[wall\] stiffness: required"):
        parse_table(Wall, {}, "pipe.toml", "wall")
    with pytest.raises(InputError, match=r"\[wall\] mode: expected one of"):
        parse_table(Wall, {"stiffness": 1.0, "mode": "c"}, "pipe.toml", "wall")
    with pytest.raises(InputError, match=r"\[wall\] normal: expected 3 numbers"):
        parse_table(Wall, {"stiffness": 1.0, "normal": [1, 0]}, "pipe.toml", "wall")


def test_cartesian_gain_forms():
    np.testing.assert_array_equal(cartesian_gain(100.0, ("x", "y"), "k"),
                                  np.diag([100.0, 100.0, 0.0]))
    np.testing.assert_array_equal(cartesian_gain([3e4, 100.0], ("x", "y"), "k"),
                                  np.diag([3e4, 100.0, 0.0]))
    np.testing.assert_array_equal(cartesian_gain([1.0, 2.0], ("x", "z"), "k"),
                                  np.diag([1.0, 0.0, 2.0]))
    np.testing.assert_array_equal(cartesian_gain([1.0, 2.0, 3.0], ("x", "y"), "k"),
                                  np.diag([1.0, 2.0, 3.0]))
    with pytest.raises(InputError, match="one per controlled axis"):
        cartesian_gain([1.0, 2.0, 3.0, 4.0], ("x", "y"), "k")


def test_per_step_filter_speed_is_superposition():
    t = np.arange(3001) * 1e-3
    steps = (StepSpec(0.5, (1.0, 0.0)), StepSpec(1.5, (0.2, 0.5)))
    a = _steps(t, np.zeros(2), steps, "point-to-point", 4.0, 1.0)
    b = _steps(t, np.zeros(2), (StepSpec(0.5, (1.0, 0.0)), StepSpec(1.5, (0.2, 0.5), 4.0)),
               "point-to-point", 5.0, 1.0)  # different default, same effective speeds? no:
    # the first step of b uses the table's 5 rad/s, so only the tails agree
    assert not np.allclose(a[0], b[0])
    c = _steps(t, np.zeros(2), (StepSpec(0.5, (1.0, 0.0), 4.0), StepSpec(1.5, (0.2, 0.5), 4.0)),
               "point-to-point", 9.0, 1.0)
    for u, v in zip(a, c, strict=True):
        np.testing.assert_allclose(u, v, atol=1e-12)
    s = _steps(t, np.zeros(2), steps, "step", 4.0, 1.0)
    assert s[0][499, 0] == 0.0 and s[0][500, 0] == 1.0 and s[0][-1, 1] == 0.5


def test_hand_guided_scenario_in_zero_gravity_mode():
    from impedance_pbd.scenarios import run_scenario

    text = MINIMAL.replace("duration = 0.1", "duration = 3.0") + """
[controller]
law = "gravity"
[hand]
stiffness = 400.0
damping = 30.0
[[hand.step]]
time = 0.2
value = [0.49321, 0.43775, 0.24003]
"""
    sc = parse_scenario(text, "hand.toml")
    r = run_scenario(sc)
    # the hand path starts at the tip; the arm, floating, follows it to a reachable point
    target = np.array([0.49321, 0.43775, 0.24003])  # Lambda((0.65, -0.35)): reachable
    assert np.abs(r.hand_position[0] - r.x[0]).max() < 1e-12
    assert np.abs(r.hand_position[-1] - target).max() < 1e-3  # filter (5.4) nearly settled
    reach = np.linalg.norm(r.x[-1] - target)
    assert reach < np.linalg.norm(r.x[0] - target) / 20
    assert np.abs(r.hand_force[-1]).max() < 400.0 * reach * 2 + 1e-9
