"""The paper's formulas (eq. 2, 5, 7) against hand-computed values, edge cases and properties."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from minimm.paper.facts import NegativeEstimate
from minimm.paper.formulas import gated_reward, prediction_error, surprise_reward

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


POLICIES = ["signed", "zero", "clamp"]
EDGES = [
    (0.0, 0.5),
    (0.5, 0.0),
    (0.5, -0.3),
    (0.0, 0.0),
    (0.0, -1.0),
    (1e-30, 1e-30),
    (1e-30, -1e-30),
    (3e38, -3e38),
    (3e38, 1e-45),
    (1e-45, -3e38),
]


@pytest.mark.parametrize("policy", POLICIES)
@pytest.mark.parametrize("e,e_hat", EDGES)
def test_surprise_reward_edge_cases_are_finite_with_the_policy_sign(e, e_hat, policy):
    for dtype in (torch.float32, torch.float64):
        lim = torch.finfo(dtype).max
        e_t, e_hat_t = (torch.tensor(max(-lim, min(lim, x)), dtype=dtype) for x in (e, e_hat))
        r = surprise_reward(e_t, e_hat_t, negative_estimate=policy)
        assert torch.isfinite(r), (e, e_hat, policy, dtype, r)
        negative = e_hat < 0 or (e_hat == 0 and math.copysign(1.0, e_hat) < 0)
        if policy == "signed" and negative:
            assert r <= 0
        elif policy == "zero" and negative:
            assert r == 0
        else:
            assert r >= 0


def test_surprise_reward_where_the_estimate_is_zero_or_negative():
    e = torch.tensor([0.5, 0.5, 0.5], dtype=torch.float64)
    e_hat = torch.tensor([0.0, -0.3, -1e-5], dtype=torch.float64)
    # signed: the bracket with ẽ's own sign, 0.5/-0.3 + -0.3/0.5 - 2 = -5/3 - 0.6 - 2 = -4.2666…
    signed = surprise_reward(e, e_hat)
    assert signed[1].item() == pytest.approx(0.5 / -0.3 + -0.3 / 0.5 - 2, rel=1e-12)
    assert signed[2].item() == pytest.approx(0.5 / -1e-5 + -1e-5 / 0.5 - 2, rel=1e-12)
    # ẽ = +0.0: the code's e/ẽ is +inf, so tanh pays +1 (the limit from above) under every policy
    assert signed[0] > 1e4 and torch.tanh(signed[0]) == 1.0
    assert torch.all(torch.tanh(signed[1:]) < -0.999)
    assert torch.all(surprise_reward(e, e_hat, negative_estimate="zero")[1:] == 0)
    # ẽ = -0.0: -inf in the code, a negative estimate here too
    minus_zero = torch.tensor(-0.0, dtype=torch.float64)
    assert torch.tanh(surprise_reward(e[0], minus_zero)) == -1.0
    assert surprise_reward(e[0], minus_zero, negative_estimate="zero") == 0
    # clamp raises ẽ to the floor 1e-6: a huge positive bracket
    clamp = surprise_reward(e, e_hat, negative_estimate="clamp")
    assert torch.all(clamp > 1e4) and clamp[0] == clamp[1]
    # the gate then passes tanh(e) under signed and zero, ≈ 1 under clamp
    for policy in ("signed", "zero"):
        gated = gated_reward(e, surprise_reward(e, e_hat, negative_estimate=policy))
        torch.testing.assert_close(gated[1:], torch.tanh(e[1:]), rtol=0, atol=0)
        assert gated[0] == 1.0
    assert torch.all(gated_reward(e, clamp) == 1.0)
    # both zero: the estimate is right, no surprise under any policy
    for policy in POLICIES:
        assert surprise_reward(torch.tensor(0.0), torch.tensor(0.0), negative_estimate=policy) == 0
    with pytest.raises(ValueError, match="negative_estimate must be one of"):
        surprise_reward(e, e_hat, negative_estimate="absolute")


@pytest.mark.parametrize("policy", POLICIES)
def test_the_policies_agree_on_positive_estimates(policy):
    e = torch.tensor([0.2, 0.2, 1e-3, 0.05], dtype=torch.float64)
    e_hat = torch.tensor([0.05, 0.195, 4e-3, 1e-7], dtype=torch.float64)
    torch.testing.assert_close(
        surprise_reward(e, e_hat, negative_estimate=policy), surprise_reward(e, e_hat, negative_estimate="clamp")
    )


def test_surprise_reward_is_large_where_estimate_is_near_zero_and_error_is_not():
    r = surprise_reward(torch.tensor(0.5), torch.tensor(1e-7))
    assert r > 1e4
    # with the clamp policy a negative ẽ reads as ẽ ≈ 0: just as large (the ablation's maximal surprise)
    assert surprise_reward(torch.tensor(0.5), torch.tensor(-0.3), negative_estimate="clamp") == surprise_reward(
        torch.tensor(0.5), torch.tensor(0.0), negative_estimate="clamp"
    )


def test_surprise_reward_accepts_python_floats():
    assert surprise_reward(0.2, 0.05).item() == pytest.approx(2.25, rel=1e-5)


@settings(max_examples=400, deadline=None)
@given(
    finite,
    finite,
    st.sampled_from(["exceeds", "within"]),
    st.sampled_from([torch.float32, torch.float64]),
    st.sampled_from(POLICIES),
)
def test_surprise_reward_never_nan_or_inf(e, e_hat, threshold, dtype, policy):
    # Values beyond the dtype's range become ±inf when cast; "finite input" means finite in that dtype.
    lim = torch.finfo(dtype).max
    e, e_hat = max(-lim, min(lim, e)), max(-lim, min(lim, e_hat))
    e_hat_t = torch.tensor(e_hat, dtype=dtype)  # a tiny float64 may round to 0 in float32
    r = surprise_reward(torch.tensor(e, dtype=dtype), e_hat_t, threshold=threshold, negative_estimate=policy)
    assert torch.isfinite(r)
    positive = bool(e_hat_t > 0) or (bool(e_hat_t == 0) and not bool(torch.signbit(e_hat_t)))  # +0.0: from above
    assert r >= 0 if positive or policy != "signed" else r <= 0


# ---- the authors' formulas, transcribed from github.com/Iskandor/MotivationModels -------------------------
# motivation/MateLearnerMotivation.py as of 2020-06-25 (Mountain Car, variant 'A') and 2020-07-23 (Lunar
# Lander, variants 'A' and 'C'); ForwardModelMotivation.reward is tanh(error). σ = 0.01 in both.


def april_2020_gated(error: torch.Tensor, error_estimate: torch.Tensor) -> torch.Tensor:
    """MetaLearnerMotivation.reward, variant 'A', June 2020 (batched branch of _surprise_reward)."""
    uncertainty = torch.tanh(error)
    surprise = torch.zeros_like(error)
    for i in range(error.shape[0]):
        if abs(error[i] - error_estimate[i]) > 0.01:
            surprise[i] = max(torch.tanh(error[i] / error_estimate[i] + error_estimate[i] / error[i] - 2).item(), 0)
        else:
            surprise[i] = 0
    return torch.max(uncertainty, surprise)


def july_2020(error: torch.Tensor, error_estimate: torch.Tensor, variant: str) -> torch.Tensor:
    """MetaLearnerMotivation.reward, variants 'A' (gated) and 'C' (pure surprise), 23 July 2020."""
    sigma = 1e-2
    mask = torch.gt(torch.abs(error - error_estimate), torch.ones_like(error) * sigma).type(error.dtype)
    reward = torch.tanh(error / error_estimate + error_estimate / error - 2) * mask
    if variant == "A":
        reward = torch.max(reward, torch.tanh(error))
    return reward


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(min_value=0.0, max_value=0.5), st.floats(min_value=-0.3, max_value=0.3)),
        min_size=1,
        max_size=16,
    )
)
def test_the_reward_equals_a_transcription_of_the_authors_code(pairs):
    """minimm's intrinsic reward beside the authors' three formulas, on (e, ẽ) with negative estimates:
    signed = July 'C' (pure) and July 'A' (gated), zero = April 'A' (gated), wherever the code's bracket is
    finite."""
    from minimm.core.motivations import KIND_CODES, MotivationSettings, intrinsic_reward

    e = torch.tensor([p[0] for p in pairs], dtype=torch.float64)
    e_hat = torch.tensor([p[1] for p in pairs], dtype=torch.float64)
    codes = torch.tensor([KIND_CODES["meta_critic"], KIND_CODES["gated"]])

    def ours(policy: NegativeEstimate) -> torch.Tensor:
        s = MotivationSettings(
            sigma=0.01,
            threshold="exceeds",
            surprise_floor=1e-6,
            squash_single=True,
            eps_fm=1.0,
            eps_mc=1.0,
            negative_estimate=policy,
        )
        return intrinsic_reward(codes, e.expand(2, -1), e_hat.expand(2, -1), s)

    expected = {
        ("signed", 0): july_2020(e, e_hat, "C"),
        ("signed", 1): july_2020(e, e_hat, "A"),
        ("zero", 1): april_2020_gated(e, e_hat),
    }
    # Where e = 0 or ẽ = 0 exactly the code divided by zero: its bracket is ±inf or NaN (tanh then made ±1 or
    # NaN of it). There minimm is finite and follows its policy for ẽ <= 0 instead.
    finite = torch.isfinite(e / e_hat + e_hat / e - 2)
    for (policy, row), theirs in expected.items():
        assert torch.all(torch.isfinite(ours(policy)[row]))
        torch.testing.assert_close(
            ours(policy)[row][finite], theirs[finite], rtol=1e-12, atol=1e-12, msg=f"{policy} row {row}"
        )


def test_a_zero_estimate_pays_what_the_code_paid():
    """At ẽ = +0.0 the July and April code compute e/ẽ = +inf: every variant pays its maximal surprise."""
    from minimm.core.motivations import KIND_CODES, MotivationSettings, intrinsic_reward

    e, e_hat = torch.tensor([0.3], dtype=torch.float64), torch.tensor([0.0], dtype=torch.float64)
    codes = torch.tensor([KIND_CODES["meta_critic"], KIND_CODES["gated"]])
    for policy, theirs in (
        ("signed", (july_2020(e, e_hat, "C"), july_2020(e, e_hat, "A"))),
        ("zero", (None, april_2020_gated(e, e_hat))),
    ):
        s = MotivationSettings(
            sigma=0.01,
            threshold="exceeds",
            surprise_floor=1e-6,
            squash_single=True,
            eps_fm=1.0,
            eps_mc=1.0,
            negative_estimate=policy,
        )
        ours = intrinsic_reward(codes, e.expand(2, -1), e_hat.expand(2, -1), s)
        for row, expected in enumerate(theirs):
            if expected is not None:
                assert expected.item() == 1.0 and ours[row].item() == expected.item(), (policy, row)


def test_the_transcription_sees_negative_estimates():
    """The example the fidelity fix is about: ẽ < 0 on a real-sized error."""
    e, e_hat = torch.tensor([0.004], dtype=torch.float64), torch.tensor([-0.02], dtype=torch.float64)
    assert july_2020(e, e_hat, "C").item() == pytest.approx(-1.0, abs=1e-3)
    assert july_2020(e, e_hat, "A").item() == pytest.approx(math.tanh(0.004))
    assert april_2020_gated(e, e_hat).item() == pytest.approx(math.tanh(0.004))
    assert torch.tanh(surprise_reward(e, e_hat)).item() == pytest.approx(july_2020(e, e_hat, "C").item(), rel=1e-12)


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


def test_exp_surprise_is_the_april_2020_variant_b():
    """``torch.exp(1 * torch.abs(error - prediction)) - 1`` of MateLearnerMotivation._surprise_reward at
    commit 8184426, against hand-computed values; the gate of that code is max(tanh(e), it)."""
    from minimm.paper.formulas import exp_surprise_reward

    e = torch.tensor([0.5, 0.2, 0.01, 0.3])
    e_hat = torch.tensor([0.2, 0.5, -0.04, 0.3])
    expected = torch.tensor([math.exp(0.3) - 1, math.exp(0.3) - 1, math.exp(0.05) - 1, 0.0])
    torch.testing.assert_close(exp_surprise_reward(e, e_hat), expected)
    assert torch.isfinite(exp_surprise_reward(torch.tensor(1e30), torch.tensor(-1e30)))
