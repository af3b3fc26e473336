"""The three verdict words: the rules on hand-made p-values, and the claims' verdicts they give."""

from __future__ import annotations

import math

import pytest
from scipy import stats

from minimm.analysis.claims import claims, verdict_in_words
from minimm.analysis.statistics import welch_interval
from minimm.analysis.verdicts import (
    INCONCLUSIVE,
    OPPOSITE,
    SUPPORTED,
    VERDICTS,
    claim_verdict,
    comparison_verdict,
    intersection_union,
)
from tests.test_analysis import population


def test_the_words_are_exactly_three():
    assert VERDICTS == ("supported", "opposite (significant)", "inconclusive")


def test_comparison_verdict_by_hand():
    assert comparison_verdict(0.01, 0.99) == SUPPORTED
    assert comparison_verdict(0.99, 0.01) == OPPOSITE
    # the sign is wrong (reverse p below 0.5) but nothing rejects: not a contradiction
    assert comparison_verdict(0.7, 0.3) == INCONCLUSIVE
    assert comparison_verdict(1.0, 0.5) == INCONCLUSIVE
    assert comparison_verdict(math.nan, math.nan) == INCONCLUSIVE  # untested
    assert comparison_verdict(0.04, 0.96, alpha=0.01) == INCONCLUSIVE
    with pytest.raises(ValueError, match="p_value must lie in"):
        comparison_verdict(1.5, 0.1)
    with pytest.raises(ValueError, match="alpha"):
        comparison_verdict(0.1, 0.1, alpha=5)


def test_intersection_union_on_three_hand_made_comparisons():
    # each raw p below 0.05: the conjunction holds at 0.05, its p-value the largest, 0.04 ...
    assert intersection_union([0.01, 0.04, 0.03]) == (True, 0.04)
    # ... where Holm, [0.03, 0.06, 0.06], would reject one of the three only
    assert claim_verdict([0.01, 0.04, 0.03], [0.99, 0.96, 0.97]) == SUPPORTED
    # one comparison at 0.06: the claim is not shown, whatever the other two
    assert intersection_union([0.001, 0.06, 0.002]) == (False, 0.06)
    assert claim_verdict([0.001, 0.06, 0.002], [0.999, 0.94, 0.998]) == INCONCLUSIVE
    # an untested comparison shows nothing
    assert intersection_union([0.01, math.nan]) == (False, 1.0)
    # the reverse of one comparison, Holm-adjusted over the three, decides "opposite"
    assert claim_verdict([0.001, 0.99, 0.002], [0.999, 0.03, 0.998]) == OPPOSITE
    with pytest.raises(ValueError, match="at least one"):
        intersection_union([])
    with pytest.raises(ValueError, match="2 p-values against 1"):
        claim_verdict([0.1, 0.2], [0.9])


OTHERS = {"forward_model": [20, 22, 24, 26, 28], "meta_critic": [21, 23, 25, 27, 29]}


def test_a_sign_flip_at_p_near_one_is_inconclusive():
    # gated level with the baseline but one baseline run a hair higher: the wrong sign, one-sided p = 1
    # (every split is at least as large as the observed difference), reverse p = 126/252 = 0.5
    found = claims(population("mountaincar", {"baseline": [50, 50, 50, 50, 51], **OTHERS, "gated": [50] * 5}))
    (c,) = found
    k = c.comparisons[0]
    assert k.other == "baseline" and k.difference == pytest.approx(-0.2)
    assert k.p_value == pytest.approx(1.0) and k.p_reverse == pytest.approx(0.5)
    assert k.verdict == k.verdict_holm == INCONCLUSIVE
    assert c.verdict == INCONCLUSIVE and c.p_value == pytest.approx(1.0)
    assert "the sign is the reverse of the paper's, and that could be chance too" in verdict_in_words(c, 4)


def test_intersection_union_supports_what_holm_would_not():
    # gated above each other agent by 5 or so: raw exact permutation p = 7, 5 and 6 of 252 (each Welch p is
    # smaller), all below 0.05: supported, p = 7/252. Holm over three would put every one above 0.05.
    scores = {
        "baseline": [55, 57, 59, 61, 63],
        "forward_model": [56, 57, 59, 61, 62],
        "meta_critic": [54, 58, 59, 60, 63],
        "gated": [60, 62, 64, 66, 68],
    }
    (c,) = claims(population("mountaincar", scores))
    assert [round(k.permutation.p_value * 252) for k in c.comparisons] == [7, 5, 6]
    assert all(k.welch.p_value < k.permutation.p_value for k in c.comparisons)
    assert c.verdict == SUPPORTED and c.p_value == pytest.approx(7 / 252)
    assert [k.p_holm for k in c.comparisons] == pytest.approx([15 / 252] * 3)  # max(3·5, 2·6, 7) / 252
    assert all(k.verdict == SUPPORTED and k.verdict_holm == INCONCLUSIVE for k in c.comparisons)


def test_welch_interval_equals_scipy():
    for a, b in (([1.0, 2.0, 3.0], [1.5, 2.5, 2.0, 9.0, 0.5, 3.0]), ([82, 90, 75, 88, 85], [60, 72, 55, 80, 63])):
        for confidence in (0.9, 0.95):
            ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(confidence)
            assert welch_interval(a, b, confidence) == pytest.approx((ci.low, ci.high), rel=1e-10)
    assert welch_interval([2.0, 2.0], [1.0, 1.0]) == (1.0, 1.0)
    with pytest.raises(ValueError, match="confidence"):
        welch_interval([1, 2], [3, 4], confidence=95)
