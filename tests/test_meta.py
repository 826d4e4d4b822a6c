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


def _public_callables(package):
    """(qualified name, function) of every public function and method in ``__all__``."""
    mod = importlib.import_module(f"impedance_pbd.{package}")
    for name in mod.__all__:
        obj = getattr(mod, name)
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj) and obj.__module__.startswith("impedance_pbd"):
            for attr, member in vars(obj).items():
                if attr.startswith("_") and attr != "__init__":
                    continue
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                elif isinstance(member, property):
                    member = member.fget
                # dataclass-generated __init__ is annotated from the fields (checked by mypy)
                if inspect.isfunction(member) and member.__module__.startswith("impedance_pbd"):
                    yield f"{name}.{attr}", member



def _unannotated(fn) -> list[str]:
    """Names of the parameters of ``fn`` without a type (and "return" when that has none)."""
    sig = inspect.signature(fn)
    missing = [p.name for i, p in enumerate(sig.parameters.values())
               if p.annotation is inspect.Parameter.empty
               and not (i == 0 and p.name in ("self", "cls"))]
    if sig.return_annotation is inspect.Signature.empty:
        missing.append("return")
    return missing


@pytest.mark.parametrize("package", PACKAGES)
def test_public_api_is_fully_annotated(package):
    """Every parameter and the return of each public function / method carries a type."""
    bad = [f"{qual}: {m}" for qual, fn in _public_callables(package) if (m := _unannotated(fn))]
    assert not bad, bad


def test_annotation_check_can_fail(monkeypatch):
    """The walk reaches a function added to ``__all__`` and reports what it lacks."""
    import impedance_pbd.thesis as thesis

    def untyped(x, y: int, *args, **kw):
        return x

    class Untyped:
        def method(self, a: float):
            return a

    monkeypatch.setattr(thesis, "__all__", [*thesis.__all__, "untyped", "Untyped"])
    monkeypatch.setattr(thesis, "untyped", untyped, raising=False)
    monkeypatch.setattr(thesis, "Untyped", Untyped, raising=False)
    Untyped.__module__ = "impedance_pbd.thesis"
    Untyped.method.__module__ = "impedance_pbd.thesis"
    untyped.__module__ = "impedance_pbd.thesis"
    found = dict(_public_callables("thesis"))
    assert _unannotated(found["untyped"]) == ["x", "args", "kw", "return"]
    assert _unannotated(found["Untyped.method"]) == ["return"]


def _defines_json_option(source: str) -> bool:
    """True when the script's argparse parser has a ``--json`` option (issue 11)."""
    import ast

    for node in ast.walk(ast.parse(source)):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr == "add_argument" and node.args
                and isinstance(node.args[0], ast.Constant) and node.args[0].value == "--json"):
            return True
    return False


def test_every_benchmark_script_takes_json():
    from pathlib import Path

    scripts = sorted((Path(__file__).resolve().parents[1] / "benchmarks").glob("*.py"))
    assert len(scripts) >= 12
    missing = [p.name for p in scripts if not _defines_json_option(p.read_text("utf-8"))]
    assert not missing, f"benchmarks without --json PATH: {missing}"
    # the check itself can fail
    assert not _defines_json_option("import argparse\nargparse.ArgumentParser()"
                                    ".add_argument('--out')\n")
