"""Flat float64 parameter layouts: the vectors that cross into compiled code.

A compiled kernel takes its parameters as one float64 vector (or the tuple of
its entries) and reads each quantity at a fixed offset.  Each such layout is a
:class:`FlatLayout`, a table of named fields laid end to end, defined once
beside the dataclass that packs it:

========================================  ==================  ==========================
layout                                    defined in          packed by
========================================  ==================  ==========================
``GAIN`` (one gain set)                   ``control/_layouts``  ``ImpedanceGains.flat``
``CTRL`` (controller settings)            ``control/_layouts``  ``ControllerConfig.kernel_params``
``REF`` (references at one instant)       ``control/_layouts``  ``simulation._runner.pack_inputs``
``ENV`` (environment)                     ``contact/_models``   ``Environment.kernel_params``
``PLANT`` (motors, springs, hand)         ``simulation/_plant`` ``FlexibleJointPlant.kernel_params``
``SIM_ARM`` (simulation arm)              ``robots/_kernels``   ``SimulationArm.kernel_params``
========================================  ==================  ==========================

The packer calls :meth:`FlatLayout.pack` with every field by name; the kernel
reads the fields through module-level offset constants taken from the same
table (``KX = GAIN.offset("K_x")``, then ``gn[KX + 4]`` for ``K_x[1, 1]``),
which numba freezes as compile-time integers.  This module imports numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Field", "FlatLayout"]


@dataclass(frozen=True)
class Field:
    """One named field of a :class:`FlatLayout`.

    Attributes
    ----------
    name : str
    size : int
        Number of float64 entries (a matrix is stored row-major).
    doc : str
        Meaning and unit.
    offset : int
        Index of the first entry in the flat vector.
    """

    name: str
    size: int
    doc: str
    offset: int


class FlatLayout:
    """A table of named fields laid end to end in one float64 vector.

    Parameters
    ----------
    name : str
        What the vector holds (for messages).
    fields : sequence of (name, size, doc)
        The fields in storage order.
    """

    def __init__(self, name: str, fields) -> None:
        self.name = name
        out = []
        offset = 0
        for fname, size, doc in fields:
            out.append(Field(fname, int(size), doc, offset))
            offset += int(size)
        names = [f.name for f in out]
        if len(set(names)) != len(names):
            raise ValueError(f"{name} layout: duplicate field names {names}")
        self.fields: tuple[Field, ...] = tuple(out)
        self.size: int = offset
        self._by_name = {f.name: f for f in out}

    def offset(self, name: str) -> int:
        """Index of the first entry of field ``name``."""
        return self._by_name[name].offset

    def offsets(self, *names: str) -> tuple[int, ...]:
        """:meth:`offset` of each of ``names``."""
        return tuple(self.offset(n) for n in names)

    def slice(self, name: str) -> slice:
        """The entries of field ``name`` in the flat vector."""
        f = self._by_name[name]
        return slice(f.offset, f.offset + f.size)

    def pack(self, **values) -> np.ndarray:
        """The flat vector (size,) float64 from every field by name.

        Each value is flattened row-major and must have the field's size; a
        missing or unknown field is an error (a programming error: the packers
        are internal).
        """
        missing = [f.name for f in self.fields if f.name not in values]
        unknown = [n for n in values if n not in self._by_name]
        if missing or unknown:
            raise KeyError(f"{self.name} layout: missing fields {missing}, unknown {unknown}")
        v = np.empty(self.size, dtype=np.float64)
        for f in self.fields:
            a = np.asarray(values[f.name], dtype=np.float64).ravel()
            if a.size != f.size:
                raise ValueError(f"{self.name} layout: field {f.name!r} takes {f.size} "
                                 f"values, got {a.size}")
            v[f.offset:f.offset + f.size] = a
        return v

    def unpack(self, vector) -> dict[str, np.ndarray]:
        """Inverse of :meth:`pack`: ``{name: entries}`` (views, 1-D)."""
        v = np.asarray(vector, dtype=np.float64)
        if v.shape != (self.size,):
            raise ValueError(f"{self.name} layout: expected shape ({self.size},), "
                             f"got {v.shape}")
        return {f.name: v[f.offset:f.offset + f.size] for f in self.fields}

    def table(self) -> str:
        """The layout as text, one field a line (``offset-last name: doc``)."""
        lines = []
        for f in self.fields:
            at = f"{f.offset}" if f.size == 1 else f"{f.offset}-{f.offset + f.size - 1}"
            lines.append(f"{at:>6}  {f.name}: {f.doc}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"FlatLayout({self.name!r}, {len(self.fields)} fields, size {self.size})"
