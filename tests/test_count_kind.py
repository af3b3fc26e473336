"""The kind ``count``, SimHash counts (Tang et al. 2017): the hash, the running standardisation and the reward
against values computed by hand, the counts a run keeps, A drawn once from the agent's init stream, a
population mixing it with other kinds, seeds, compiled equal to eager, a resumed run, and bad settings."""

import numpy as np
import pytest
import torch

from minimm.agent.population import PopulationAgent
from minimm.config import unused_fields
from minimm.core.count import COUNT_TABLES, MAX_COUNT_BITS, novelty, simhash, standardise, welford
from minimm.core.motivations import KIND_CODES
from minimm.core.networks import actor_spec, critic_spec, init_mlp
from minimm.core.rng import agent_generators
from minimm.kinds import KINDS, agent_kinds
from minimm.presets import preset
from minimm.run.trainer import Trainer, train

SHORT = dict(episodes=2, max_episode_steps=80, compile=False)


def comparable(run):
    return {k: v for k, v in run.records.items() if k != "wall_time"}


def count_agent(**kw):
    return PopulationAgent(
        [preset("mountaincar", "count", **{"seed": 3, "dtype": "float64", "compile": False, **kw})], 2, 1
    )


# ---------------------------------------------------------------- the formulas, by hand
def test_the_code_is_the_sign_bits_of_the_projection():
    a = torch.tensor([[[1.0, 0.0], [0.0, 1.0], [1.0, -1.0]]], dtype=torch.float64)  # k = 3, D = 2
    s = torch.tensor([[[0.5, -0.2], [-1.0, 0.3], [0.0, 0.0]]], dtype=torch.float64)
    # A s = (0.5, -0.2, 0.7): bits 1 0 1 → 1 + 4; (-1, 0.3, -1.3): 0 1 0 → 2; (0, 0, 0): sgn 0 taken as +1 → 7
    assert simhash(a, s).tolist() == [[5, 2, 7]]


def test_the_running_moments_and_the_standardised_state():
    moments = torch.zeros(1, 5, dtype=torch.float64)  # n, mean (2), M2 (2)
    for x in ([1.0, 10.0], [3.0, 14.0]):
        moments = welford(moments, torch.tensor([x], dtype=torch.float64), torch.tensor([True]))
    # mean (2, 12); M2 = Σ(x − mean)² = (1 + 1, 4 + 4); std = sqrt(M2 / n) = (1, 2)
    assert moments.tolist() == [[2.0, 2.0, 12.0, 2.0, 8.0]]
    g = standardise(torch.tensor([[[4.0, 12.0]]], dtype=torch.float64), moments)
    assert g.tolist() == [[[2.0, 0.0]]]
    # an agent out of the mask keeps its moments; one state so far: only centred
    assert torch.equal(
        welford(moments, torch.tensor([[9.0, 9.0]], dtype=torch.float64), torch.tensor([False])), moments
    )
    one = welford(
        torch.zeros(1, 5, dtype=torch.float64), torch.tensor([[1.0, 10.0]], dtype=torch.float64), torch.tensor([True])
    )
    assert standardise(torch.tensor([[[4.0, 12.0]]], dtype=torch.float64), one).tolist() == [[[3.0, 2.0]]]


