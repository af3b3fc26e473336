"""The three verdict words of a claim and the rules that give them, on p-values alone.

A test of a one-sided hypothesis ("A scores higher than B") has three honest outcomes, and only three:

- *supported*: the test rejects chance at level α in the claimed direction;
- *opposite (significant)*: the test of the reverse hypothesis rejects chance at level α;
- *inconclusive*: neither; whatever the sign of the observed difference, it could be chance.

An observed difference of the wrong sign is not on its own a contradiction: at five runs a difference of
either sign is often noise. The rules here know nothing of runs or agents (:mod:`minimm.analysis.claims`
does the testing); they say which word a set of p-values earns.

A claim such as "the gated agent was the best of all" is a conjunction: gated beats each of the others.
It holds at level α when *each* of its one-sided tests rejects at α, raw p-values, no correction: the
intersection–union test (Berger 1982), whose p-value is the largest of the comparisons' p-values. The claim
is false when at least one comparison is, and a false "supported" then needs that one to reject as well,
which it does with probability at most α. Its
opposite, "some other agent beats gated", is a union: any one rejection makes it, so those reverse tests
are Holm-corrected (:func:`minimm.analysis.statistics.holm`) before one of them may say the claim is
*opposite (significant)*.
"""

from __future__ import annotations

import math
from typing import Sequence

SUPPORTED = "supported"
OPPOSITE = "opposite (significant)"
INCONCLUSIVE = "inconclusive"
#: Every verdict on a claim (a one-sided hypothesis) is one of these. Comparisons with no claimed direction
#: (ablations, agent kinds the paper never ran) have their two-sided words in :mod:`minimm.analysis.ablations`.
VERDICTS = (SUPPORTED, OPPOSITE, INCONCLUSIVE)


def _check(p: float, name: str) -> None:
    if not (math.isnan(p) or 0.0 <= p <= 1.0):
        raise ValueError(f"{name} must lie in [0, 1] or be nan (untested), got {p}")


def comparison_verdict(p_value: float, p_reverse: float, alpha: float = 0.05) -> str:
    """The word for one one-sided comparison: *supported* when ``p_value`` (the claimed direction) is below
    ``alpha``, *opposite (significant)* when ``p_reverse`` (the reverse direction) is, else *inconclusive*
    (also when either is nan: untested)."""
    _check(p_value, "p_value")
    _check(p_reverse, "p_reverse")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must lie in (0, 1), got {alpha}")
    if p_value < alpha:
        return SUPPORTED
    if p_reverse < alpha:
        return OPPOSITE
    return INCONCLUSIVE


def intersection_union(p_values: Sequence[float], alpha: float = 0.05) -> tuple[bool, float]:
    """The intersection–union test of a conjunction of one-sided hypotheses: it holds at level ``alpha``
    iff every one of ``p_values`` (raw, one per comparison) is below ``alpha``; its p-value is the largest.
    A nan (an untested comparison) counts as 1: nothing shown. Raises on an empty list."""
    if len(p_values) == 0:
        raise ValueError("intersection_union needs at least one p-value")
    for p in p_values:
        _check(p, "p_value")
    p = max(1.0 if math.isnan(x) else x for x in p_values)
    return p < alpha, p


def claim_verdict(p_values: Sequence[float], p_reverse_holm: Sequence[float], alpha: float = 0.05) -> str:
    """The word for a conjunctive claim from its comparisons: *supported* by the intersection–union test
    on the raw ``p_values``; else *opposite (significant)* when any of the Holm-adjusted reverse p-values
    ``p_reverse_holm`` is below ``alpha``; else *inconclusive*."""
    if len(p_values) != len(p_reverse_holm):
        raise ValueError(f"{len(p_values)} p-values against {len(p_reverse_holm)} reverse ones")
    holds, _ = intersection_union(p_values, alpha)
    if holds:
        return SUPPORTED
    for p in p_reverse_holm:
        _check(p, "p_reverse_holm")
    return OPPOSITE if any(p < alpha for p in p_reverse_holm) else INCONCLUSIVE


def p_text(p: float) -> str:
    """A p-value as printed: two significant digits, "p < 0.001" below that, "p = n/a" for nan."""
    if math.isnan(p):
        return "p = n/a"
    return "p < 0.001" if p < 0.001 else f"p = {p:.2g}"
