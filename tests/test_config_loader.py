"""The one TOML loader (config.Dialect) and spec defaults taken from the domain classes."""

import numpy as np
import pytest

from impedance_pbd import InputError
from impedance_pbd.config import domain_default
from impedance_pbd.contact import CoulombFriction, KelvinVoigt, Plane
from impedance_pbd.perception import EstimatorParams
from impedance_pbd.pipeline import builtin_task_text, load_task, parse_task
from impedance_pbd.scenarios import builtin_text, load_scenario, parse_scenario
from impedance_pbd.scenarios._schema import EnvironmentSpec, PlantSpec
from impedance_pbd.simulation import FlexibleJointPlant, MotorFriction


def test_domain_default_is_the_domain_objects_value_as_toml():
    # arrays become (nested) tuples of floats, equal to what the class builds by default
    assert domain_default(Plane, "normal") == (0.0, 1.0, 0.0)
    assert np.array_equal(domain_default(Plane, "point"), Plane().point)
    assert domain_default(FlexibleJointPlant, "torque_limit") == (np.inf, np.inf)
    assert np.array_equal(domain_default(MotorFriction, "stribeck_velocity"),
                          MotorFriction().stribeck_velocity)
    assert domain_default(CoulombFriction, "coefficient") == 0.0


def test_spec_tables_build_the_domain_defaults():
    # an empty [plant] / [environment] table is the domain classes' default objects
    pl = PlantSpec().plant()
    ref = FlexibleJointPlant()
    assert np.array_equal(pl.joint_damping, ref.joint_damping)
    assert np.array_equal(pl.torque_limit, ref.torque_limit)
    for name in ("viscous", "coulomb", "static", "stribeck_velocity", "smoothing_velocity"):
        assert np.array_equal(getattr(pl.friction, name), getattr(MotorFriction(), name))
    env = EnvironmentSpec()
    assert (env.stiffness, env.damping, env.unilateral) == (
        KelvinVoigt().stiffness, KelvinVoigt().damping, KelvinVoigt().unilateral)


def test_identification_table_is_estimator_params_under_the_task_names():
    ident = load_task("wipe-laboratory").identification
    prm = ident.params((0, 2), 1e-3)
    assert (prm.K_v, prm.B_v, prm.X_H, prm.T_H, prm.A, prm.U) == (
        ident.kv, ident.bv, ident.xh, ident.th, ident.a, ident.u)
    assert (prm.detector, prm.force_threshold) == (ident.detector, ident.force_threshold)
    # an absent table is EstimatorParams' defaults
    text = builtin_task_text("wipe-laboratory")
    i = text.index("[identification]")
    j = text.index("\n[", i + 1)
    task = parse_task(text[:i] + text[j + 1:], "t.toml")
    default = EstimatorParams()
    assert task.identification.params(default.axes, default.sample_time) == default


@pytest.mark.parametrize("name", ["thesis-5.2-press"])
def test_scenario_by_name_and_by_path_are_the_same(tmp_path, name):
    p = tmp_path / f"{name}.toml"
    p.write_text(builtin_text(name), encoding="utf-8")
    assert load_scenario(p) == load_scenario(name)
    assert load_scenario(p).source == f"{name}.toml"  # named by its file name


def test_each_dialect_refuses_the_others_file_in_one_line(tmp_path):
    task_text = builtin_task_text("wipe-laboratory")
    with pytest.raises(InputError) as exc:
        parse_scenario(task_text, "task.toml")
    assert str(exc.value).startswith("task.toml:") and "\n" not in str(exc.value)
    with pytest.raises(InputError, match=r"^press\.toml: not a task scenario"):
        parse_task(builtin_text("thesis-5.2-press"), "press.toml")
    with pytest.raises(InputError, match="no such task file"):
        load_task(tmp_path / "missing.toml")
    with pytest.raises(InputError, match="unknown task scenario 'nope'"):
        builtin_task_text("nope")


def test_domain_check_runs_once_and_names_file_and_table():
    base = builtin_text("thesis-5.2-press")
    with pytest.raises(InputError) as exc:
        parse_scenario(base.replace("normal = [0.0, 1.0, 0.0]", "normal = [0.0, 0.0, 0.0]"),
                       "f.toml")
    msg = str(exc.value)
    assert msg.startswith("f.toml: [environment]") and "normal" in msg and "\n" not in msg
