"""CUSUM test on a residual (paper Eq. 12) and its false-alarm design.

Two one-sided sums on the residual ``r`` with reference mean ``mu0`` and drift ``delta``::

    S1(t) = max(S1(t-1) + r(t) - mu0 - delta, 0)
    S2(t) = max(S2(t-1) - r(t) + mu0 - delta, 0)

and the decision ``S1 > lambda*delta or S2 > lambda*delta``, held for at least ``persist_s``
seconds before the flag is raised. The sums are not reset by an alarm (as in the paper): the
flag stays up while the sum stays above the threshold, which is what the good-detection rate
(share of time flagged) measures.

False alarms are designed from the average run length (ARL) of the test under nominal
operation, with Siegmund's approximation for a Gaussian residual, corrected for the residual's
autocorrelation by using its long-run standard deviation (see ``docs/diagnosers.md``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from workbench.diag.slots import Block, Layout

__all__ = [
    "cusum_update",
    "siegmund_arl",
    "arl_two_sided",
    "expected_false_alarms",
    "design_lambda",
    "long_run_sigma",
]

#: The CUSUM part of a kernel's state vector (its offset is given by the caller).
CUSUM_STATE = Block("cusum", ("s1", "s2", "above_s", "flag"))
_STATE = Layout("CUSUM state", CUSUM_STATE)
S1, S2, ABOVE_S, FLAG = _STATE.indices(*CUSUM_STATE.slots)
N_STATE = _STATE.size


@njit(cache=True, nogil=True)
def cusum_update(
    state: np.ndarray,
    k: int,
    r: float,
    mu0: float,
    delta: float,
    lam: float,
    persist_s: float,
    dt_s: float,
) -> bool:
    """Advance the sums stored at ``state[k:k+N_STATE]`` by one residual ``r``; returns the
    flag. ``state[k+ABOVE_S]`` is the time [s] the decision rule has held without interruption.
    """
    # paper Eq. 12
    s1 = max(state[k + S1] + r - mu0 - delta, 0.0)
    s2 = max(state[k + S2] - r + mu0 - delta, 0.0)
    h = lam * delta
    if s1 > h or s2 > h:
        state[k + ABOVE_S] += dt_s
    else:
        state[k + ABOVE_S] = 0.0
    flag = (s1 > h or s2 > h) and state[k + ABOVE_S] >= persist_s
    state[k + S1] = s1
    state[k + S2] = s2
    state[k + FLAG] = 1.0 if flag else 0.0
    return flag


def siegmund_arl(k: float, h: float) -> float:
    """Average run length [samples] of a one-sided CUSUM on N(0, 1) data.

    ``k`` is the drift and ``h`` the threshold, both in units of the residual's standard
    deviation. Siegmund (1985): ``ARL = (exp(2 k b) - 2 k b - 1) / (2 k^2)``, ``b = h + 1.166``.
    """
    b = h + 1.166
    if abs(k) < 1e-9:
        return b * b  # the k -> 0 limit
    x = 2.0 * k * b  # valid for either sign of k (k < 0: drift towards the threshold)
    if x > 700.0:
        return math.inf
    return (math.exp(x) - x - 1.0) / (2.0 * k * k)


def arl_two_sided(delta: float, lam: float, sigma_lr: float, offset: float = 0.0) -> float:
    """ARL [samples] of the two-sided test (``1/ARL = 1/ARL+ + 1/ARL-``) on nominal residuals.

    ``sigma_lr`` is the residual's long-run standard deviation (:func:`long_run_sigma`); with
    white noise it is the plain standard deviation. ``offset`` is an error of ``mu0`` the
    design must tolerate: one side sees the drift ``delta - offset``, the other
    ``delta + offset``.
    """
    if sigma_lr <= 0.0 or not math.isfinite(sigma_lr):
        return math.inf
    h = lam * delta / sigma_lr
    a1 = siegmund_arl((delta - offset) / sigma_lr, h)
    a2 = siegmund_arl((delta + offset) / sigma_lr, h)
    if math.isinf(a1) and math.isinf(a2):
        return math.inf
    return 1.0 / (1.0 / a1 + 1.0 / a2)


def expected_false_alarms(
    delta: float, lam: float, sigma_lr: float, rate_hz: float, armed_s: float, offset: float = 0.0
) -> float:
    """Expected number of false alarms of one firing armed for ``armed_s`` seconds."""
    arl = arl_two_sided(delta, lam, sigma_lr, offset)
    return 0.0 if math.isinf(arl) else rate_hz * armed_s / arl


def design_lambda(
    delta: float,
    sigma_lr: float,
    rate_hz: float,
    armed_s: float,
    target: float,
    lam_min: float = 2.0,
    offset: float = 0.0,
) -> float:
    """The smallest ``lambda`` (at least ``lam_min``, the paper's value) giving at most
    ``target`` expected false alarms per firing (bisection on the monotone ARL)."""

    def fa(lam: float) -> float:
        return expected_false_alarms(delta, lam, sigma_lr, rate_hz, armed_s, offset)

    if fa(lam_min) <= target:
        return lam_min
    lo, hi = lam_min, lam_min * 2.0
    while fa(hi) > target:
        lo, hi = hi, hi * 2.0
        if hi > 1e12:
            return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if fa(mid) > target:
            lo = mid
        else:
            hi = mid
    return hi


def long_run_sigma(residual: np.ndarray, max_lag: int | None = None) -> float:
    """Long-run standard deviation of a (correlated) residual, ``sqrt(sum_k gamma_k)``.

    Two estimates, the larger is returned (a Bartlett window biases low when the correlation
    is long): the Bartlett-weighted autocovariance sum (Newey-West) up to ``max_lag`` samples
    (default a tenth of the series), and the AR(1) value ``sigma sqrt((1 + phi)/(1 - phi))``
    with ``phi`` the lag-1 autocorrelation. For white noise both equal the standard deviation.
    """
    x = np.asarray(residual, dtype=np.float64)
    x = x[np.isfinite(x)]
    n = x.size
    if n < 2:
        return float("nan")
    x = x - x.mean()
    if max_lag is None:
        max_lag = max(1, n // 10)
    max_lag = min(max_lag, n - 1)
    # autocovariances by FFT (zero padded, biased estimator)
    m = 1 << int(np.ceil(np.log2(2 * n)))
    f = np.fft.rfft(x, m)
    acov = np.fft.irfft(f * np.conj(f), m)[: max_lag + 1] / n
    w = 1.0 - np.arange(max_lag + 1) / (max_lag + 1.0)
    var_lr = acov[0] + 2.0 * float(np.sum(w[1:] * acov[1:]))
    phi = float(acov[1] / acov[0]) if acov[0] > 0 else 0.0
    phi = min(max(phi, 0.0), 1.0 - 1e-9)
    var_ar1 = acov[0] * (1.0 + phi) / (1.0 - phi)
    return float(np.sqrt(max(var_lr, var_ar1, acov[0])))
