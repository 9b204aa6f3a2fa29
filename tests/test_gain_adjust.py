"""Gain adjustment, eqs. (31)-(33), with |w| and the paper's thresholds."""

import math

import numpy as np
import pytest

from marv_mujoco.controllers import gain_adjust as ga
from marv_mujoco.controllers.params import GainAdjustment

P = GainAdjustment()
D = math.radians


@pytest.mark.parametrize("w0,rates,expect", [
    (D(24), [0, 0, 0], False), (D(26), [0, 0, 0], True), (-D(26), [0, 0, 0], True),
    (0, [D(26), 0, 0], True), (0, [0, -D(26), 0], True), (0, [0, 0, D(14)], False),
    (0, [0, 0, -D(16)], True), (0, [D(24), D(24), D(14)], False),
])
def test_thresholds_apply_to_magnitudes(w0, rates, expect):
    assert ga.adjustment_triggered(w0, np.array(rates), P) is expect


def test_gains_only_shrink_and_never_flip_sign():
    K1 = np.array([1.0, 1.0, 1.0])
    for w in np.linspace(-20, 20, 81):
        g = ga.adjust_gains(K1, 4.0, 4.0, w, w, True, P)
        assert np.all(g.K1f_position > 0) and np.all(g.K1f_position <= K1)
        assert 0 < g.ku <= 4.0 and 0 < g.kw <= 4.0
        assert g.K1f_position[0] == pytest.approx(1.0 / (1 + 0.45 * abs(w)))
        assert g.ku == pytest.approx(4.0 / (1 + 0.06 * abs(w)))
        assert g.kw == pytest.approx(4.0 / (1 + 0.03 * abs(w)))


def test_inactive_keeps_nominal_gains():
    g = ga.adjust_gains([1, 1, 1], 4.0, 4.0, 3.0, 3.0, False, P)
    assert g.active is False and g.ku == 4.0 and g.kw == 4.0
    assert g.K1f_position.dtype == np.float64 and g.K1f_position.tolist() == [1.0, 1.0, 1.0]


def test_a_rate_exactly_at_its_threshold_does_not_trigger():
    """Section 3.5 asks for rates above the thresholds."""
    assert not ga.adjustment_triggered(P.w0_threshold, np.zeros(3), P)
    assert not ga.adjustment_triggered(0.0, np.array([P.psi_rate_threshold, 0.0, 0.0]), P)
    assert not ga.adjustment_triggered(0.0, np.array([0.0, 0.0, P.last_psi_rate_threshold]), P)
