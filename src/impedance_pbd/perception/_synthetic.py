"""Synthetic demonstrations with a known environment (for tests, examples, benchmarks).

A rigid tip moves along a plane, approaches it, presses into it with a
varying, multi-sine penetration while wiping along it, and leaves it again.
The environment is a Kelvin-Voigt (1.1) or Hunt-Crossley (1.2) element along
the plane's normal, without friction; the force is the one the tip applies to
the environment (pointing into it), evaluated from the analytic trajectory
(continuous-time model, sampled).  Everything is a function of the time
array, so arbitrarily long logs can be generated in chunks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impedance_pbd.defaults import ENV_DAMPING, ENV_STIFFNESS, SAMPLE_TIME

__all__ = ["PlaneContactScenario"]


def _multisine(t: np.ndarray, amps, freqs, phases) -> tuple[np.ndarray, np.ndarray]:
    v = np.zeros_like(t)
    dv = np.zeros_like(t)
    for a, f, ph in zip(amps, freqs, phases, strict=True):
        w = 2.0 * np.pi * f
        v += a * np.sin(w * t + ph)
        dv += a * w * np.cos(w * t + ph)
    return v, dv


@dataclass(frozen=True)
class PlaneContactScenario:
    """Free motion, pressing and wiping on a plane, free motion (one cycle or periodic).

    Attributes
    ----------
    surface_point : tuple of 3 float
        A point of the undeformed surface, base frame, m.
    normal : tuple of 3 float
        Outward unit normal (pointing out of the environment), base frame.
    tangent : tuple of 3 float
        Wiping direction (orthogonal to ``normal``).
    stiffness : float
        k_E, N/m (Kelvin-Voigt) or N/m^exponent (Hunt-Crossley).
    damping : float
        b_E, N s/m (Kelvin-Voigt) or N s/m^(exponent+1) (Hunt-Crossley).
    exponent : float
        Hunt-Crossley exponent n; 1 with ``model="kelvin-voigt"``.
    model : {"kelvin-voigt", "hunt-crossley"}
    contact_start, contact_end : float
        Centres of the approach and retreat, s (contact begins a little after
        ``contact_start`` and ends a little before ``contact_end``).
    duration : float
        Length of one cycle, s; with ``periodic`` the motion repeats.
    lift : float
        Height above the surface during free motion, m.
    transition_time : float
        Time constant of the approach and retreat, s.
    mean_penetration, penetration_amplitude : float
        Penetration of the rigid tip in contact: mean and multi-sine
        amplitude (sum of the component amplitudes), m.
    wipe_amplitude : float
        Amplitude of the tangential wiping motion, m.
    free_motion_amplitude : float or None
        Amplitude of the motion along the normal during free motion, m
        (default a third of ``lift``).
    force_noise, position_noise : float
        Standard deviation of white measurement noise, N and m.
    seed : int
        Seed of the noise generator (noise depends on the sample index).
    periodic : bool
        Repeat the cycle every ``duration`` seconds.
    """

    surface_point: tuple[float, float, float] = (0.42426, 0.49497, 0.25980)
    normal: tuple[float, float, float] = (0.0, 1.0, 0.0)
    tangent: tuple[float, float, float] = (1.0, 0.0, 0.0)
    stiffness: float = ENV_STIFFNESS
    damping: float = ENV_DAMPING
    exponent: float = 1.0
    model: str = "kelvin-voigt"
    contact_start: float = 2.0
    contact_end: float = 8.0
    duration: float = 10.0
    lift: float = 0.03
    transition_time: float = 0.15
    mean_penetration: float = 2.0e-4
    penetration_amplitude: float = 1.2e-4
    wipe_amplitude: float = 0.04
    free_motion_amplitude: float | None = None
    force_noise: float = 0.0
    position_noise: float = 0.0
    seed: int = 0
    periodic: bool = False

    # -------------------------------------------------------------- geometry
    def _height(self, tc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Height of the rigid tip above the surface and its rate (m, m/s)."""
        tau = self.transition_time
        a = (tc - self.contact_start) / tau
        b = (tc - self.contact_end) / tau
        w = 0.5 * (np.tanh(a) - np.tanh(b))
        dw = 0.5 * (1.0 / np.cosh(a) ** 2 - 1.0 / np.cosh(b) ** 2) / tau
        amp = self.penetration_amplitude
        osc, dosc = _multisine(
            tc, [0.5 * amp, 0.3 * amp, 0.2 * amp], [1.3, 3.7, 0.6], [0.0, 1.0, 2.0]
        )
        # the oscillation sets in only once the tip is well in contact (w^3)
        pen = self.mean_penetration + osc * w**3
        dpen = dosc * w**3 + 3.0 * osc * w**2 * dw
        h = self.lift * (1.0 - w) - pen * w
        dh = -self.lift * dw - dpen * w - pen * dw
        # free motion also moves along the normal (persistent excitation there)
        fa = 0.33 * self.lift if self.free_motion_amplitude is None else self.free_motion_amplitude
        fm, dfm = _multisine(tc, [0.6 * fa, 0.4 * fa], [0.9, 2.3], [0.3, 1.7])
        h = h + fm * (1.0 - w) ** 3
        dh = dh + dfm * (1.0 - w) ** 3 - 3.0 * fm * (1.0 - w) ** 2 * dw
        return h, dh

    def _wipe(self, tc: np.ndarray) -> np.ndarray:
        amp = self.wipe_amplitude
        s, _ = _multisine(tc, [0.6 * amp, 0.3 * amp, 0.1 * amp], [0.35, 1.1, 2.9],
                          [0.0, 0.5, 1.5])
        return s

    def true_height(self, t: np.ndarray) -> np.ndarray:
        """Height of the rigid tip above the surface at ``t`` (m), noise-free."""
        t = np.asarray(t, dtype=float)
        tc = np.mod(t, self.duration) if self.periodic else t
        return self._height(tc)[0]

    def contact_intervals(self, t: np.ndarray) -> list[tuple[int, int]]:
        """Sample intervals ``[first, last]`` where the rigid tip penetrates."""
        inside = self.true_height(t) < 0.0
        edges = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
        starts = np.nonzero(edges == 1)[0]
        ends = np.nonzero(edges == -1)[0] - 1
        return list(zip(starts.tolist(), ends.tolist(), strict=True))

    # -------------------------------------------------------------- signals
    def signals(self, t: np.ndarray, index0: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Position of the rigid tip and force applied to the environment.

        Parameters
        ----------
        t : array, shape (n_samples,)
            Times, s.
        index0 : int
            Global index of ``t[0]`` (so that chunked noise equals unchunked).

        Returns
        -------
        position : ndarray, shape (n_samples, 3)
            m, base frame.
        force : ndarray, shape (n_samples, 3)
            N, base frame; ``-(k d + b d') n`` (KV) or ``-(k d^n + b d^n d') n``
            (HC) while the penetration ``d > 0``, else 0 (docs/theory.md §1.1, 1.2, as
            printed, unclamped).
        """
        t = np.asarray(t, dtype=float)
        tc = np.mod(t, self.duration) if self.periodic else t
        n = np.asarray(self.normal, dtype=float)
        n = n / np.linalg.norm(n)
        tg = np.asarray(self.tangent, dtype=float)
        tg = tg - (tg @ n) * n
        tg = tg / np.linalg.norm(tg)
        h, dh = self._height(tc)
        s = self._wipe(tc)
        pos = np.asarray(self.surface_point, dtype=float) + np.outer(h, n) + np.outer(s, tg)
        delta = -h  # penetration of the rigid tip
        ddelta = -dh
        inside = delta > 0.0
        if self.model == "kelvin-voigt":
            mag = self.stiffness * delta + self.damping * ddelta
        elif self.model == "hunt-crossley":
            dn = np.where(inside, np.abs(delta) ** self.exponent, 0.0)
            mag = self.stiffness * dn + self.damping * dn * ddelta
        else:
            raise ValueError(f"unknown contact model {self.model!r}")
        mag = np.where(inside, mag, 0.0)
        force = -np.outer(mag, n)
        if self.force_noise > 0.0 or self.position_noise > 0.0:
            # noise by global sample index: chunked generation equals unchunked
            rng_f, rng_p = self._noise(index0, len(t))
            force = force + self.force_noise * rng_f
            pos = pos + self.position_noise * rng_p
        return pos, force

    def _noise(self, index0: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        block = 4096
        b0 = index0 // block
        b1 = (index0 + n - 1) // block if n else b0
        fs, ps = [], []
        for b in range(b0, b1 + 1):
            rng = np.random.default_rng([self.seed, b])
            fs.append(rng.standard_normal((block, 3)))
            ps.append(rng.standard_normal((block, 3)))
        f = np.concatenate(fs)
        p = np.concatenate(ps)
        off = index0 - b0 * block
        return f[off : off + n], p[off : off + n]

    def log_arrays(
        self, sample_time: float = SAMPLE_TIME, t_end: float | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, position, force)`` sampled from 0 to ``t_end`` (default one cycle)."""
        t_end = self.duration if t_end is None else t_end
        n = int(round(t_end / sample_time))
        t = np.arange(n) * sample_time
        pos, force = self.signals(t)
        return t, pos, force
