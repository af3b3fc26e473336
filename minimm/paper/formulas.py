"""The paper's intrinsic rewards: prediction error (eq. 2-3), predictive surprise (eq. 5), the gate (eq. 7).

Chapters 6 (eq. 2-3), 7 (eq. 5) and 8 (eq. 7) derive them.

These three functions are the whole of the paper's new mathematics. They are pure tensor functions of any
shape, so the same code serves one transition, a minibatch, or a population of minibatches.
"""

from __future__ import annotations

import torch
from torch import Tensor

from minimm.paper.facts import NEGATIVE_ESTIMATE_POLICIES, SURPRISE_FLOOR, NegativeEstimate, Threshold


def prediction_error(predicted: Tensor, actual: Tensor) -> Tensor:
    """Forward-model prediction error, eq. 2: ``e = (1/n) ||s' - ŝ'||²``. Introduced in chapter 6.

    The mean over the last dimension (the n state dimensions) of the squared difference; every leading
    dimension (population, batch) is kept. Used as the forward model's reward ``r^ifm = e`` (eq. 3).

    Raises
    ------
    ValueError
        If the two tensors do not have the same shape.
    """
    if predicted.shape != actual.shape:
        raise ValueError(
            f"prediction_error: predicted has shape {tuple(predicted.shape)} but actual has shape "
            f"{tuple(actual.shape)}; they must be equal (… × state dimension)"
        )
    return (predicted - actual).pow(2).mean(dim=-1)


def surprise_reward(
    error: Tensor | float,
    estimate: Tensor | float,
    sigma: float = 0.01,
    threshold: Threshold = "exceeds",
    floor: float = SURPRISE_FLOOR,
    negative_estimate: NegativeEstimate = "signed",
) -> Tensor:
    """Predictive surprise, eq. 5: ``e/ẽ + ẽ/e - 2`` where the meta-critic's estimate ẽ misses e.

    Introduced in chapter 7. ``threshold="exceeds"`` (default) rewards only where ``|e - ẽ| > σ``: the
    paper's text ("a threshold σ which has to be exceeded") and every version of the authors' code.
    ``threshold="within"`` gives the formula as printed in eq. 5, ``|e - ẽ| < σ``.

    The meta-critic's output layer is linear, so ẽ can be zero or negative (often, early in training),
    where eq. 5 is not a surprise at all. ``negative_estimate`` says what is paid there:

    ``"signed"`` (default)
        The bracket with ẽ's own sign, as the authors' July 2020 code computed it (the code that ran
        Lunar Lander): for ẽ ≤ 0 it is ``e/ẽ + ẽ/e - 2 = -(e + |ẽ|)²/(e·|ẽ|) ≤ -4``, so the pure
        meta-critic agent's ``tanh`` pays about -1 and the gate of eq. 7 passes ``tanh(e)``.
    ``"zero"``
        ẽ ≤ 0 pays 0, the April 2020 code's ``max(tanh(·), 0)`` (the code that ran Mountain Car); the
        gate again passes ``tanh(e)``.
    ``"clamp"``
        ẽ is raised to ``floor`` first, so a negative estimate reads as a near-zero one and pays a huge
        bracket (``tanh`` ≈ +1, a maximal surprise). Not what any code of the authors ran: kept for the
        book's ablation.

    Where ẽ > 0 the three agree. At ẽ = 0 exactly the 2020 code divided by zero: ``+0.0`` gave a bracket of
    +inf (``tanh`` pays +1), ``-0.0`` one of -inf, so ``+0.0`` counts as positive (the limit from above, a
    maximal surprise under every policy) and ``-0.0`` as negative.

    Why it can never return NaN or inf for finite inputs (the 2020 code could):

    1. ``e`` and ``|ẽ|`` are clamped below at ``floor`` (e can be 0, and so can ẽ).
    2. For ẽ > 0 the bracket is computed in the equal form ``(d/e)·(d/ẽ)`` with ``d = |e - ẽ|``: a product
       of non-negative numbers, without the cancellation that costs the raw form its accuracy when e and
       ẽ are close. For ẽ ≤ 0 it is ``-(1 + |ẽ|/e)·(1 + e/|ẽ|)``, which never forms ``e + |ẽ|`` (it could
       overflow).
    3. Each factor is capped at ``sqrt(max float)`` so the product cannot overflow.

    The threshold test uses the unclamped inputs. Returns a tensor of the broadcast shape of the inputs.
    """
    if threshold not in ("exceeds", "within"):
        raise ValueError(f"surprise_reward: threshold must be 'exceeds' or 'within', got {threshold!r}")
    if negative_estimate not in NEGATIVE_ESTIMATE_POLICIES:
        raise ValueError(
            f"surprise_reward: negative_estimate must be one of {NEGATIVE_ESTIMATE_POLICIES}, got {negative_estimate!r}"
        )
    if floor <= 0:
        raise ValueError(f"surprise_reward: floor must be > 0, got {floor}")
    e = torch.as_tensor(error)
    e_hat = torch.as_tensor(estimate, dtype=e.dtype if e.is_floating_point() else None)
    if not e.is_floating_point():
        e = e.to(e_hat.dtype if e_hat.is_floating_point() else torch.get_default_dtype())
    e_hat = e_hat.to(e.dtype)
    cap = torch.finfo(e.dtype).max ** 0.5
    e_c = e.clamp(min=floor)
    if negative_estimate == "clamp":
        e_hat_c = e_hat.clamp(min=floor)
        d = (e_c - e_hat_c).abs()  # difference of two positive finite numbers: never overflows
        bracket = (d / e_c).clamp(max=cap) * (d / e_hat_c).clamp(max=cap)
    else:
        positive = (e_hat > 0) | ((e_hat == 0) & ~torch.signbit(e_hat))  # +0.0 as the code: the limit from above
        size = e_hat.abs().clamp(min=floor)
        d = (e_c - size).abs()
        first = torch.where(positive, d / e_c, 1.0 + size / e_c).clamp(max=cap)
        second = torch.where(positive, d / size, 1.0 + e_c / size).clamp(max=cap)
        bracket = first * second
        if negative_estimate == "signed":
            bracket = torch.where(positive, bracket, -bracket)
        else:
            bracket = torch.where(positive, bracket, torch.zeros_like(bracket))
    gap = (e - e_hat).abs()  # may be inf for huge opposite-signed inputs; compares correctly
    passes = gap > sigma if threshold == "exceeds" else gap < sigma
    return torch.where(passes, bracket, torch.zeros_like(bracket))


