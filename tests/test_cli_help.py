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


def test_help_subprocess_is_fast():
    # issue 9: every --help under 0.3 s; measured as the child's CPU time (user + system),
    # which other jobs on the machine do not inflate (about 0.14 s here, interpreter start
    # included)
    import resource

    for args in (["--help"], ["reproduce", "--help"], ["simulate", "--help"]):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        out = subprocess.run([sys.executable, "-m", "impedance_pbd.cli", *args],
                             capture_output=True, text=True)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        assert out.returncode == 0, out.stderr
        assert "usage: impedance-pbd" in out.stdout
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        assert cpu < 0.3, f"{args}: {cpu:.3f} s CPU"
