"""Atomic output: nothing is ever half-written.

Files are written to a temporary sibling and renamed into place; a whole output
directory is checked before any work (:func:`check_out_dir`), staged in a
temporary directory and moved into place only when every file of it has been
written and no clash was found, so an error leaves ``DIR`` untouched.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

__all__ = ["atomic_write_bytes", "atomic_write_text", "write_json", "staged_dir", "check_out_dir",
           "to_jsonable"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples and dataclass-like dicts to JSON types."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        kind = obj.dtype.kind
        if kind in "biu" or (kind == "f" and bool(np.isfinite(obj).all())):
            return obj.tolist()  # nested lists of Python bool/int/float: JSON types already
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        v = float(obj)
        if v != v or v in (float("inf"), float("-inf")):
            return None
        return v
    return obj


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented, key-sorted JSON atomically (deterministic bytes)."""
    text = json.dumps(to_jsonable(obj), indent=2, sort_keys=True) + "\n"
    return atomic_write_text(path, text)


def _nearest_existing(path: Path) -> Path:
    """``path`` or its closest ancestor that exists (``lexists``)."""
    p = path
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def check_out_dir(out: str | os.PathLike, inputs: Iterable[str | os.PathLike | None] = (),
                  option: str = "--out") -> Path:
    """Check an output directory before any work starts.

    Parameters
    ----------
    out : str or path-like
        The directory the command will write into (created when missing).
    inputs : iterable of str or path-like
        The command's input files (``None`` entries are skipped); ``out`` must
        not lie inside, or be, one of them.
    option : str
        Names the option in messages.

    Returns
    -------
    Path
        ``out`` as a path.

    Raises
    ------
    InputError
        One line: an empty name; an existing entry that is not a directory (a
        regular file, a dangling link); a directory that is not writable; a
        missing directory whose nearest existing ancestor is a file or not
        writable; ``out`` inside an input path.
    """
    from impedance_pbd.errors import InputError

    s = os.fspath(out)
    if not isinstance(s, str) or not s.strip():
        raise InputError(f"{option}: expected a directory name, got {s!r}")
    if "\0" in s:
        raise InputError(f"{option}: expected a directory name, got one with a NUL character")
    p = Path(s)
    rp = Path(os.path.abspath(p)).resolve()
    for inp in inputs:
        if inp is None or not os.path.lexists(os.fspath(inp)):
            continue  # (a built-in scenario name, a missing file: reported by its reader)
        ri = Path(os.path.abspath(os.fspath(inp))).resolve()
        if rp == ri or ri in rp.parents:
            raise InputError(f"{option} {s}: lies inside the input {os.fspath(inp)}; choose a "
                             f"directory elsewhere")
    if os.path.lexists(p):
        if p.is_symlink() and not p.exists():
            raise InputError(f"{option} {s}: is a dangling symbolic link, not a directory")
        if not p.is_dir():
            raise InputError(f"{option} {s}: exists and is not a directory")
        if not os.access(p, os.W_OK | os.X_OK):
            raise InputError(f"{option} {s}: directory is not writable")
        return p
    anc = _nearest_existing(Path(os.path.abspath(p)))
    if not anc.is_dir():
        raise InputError(f"{option} {s}: cannot create it: {anc} is a file, not a directory")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise InputError(f"{option} {s}: cannot create it: {anc} is not writable")
    return p


def _rel(path: Path, root: Path) -> str:
    return path.relative_to(root).as_posix()


