"""Compile the estimator's kernels by running them once on a tiny log.

``python -m impedance_pbd.perception._warm`` is what a first ``demo`` (empty
numba cache) starts in the background (:func:`impedance_pbd.cli._output.compile_notice`),
so that the estimator (:mod:`impedance_pbd.perception._kernel`) compiles on the
second core while the main process compiles the simulator; numba's file cache
(``cache=True``) hands the result over (README, Performance / first run).

The kernels are reached through the same public calls that identification
makes (:class:`~impedance_pbd.perception._recursive.RecursiveEstimator` and
:func:`~impedance_pbd.perception._vsf.virtual_soft_finger`), whose inputs are
normalised to one array type, so what is compiled here is the specialisation
a real run loads.
"""

from __future__ import annotations

import numpy as np


def warm_up(n_samples: int = 8) -> None:
    """Run the recursive estimator and the virtual soft finger on ``n_samples`` samples.

    Parameters
    ----------
    n_samples : int
        Length of the synthetic log (zero position and force, sampled at
        ``EstimatorParams().sample_time``); its values are irrelevant, only the
        compiled code it reaches matters.
    """
    from impedance_pbd.perception._params import EstimatorParams
    from impedance_pbd.perception._recursive import RecursiveEstimator
    from impedance_pbd.perception._vsf import virtual_soft_finger

    params = EstimatorParams()
    t = np.arange(n_samples) * params.sample_time
    zeros = np.zeros((n_samples, 3))
    est = RecursiveEstimator(params)
    est.run(t, zeros, zeros)
    est.step(float(t[-1] + params.sample_time), zeros[0], zeros[0])
    virtual_soft_finger(zeros[:, list(params.axes)], params.K_v, params.B_v, params.sample_time)


if __name__ == "__main__":  # pragma: no cover - run as a background process
    warm_up()
