"""The paper's presets, the learning rates the authors' code ran, the earlier versions of that code (the
book's settings appendix), and the settings of the committed landscape grid of ``rnd`` and ``icm`` (chapter 10).

``preset(env, agent)`` gives the configuration the replication uses for that pair; any field can be
overridden from code (``preset("mountaincar", "gated", lr_actor=3e-4)``) or from the command line
(``--lr-actor 3e-4``).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import fields
from typing import Any, Sequence

from minimm.config import ENV_NAMES, Config, identity_differences, unused_fields
from minimm.kinds import AGENT_KINDS, KINDS, agent_kinds
from minimm.paper.facts import PAPER_TEXT_RATES

_PRESETS: dict[str, dict[str, Any]] = {
    "mountaincar": dict(
        actor_hidden=(40, 30),
        critic_hidden=(40, 30),
        fm_hidden=(50, 30),
        mc_hidden=(50, 30),
        motivation_training="online",
        buffer_size=10_000,
        noise="ou",
        noise_mu=0.4,
        noise_sigma=0.2,
        noise_theta=0.15,
        noise_dt=0.01,
        episodes=1000,
        checkpoint_every=1,
    ),
    "lunarlander": dict(
        actor_hidden=(160, 120),
        critic_hidden=(160, 120),
        fm_hidden=(200, 120),
        mc_hidden=(200, 120),
        motivation_training="online",
        buffer_size=10_000,
        noise="gaussian",
        noise_mu=0.0,
        noise_sigma=0.2,
        episodes=4000,
        checkpoint_every=1,
    ),
    "halfcheetah": dict(
        actor_hidden=(128, 64),
        critic_hidden=(128, 64),
        fm_hidden=(128, 128),
        mc_hidden=(128, 64),
        motivation_training="replay",
        buffer_size=100_000,
        motivation_buffer_size=100_000,
        motivation_batch_size=64,
        noise="gaussian",
        noise_mu=0.0,
        noise_sigma=0.2,
        episodes=6000,
        checkpoint_every=10,
    ),
}

#: The rates (lr_fm, lr_mc) the authors' 2020 code ran, per environment and agent: the presets' defaults,
#: because a replication reproduces what was run. Mountain Car's script ran 2e-4 / 2e-4 for every motivated
#: agent; Lunar Lander's 1e-4 for the forward-model agent but 2e-4 / 2e-3 for the meta-critic and gated
#: agents. A baseline reads neither; it is given its environment's forward-model agent's.
CODE_RATES: dict[str, dict[str, tuple[float, float]]] = {
    "mountaincar": dict.fromkeys(AGENT_KINDS, (2e-4, 2e-4)),
    "lunarlander": {
        "baseline": (1e-4, 2e-4),
        "forward_model": (1e-4, 2e-4),
        "meta_critic": (2e-4, 2e-3),
        "gated": (2e-4, 2e-3),
    },
    "halfcheetah": dict.fromkeys(AGENT_KINDS, (1e-3, 2e-3)),
}
# The kinds beyond the paper's (RND's predictor and ICM's three networks) learn where the forward model does, at
# its rate: each pays the error of a model as the forward-model agent does, so a comparison changes the model
# and not its step size.
for _rates in CODE_RATES.values():
    _rates.update({k.name: _rates["forward_model"] for k in KINDS.values() if not k.paper})

#: ICM's networks learn at this multiple of the actor's rate: Pathak et al.'s ``PREDICTION_LR_SCALE`` ("scale
#: lr of predictor wrt to policy network"; the paper's λ = 0.1 weighs the policy's loss against the module's).
#: Their code applies it as a factor on the module's loss under one Adam, which by itself leaves Adam's step
#: nearly unchanged (it acts through their gradient-norm clip); the preset takes the constant at its stated
#: meaning, a rate. ``lr_fm`` set to the forward model's rate gives the ICM of the committed landscape runs.
ICM_LR_SCALE = 10.0
for _rates in CODE_RATES.values():
    _rates["icm"] = (ICM_LR_SCALE * Config.lr_actor, _rates["forward_model"][1])


#: Earlier versions of the authors' code, as the settings in which each differs from the preset, per
#: environment and agent. ``"2020-04-10"`` is the Mountain Car script of commit 8184426 (10 April 2020,
#: ``DDPG_MountainCar.py``), the last before the 40-30 networks: actor and critic 400-300 (forward model and
#: meta-critic 50-30, rates and noise as the preset), its baseline run for 500 episodes, its forward-model agent
#: for 2,000 and its gated agent for 1,000 with the surprise ``exp(|e - ẽ|) - 1`` (variant B). That script has
#: no pure meta-critic agent. Its trials per agent were 7, 3 and 9 (:data:`ERA_TRIALS`).
ERAS: dict[str, dict[str, dict[str, dict[str, Any]]]] = {
    "2020-04-10": {
        "mountaincar": {
            # surprise is read by the gated agent alone; the others carry it so that they share its populations
            "baseline": dict(actor_hidden=(400, 300), critic_hidden=(400, 300), surprise="exp", episodes=500),
            "forward_model": dict(actor_hidden=(400, 300), critic_hidden=(400, 300), surprise="exp", episodes=2000),
            "gated": dict(actor_hidden=(400, 300), critic_hidden=(400, 300), surprise="exp", episodes=1000),
        }
    },
}

#: How many trials of each agent the era's script ran (``for i in range(…)``).
ERA_TRIALS: dict[str, dict[str, dict[str, int]]] = {
    "2020-04-10": {"mountaincar": {"baseline": 7, "forward_model": 3, "gated": 9}},
}


#: The surprise the gated agent of the authors' Mountain Car script computed, commit by commit (their
#: repository's history, 2020): ``(commit, first day, day the next of these commits replaced it, surprise,
#: actor and critic hidden sizes)``. ``"exp"`` is variant B, ``max(tanh e, exp|e − ẽ| − 1)`` (``surprise="exp"``);
#: ``"eq5"`` is eq. 5's form inside the gate, ``max(tanh(e/ẽ + ẽ/e − 2)·[|e − ẽ| > σ], 0)`` (the preset). From
#: ``4c655e4`` (30 June) the committed script cannot run its motivated agents until November, and no script
#: of 2020 has a pure meta-critic agent; no run log says which of these produced Table II.
GATED_SURPRISE_HISTORY: tuple[tuple[str, str, str, str, tuple[int, int]], ...] = (
    ("8184426", "2020-04-10", "2020-04-24", "exp", (400, 300)),
    ("aa2f856", "2020-04-24", "2020-06-27", "eq5", (40, 30)),
    ("c501cfe", "2020-06-27", "2020-06-30", "exp", (40, 30)),
)


#: Where the committed landscape grid's runs (``book/results/landscape``, chapter 10) differ from the presets,
#: besides ICM's rate (:func:`landscape_grid_settings`): RND on the raw state, its reward squashed; ICM paid
#: η = 1, reading the stored action. Every run of the grid carries all four, so that the two kinds share
#: populations; each kind reads its own.
LANDSCAPE_GRID_SETTINGS: dict[str, Any] = dict(
    rnd_obs_norm="none", rnd_reward_norm="squash", icm_eta=1.0, icm_actions="stored"
)


def landscape_grid_settings(env: str, kind: str) -> dict[str, Any]:
    """The overrides that make ``preset(env, kind)`` a run of the committed landscape grid: the settings of
    :data:`LANDSCAPE_GRID_SETTINGS` and, for ``icm``, the forward model's learning rate. Raises ValueError for
    a kind other than ``rnd`` and ``icm`` or an unknown environment."""
    if kind not in ("rnd", "icm"):
        raise ValueError(f"the landscape grid has rnd and icm agents, not {kind!r}")
    if env not in CODE_RATES:
        raise ValueError(f"unknown environment {env!r}; expected one of {', '.join(ENV_NAMES)}")
    rate = {"lr_fm": CODE_RATES[env]["forward_model"][0]} if kind == "icm" else {}
    return {**LANDSCAPE_GRID_SETTINGS, **rate}


def era_settings(era: str, env: str, agent: str) -> dict[str, Any]:
    """The settings in which the authors' code of ``era`` (a key of :data:`ERAS`) differs from the preset
    for ``env`` and ``agent``. Raises ValueError where that code had no such environment or agent."""
    if era not in ERAS:
        raise ValueError(f"unknown era {era!r}; known: {', '.join(ERAS)}")
    if env not in ERAS[era] or agent not in ERAS[era][env]:
        have = ", ".join(f"{e} ({', '.join(kinds)})" for e, kinds in ERAS[era].items())
        raise ValueError(f"the code of {era} has no {agent} agent for {env}; it has: {have}")
    return dict(ERAS[era][env][agent])


def preset(env: str, agent: str = "gated", era: str | None = None, **overrides: Any) -> Config:
    """The paper's configuration for ``env`` and ``agent``, with ``overrides`` applied; with ``era``, the
    settings of that earlier version of the authors' code first (:data:`ERAS`).

    Raises ValueError for an unknown environment, agent, era or field.
    """
    if env not in _PRESETS:
        raise ValueError(f"unknown environment {env!r}; expected one of {', '.join(ENV_NAMES)}")
    known = {f.name for f in fields(Config)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"unknown configuration fields {unknown}; known fields are {sorted(known)}")
    if agent not in agent_kinds():
        raise ValueError(f"unknown agent {agent!r}; expected one of {', '.join(agent_kinds())}")
    lr_fm, lr_mc = CODE_RATES[env].get(agent, PAPER_TEXT_RATES[env])  # a kind the paper has not: its text's rates
    past = era_settings(era, env, agent) if era is not None else {}
    return Config(**{**_PRESETS[env], "lr_fm": lr_fm, "lr_mc": lr_mc, "env": env, "agent": agent, **past, **overrides})


def format_preset_differences(configs: Sequence[Config]) -> str:
    """One line for a reader: whether ``configs`` (a grid's runs) are each their environment's and agent's
    preset in every field their agent reads (:func:`identity_differences`), else every field that differs
    with its values, the preset's and in how many runs; then the policy of eq. 5 on negative estimates
    (``negative_estimate``) of the runs that read it. ``minimm table`` and chapters 16 and 17 print it.

    Raises ValueError for a configuration of an environment without a preset.
    """
    changed: Counter[tuple[str, Any, Any]] = Counter()  # (field, ours, the preset's) -> runs
    for c in configs:
        for name, values in identity_differences(c, preset(c.env, c.agent, seed=c.seed)).items():
            ours, theirs = (tuple(v) if isinstance(v, list) else v for v in values)
            changed[(name, ours, theirs)] += 1
    total = len(configs)
    if not changed:
        runs = "the run is" if total == 1 else f"each of the {total} runs is"
        line = f"settings: {runs} its environment's preset in every field its agent reads"
    else:
        line = f"settings differing from the preset ({total} {'run' if total == 1 else 'runs'} in all): " + "; ".join(
            f"{name} {ours!r} in {count} (the preset: {theirs!r})" for (name, ours, theirs), count in changed.items()
        )
    readers = [c for c in configs if "negative_estimate" not in unused_fields(c.agent)]
    if readers:
        policies = Counter(c.negative_estimate for c in readers)
        line += (
            "; eq. 5 on negative estimates: "
            + ", ".join(f"{p!r} in {count}" for p, count in policies.items())
            + f" of the {len(readers)} runs that read it"
        )
    return line
