"""Meta-tests: documented public API, no plotting library in the core, version."""

import importlib
import inspect
import subprocess
import sys

import pytest

PACKAGES = ["robots", "contact", "control", "trajectory", "simulation", "perception",
            "pipeline", "logs", "scenarios", "report", "signals", "config", "thesis"]


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_callable_is_documented(package):
    mod = importlib.import_module(f"impedance_pbd.{package}")
    assert mod.__doc__, package
    bad = []
    for name in mod.__all__:
        obj = getattr(mod, name)
        if not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        doc = inspect.getdoc(obj) or ""
        if not doc:
            bad.append(f"{name}: no docstring")
        elif inspect.isfunction(obj):
            params = [p for p in inspect.signature(obj).parameters if p != "self"]
            if params and "Parameters" not in doc:
                missing = [p for p in params if p not in doc]
                if missing:
                    bad.append(f"{name}: parameters {missing} undocumented")
    assert not bad, bad


def test_core_does_not_import_matplotlib():
    code = ("import sys, impedance_pbd.robots, impedance_pbd.control, impedance_pbd.simulation, "
            "impedance_pbd.perception, impedance_pbd.pipeline, impedance_pbd.cli; "
            "print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_cli_version(capsys):
    from impedance_pbd import __version__
    from impedance_pbd.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert __version__ in capsys.readouterr().out
