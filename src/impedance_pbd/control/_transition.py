"""Contact-transition control (docs/theory.md §4.6): force hysteresis and gain smoothing (5.1).

The hysteresis selects ``Q in {0, 1}`` (free / constrained gain set) from the
normal contact force.  The thesis smooths the step change of every gain with
the second-order filter (5.1), ``G(s) = w^2 / (s^2 + 2 zeta w s + w^2)``.

Equivalence used by the simulator: the selected gain is the affine function
``G(t) = G_free + (G_con - G_free) Q(t)`` of the scalar ``Q``.  The filter is
linear and time-invariant with unit DC gain, so filtering every gain entry
(each started at rest at its own value) gives exactly
``G_free + (G_con - G_free) s(t)``, where ``s`` is ``Q`` filtered once: the
filter maps the constant ``G_free`` to itself and ``(G_con - G_free) Q`` to
``(G_con - G_free) s``.  Two filter states (``s``, ``s_dot``) therefore replace
one filter per gain.  (When ``G_free``, ``G_con`` themselves vary in time, the
blend is the natural generalisation; it no longer equals filtering each
scheduled gain.)
"""

from __future__ import annotations

import numpy as np

from impedance_pbd.control._gains import ImpedanceGains, Transition

__all__ = ["hysteresis_step", "gain_filter_derivative", "blend_gains", "ForceHysteresis"]


def hysteresis_step(Q: int, force: float, transition: Transition) -> int:
    """One update of the force hysteresis (thesis Fig. 4.4).

    Parameters
    ----------
    Q : int
        Current switch state (0 free motion, 1 constrained motion).
    force : float
        Measured contact force magnitude, N.
    transition : Transition

    Returns
    -------
    Q : int
        ``1`` if ``Q == 0`` and ``force > force_high``; ``0`` if ``Q == 1`` and
        ``force <= force_low``; unchanged in between (the safety region).
    """
    if Q == 0 and force > transition.force_high:
        return 1
    if Q == 1 and force <= transition.force_low:
        return 0
    return Q


def gain_filter_derivative(state: np.ndarray, Q: float, transition: Transition) -> np.ndarray:
    """Time derivative of the filter (5.1) state ``(s, s_dot)`` for input ``Q``.

    Parameters
    ----------
    state : array, shape (2,)
        ``(s, s_dot)``.
    Q : float
        Hysteresis switch (0 or 1).
    transition : Transition
        ``omega_n`` (rad/s) and ``zeta``.
    """
    w, z = transition.omega_n, transition.zeta
    s, sd = state
    return np.array([sd, w * w * (Q - s) - 2.0 * z * w * sd])


def blend_gains(free: ImpedanceGains, constrained: ImpedanceGains, s: float) -> ImpedanceGains:
    """``G_free + (G_con - G_free) s`` for every gain entry (see module docstring).

    Parameters
    ----------
    free, constrained : ImpedanceGains
        Gain sets of free and constrained motion.
    s : float
        Blend in [0, 1], the filtered hysteresis switch (5.1).
    """
    v = free.flat() + (constrained.flat() - free.flat()) * float(s)
    return ImpedanceGains.from_flat(v)


class ForceHysteresis:
    """Stateful wrapper of :func:`hysteresis_step`.

    Parameters
    ----------
    transition : Transition
    initial : int
        Initial switch state.
    """

    def __init__(self, transition: Transition, initial: int = 0) -> None:
        self.transition = transition
        self.Q = int(initial)

    def update(self, force: float) -> int:
        """Feed one force sample (N); returns the new Q."""
        self.Q = hysteresis_step(self.Q, force, self.transition)
        return self.Q
