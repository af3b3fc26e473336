"""The paper's formulas (eq. 2, 5, 7) against hand-computed values, edge cases and properties."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from minimm.motivation import gated_reward, prediction_error, surprise_reward

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def test_prediction_error_is_mean_squared_difference_over_last_dim():
    predicted = torch.tensor([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    actual = torch.tensor([[1.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    # row 0: (0 + 4 + 9) / 3 ; row 1: (1 + 1 + 1) / 3
    assert torch.allclose(prediction_error(predicted, actual), torch.tensor([13.0 / 3.0, 1.0]))


def test_prediction_error_keeps_leading_dimensions():
    e = prediction_error(torch.zeros(5, 7, 3), torch.ones(5, 7, 3))
    assert e.shape == (5, 7)
    assert torch.all(e == 1.0)


def test_prediction_error_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match=r"predicted has shape \(2, 3\).*actual has shape \(2, 4\)"):
        prediction_error(torch.zeros(2, 3), torch.zeros(2, 4))


def test_surprise_reward_hand_computed():
    # e = 0.2, ẽ = 0.05: 0.2/0.05 + 0.05/0.2 - 2 = 4 + 0.25 - 2 = 2.25 ; |e - ẽ| = 0.15 > 0.01
    r = surprise_reward(torch.tensor(0.2, dtype=torch.float64), torch.tensor(0.05, dtype=torch.float64))
    assert r.item() == pytest.approx(2.25, rel=1e-12)
    # symmetric in e and ẽ
    assert surprise_reward(torch.tensor(0.05), torch.tensor(0.2)).item() == pytest.approx(2.25, rel=1e-6)


def test_surprise_reward_threshold_directions():
    e = torch.tensor([0.100, 0.100, 0.5])
    e_hat = torch.tensor([0.105, 0.100, 0.1])  # gaps 0.005, 0, 0.4
    exceeds = surprise_reward(e, e_hat, sigma=0.01)
    within = surprise_reward(e, e_hat, sigma=0.01, threshold="within")
    raw = e / e_hat + e_hat / e - 2
    assert exceeds[0] == 0 and exceeds[1] == 0 and exceeds[2] == pytest.approx(raw[2].item(), rel=1e-5)
    assert within[0] == pytest.approx(raw[0].item(), abs=1e-6) and within[2] == 0
    with pytest.raises(ValueError, match="threshold"):
        surprise_reward(e, e_hat, threshold="below")


@pytest.mark.parametrize("e,e_hat", [(0.0, 0.5), (0.5, 0.0), (0.5, -0.3), (0.0, 0.0), (0.0, -1.0), (1e-30, 1e-30)])
def test_surprise_reward_edge_cases_are_finite_and_non_negative(e, e_hat):
    for dtype in (torch.float32, torch.float64):
        r = surprise_reward(torch.tensor(e, dtype=dtype), torch.tensor(e_hat, dtype=dtype))
        assert torch.isfinite(r) and r >= 0


def test_surprise_reward_is_large_where_estimate_is_near_zero_and_error_is_not():
    r = surprise_reward(torch.tensor(0.5), torch.tensor(0.0))
    assert r > 1e4
    # ẽ < 0 is treated as ẽ ≈ 0: just as large
    assert surprise_reward(torch.tensor(0.5), torch.tensor(-0.3)) == r
    # both zero: the estimate is right, no surprise
    assert surprise_reward(torch.tensor(0.0), torch.tensor(0.0)) == 0


def test_surprise_reward_accepts_python_floats():
    assert surprise_reward(0.2, 0.05).item() == pytest.approx(2.25, rel=1e-5)


@settings(max_examples=400, deadline=None)
@given(finite, finite, st.sampled_from(["exceeds", "within"]), st.sampled_from([torch.float32, torch.float64]))
def test_surprise_reward_never_nan_or_inf(e, e_hat, threshold, dtype):
    # Values beyond the dtype's range become ±inf when cast; "finite input" means finite in that dtype.
    lim = torch.finfo(dtype).max
    e, e_hat = max(-lim, min(lim, e)), max(-lim, min(lim, e_hat))
    r = surprise_reward(torch.tensor(e, dtype=dtype), torch.tensor(e_hat, dtype=dtype), threshold=threshold)
    assert torch.isfinite(r) and r >= 0


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=1e-3, max_value=1e3), st.floats(min_value=1e-3, max_value=1e3))
def test_surprise_reward_equals_the_printed_formula_on_positive_inputs(e, e_hat):
    r = surprise_reward(torch.tensor(e, dtype=torch.float64), torch.tensor(e_hat, dtype=torch.float64))
    expected = e / e_hat + e_hat / e - 2 if abs(e - e_hat) > 0.01 else 0.0
    assert r.item() == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_gated_reward_hand_computed():
    r_fm = torch.tensor([0.1, 2.0, 0.0])
    r_mc = torch.tensor([3.0, 0.0, 0.0])
    expected = torch.tensor([math.tanh(3.0), math.tanh(2.0), 0.0])
    assert torch.allclose(gated_reward(r_fm, r_mc), expected)
    # the ε scale each signal before the max: ε_mc = 0.1 lets the forward model win the first entry
    scaled = gated_reward(r_fm, r_mc, eps_fm=1.0, eps_mc=0.1)
    assert scaled[0].item() == pytest.approx(max(math.tanh(0.1), 0.1 * math.tanh(3.0)))


@settings(max_examples=200, deadline=None)
@given(finite, finite)
def test_gated_reward_bounded_and_finite(a, b):
    r = gated_reward(torch.tensor(a, dtype=torch.float64), torch.tensor(b, dtype=torch.float64))
    assert torch.isfinite(r) and -1 <= r <= 1
