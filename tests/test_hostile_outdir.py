"""Output directories: checked before any work; a failure at any moment leaves DIR as it was."""

import os

import numpy as np
import pytest

from impedance_pbd._io import check_out_dir, staged_dir
from impedance_pbd.cli import main
from impedance_pbd.errors import InputError
from impedance_pbd.logs import DemonstrationLog, write_log


def _snapshot(root):
    """Every entry under root: kind and bytes (byte-for-byte comparison)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = "dir"
        for f in filenames:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, root)] = open(p, "rb").read()
    return out


@pytest.fixture()
def small_log(tmp_path):
    n = 600
    t = np.arange(n) * 1e-3
    pos = np.column_stack([0.4 + 0.01 * t, np.full(n, 0.1), np.full(n, -0.45)])
    frc = np.zeros((n, 3))
    frc[200:400, 2] = -5.0
    p = tmp_path / "log.csv"
    write_log(DemonstrationLog(t, pos, frc), p)
    return p


def _run(argv):
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


@pytest.mark.parametrize("command", ["identify", "plan", "replay", "simulate", "reproduce",
                                     "demo"])
def test_every_command_checks_out_before_any_work(command, small_log, tmp_path, capsys):
    file_out = tmp_path / "a_file"
    file_out.write_text("keep")
    args = {"identify": ["identify", small_log], "plan": ["plan", small_log],
            "replay": ["replay", small_log, "--scenario", "wipe-laboratory"],
            "simulate": ["simulate", "thesis-5.2-press"], "reproduce": ["reproduce"],
            "demo": ["demo"]}[command]
    for out, match in [("", "expected a directory name"),
                       (file_out, "exists and is not a directory"),
                       (file_out / "sub", "is a file, not a directory")]:
        assert _run(args + ["--out", out]) == 2, (command, out)
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and match in err, err
        assert "Traceback" not in err
    assert file_out.read_text() == "keep"


def test_out_inside_the_input_and_unwritable_parent(small_log, tmp_path, capsys, monkeypatch):
    assert _run(["identify", small_log, "--out", small_log / "x"]) == 2
    assert "inside the input" in capsys.readouterr().err
    with pytest.raises(InputError, match="expected a directory name"):
        check_out_dir("   ")
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access
    # permissions do not bind for root: make the directory read-only for the check itself
    monkeypatch.setattr(os, "access", lambda p, mode: False if os.fspath(p) == str(ro) else
                        real(p, mode))
    assert _run(["identify", small_log, "--out", ro / "new"]) == 2
    assert "not writable" in capsys.readouterr().err
    assert _run(["identify", small_log, "--out", ro]) == 2
    assert "not writable" in capsys.readouterr().err
    assert os.listdir(ro) == []


def test_clash_with_a_directory_named_like_an_output_leaves_dir_unchanged(small_log, tmp_path,
                                                                           capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "identification.json").mkdir()  # a directory where a file goes
    (out / "identification.json" / "inner.txt").write_text("mine")
    (out / "recursive.csv").write_text("old recursive")
    before = _snapshot(out)
    assert _run(["identify", small_log, "--out", out]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if "error:" in ln]
    assert len(err) == 1 and "is a directory" in err[0], err
    assert _snapshot(out) == before


def test_staged_dir_undoes_a_failure_while_moving(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old a")
    (out / "sub").mkdir()
    (out / "sub" / "keep.txt").write_text("keep")
    before = _snapshot(out)
    real = os.replace
    calls = {"n": 0}

    def failing(src, dst):
        calls["n"] += 1
        if calls["n"] == 4:  # in the middle of the moves
            raise OSError(28, "No space left on device")
        return real(src, dst)

    with pytest.raises(InputError, match="No space left"):
        with staged_dir(out) as stage:
            for name in ("a.txt", "b.txt", "sub/c.txt", "sub/keep.txt", "z.txt"):
                (stage / name).parent.mkdir(parents=True, exist_ok=True)
                (stage / name).write_text("new " + name)
            monkeypatch.setattr(os, "replace", failing)
    monkeypatch.setattr(os, "replace", real)
    assert _snapshot(out) == before
    # a directory where the output needs a file: nothing moves at all
    (out / "z.txt").mkdir()
    before = _snapshot(out)
    with pytest.raises(InputError, match="z.txt"):
        with staged_dir(out) as stage:
            (stage / "a.txt").write_text("new")
            (stage / "z.txt").write_text("new")
    assert _snapshot(out) == before
    # a file where the output needs a directory
    with pytest.raises(InputError, match="not a directory"):
        with staged_dir(out) as stage:
            (stage / "a.txt").mkdir()
            (stage / "a.txt" / "f").write_text("x")
    assert _snapshot(out) == before


def test_staged_dir_creates_nothing_on_failure_and_never_overwrites_an_input(tmp_path):
    out = tmp_path / "deep" / "er" / "out"
    with pytest.raises(RuntimeError):
        with staged_dir(out) as stage:
            (stage / "f.txt").write_text("x")
            raise RuntimeError("boom")
    assert not (tmp_path / "deep").exists()
    assert sorted(os.listdir(tmp_path)) == []
    with staged_dir(out) as stage:
        (stage / "f.txt").write_text("x")
    assert (out / "f.txt").read_text() == "x"
    assert sorted(os.listdir(out)) == ["f.txt"]  # no staging left behind
    inp = out / "f.txt"
    with pytest.raises(InputError, match="would overwrite the input"):
        with staged_dir(out, [inp]) as stage:
            (stage / "f.txt").write_text("y")
    assert inp.read_text() == "x"
