"""Contact models (docs/theory.md §1): a planar surface by point and outward normal,
Kelvin-Voigt (3.3) and Hunt-Crossley (3.4) normal force, unilateral by default,
and optional regularised Coulomb friction along the surface.

Sign convention: ``Environment.force_on_robot`` is the reaction ``f_ext`` on the
end-effector (4.31); the identification's ``f`` is the force on the environment,
``f = -f_ext`` (``Environment.force_on_environment``).
"""

from impedance_pbd.contact._models import (
    ENV_NPARAM,
    HUNT_CROSSLEY,
    KELVIN_VOIGT,
    NO_CONTACT,
    CoulombFriction,
    Environment,
    HuntCrossley,
    KelvinVoigt,
    Plane,
)

__all__ = [
    "Plane",
    "KelvinVoigt",
    "HuntCrossley",
    "CoulombFriction",
    "Environment",
    "NO_CONTACT",
    "KELVIN_VOIGT",
    "HUNT_CROSSLEY",
    "ENV_NPARAM",
]
