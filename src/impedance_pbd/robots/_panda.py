"""The shipped Franka Emika Panda and access to ``example-robot-data``'s URDFs.

The PyPI package ``example-robot-data`` (the ``arms`` extra) installs its robot
descriptions under ``cmeel.prefix/share/example-robot-data/robots/``; older
releases also have a Python module ``example_robot_data`` with the same files.
"""

from __future__ import annotations

import os
from importlib import resources
from typing import TYPE_CHECKING

from impedance_pbd.errors import InputError

if TYPE_CHECKING:
    from impedance_pbd.robots._urdf import UrdfArm

__all__ = ["example_robot_data_file", "panda", "PANDA_CONFIG"]

#: The shipped robot configuration of the Panda (TOML; see the comments in it).
PANDA_CONFIG = "arms/panda.toml"


def example_robot_data_file(relative: str) -> str:
    """Absolute path of a file of the ``example-robot-data`` package.

    Parameters
    ----------
    relative : str
        Path below ``robots/``, e.g. ``panda_description/urdf/panda.urdf``.

    Raises
    ------
    InputError
        If the package is not installed or has no such file.
    """
    from importlib import metadata

    candidates = []
    try:
        dist = metadata.distribution("example-robot-data")
        candidates.append(str(dist.locate_file(
            f"cmeel.prefix/share/example-robot-data/robots/{relative}")))
    except metadata.PackageNotFoundError:
        pass
    try:  # releases with the Python module
        import example_robot_data

        candidates.append(os.path.join(example_robot_data.getModelPath(relative), relative))
    except (ImportError, AttributeError, OSError, ValueError):
        pass
    for path in candidates:
        if os.path.isfile(path):
            return path
    raise InputError(f"example-robot-data: no file robots/{relative}; install it with "
                     f"pip install 'impedance-pbd[arms]'")


def panda(config: str | os.PathLike | None = None) -> UrdfArm:
    """The Franka Emika Panda as a 7-joint flexible-joint :class:`UrdfArm`.

    Parameters
    ----------
    config : str or os.PathLike, optional
        A robot configuration TOML to use instead of the shipped one
        (``impedance_pbd/robots/arms/panda.toml``).

    Returns
    -------
    UrdfArm
        End-effector frame ``panda_hand_tcp``, finger joints locked at 0,
        joints data attached, ``arm.home`` the ready pose (7,), rad.
    """
    from impedance_pbd.robots._flexible import load_arm_config

    if config is None:
        with resources.as_file(resources.files("impedance_pbd.robots") / PANDA_CONFIG) as p:
            return load_arm_config(p).build()
    return load_arm_config(config).build()
