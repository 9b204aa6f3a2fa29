"""Gain adjustment against jackknife, eqs. (31)-(33), with |w| (docs/paper-errata.md, 4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import GainAdjustment


@dataclass(frozen=True)
class AdjustedGains:
    """Gains in use after the adjustment.

    Attributes:
        K1f_position: (3,) adjusted K_1f for (x_f, y_f, z_f), m/s, eq. (31).
        ku: adjusted k_u, 1/s, eq. (32).
        kw: adjusted k_w, 1/s, eq. (33).
        active: whether the adjustment is in force this period.
    """

    K1f_position: np.ndarray
    ku: float
    kw: float
    active: bool


def adjustment_triggered(w0_ref: float, psi_rates: np.ndarray, p: GainAdjustment) -> bool:
    """Section 3.5 trigger, on magnitudes (erratum 4 of docs/paper-errata.md).

    |w_0ref| > 25 deg/s, |psi_0 rate| or |psi_1 rate| > 25 deg/s, or |psi_N rate| > 15 deg/s.

    Args:
        w0_ref: tractor yaw-rate reference, rad/s.
        psi_rates: (N+1,) measured heading rates, rad/s, tractor first.
        p: thresholds.

    Returns:
        True if the gains are to be adjusted.
    """
    rates = [abs(v) for v in np.asarray(psi_rates, float).tolist()]
    return (abs(w0_ref) > p.w0_threshold or any(v > p.psi_rate_threshold for v in rates[:-1])
            or rates[-1] > p.last_psi_rate_threshold)


def adjust_gains(K1f_position: np.ndarray, ku: float, kw: float, w_last_ref: float,
                 w0_ref: float, active: bool, p: GainAdjustment) -> AdjustedGains:
    """Eqs. (31)-(33): divide each nominal gain by 1 + lambda |w|.

    Args:
        K1f_position: (3,) nominal K_1f position gains.
        ku: nominal k_u.
        kw: nominal k_w.
        w_last_ref: w_Nref of the last trailer, rad/s (eq. 31's w_2ref).
        w0_ref: w_0ref, rad/s.
        active: the trigger of `adjustment_triggered`.
        p: lambdas.

    Returns:
        The gains in use.
    """
    K1 = np.asarray(K1f_position, float)
    if not active:
        return AdjustedGains(K1.copy(), ku, kw, False)
    return AdjustedGains(K1 / (1.0 + p.lambda_K1f * abs(w_last_ref)),
                         ku / (1.0 + p.lambda_ku * abs(w0_ref)),
                         kw / (1.0 + p.lambda_kw * abs(w0_ref)), True)
