"""The command line's help is fast: building the parser imports no numerical stack."""

from __future__ import annotations

import json
import subprocess
import sys

_PROBE = r"""
import json, sys, time
t0 = time.process_time()  # CPU time: a loaded machine does not inflate it
from impedance_pbd.cli import build_parser
parser = build_parser()
texts = [parser.format_help()]
sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
for name, p in sub.choices.items():
    texts.append(p.format_help())
elapsed = time.process_time() - t0
heavy = sorted(m for m in sys.modules
               if m.split(".")[0] in ("numpy", "scipy", "numba", "matplotlib", "pandas"))
print(json.dumps({"elapsed": elapsed, "heavy": heavy, "commands": sorted(sub.choices),
                  "sizes": [len(t) for t in texts]}))
"""


def _probe() -> dict:
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_parser_imports_no_numerical_stack():
    r = _probe()
    assert r["heavy"] == []
    assert {"demo", "identify", "plan", "replay", "reproduce", "simulate",
            "scenarios"} <= set(r["commands"])
    assert all(n > 100 for n in r["sizes"])
    # the real figure is a few milliseconds of CPU (issue 9: --help under 0.3 s)
    assert r["elapsed"] < 0.3


_EVERY_HELP = r"""
import contextlib, io, json, sys, time
from impedance_pbd.cli import main
out = {}
for args in [["--help"]] + [[c, "--help"] for c in sys.argv[1:]]:
    t0 = time.process_time()
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        try:
            main(args)
        except SystemExit:
            pass
    heavy = sorted(m for m in sys.modules
                   if m.split(".")[0] in ("numpy", "scipy", "numba", "matplotlib", "pandas"))
    out[" ".join(args)] = {"cpu": time.process_time() - t0, "heavy": heavy,
                           "usage": text.getvalue().startswith("usage: impedance-pbd")}
print(json.dumps(out))
"""


def test_every_help_is_fast():
    # issue 9: `impedance-pbd --help` and every subcommand's --help under 0.3 s without
    # numba or scipy.  One child runs main([cmd, "--help"]) for every command the parser
    # registers (a new command is covered without editing this) and reports each call's
    # CPU time and the heavy modules imported so far; the child's whole CPU time (user +
    # system, interpreter start and imports included; about 0.15 s + 0.01 s per command
    # here) is measured too.  CPU time: other jobs on the machine do not inflate it
    import resource

    commands = _probe()["commands"]
    assert len(commands) >= 10
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    run = subprocess.run([sys.executable, "-c", _EVERY_HELP, *commands], capture_output=True,
                         text=True, check=True)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    res = json.loads(run.stdout.strip().splitlines()[-1])
    assert len(res) == len(commands) + 1
    for args, r in res.items():
        assert r["usage"], args
        assert r["heavy"] == [], f"{args}: imports {r['heavy']}"
        assert r["cpu"] < 0.3, f"{args}: {r['cpu']:.3f} s CPU"
    child = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    # the first --help in a fresh interpreter carries the start-up and every import
    assert child - sum(r["cpu"] for a, r in res.items() if a != "--help") < 0.3, child


def test_console_script_help():
    # the entry point itself (python -m impedance_pbd.cli), in a fresh interpreter
    import resource

    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-m", "impedance_pbd.cli", "--help"],
                         capture_output=True, text=True)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert out.returncode == 0, out.stderr
    assert "usage: impedance-pbd" in out.stdout
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    assert cpu < 0.3, f"{cpu:.3f} s CPU"
