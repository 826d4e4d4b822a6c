"""Recursive impedance estimator: streaming ``step`` and array ``run``.

Both call the same compiled per-sample kernel
(:func:`impedance_pbd.perception._kernel.run_estimator`), so a 1 kHz control loop
calling :meth:`RecursiveEstimator.step` and an offline call of
:meth:`RecursiveEstimator.run` (on the whole log or on chunks of it) give
bit-identical estimates.  Memory is bounded by the kappa window
(``EstimatorParams.max_kappa_window``), never by the length of the log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from impedance_pbd.errors import InputError
from impedance_pbd.perception import _kernel as kn
from impedance_pbd.perception._params import AXIS_NAMES, EstimatorParams
from impedance_pbd.perception._regression import ParameterBlocks

__all__ = [
    "Discontinuity",
    "StepOutput",
    "RecursiveResult",
    "RecursiveEstimator",
    "run_recursive",
]

_KINDS = {kn.EV_MODEL: "model", kn.EV_GAIN: "contact", kn.EV_LOSS: "release"}

# relative tolerance on the sample interval (same rule as the log reader)
TIME_TOLERANCE = 0.01
_CHUNK = 65536


class Discontinuity(NamedTuple):
    """A detected discontinuity (change of the constraint condition).

    Attributes
    ----------
    onset_index : int
        Last sample under the old condition: ``kappa_c`` of the model-mismatch
        test (3.41); for the force threshold, the last sample at the no-contact
        level before the force crossed the threshold (contact) or the last
        sample above it before the force returned to it (release).  The new
        condition starts at ``onset_index + 1``.
    detection_index : int
        Sample at which the detector decided (``k_c``; threshold crossing).
        The estimator is reset there.
    onset_time, detection_time : float
        The times of those samples, s.
    kind : str
        ``"model"`` (model mismatch), ``"contact"`` or ``"release"`` (threshold).
    provisional : bool
        True for a release whose force has not yet returned to the
        no-contact level (its onset is the smallest force so far).

    Notes
    -----
    With the threshold detector a release is confirmed only when the force
    norm returns to the no-contact level; if it rises above the threshold
    again first (threshold chatter on a noisy ramp) contact was never lost and
    no discontinuity is reported, although the estimator is reset at every
    threshold crossing as in the thesis.
    """

    onset_index: int
    detection_index: int
    onset_time: float
    detection_time: float
    kind: str
    provisional: bool = False


@dataclass(frozen=True)
class StepOutput(ParameterBlocks):
    """Output of one :meth:`RecursiveEstimator.step` (``d`` axes, ``n = 1 + 3d``).

    Attributes
    ----------
    index : int
        Sample index ``k`` (0 for the first sample).
    t : float
        Time, s.
    theta_I : ndarray, shape (n, d)
        ``[c^T; K^T; B^T; M^T]`` (3.18); NaN for the first two samples.
    sigma_I : ndarray, shape (n, d)
        Uncertainty (half-width) of every element (3.29, docs/theory.md §2.5).
    e : float
        Model-mismatch measure (3.41); NaN when not evaluated.
    du : float
        Distance on the scale of forgetting (3.32).
    speed : float
        Norm of the VSF velocity of the identified components, m/s.
    phi, phi_hat : ndarray, shape (d,)
        Model output (3.14) and its estimate with the current model, N.
    kappa : int
        Referential past instant (3.36), -1 when the test was not evaluated.
    contact : bool
        Force norm above ``force_threshold`` (threshold-detector state).
    position : ndarray, shape (d,)
        VSF position ``p = p_r + dp_v`` (3.7), m.
    discontinuities : tuple of Discontinuity
        Discontinuities completed at this sample (usually empty).
    """

    index: int
    t: float
    theta_I: np.ndarray
    sigma_I: np.ndarray
    e: float
    du: float
    speed: float
    phi: np.ndarray
    phi_hat: np.ndarray
    kappa: int
    contact: bool
    position: np.ndarray
    discontinuities: tuple[Discontinuity, ...]


@dataclass(frozen=True)
class RecursiveResult(ParameterBlocks):
    """Per-sample outputs of the recursive estimator (possibly decimated).

    ``m`` is the number of stored samples (every ``decimation``-th), ``d`` the
    number of identified components and ``n = 1 + 3d``.

    Attributes
    ----------
    params : EstimatorParams
    decimation : int
    index : ndarray of int, shape (m,)
        Sample indices ``k`` of the stored rows.
    t : ndarray, shape (m,)
        Time, s.
    theta_I : ndarray, shape (m, n, d)
        Recursive estimate ``[c^T; K^T; B^T; M^T]`` (3.18), SI units.
    sigma_I : ndarray, shape (m, n, d)
        Uncertainty (half-width) of each element (3.29).
    e : ndarray, shape (m,)
        Model mismatch (3.41), NaN where not evaluated.
    du : ndarray, shape (m,)
        Distance on the scale of forgetting (3.32).
    speed : ndarray, shape (m,)
        VSF speed of the identified components, m/s.
    phi, phi_hat : ndarray, shape (m, d)
        Model output (3.14) and its estimate (2.9), N.
    kappa : ndarray of int, shape (m,)
        Referential instant (3.36), -1 where not evaluated.
    contact : ndarray of bool, shape (m,)
        Force norm above the threshold.
    position : ndarray, shape (m, d)
        VSF position (3.7), m.
    discontinuities : tuple of Discontinuity
    """

    params: EstimatorParams
    decimation: int
    index: np.ndarray
    t: np.ndarray
    theta_I: np.ndarray
    sigma_I: np.ndarray
    e: np.ndarray
    du: np.ndarray
    speed: np.ndarray
    phi: np.ndarray
    phi_hat: np.ndarray
    kappa: np.ndarray
    contact: np.ndarray
    position: np.ndarray
    discontinuities: tuple[Discontinuity, ...]

    @property
    def axes(self) -> tuple[int, ...]:
        return self.params.axes


    def columns(self) -> dict[str, np.ndarray]:
        """Named columns for a table (``recursive.csv``), in a fixed order.

        ``t, k, c_<b>, K_<a><b>, B_<a><b>, M_<a><b>`` (``<a>`` position and
        ``<b>`` force component letters, so ``K_xz = dF_z/dp_x``), the same
        names prefixed ``sigma_``, then ``e, du, speed, kappa, contact``,
        ``phi_<b>, phi_hat_<b>, p_<b>`` (VSF position).
        """
        names = parameter_names(self.params.axes)
        flat = self.theta_I.reshape(len(self.t), -1)
        flat_s = self.sigma_I.reshape(len(self.t), -1)
        cols: dict[str, np.ndarray] = {"t": self.t, "k": self.index}
        for j, nm in enumerate(names):
            cols[nm] = flat[:, j]
        for j, nm in enumerate(names):
            cols["sigma_" + nm] = flat_s[:, j]
        cols["e"] = self.e
        cols["du"] = self.du
        cols["speed"] = self.speed
        cols["kappa"] = self.kappa
        cols["contact"] = self.contact.astype(np.int64)
        letters = [AXIS_NAMES[a] for a in self.params.axes]
        for b, lb in enumerate(letters):
            cols["phi_" + lb] = self.phi[:, b]
        for b, lb in enumerate(letters):
            cols["phi_hat_" + lb] = self.phi_hat[:, b]
        for b, lb in enumerate(letters):
            cols["p_" + lb] = self.position[:, b]
        return cols


def parameter_names(axes: tuple[int, ...]) -> list[str]:
    """Names of the elements of ``Theta_I`` in row-major order (rows, then columns).

    Row ``0`` is ``c_<b>``; rows of the K, B, M blocks are ``K_<a><b>`` with
    ``a`` the position and ``b`` the force component (docs/theory.md §2.3 convention).

    Parameters
    ----------
    axes : tuple of int
        Identified Cartesian components (0 = x, 1 = y, 2 = z).

    Returns
    -------
    list of str, length (1 + 3 d) d
    """
    letters = [AXIS_NAMES[a] for a in axes]
    names = [f"c_{b}" for b in letters]
    for blk in "KBM":
        for a in letters:
            for b in letters:
                names.append(f"{blk}_{a}{b}")
    return names


def _readonly(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a``: the compiled kernel then sees one array type for its
    inputs, whatever the caller's flags, so it is compiled once (one specialisation,
    README, Performance / first run)."""
    v = a.view()
    v.flags.writeable = False
    return v