def exp_surprise_reward(error: Tensor | float, estimate: Tensor | float) -> Tensor:
    """The surprise of the authors' code of April 2020 ("variant B"): ``exp(|e - ẽ|) - 1``. Chapter 14.

    Before eq. 5 took its final form, the Mountain Car script of 10 April 2020 paid this to its gated agent,
    ``max(tanh(e), exp(|e - ẽ|) - 1)``: no threshold σ, no ratio, no sign of ẽ, and not squashed by tanh.
    It grows with the meta-critic's miss whichever way it misses, and is 0 where ẽ = e. The book's test of
    that era (``preset(..., era="2020-04-10")``) uses it; it is capped at the largest float, so it never returns
    inf for finite inputs. Returns a tensor of the broadcast shape of the inputs.
    """
    e = torch.as_tensor(error)
    if not e.is_floating_point():
        e = e.to(torch.get_default_dtype())
    e_hat = torch.as_tensor(estimate).to(e.dtype)
    return (torch.exp((e - e_hat).abs()) - 1.0).clamp(max=torch.finfo(e.dtype).max)


def gated_reward(r_fm: Tensor, r_mc: Tensor, eps_fm: float = 1.0, eps_mc: float = 1.0) -> Tensor:
    """The gate, eq. 7: ``r^i = max(tanh(r^ifm)·ε_fm, tanh(r^imc)·ε_mc)``. Introduced in chapter 8.

    Each signal is squashed to (-1, 1) by tanh and scaled by its ε; the larger passes. The paper uses
    ε_fm = ε_mc = 1.
    """
    return torch.maximum(torch.tanh(r_fm) * eps_fm, torch.tanh(r_mc) * eps_mc)
