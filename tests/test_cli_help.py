"""The command line's help is fast: building the parser imports no numerical stack."""

from __future__ import annotations

import json
import subprocess
import sys

_PROBE = r"""
import json, sys, time
t0 = time.perf_counter()
from impedance_pbd.cli import build_parser
parser = build_parser()
texts = [parser.format_help()]
sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
for name, p in sub.choices.items():
    texts.append(p.format_help())
elapsed = time.perf_counter() - t0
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
    # the real figure is a few milliseconds; the bound leaves room for a loaded machine
    assert r["elapsed"] < 1.0


def test_help_subprocess_is_fast():
    import time

    for args in (["--help"], ["reproduce", "--help"], ["simulate", "--help"]):
        t = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "impedance_pbd.cli", *args],
                             capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        assert "usage: impedance-pbd" in out.stdout
        assert time.perf_counter() - t < 3.0  # generous: ~0.1 s unloaded