def _check_series(name: str, arr: np.ndarray, n: int | None, ncol: int | None) -> np.ndarray:
    """Shape and finiteness check; returns a C-contiguous float64 read-only view (copy
    only if needed)."""
    a = np.ascontiguousarray(arr, dtype=np.float64)
    if ncol is None:
        if a.ndim != 1 or (n is not None and a.shape[0] != n):
            raise InputError(
                f"{name}: expected shape ({n if n is not None else 'n'},), got {a.shape}"
            )
    else:
        if a.ndim != 2 or a.shape[1] != ncol or (n is not None and a.shape[0] != n):
            raise InputError(
                f"{name}: expected shape ({n if n is not None else 'n'}, {ncol}), got {a.shape}"
            )
    for s0 in range(0, a.shape[0], _CHUNK):
        blk = a[s0 : s0 + _CHUNK]
        if not np.isfinite(blk).all():
            bad = np.argwhere(~np.isfinite(blk))[0]
            bad[0] += s0
            raise InputError(
                f"{name}: expected finite values, got {a[tuple(bad)]} at index {tuple(bad)}"
            )
    return _readonly(a)


class RecursiveEstimator:
    """Weighted recursive least squares with speed-dependent forgetting.

    Implements the thesis's Section 3.3 / docs/theory.md §2.11 per sample: virtual soft
    finger, Tustin regression, forgetting (3.30)-(3.35), estimate and
    uncertainty (3.23)-(3.29), model-mismatch or force-threshold detection
    (3.36)-(3.41) with reset of ``R, Q, F``.

    Parameters
    ----------
    params : EstimatorParams
        Design parameters; ``params.sample_time`` must be the sampling time
        of the data.

    Notes
    -----
    State held: ``R`` (n x n), ``Q`` (n x d), ``F`` (d x d), the VSF and
    two-sample histories, and a ring buffer of the last
    ``params.kappa_window_samples`` models (``Theta_I``, the factor
    ``L^{-1} D`` of ``R`` and the inverse Cholesky factor of ``S``) for the
    kappa search -- about ``8 (n d + n^2 + d^2 + 2)`` bytes per stored sample.
    """

    def __init__(self, params: EstimatorParams | None = None) -> None:
        self.params = params if params is not None else EstimatorParams()
        p = self.params
        d = p.n_axes
        n = p.n_regressors
        W = p.kappa_window_samples
        self._axes = np.array(p.axes, dtype=np.int64)
        self._cfg = kn.pack_config(
            kv=p.K_v, bv=p.B_v, xh=p.X_H, th=p.T_H, a=p.A, u=p.U, ts=p.sample_time,
            fth=p.force_threshold, floor=-1.0 if p.noise_floor is None else p.noise_floor,
            nsig=p.noise_floor_sigmas, warm=p.noise_floor_warmup,
            fmin=p.noise_floor_fraction * p.force_threshold, eps=p.reset_eps,
            sfloor=p.residual_floor, srel=p.residual_floor_relative, damp=p.damping,
            rcond=p.rcond, margin=p.reset_margin,
            det=kn.DET_MODEL if p.detector == "model" else kn.DET_THRESHOLD, w=W)
        self._state = kn.initial_state()
        self._hist = kn.initial_history(d)
        self._R = np.zeros((n, n))
        self._Q = np.zeros((n, d))
        self._F = np.zeros((d, d))
        kn.reset_rls(self._R, self._Q, self._F, p.reset_eps)
        self._ring_u = np.zeros(W)
        self._ring_t = np.zeros(W)
        self._ring_theta = np.zeros((W, n, d))
        self._ring_g = np.zeros((W, n, n))
        self._ring_ls = np.zeros((W, d, d))
        self._ring = kn.Ring(self._ring_u, self._ring_t, self._ring_theta, self._ring_g,
                             self._ring_ls)
        self._events: list[Discontinuity] = []
        self._t_last: float | None = None
        self._step_out = kn.Outputs(*_alloc_outputs(1, n, d))
        self._step_in = (np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3)))
        self._step_view = tuple(_readonly(a) for a in self._step_in)  # what the kernel reads
        self._ev = np.zeros((8, 5))

    # ------------------------------------------------------------ properties
    @property
    def n_samples(self) -> int:
        """Number of samples processed so far."""
        return int(self._state["k"][0])

    @property
    def discontinuities(self) -> tuple[Discontinuity, ...]:
        """Discontinuities found so far (a pending release last, provisional)."""
        out = list(self._events)
        st = self._state[0]
        if st["pending"] == 1:
            out.append(
                Discontinuity(
                    int(st["pendmin"]),
                    int(st["k"]) - 1,
                    float(st["pendmin_t"]),
                    float(st["tprev"]),
                    "release",
                    True,
                )
            )
        return tuple(out)

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the estimator's state arrays (independent of log length)."""
        arrs = (self._R, self._Q, self._F, *self._hist, self._ring_u, self._ring_t,
                self._ring_theta, self._ring_g, self._ring_ls, self._state, self._cfg)
        return int(sum(a.nbytes for a in arrs))

    # ------------------------------------------------------------ internals
    def _check_time(self, t: np.ndarray) -> None:
        """Uniform sampling with ``params.sample_time`` (checked in chunks)."""
        ts = self.params.sample_time
        prev = self._t_last
        n = len(t)
        off = self.n_samples
        for a in range(0, n, _CHUNK):
            b = min(n, a + _CHUNK)
            first = prev if a == 0 else t[a - 1]
            if first is None:
                seg = t[a:b]
                base = off + a + 1
            else:
                seg = np.concatenate([[first], t[a:b]])
                base = off + a
            if len(seg) < 2:
                continue
            dt = np.diff(seg)
            bad = np.nonzero(~(np.abs(dt - ts) <= TIME_TOLERANCE * ts))[0]
            if len(bad):
                j = int(bad[0])
                raise InputError(
                    f"t: expected uniform sampling with sample_time {ts:g} s "
                    f"(params.sample_time), got a step of {dt[j]:.6g} s before sample {base + j}"
                )

    def _collect_events(self, n_ev: int) -> tuple[Discontinuity, ...]:
        new = []
        for r in range(n_ev):
            row = self._ev[r]
            new.append(
                Discontinuity(int(row[0]), int(row[1]), float(row[2]), float(row[3]),
                              _KINDS[int(row[4])], False)
            )
        self._events.extend(new)
        return tuple(new)

    def _call(self, t, pos, frc, i_start, i_end, dec, out, o_start):
        if not isinstance(out, kn.Outputs):
            out = kn.Outputs(*out)
        return kn.run_estimator(
            t, pos, frc, self._axes, i_start, i_end, dec, self._cfg, self._state, self._hist,
            self._R, self._Q, self._F, self._ring, out, o_start, self._ev, self._ev.shape[0],
        )

    # ------------------------------------------------------------ public API
    def step(self, t: float, position: np.ndarray, force: np.ndarray) -> StepOutput:
        """Process one sample (what a 1 kHz control loop would call).

        Parameters
        ----------
        t : float
            Time, s; consecutive calls must be ``sample_time`` apart.
        position : array, shape (3,)
            Real end-effector position in the base frame, m.
        force : array, shape (3,)
            Force applied by the end-effector to the environment, base frame, N.

        Returns
        -------
        StepOutput
        """
        buf_t, buf_p, buf_f = self._step_in
        if np.shape(position) != (3,):
            raise InputError(f"position: expected shape (3,), got {np.shape(position)}")
        if np.shape(force) != (3,):
            raise InputError(f"force: expected shape (3,), got {np.shape(force)}")
        try:
            tf = float(t)
            buf_p[0] = position
            buf_f[0] = force
        except (TypeError, ValueError):
            raise InputError("t, position, force: expected numbers") from None
        if not (math.isfinite(tf) and np.isfinite(buf_p).all() and np.isfinite(buf_f).all()):
            raise InputError(
                f"t, position, force: expected finite values, got {tf}, {list(buf_p[0])}, "
                f"{list(buf_f[0])}"
            )
        prev = self._t_last
        ts = self.params.sample_time
        if prev is not None and not abs(tf - prev - ts) <= TIME_TOLERANCE * ts:
            raise InputError(
                f"t: expected uniform sampling with sample_time {ts:g} s (params.sample_time), "
                f"got a step of {tf - prev:.6g} s before sample {self.n_samples}"
            )
        buf_t[0] = tf
        out = self._step_out
        view_t, view_p, view_f = self._step_view
        _, o_next, n_ev = self._call(view_t, view_p, view_f, 0, 1, 1, out, 0)
        self._t_last = tf
        events = self._collect_events(n_ev) if n_ev else ()
        (o_k, o_t, o_theta, o_sigma, o_e, o_du, o_speed, o_phi, o_phihat, o_kappa, o_contact,
         o_pos) = out
        return StepOutput(
            index=int(o_k[0]),
            t=float(o_t[0]),
            theta_I=o_theta[0].copy(),
            sigma_I=o_sigma[0].copy(),
            e=float(o_e[0]),
            du=float(o_du[0]),
            speed=float(o_speed[0]),
            phi=o_phi[0].copy(),
            phi_hat=o_phihat[0].copy(),
            kappa=int(o_kappa[0]),
            contact=bool(o_contact[0]),
            position=o_pos[0].copy(),
            discontinuities=events,
        )

    def run(
        self, t: np.ndarray, position: np.ndarray, force: np.ndarray, decimation: int = 1
    ) -> RecursiveResult:
        """Process arrays of samples, continuing from the current state.

        Calling ``run`` on consecutive chunks of a log, or ``step`` on every
        sample, gives the same numbers bit for bit as one call on the whole log.
        The input arrays are not copied (float64 input), so the memory is the
        inputs, the kept outputs and the fixed estimator state.

        Parameters
        ----------
        t : array, shape (n_samples,)
            Time, s, uniformly spaced by ``params.sample_time``.
        position : array, shape (n_samples, 3)
            Real end-effector position, base frame, m.
        force : array, shape (n_samples, 3)
            Force applied to the environment, base frame, N.
        decimation : int
            Keep the outputs of every ``decimation``-th sample (by global
            sample index ``k``, so chunking does not shift them).

        Returns
        -------
        RecursiveResult
            Outputs of the kept samples of this call; ``discontinuities`` are
            all found so far (this and earlier calls).
        """
        if not isinstance(decimation, int | np.integer) or isinstance(decimation, bool) or (
            decimation < 1
        ):
            raise InputError(f"decimation: expected a positive integer, got {decimation!r}")
        dec = int(decimation)
        tt = _check_series("t", t, None, None)
        n = len(tt)
        pos = _check_series("position", position, n, 3)
        frc = _check_series("force", force, n, 3)
        self._check_time(tt)
        k0 = self.n_samples
        n_out = _count_kept(k0, n, dec)
        p = self.params
        out = _alloc_outputs(n_out, p.n_regressors, p.n_axes)
        self._ev = np.zeros((1024, 5))
        i = 0
        o = 0
        while i < n:
            i, o, n_ev = self._call(tt, pos, frc, i, n, dec, out, o)
            self._collect_events(n_ev)
        if n:
            self._t_last = float(tt[-1])
        self._ev = np.zeros((8, 5))
        (o_k, o_t, o_theta, o_sigma, o_e, o_du, o_speed, o_phi, o_phihat, o_kappa, o_contact,
         o_pos) = out
        return RecursiveResult(
            params=p,
            decimation=dec,
            index=o_k,
            t=o_t,
            theta_I=o_theta,
            sigma_I=o_sigma,
            e=o_e,
            du=o_du,
            speed=o_speed,
            phi=o_phi,
            phi_hat=o_phihat,
            kappa=o_kappa,
            contact=o_contact.astype(bool),
            position=o_pos,
            discontinuities=self.discontinuities,
        )


def _count_kept(k0: int, n: int, dec: int) -> int:
    """Number of k in [k0, k0 + n) with k % dec == 0."""
    if n <= 0:
        return 0
    first = ((k0 + dec - 1) // dec) * dec
    last = k0 + n - 1
    return 0 if first > last else (last - first) // dec + 1


def _alloc_outputs(m: int, n: int, d: int):
    return (
        np.zeros(m, dtype=np.int64),
        np.zeros(m),
        np.zeros((m, n, d)),
        np.zeros((m, n, d)),
        np.zeros(m),
        np.zeros(m),
        np.zeros(m),
        np.zeros((m, d)),
        np.zeros((m, d)),
        np.zeros(m, dtype=np.int64),
        np.zeros(m, dtype=np.int64),
        np.zeros((m, d)),
    )


def run_recursive(
    t: np.ndarray,
    position: np.ndarray,
    force: np.ndarray,
    params: EstimatorParams | None = None,
    decimation: int = 1,
) -> RecursiveResult:
    """Run a fresh :class:`RecursiveEstimator` over whole arrays.

    Parameters and return value as :meth:`RecursiveEstimator.run`.
    """
    return RecursiveEstimator(params).run(t, position, force, decimation=decimation)
