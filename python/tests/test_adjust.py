"""adjust: one catch plan and one RETRO adjustment of it for a shifted belief."""
import numpy as np
import pytest

import retro

TARGET = np.array([0.5, 0.05, 0.55])
SHIFTED = TARGET + np.array([0.03, 0.03, -0.02])


def test_adjustment_moves_the_hand_toward_the_posterior():
    a = retro.adjust(TARGET, SHIFTED, horizon_s=0.6, method="retro_sensitivity")
    assert a["plan_status"] == "ready" and a["adjust_status"] == "ok", a["adjust_status"]
    assert a["tcp_path"].shape == a["tcp_path_adjusted"].shape == (51, 3)
    assert a["controls_adjusted"].shape == (50, 7)
    # the plan reaches the prior target; the adjusted plan ends nearer the posterior's
    assert np.linalg.norm(a["tcp_final"] - TARGET) < 0.02
    before = np.linalg.norm(a["tcp_final"] - SHIFTED)
    after = np.linalg.norm(a["tcp_final_adjusted"] - SHIFTED)
    assert after < 0.5 * before, (before, after)
    # the adjustment starts from the same state: the first knot is unchanged
    np.testing.assert_array_equal(a["tcp_path"][0], a["tcp_path_adjusted"][0])


def test_paper_form_adjusts_the_plan():
    a = retro.adjust(TARGET, SHIFTED, horizon_s=0.6, method="retro_paper")
    assert a["plan_status"] == "ready" and a["adjust_status"] == "ok"
    np.testing.assert_array_equal(a["tcp_path"][0], a["tcp_path_adjusted"][0])
    assert np.abs(a["controls_adjusted"] - a["controls"]).max() > 1e-6


def test_adjust_bad_input():
    with pytest.raises(ValueError, match="method: expected retro_sensitivity or retro_paper, got 'oracle'"):
        retro.adjust(TARGET, SHIFTED, method="oracle")
    with pytest.raises(ValueError, match=r"shifted_target: expected shape \(3,\), got shape \(2,\)"):
        retro.adjust(TARGET, SHIFTED[:2])
    with pytest.raises(ValueError, match="target: element 2 is not finite"):
        retro.adjust([0.5, float("nan"), 0.5], SHIFTED)
    with pytest.raises(ValueError, match="now_s must be in"):
        retro.adjust(TARGET, SHIFTED, horizon_s=0.5, now_s=0.7)
