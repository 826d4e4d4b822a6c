"""Design parameters of the impedance-perception estimator (thesis Section 3.3)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from impedance_pbd import defaults as D
from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.errors import InputError

__all__ = ["EstimatorParams", "parse_axes", "AXIS_NAMES"]


DETECTORS = ("model", "threshold")


def parse_axes(axes: str | tuple[int, ...] | list[int], name: str = "axes") -> tuple[int, ...]:
    """Normalise an axis selection to a sorted tuple of distinct indices 0..2.

    Parameters
    ----------
    axes : str or sequence of int
        ``"xz"``, ``"y"``, ``(0, 2)``, ...: the Cartesian components of the
        base frame that are identified (1 to 3 of them).
    name : str
        Name used in the error message.

    Returns
    -------
    tuple of int
        Sorted, distinct axis indices.
    """
    if isinstance(axes, str):
        s = axes.strip().lower()
        if not s or any(ch not in AXIS_NAMES for ch in s) or len(set(s)) != len(s):
            raise InputError(
                f"{name}: expected 1 to 3 distinct letters from 'xyz' (e.g. 'xz'), got {axes!r}"
            )
        idx = tuple(sorted(AXIS_NAMES.index(ch) for ch in s))
    else:
        try:
            idx = tuple(int(a) for a in axes)
        except (TypeError, ValueError):
            raise InputError(
                f"{name}: expected axis letters or indices 0..2, got {axes!r}"
            ) from None
        if (
            not idx
            or len(idx) > 3
            or len(set(idx)) != len(idx)
            or any(a not in (0, 1, 2) for a in idx)
            or any(float(a) != float(b) for a, b in zip(axes, idx, strict=True))
        ):
            raise InputError(f"{name}: expected 1 to 3 distinct indices from 0..2, got {axes!r}")
        idx = tuple(sorted(idx))
    return idx


def _positive(name: str, value: float) -> None:
    if not isinstance(value, int | float) or isinstance(value, bool):
        raise InputError(f"EstimatorParams.{name}: expected a number, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise InputError(
            f"EstimatorParams.{name}: expected a positive finite number, got {value!r}"
        )


def _non_negative(name: str, value: float) -> None:
    if not isinstance(value, int | float) or isinstance(value, bool):
        raise InputError(f"EstimatorParams.{name}: expected a number, got {value!r}")
    if not (math.isfinite(value) and value >= 0):
        raise InputError(
            f"EstimatorParams.{name}: expected a non-negative finite number, got {value!r}"
        )


@dataclass(frozen=True)
class EstimatorParams:
    """Design parameters of the recursive and batch estimators.

    The defaults are those of the thesis's experiments (Chapter 6, docs/theory.md §6.3):
    identified components x and z, ``A = 0.5``, force-threshold detection with
    0.5 N (App. F.3).  :meth:`simulation` gives the settings of the thesis's
    simulation 5.1 (x and y, ``A = 0.1``, model-mismatch detection).

    Attributes
    ----------
    axes : tuple of int
        Identified Cartesian components of the base frame (0 = x, 1 = y,
        2 = z); a string such as ``"xz"`` is accepted.  ``d = len(axes)``.
    K_v : float
        Virtual-soft-finger stiffness, N/m (3.6).
    B_v : float
        Virtual-soft-finger damping, N s/m (3.6).
    X_H : float
        Half-life of forgetting in space, m (3.32).
    T_H : float
        Half-life of forgetting in time, s (3.32).
    A : float
        Size of the confidence ellipsoid (3.28), dimensionless.
    U : float
        Distance on the scale of forgetting to the referential past instant
        kappa (3.36), dimensionless.
    sample_time : float
        Sampling time ``T_s``, s.  The data must be uniformly sampled with it.
    detector : {"threshold", "model"}
        Discontinuity detector: Method 1 (force-norm threshold) or Method 2
        (model mismatch (3.36)-(3.41), moving-kappa reading of docs/theory.md §2.7).
        Either resets ``R, Q, F`` at the detection instant.  The threshold
        detector reports the contact onset where the force norm last left the
        no-contact level before crossing the threshold, and the release where
        it returned to that level; a release that rises above the threshold
        again before reaching that level is threshold chatter, not a
        discontinuity.
    force_threshold : float
        Contact threshold on the norm of the identified force components, N.
        Also used to mark segments as in contact (their median force norm
        exceeds it) whichever detector is chosen.
    noise_floor : float or None
        No-contact level of the force norm, N, used to place the threshold
        detector's boundaries at the onset of the change.  ``None``: estimated
        from the free-phase samples as mean + ``noise_floor_sigmas`` standard
        deviations of the force norm.
    noise_floor_fraction : float
        Least no-contact level, as a fraction of ``force_threshold`` (default
        0.005: 2.5 mN for the 0.5 N threshold, the resolution of a small F/T
        sensor).  An estimated level is never
        below it, so that noise-free data (a level of exactly 0) do not place
        a release at the far end of a filter's decaying tail.
    noise_floor_sigmas : float
        Number of standard deviations above the free-phase mean that still
        count as no contact.
    noise_floor_warmup : int
        Number of free samples at the start that always enter the noise-floor
        estimate (afterwards only samples below the current level do).
    reset_eps : float
        Value of the diagonal of R and F after a reset (docs/theory.md §2.7: ``1e-12``).
    residual_floor : float
        Added to the diagonal of the residual matrix ``S_k``, N^2, so that
        ``S_k^{-1}`` exists when the model fits exactly (zero force in free
        motion, noise-free data).  Negligible for measured data.
    residual_floor_relative : float
        Adds ``residual_floor_relative * tr(F_k)/d`` to that floor: a model
        precision relative to the weighted force power (not in the thesis).
        On noise-free simulated data the Tustin model of the series
        environment + finger fits so closely (S ~ 1e-10 N^2) that with A = 0.1
        sub-millinewton approximation errors during sliding exceed the bound
        (3.41); 1e-9 (a relative model precision of about 3e-5) removes those
        false detections without moving the contact onsets (free motion has
        F = 0).  0 reproduces the printed algorithm.
    damping : float
        Levenberg-Marquardt damping of the weighted least-squares solve
        (docs/theory.md §7 item 4): ``R`` is equilibrated to unit diagonal and ``damping``
        is added to its diagonal.  0 reproduces the thesis.
    rcond : float
        Pivot floor of the Cholesky factorisation of the equilibrated ``R``:
        smaller pivots (directions that the motion does not excite) are raised
        to it, so the estimate stays finite and the uncertainty of those
        directions becomes large.
    reset_margin : float
        After a reset the model-mismatch test is evaluated only with
        referential models at least this far (on the scale of forgetting)
        after the reset, so that the post-reset transient does not trigger
        repeated detections (docs/theory.md §2.7; not in the thesis).  The default
        0.5 corresponds to the thesis's ~0.5 s post-reset transient at high
        speed; a second discontinuity sooner than ``reset_margin + U`` after a
        reset is not detected.
    max_kappa_window : float
        Longest look-back, s, that is stored for the search of kappa.  When
        kappa would lie further back (very slow motion) the test is skipped.
        Bounds the memory: ``max_kappa_window / sample_time`` stored models.
    """

    axes: tuple[int, ...] = D.CONTROLLED_AXES
    K_v: float = D.K_V  # N/m
    B_v: float = D.B_V  # N s/m
    X_H: float = D.X_H  # m
    T_H: float = D.T_H  # s
    A: float = D.A_EXPERIMENT  # -
    U: float = D.U  # -
    sample_time: float = D.SAMPLE_TIME  # s
    detector: str = "threshold"
    force_threshold: float = D.FORCE_THRESHOLD  # N
    noise_floor: float | None = None  # N
    noise_floor_fraction: float = D.NOISE_FLOOR_FRACTION  # -
    noise_floor_sigmas: float = 4.0  # -
    noise_floor_warmup: int = 100  # samples
    reset_eps: float = D.NUMERICAL_FLOOR  # (R, F units)
    residual_floor: float = D.NUMERICAL_FLOOR  # N^2
    residual_floor_relative: float = 0.0  # -
    damping: float = 0.0  # -
    rcond: float = D.NUMERICAL_FLOOR  # -
    reset_margin: float = D.RESET_MARGIN  # scale-of-forgetting units
    max_kappa_window: float = D.MAX_KAPPA_WINDOW  # s

    def __post_init__(self) -> None:
        object.__setattr__(self, "axes", parse_axes(self.axes, "EstimatorParams.axes"))
        for name in ("K_v", "B_v", "X_H", "T_H", "A", "U", "sample_time", "force_threshold",
                     "reset_eps", "rcond", "max_kappa_window", "noise_floor_sigmas"):
            _positive(name, getattr(self, name))
        for name in ("residual_floor", "residual_floor_relative", "damping", "reset_margin"):
            _non_negative(name, getattr(self, name))
        _non_negative("noise_floor_fraction", self.noise_floor_fraction)
        if self.noise_floor_fraction >= 1.0:
            raise InputError("EstimatorParams.noise_floor_fraction: expected a value below 1, "
                             f"got {self.noise_floor_fraction!r}")
        if self.noise_floor is not None:
            _non_negative("noise_floor", self.noise_floor)
            if self.noise_floor >= self.force_threshold:
                raise InputError(
                    f"EstimatorParams.noise_floor: expected a value below force_threshold "
                    f"({self.force_threshold}), got {self.noise_floor!r}"
                )
        w = self.noise_floor_warmup
        if not isinstance(w, int) or isinstance(w, bool) or w < 0:
            raise InputError(
                f"EstimatorParams.noise_floor_warmup: expected a non-negative integer, got {w!r}"
            )
        if self.detector not in DETECTORS:
            raise InputError(
                f"EstimatorParams.detector: expected one of {DETECTORS}, got {self.detector!r}"
            )
        if self.rcond >= 1.0:
            raise InputError(f"EstimatorParams.rcond: expected a value below 1, got {self.rcond!r}")
        if self.max_kappa_window < 2 * self.sample_time:
            raise InputError(
                "EstimatorParams.max_kappa_window: expected at least two sample times, got "
                f"{self.max_kappa_window!r}"
            )

    # ------------------------------------------------------------------ derived
    @property
    def n_axes(self) -> int:
        """Number ``d`` of identified components."""
        return len(self.axes)

    @property
    def n_regressors(self) -> int:
        """Size ``1 + 3 d`` of the regression vector (3.15)."""
        return 1 + 3 * len(self.axes)

    @property
    def axis_names(self) -> str:
        """Letters of the identified components, e.g. ``"xz"``."""
        return "".join(AXIS_NAMES[a] for a in self.axes)

    @property
    def kappa_window_samples(self) -> int:
        """Number of stored referential models (ring-buffer length)."""
        return max(2, int(round(self.max_kappa_window / self.sample_time)))

    def replace(self, **changes: Any) -> EstimatorParams:
        """Return a copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, object]:
        """Plain dictionary of the parameters (axes as letters)."""
        out: dict[str, object] = {}
        for f in fields(self):
            out[f.name] = getattr(self, f.name)
        out["axes"] = self.axis_names
        return out

    # ---------------------------------------------------------------- presets
    @classmethod
    def simulation(cls, **changes: object) -> EstimatorParams:
        """Settings of the thesis's simulation 5.1 (docs/theory.md §6.1).

        Components x and y, ``A = 0.1``, ``U = 0.1``, model-mismatch detection.
        """
        base = {"axes": (0, 1), "A": 0.1, "U": 0.1, "detector": "model"}
        base.update(changes)
        return cls(**base)  # type: ignore[arg-type]

    @classmethod
    def experiment(cls, **changes: object) -> EstimatorParams:
        """Settings of the thesis's experiments (docs/theory.md §6.3): x and z, ``A = 0.5``."""
        base = {"axes": (0, 2), "A": 0.5, "U": 0.1, "detector": "threshold"}
        base.update(changes)
        return cls(**base)  # type: ignore[arg-type]
