"""The paper's facts in one place: its Table II, its runs and episodes per environment, its agents, its
claims, the learning rates its text gives and the choices its equations leave open. Everything that compares
our runs with the paper reads them from here (chapters 14-17 and 18, :mod:`minimm.analysis.scores`,
:mod:`minimm.presets`, :mod:`minimm.grid.plan`).

The settings the authors' code ran, where it differs from the text, are the presets' defaults
(:data:`minimm.presets.CODE_RATES`); the book's settings appendix lists both with their sources.
"""

from __future__ import annotations

from typing import Literal, NamedTuple, get_args

#: Where eq. 5 pays a surprise: where ``|e - ẽ|`` exceeds σ (the text and the code) or is within σ (eq. 5 as
#: printed).
Threshold = Literal["exceeds", "within"]
#: What eq. 5 pays where the meta-critic's estimate ẽ is zero or negative
#: (:func:`minimm.paper.formulas.surprise_reward`).
NegativeEstimate = Literal["signed", "zero", "clamp"]
#: The forms of the surprise signal: eq. 5's ratio (the paper) and the April 2020 code's ``exp(|e - ẽ|) - 1``.
SurpriseForm = Literal["ratio", "exp"]

SURPRISE_FORMS: tuple[str, ...] = get_args(SurpriseForm)
NEGATIVE_ESTIMATE_POLICIES: tuple[str, ...] = get_args(NegativeEstimate)

#: Lower bound applied to ``e`` and ``|ẽ|`` inside eq. 5 (:func:`minimm.paper.formulas.surprise_reward`). Small
#: next to Mountain Car's errors (~1e-4..1e-2) so the reward stays large where ẽ is near 0 and e is not.
SURPRISE_FLOOR = 1e-6

#: The paper's Table II (average cumulative reward per episode), mean ± std across runs, or None for an
#: agent the paper did not run.
PAPER_TABLE_II: dict[str, dict[str, tuple[float, float] | None]] = {
    "mountaincar": {
        "baseline": (56.4, 16.6),
        "forward_model": (64.4, 12.3),
        "meta_critic": (68.8, 11.5),
        "gated": (82.9, 6.2),
    },
    "lunarlander": {
        "baseline": (70.5, 50.8),
        "forward_model": (54.8, 63.8),
        "meta_critic": (79.5, 76.9),
        "gated": (130.8, 21.7),
    },
    "halfcheetah": {
        "baseline": (782.6, 174.2),
        "forward_model": (523.6, 133.3),
        "meta_critic": None,
        "gated": (485.3, 178.3),
    },
}

#: Runs per agent in the paper (Table II).
PAPER_RUNS: dict[str, int] = {"mountaincar": 10, "lunarlander": 5, "halfcheetah": 5}

#: Training episodes per run: Half Cheetah's from the paper's §V; Mountain Car's and Lunar Lander's from the
#: authors' run scripts (the paper's text gives no number for them).
PAPER_EPISODES: dict[str, int] = {"mountaincar": 1000, "lunarlander": 4000, "halfcheetah": 6000}

#: The agents of each environment in Table II (no meta-critic-only run on Half Cheetah).
PAPER_AGENTS: dict[str, tuple[str, ...]] = {
    "mountaincar": ("baseline", "forward_model", "meta_critic", "gated"),
    "lunarlander": ("baseline", "forward_model", "meta_critic", "gated"),
    "halfcheetah": ("baseline", "forward_model", "gated"),
}

#: The forward model's and meta-critic's learning rates (lr_fm, lr_mc) the paper's text gives.
PAPER_TEXT_RATES: dict[str, tuple[float, float]] = {
    "mountaincar": (1e-4, 2e-4),
    "lunarlander": (1e-4, 2e-4),
    "halfcheetah": (1e-3, 2e-3),
}

#: The paper's names of the environments (Fig. 3 panel titles); those of the agents are in :mod:`minimm.kinds`.
ENV_TITLES: dict[str, str] = {
    "mountaincar": "Mountain car",
    "lunarlander": "Lunar lander",
    "halfcheetah": "Half cheetah",
}


class PaperClaim(NamedTuple):
    """One claim of the paper's results: ``subject`` is better than each of ``others`` on ``measure``
    (``"score"``: the run score of Table II; ``"instability"``: the subject's returns swing more), in the
    paper's ``words``. :func:`minimm.analysis.claims.claims` tests them."""

    name: str
    environment: str
    subject: str
    others: tuple[str, ...]
    measure: str
    words: str


CLAIMS: tuple[PaperClaim, ...] = (
    PaperClaim(
        "gated best on Mountain Car",
        "mountaincar",
        "gated",
        ("baseline", "forward_model", "meta_critic"),
        "score",
        '"The model with gated meta-critic was the best of all" (§V, Fig. 3a; Table II: 82.9 against at most 68.8)',
    ),
    PaperClaim(
        "gated best on Lunar Lander",
        "lunarlander",
        "gated",
        ("baseline", "forward_model", "meta_critic"),
        "score",
        '"the most effective was the agent with a gated meta-critic module" (Fig. 3 caption; '
        "Table II: 130.8 against at most 79.5)",
    ),
    PaperClaim(
        "baseline best on Half Cheetah",
        "halfcheetah",
        "baseline",
        ("forward_model", "gated"),
        "score",
        '"the baseline agent outperformed both agents with motivation" (§V, Fig. 3c; Table II: 782.6 '
        "against 523.6 and 485.3)",
    ),
    PaperClaim(
        "motivated agents more stable on Half Cheetah",
        "halfcheetah",
        "baseline",
        ("forward_model", "gated"),
        "instability",
        '"Both agents with motivation modules were more stable" (Fig. 3 caption; §V adds '
        "that the gated agent's \"stability was very similar\" to the baseline's)",
    ),
)
