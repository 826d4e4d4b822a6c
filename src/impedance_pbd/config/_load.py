"""One loader for both TOML dialects: simulation scenarios and task files.

A :class:`Dialect` names the root dataclass of a file, where its built-in
files live and what is checked after the tables are parsed; :meth:`Dialect.parse`
and :meth:`Dialect.load` read text, a built-in name or a path, and raise
:class:`~impedance_pbd.InputError` with one line naming the file (and, from
:func:`~impedance_pbd.config.parse_table`, the table and key).
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from impedance_pbd.config._validate import parse_table
from impedance_pbd.errors import InputError

__all__ = ["Dialect"]


@dataclass(frozen=True)
class Dialect:
    """A TOML file format parsed into the frozen dataclass ``root``.

    Attributes
    ----------
    kind : str
        The file kind in messages (``"scenario"``, ``"task"``).
    root : type
        Dataclass of the whole file (fields with :func:`~impedance_pbd.config.spec`).
    package, folder : str
        Where the built-in ``*.toml`` files are (``resources.files(package) / folder``).
    builtin_label : str
        How the list of built-ins is introduced in an unknown-name message.
    finish : callable, optional
        ``finish(data, obj, where) -> obj``: checks or completes the parsed file
        (``data`` is the raw TOML dictionary; ``None`` parses it first, to refuse
        a file of the other dialect before its tables are read).
    where_is_name : bool
        Name a file in messages (and in ``finish``) by its file name rather than
        by the path it was given as.
    variant : callable, optional
        ``variant(data, where) -> obj | None``: a file of another root type in the
        same dialect (e.g. a 3-D task on a URDF arm) parsed by its own code, or
        ``None`` for the usual ``root``.
    """

    kind: str
    root: type
    package: str
    folder: str
    builtin_label: str
    finish: Callable | None = None
    where_is_name: bool = False
    variant: Callable | None = None

    def _dir(self):
        return resources.files(self.package) / self.folder

    def builtin_names(self) -> list[str]:
        """Names of the built-in files, sorted."""
        return sorted(p.name[:-5] for p in self._dir().iterdir() if p.name.endswith(".toml"))

    def builtin_text(self, name: str) -> str:
        """The TOML text of the built-in file ``name``."""
        names = self.builtin_names()
        if name not in names:
            raise InputError(f"unknown {self.builtin_label} {name!r}; built-in: {names}")
        return (self._dir() / f"{name}.toml").read_text(encoding="utf-8")

    def parse(self, text: str, where: str = "<string>") -> Any:
        """Parse and validate TOML ``text``; ``where`` names the source in errors."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{where}: invalid TOML ({exc})") from None
        if self.finish is not None:
            self.finish(data, None, where)
        if self.variant is not None:
            alt = self.variant(data, where)
            if alt is not None:
                return alt
        obj = parse_table(self.root, data, where)
        return obj if self.finish is None else self.finish(data, obj, where)

    def load(self, source: str | Path) -> Any:
        """A built-in file by name, or a file by path."""
        s = str(source)
        if not s.endswith(".toml") and s in self.builtin_names():
            return self.parse(self.builtin_text(s), f"{s}.toml")
        path = Path(s)
        if not path.is_file():
            raise InputError(f"{s}: no such {self.kind} file or built-in {self.kind} "
                             f"(built-in: {', '.join(self.builtin_names())})")
        where = path.name if self.where_is_name else str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{s}: cannot read ({exc})") from None
        return self.parse(text, where)