def _commit(stage: Path, out: Path, protect: list[Path]) -> None:
    """Move every entry of ``stage`` into ``out``; all or nothing (see :func:`staged_dir`)."""
    from impedance_pbd.errors import InputError

    entries = sorted(stage.rglob("*"))
    dirs = [e for e in entries if e.is_dir() and not e.is_symlink()]
    files = [e for e in entries if not (e.is_dir() and not e.is_symlink())]
    # every clash is found before anything moves
    for d in dirs:
        dst = out / d.relative_to(stage)
        if os.path.lexists(dst) and (dst.is_symlink() or not dst.is_dir()):
            raise InputError(f"{out}: cannot write the directory {_rel(d, stage)}/: {dst} "
                             f"exists and is not a directory; nothing was written")
    for f in files:
        dst = out / f.relative_to(stage)
        if os.path.lexists(dst) and dst.is_dir() and not dst.is_symlink():
            raise InputError(f"{out}: cannot write {_rel(f, stage)}: {dst} is a directory; "
                             f"nothing was written")
        if os.path.lexists(dst) and Path(os.path.abspath(dst)).resolve() in protect:
            raise InputError(f"{out}: writing {_rel(f, stage)} would overwrite the input "
                             f"{dst}; choose another output directory; nothing was written")
    created: list[Path] = []
    moved: list[tuple[Path, Path | None]] = []
    backup = Path(tempfile.mkdtemp(prefix=".backup.", dir=stage)) if os.path.isdir(out) else None
    try:
        missing = []
        p = Path(os.path.abspath(out))
        while not os.path.lexists(p):
            missing.append(p)
            p = p.parent
        for d in reversed(missing):
            os.mkdir(d)
            created.append(d)
        for d in dirs:
            dst = out / d.relative_to(stage)
            if not os.path.lexists(dst):
                os.mkdir(dst)
                created.append(dst)
        for i, f in enumerate(files):
            dst = out / f.relative_to(stage)
            if os.path.lexists(dst):
                assert backup is not None
                bk = backup / str(i)
                os.replace(dst, bk)
                moved.append((dst, bk))
                os.replace(f, dst)
            else:
                os.replace(f, dst)
                moved.append((dst, None))
    except BaseException as exc:
        for dst, prev in reversed(moved):
            with contextlib.suppress(OSError):
                if prev is None:
                    os.unlink(dst)
                else:
                    os.replace(prev, dst)
        for d in reversed(created):
            with contextlib.suppress(OSError):
                os.rmdir(d)
        if isinstance(exc, OSError):
            raise InputError(f"{out}: cannot write: {exc.strerror or exc}; nothing was "
                             f"written") from None
        raise


@contextlib.contextmanager
def staged_dir(out: str | os.PathLike,
               inputs: Iterable[str | os.PathLike | None] = ()) -> Iterator[Path]:
    """Stage an output directory and move its files into ``out`` on success.

    ``out`` is checked first (:func:`check_out_dir`).  The block writes into
    the yielded temporary directory (inside ``out`` when it exists, else
    inside its nearest existing ancestor, so every move is a rename on one
    file system).  When the block finishes without an exception every entry
    is moved into ``out``, replacing files of the same name.  Before anything
    moves, every clash is checked: an output whose name exists in ``out`` as
    an entry of the other kind (a directory where a file goes, a file or a
    link where a directory goes) or that is one of ``inputs``.  A failure at
    any moment -- in the block, a clash, an error while moving (then the
    moves already made are undone) -- removes the staging directory and leaves
    ``out`` byte for byte as it was (not created when it did not exist).

    Parameters
    ----------
    out : str or path-like
        Output directory.
    inputs : iterable of str or path-like
        The command's inputs: ``out`` may not lie inside one, and no output
        may overwrite one.

    Yields
    ------
    Path
        The staging directory.

    Raises
    ------
    InputError
        A bad ``out`` (see :func:`check_out_dir`), a clash, or an operating
        system error while writing (one line; nothing is written).
    """
    from impedance_pbd.errors import InputError

    given = [i for i in inputs if i is not None]
    out = check_out_dir(out, given)
    protect = [Path(os.path.abspath(os.fspath(i))).resolve() for i in given]
    base = out if out.is_dir() else _nearest_existing(Path(os.path.abspath(out)))
    try:
        stage = Path(tempfile.mkdtemp(prefix=".impedance-pbd.", suffix=".staging", dir=base))
    except OSError as exc:
        raise InputError(f"{out}: cannot write: {exc.strerror or exc}") from None
    try:
        try:
            yield stage
        except OSError as exc:
            name = getattr(exc, "filename", None)
            if name is not None and Path(os.path.abspath(os.fspath(name))).is_relative_to(stage):
                raise InputError(f"{out}: cannot write "
                                 f"{Path(os.fspath(name)).relative_to(stage).as_posix()}: "
                                 f"{exc.strerror or exc}; nothing was written") from None
            raise
        _commit(stage, out, protect)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