def test_welford_gives_numpys_mean_and_variance():
    xs = np.random.default_rng(0).normal([-0.5, 0.0], [0.3, 0.02], size=(200, 2))
    moments = torch.zeros(1, 5, dtype=torch.float64)
    for x in xs:
        moments = welford(moments, torch.as_tensor(x)[None], torch.tensor([True]))
    np.testing.assert_allclose(moments[0, 1:3].numpy(), xs.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(moments[0, 3:].numpy() / 200, xs.var(axis=0), rtol=1e-10)


def test_the_reward_is_beta_over_the_square_root_of_the_count():
    agent = count_agent(count_bits=2, count_beta=0.5, count_normalise=False)
    agent.nets["count_hash"][0] = torch.tensor([1.0, 0.0, 0.0, 1.0], dtype=torch.float64)  # A = I: code = quadrant
    agent.nets["count_table"][0] = torch.tensor([4.0, 0.0, 9.0, 1.0], dtype=torch.float64)
    s2 = np.array([[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]])  # codes 0, 1, 2, 3
    out = agent.evaluate(0, np.zeros((4, 2)), np.zeros((4, 1)), s2)
    # β / √n, n read as at least 1: 0.5/2, 0.5/1 (never seen), 0.5/3, 0.5/1
    np.testing.assert_allclose(out["intrinsic"], [0.25, 0.5, 0.5 / 3, 0.5], rtol=1e-15)
    np.testing.assert_allclose(out["error"], [0.5, 1.0, 1 / 3, 1.0], rtol=1e-15)
    np.testing.assert_array_equal(out["estimate"], np.zeros(4))
    assert novelty(torch.tensor([0.0, 1.0, 16.0])).tolist() == [1.0, 1.0, 0.25]


# ---------------------------------------------------------------- what an agent keeps
def test_a_is_standard_normal_from_the_init_stream_after_actor_and_critic():
    agent = count_agent(count_bits=5)
    g = agent_generators(3)["init"]
    init_mlp(actor_spec(2, 1, agent.config.actor_hidden), [g], torch.float64)
    init_mlp(critic_spec(2, 1, agent.config.critic_hidden), [g], torch.float64)
    np.testing.assert_array_equal(agent.nets["count_hash"][0].numpy(), g.standard_normal(5 * 2))
    assert agent.nets["count_table"].shape == (1, 2**5) and agent.nets["count_moments"].shape == (1, 5)
    assert not agent.nets["count_table"].any() and not agent.nets["count_moments"].any()
    assert set(agent.opt) == {"actor", "critic"}  # nothing of the kind has an optimiser


def _by_hand(a, xs, k, beta, normalise):
    """Every step's code, count and reward in numpy: standardise by the moments with this state counted,
    then hash, then count."""
    counts = np.zeros(2**k)
    seen = []
    for t in range(len(xs)):
        past = xs[: t + 1]
        g = xs[t]
        if normalise:
            std = past.std(axis=0)
            g = (xs[t] - past.mean(axis=0)) / np.where(std > 0, std, 1.0)
        code = int(sum(2**j for j in range(k) if a[j] @ g >= 0))
        counts[code] += 1
        seen.append(beta / np.sqrt(counts[code]))
    return counts, np.array(seen)


@pytest.mark.parametrize("normalise", [True, False])
def test_the_counts_and_rewards_of_a_short_run_match_the_hand_count(normalise):
    k, beta = 4, 0.3
    agent = count_agent(count_bits=k, count_beta=beta, count_normalise=normalise)
    a = agent.nets["count_hash"][0].view(k, 2).numpy().copy()
    g = np.random.default_rng(2)
    xs = np.column_stack([g.uniform(-1.2, 0.6, 40), g.uniform(-0.07, 0.07, 40)])
    xs[10:20] = xs[5]  # a state revisited: its count grows
    counts, expected = _by_hand(a, xs, k, beta, normalise)
    rewards = []
    for t in range(len(xs)):  # fewer steps than a DDPG minibatch: only the counts change
        out = agent.observe([0], xs[t : t + 1], np.zeros((1, 1)), np.zeros(1), xs[t : t + 1], np.zeros(1))
        rewards.append(out["intrinsic"][0])
    np.testing.assert_array_equal(agent.nets["count_table"][0].numpy(), counts)
    np.testing.assert_allclose(rewards, expected, rtol=1e-12)
    assert counts.sum() == agent.nets["count_moments"][0, 0] == len(xs)
    if not normalise:  # the raw state revisited keeps its code
        assert counts.max() >= 11
    assert torch.equal(agent.nets["count_hash"][0].view(k, 2), torch.as_tensor(a))  # A never changes


def test_a_run_counts_every_training_step_once():
    (run,), trainer = train_with_trainer(preset("mountaincar", "count", seed=1, **SHORT))
    steps = sum(run.records["train_length"])
    assert trainer.agent.nets["count_table"].sum().item() == steps == trainer.agent.nets["count_moments"][0, 0].item()
    assert run.records["intrinsic_return"][0] > run.records["intrinsic_return"][1] > 0  # novelty wears off


def train_with_trainer(config):
    trainer = Trainer([config])
    return trainer.run(), trainer


# ---------------------------------------------------------------- runs: populations, seeds, compiled, resumed
def test_a_count_agent_in_a_population_follows_the_agent_trained_alone():
    """Two count agents beside the paper's kinds and RND (three sets of modules), float64: each agent equals
    itself trained alone, in its networks, its tables, its buffer and its streams."""
    kinds = ["count", "gated", "count", "baseline", "rnd"]
    configs = [preset("mountaincar", k, seed=30 + i, dtype="float64", compile=False) for i, k in enumerate(kinds)]
    together = Trainer(configs)
    together.run(max_agent_steps=len(kinds) * 300)
    reads = {"count": list(COUNT_TABLES), "gated": ["fm", "mc"], "baseline": [], "rnd": ["rnd_target", "rnd_predictor"]}
    for i, config in enumerate(configs):
        alone = Trainer([config])
        alone.run(max_agent_steps=300)
        a, b = alone.agent.get_agent_state(0), together.agent.get_agent_state(i)
        for name in ["actor", "critic", "actor_target", "critic_target"] + reads[config.agent]:
            torch.testing.assert_close(
                b["nets"][name], a["nets"][name], rtol=1e-10, atol=1e-12, msg=f"{config.agent} {name}"
            )
        torch.testing.assert_close(b["buffer"]["data"], a["buffer"]["data"], rtol=1e-10, atol=1e-12)
        assert a["generators"] == b["generators"]
    assert together.agent.nets["count_table"][0].sum() == 300  # the first count agent's 300 steps


def test_a_seed_gives_the_same_run():
    def run(seed, **kw):
        return comparable(train([preset("mountaincar", "count", seed=seed, **SHORT, **kw)])[0])

    a, b, other = run(7), run(7), run(8)
    assert a == b
    assert a["intrinsic_return"] != other["intrinsic_return"]
    assert run(7, count_normalise=False)["intrinsic_return"] != a["intrinsic_return"]


def test_the_count_kind_records_the_same_compiled_and_eager(compiled_equals_eager):
    eager = compiled_equals_eager(["count", "baseline"])
    assert eager[0]["intrinsic_return"][0] > 0


def test_a_resumed_run_gives_the_uninterrupted_records(tmp_path):
    """The counts and the running moments are carried by the checkpoint: a run stopped in its second
    episode and resumed records what the uninterrupted run records."""
    configs = [preset("mountaincar", "count", seed=s, episodes=3, max_episode_steps=150, compile=False) for s in (0, 1)]
    whole = train(configs, out=tmp_path / "whole")
    first = Trainer(configs, out=tmp_path / "cut")
    first.run(max_agent_steps=2 * 220)
    first.close()
    assert [r.episodes for r in first.runs] == [1, 1]
    resumed = Trainer(configs, out=tmp_path / "cut")
    for w, r in zip(whole, resumed.run()):
        assert comparable(w) == comparable(r)
    resumed.close()


# ---------------------------------------------------------------- settings and names
def test_the_kind_is_named_and_reads_only_its_settings_and_the_modules_schedule():
    assert agent_kinds()[-1] == "count" and list(KIND_CODES)[-1] == "count" and KINDS["count"].label == "SimHash counts"
    c = preset("mountaincar", "count")
    assert (c.count_bits, c.count_beta, c.count_normalise) == (16, 0.1, True)
    assert {"fm_hidden", "lr_fm", "squash_single", "icm_eta"} <= unused_fields("count")
    assert not {"count_bits", "count_beta", "count_normalise", "motivation_training"} & unused_fields("count")
    assert {"count_bits", "count_beta", "count_normalise"} <= unused_fields("gated")


@pytest.mark.parametrize(
    "bad,match",
    [
        (dict(count_bits=0), "count_bits must be >= 1, got 0"),
        (dict(count_bits=-3), "count_bits must be >= 1, got -3"),
        (dict(count_beta=0.0), "count_beta must be > 0, got 0.0"),
        (dict(count_beta=-0.1), "count_beta must be > 0, got -0.1"),
        (dict(count_beta=float("inf")), "count_beta must be finite"),
        (dict(count_bits=2.5), "count_bits must be an integer"),
        (dict(count_normalise="yes"), "count_normalise must be true or false"),
    ],
)
def test_bad_count_settings_give_clear_errors(bad, match):
    with pytest.raises(ValueError, match=match):
        preset("mountaincar", "count", **bad)


def test_a_table_too_large_is_refused_when_the_agent_is_built():
    with pytest.raises(
        ValueError,
        match=rf"count_bits must be an integer in \[1, {MAX_COUNT_BITS}\] \(a table of 2\^k counts\), got 21",
    ):
        PopulationAgent([preset("mountaincar", "count", count_bits=MAX_COUNT_BITS + 1)], 2, 1)
