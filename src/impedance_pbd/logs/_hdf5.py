"""HDF5 demonstrations through ``h5py`` (robomimic- and LeRobot-style layouts).

A file holds one or several demonstrations, each a group of arrays (e.g.
robomimic's ``data/demo_0/obs/robot0_eef_pos``).  The user names the
demonstration group (``--demo data/demo_0``) and the datasets relative to it
(``--columns t=timestamp,position=obs/robot0_eef_pos,force=obs/ft_force,
orientation=obs/robot0_eef_quat``); without a time dataset ``--rate`` gives
the sampling rate.  Position arrays are (n, 3), force and torque (n, 3),
orientation (n, 4) ``qx,qy,qz,qw``, time (n,); ``x``, ``y``, ``z``, ``fx``, ...
may also be given one (n,) dataset each.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from impedance_pbd.errors import InputError

__all__ = ["is_hdf5", "list_demos", "read_hdf5_arrays", "HDF5_KEYS"]

#: Dataset keys a column map may name for an HDF5 source, with their widths.
HDF5_KEYS = {"t": 1, "position": 3, "force": 3, "orientation": 4, "torque": 3,
             "x": 1, "y": 1, "z": 1, "fx": 1, "fy": 1, "fz": 1,
             "qx": 1, "qy": 1, "qz": 1, "qw": 1, "tx": 1, "ty": 1, "tz": 1}

def _h5py():
    try:
        import h5py
    except ImportError:
        raise InputError("reading HDF5 needs the 'h5py' package: pip install "
                         "'impedance-pbd[robot]'") from None
    return h5py


def is_hdf5(path: str | os.PathLike) -> bool:
    """An ``.h5``/``.hdf5``/``.hdf``/``.he5`` name (a misnamed file is reported by the reader)."""
    return Path(path).suffix.lower() in (".h5", ".hdf5", ".hdf", ".he5")


def _open(path):
    h5py = _h5py()
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: cannot read: no such file")
    try:
        return h5py.File(p, "r")
    except OSError as exc:
        raise InputError(f"{p}: cannot read as HDF5: {' '.join(str(exc).split())[:120]}") from None


def list_demos(path: str | os.PathLike) -> list[tuple[str, list[tuple[str, tuple[int, ...]]]]]:
    """The groups that hold datasets, each with its datasets' paths and shapes.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    list of (group, [(dataset path relative to the group, shape), ...])
        Groups in file order; robomimic's ``data/demo_k`` are listed with
        everything below them.
    """
    h5py = _h5py()
    out: dict[str, list] = {}
    with _open(path) as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                parts = name.split("/")
                # the demonstration: the deepest group whose name looks like one, else the parent
                idx = max((i for i, s in enumerate(parts[:-1]) if s.startswith(("demo", "episode",
                                                                                 "traj"))),
                          default=len(parts) - 2)
                group = "/".join(parts[:idx + 1]) or "/"
                rel = "/".join(parts[idx + 1:])
                out.setdefault(group, []).append((rel, tuple(obj.shape)))

        f.visititems(visit)
    return list(out.items())


def read_hdf5_arrays(path: str | os.PathLike, demo: str | None,
                     datasets: dict[str, str]) -> tuple[str, dict[str, np.ndarray]]:
    """Read the named datasets of one demonstration.

    Parameters
    ----------
    path : str or path-like
    demo : str or None
        Group of the demonstration; ``None``: the file's only one (an error
        naming them when there are several).
    datasets : dict of str to str
        Key (see :data:`HDF5_KEYS`) -> dataset path relative to ``demo``.

    Returns
    -------
    demo : str
        The group read.
    arrays : dict of str to array
        Each of shape (n,) or (n, k) as :data:`HDF5_KEYS` says, float64.
    """
    h5py = _h5py()
    demos = list_demos(path)
    names = [g for g, _ in demos]
    if demo is None:
        if len(names) != 1:
            raise InputError(f"{path}: holds {len(names)} demonstrations ({', '.join(names[:8])}"
                             f"{', ...' if len(names) > 8 else ''}); choose one with --demo")
        demo = names[0]
    if not datasets:
        have = dict(demos).get(demo, [])
        raise InputError(f"{path}: name the datasets with --columns t=...,position=...,force=... "
                         f"(demonstration {demo!r} has {', '.join(r for r, _ in have[:10])})")
    out = {}
    with _open(path) as f:
        if demo not in f or not isinstance(f[demo], h5py.Group):
            raise InputError(f"{path}: no demonstration group {demo!r} (groups: "
                             f"{', '.join(names[:10]) or 'none'})")
        g = f[demo]
        n = None
        for key, rel in datasets.items():
            if key not in HDF5_KEYS:
                raise InputError(f"--columns: unknown key {key!r} for HDF5; expected some of "
                                 f"{', '.join(HDF5_KEYS)}")
            if rel not in g or not isinstance(g[rel], h5py.Dataset):
                rels = [r for r, _ in dict(demos).get(demo, [])]
                raise InputError(f"{path}: no dataset {demo}/{rel} (given for {key!r}); "
                                 f"{demo} has {', '.join(rels[:10]) or 'no datasets'}")
            ds = g[rel]
            if ds.dtype.kind not in "fiu":
                raise InputError(f"{path}: dataset {demo}/{rel} holds {ds.dtype}, not numbers")
            a = np.asarray(ds[()], dtype=float)
            k = HDF5_KEYS[key]
            if a.ndim == 2 and a.shape[1] == 1 and k == 1:
                a = a[:, 0]
            if (k == 1 and a.ndim != 1) or (k > 1 and (a.ndim != 2 or a.shape[1] != k)):
                want = "(n,)" if k == 1 else f"(n, {k})"
                raise InputError(f"{path}: dataset {demo}/{rel} ({key}) has shape {a.shape}; "
                                 f"expected {want}")
            if n is not None and a.shape[0] != n:
                raise InputError(f"{path}: dataset {demo}/{rel} has {a.shape[0]} rows, the "
                                 f"others {n}; expected one row per sample")
            n = a.shape[0]
            out[key] = a
    return demo, out
