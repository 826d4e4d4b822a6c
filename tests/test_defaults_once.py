"""Each parameter default is written once (issue 9: "no parameter default is written twice").

Two checks that can fail: an AST scan of the package for the same keyword (or field) name
given the same non-trivial numeric literal default in two places, and the command line's
option defaults against the library classes they build (no second copy to drift).
"""

from __future__ import annotations

import ast
import dataclasses
from collections import defaultdict
from pathlib import Path

import impedance_pbd

_SRC = Path(impedance_pbd.__file__).parent

# (name, value) pairs still written twice, in files this scan's branch did not own; each
# entry names where.  Remove an entry when its copy is replaced by one constant.
_KNOWN: dict = {}


def _literal(node: ast.AST):
    """A numeric literal (or a tuple of them), else None; bools are not numbers here."""
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        v = _literal(node.operand)
        return None if v is None or isinstance(v, tuple) else -v
    if isinstance(node, ast.Tuple) and node.elts:
        vs = tuple(_literal(e) for e in node.elts)
        return None if any(v is None for v in vs) else vs
    return None


def _trivial(value) -> bool:
    """0, 1, -1 and tuples of 0 and 1: sentinels and identities, not tuned values."""
    vals = value if isinstance(value, tuple) else (value,)
    return all(v in (0, 1, -1) for v in vals)


def _defaults(tree: ast.AST):
    """Yield (name, literal, line) of every signature default, dataclass field default and
    argparse ``default=`` that is a numeric literal."""
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            pos = a.posonlyargs + a.args
            pairs = list(zip(pos[len(pos) - len(a.defaults):], a.defaults, strict=True))
            pairs += [(k, d) for k, d in zip(a.kwonlyargs, a.kw_defaults, strict=True)
                      if d is not None]
            for arg, d in pairs:
                yield arg.arg, _literal(d), node.lineno
        elif isinstance(node, ast.ClassDef):
            for st in node.body:
                if not (isinstance(st, ast.AnnAssign) and st.value is not None
                        and isinstance(st.target, ast.Name)):
                    continue
                v = st.value
                if isinstance(v, ast.Call) and getattr(v.func, "id", "") == "field":
                    v = next((kw.value for kw in v.keywords if kw.arg == "default"), None)
                if v is not None:
                    yield st.target.id, _literal(v), st.lineno
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "add_argument":
            flag = next((a.value for a in node.args if isinstance(a, ast.Constant)), "?")
            for kw in node.keywords:
                if kw.arg == "default":
                    yield flag, _literal(kw.value), node.lineno


def test_no_numeric_default_written_twice():
    places = defaultdict(list)
    for path in sorted(_SRC.rglob("*.py")):
        for name, value, line in _defaults(ast.parse(path.read_text())):
            if value is not None and not _trivial(value):
                places[(name, value)].append(f"{path.relative_to(_SRC)}:{line}")
    twice = {k: v for k, v in places.items() if len(v) > 1 and k not in _KNOWN}
    assert not twice, ("defaults written twice (take them from impedance_pbd.defaults or "
                       f"the owning class): {twice}")
    # the scan sees what it should: defaults.py's values reach the code as names, so
    # the literals that remain are single (a scan that found nothing would prove nothing)
    assert sum(len(v) for v in places.values()) > 100


def _parser_defaults(command: str) -> dict:
    from impedance_pbd.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return {a.dest: a.default for a in sub.choices[command]._actions}


def test_identify_options_default_to_the_estimator_settings():
    from impedance_pbd.cli._identify import _OPTION_OF_FIELD
    from impedance_pbd.perception import EstimatorParams

    lib = EstimatorParams()
    cli = _parser_defaults("identify")
    checked = 0
    for field, option in _OPTION_OF_FIELD.items():
        dest = option.lstrip("-").replace("-", "_")
        if cli[dest] is None:  # from the data or the log (axes, noise floor)
            continue
        assert cli[dest] == getattr(lib, field), (option, cli[dest], getattr(lib, field))
        checked += 1
    assert checked >= 10


def test_sweep_criteria_options_default_to_the_criteria():
    from impedance_pbd.pipeline._sweep import Criteria

    cli = _parser_defaults("sweep")
    fields = dataclasses.fields(Criteria)
    assert len(fields) == 4
    for f in fields:
        assert cli[f.name] == f.default, (f.name, cli[f.name], f.default)
