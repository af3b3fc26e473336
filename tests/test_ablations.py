"""An ablation's verdict on hand-made records: the settings it changed, the Welch comparison, the words."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from minimm.analysis.ablations import (
    ABLATION_VERDICTS,
    HIGHER,
    INCONCLUSIVE,
    LOWER,
    ablation_sentence,
    changed_settings,
    changes_text,
    compare_ablation,
)
from minimm.presets import preset
from minimm.run.records import RECORD_FIELDS, RunRecords


def run(returns, agent="gated", seed=0, lengths=None, env="mountaincar", **settings):
    """A run whose test episodes have these returns (and lengths: 999, the time limit, unless given)."""
    n = len(returns)
    records = {k: [0.0] * n for k in RECORD_FIELDS}
    records["test_return"] = [float(x) for x in returns]
    records["test_length"] = [float(x) for x in (lengths if lengths is not None else [999] * n)]
    return RunRecords(preset(env, agent, seed=seed, episodes=n, **settings), records)


def grid(scores, agent="gated", **settings):
    """Runs with constant test returns: each run's score is its value."""
    return [run([s] * 4, agent=agent, seed=k, **settings) for k, s in enumerate(scores)]


def test_the_settings_that_differ_are_read_from_the_configs_and_bookkeeping_is_not_one():
    base = grid([1.0, 2.0])
    assert changed_settings(base, grid([1.0, 2.0], sigma=0.1)) == {"sigma": (0.01, 0.1)}
    both = changed_settings(base, grid([1.0], negative_estimate="clamp", lr_fm=1e-4))
    assert set(both) == {"negative_estimate", "lr_fm"} and both["negative_estimate"] == ("signed", "clamp")
    assert changed_settings(base, grid([3.0, 4.0], compile=False)) == {}  # not a setting
    fm = grid([1.0, 2.0], agent="forward_model")
    eq5_and_rate = grid([1.0, 2.0], agent="forward_model", negative_estimate="clamp", lr_fm=1e-4)
    assert changed_settings(fm, eq5_and_rate) == {"lr_fm": (2e-4, 1e-4)}  # it never reads eq. 5
    assert changed_settings(grid([1.0], agent="baseline"), grid([1.0], agent="baseline", lr_fm=1e-4)) == {}
    # baselines made under two motivation settings are one preset for a baseline: it reads neither
    mixed = grid([1.0], agent="baseline") + grid([2.0], agent="baseline", lr_fm=1e-4, negative_estimate="clamp")
    assert changed_settings(mixed, grid([1.0, 2.0], agent="baseline", noise_mu=0.0)) == {"noise_mu": (0.4, 0.0)}
    assert changes_text({"sigma": (0.01, 0.1), "noise_mu": (0.4, 0.0)}) == "sigma 0.01 → 0.1, noise_mu 0.4 → 0.0"
    assert changes_text({}) == "nothing"


def test_an_ablation_of_a_setting_its_agent_never_reads_is_no_change():
    """The gate squashes both signals whatever squash_single says, the pure meta-critic agent reads no gate
    scale, and no kind of the paper's reads ICM's settings: ablations of those change nothing for its runs, and
    the same field is a change for a kind that reads it."""
    assert changed_settings(grid([1.0, 2.0]), grid([1.0, 2.0], squash_single=False)) == {}
    meta = grid([1.0, 2.0], agent="meta_critic")
    assert changed_settings(meta, grid([1.0, 2.0], agent="meta_critic", eps_fm=0.5, eps_mc=2.0)) == {}
    assert changed_settings(meta, grid([1.0, 2.0], agent="meta_critic", icm_eta=0.5)) == {}
    squash = changed_settings(meta, grid([1.0, 2.0], agent="meta_critic", squash_single=False))
    assert squash == {"squash_single": (True, False)}
    assert changed_settings(grid([1.0, 2.0]), grid([1.0, 2.0], eps_mc=2.0)) == {"eps_mc": (1.0, 2.0)}
    rnd = grid([1.0, 2.0], agent="rnd")
    assert changed_settings(rnd, grid([1.0, 2.0], agent="rnd", sigma=0.1, icm_beta=0.5)) == {}
    assert changed_settings(rnd, grid([1.0, 2.0], agent="rnd", lr_fm=1e-3)) == {"lr_fm": (2e-4, 1e-3)}


def test_runs_that_disagree_among_themselves_or_another_environment_are_refused():
    mixed = grid([1.0]) + grid([2.0], sigma=0.1)
    with pytest.raises(ValueError, match="ablation runs disagree among themselves on sigma"):
        changed_settings(grid([1.0]), mixed)
    with pytest.raises(ValueError, match="not one environment"):
        changed_settings(grid([1.0]), [run([1.0], env="lunarlander")])
    with pytest.raises(ValueError, match="no preset runs"):
        changed_settings([], grid([1.0]))


def test_the_verdict_is_a_two_sided_welch_test_by_hand():
    preset_scores, ablation_scores = [10.0, 12.0, 14.0, 16.0], [20.0, 23.0, 26.0, 29.0]
    result = compare_ablation(grid(preset_scores), grid(ablation_scores, sigma=0.1), "gated")
    # Welch by hand: means 13 and 24.5, variances 20/3 and 15, n = 4 each
    se = math.sqrt((20 / 3) / 4 + 15 / 4)
    t = (24.5 - 13.0) / se
    df = se**4 / (((20 / 3) / 4) ** 2 / 3 + (15 / 4) ** 2 / 3)
    assert result.difference == pytest.approx(11.5)
    assert result.p_value == pytest.approx(2 * stats.t.sf(t, df))
    half = stats.t.ppf(0.975, df) * se
    assert result.interval == pytest.approx((11.5 - half, 11.5 + half))
    assert result.verdict == HIGHER and result.episodes == 4
    flipped = compare_ablation(grid(ablation_scores), grid(preset_scores, sigma=0.1), "gated")
    assert flipped.verdict == LOWER and flipped.p_value == pytest.approx(result.p_value)


def test_a_difference_that_could_be_chance_is_inconclusive_with_its_detectable_size():
    result = compare_ablation(grid([0.0, 50.0, 100.0, 20.0]), grid([60.0, 10.0, 90.0, 30.0], sigma=0.1), "gated")
    assert result.p_value > 0.5 and result.verdict == INCONCLUSIVE
    z = stats.norm.ppf(1 - 0.025) + stats.norm.ppf(0.8)
    se = math.sqrt(np.var([60, 10, 90, 30], ddof=1) / 4 + np.var([0, 50, 100, 20], ddof=1) / 4)
    assert result.detectable == pytest.approx(z * se)
    sentence = ablation_sentence(result, label="gated, σ = 0.1")
    assert sentence.startswith("gated, σ = 0.1 (one setting: sigma 0.01 → 0.1): 47.5 ± ")
    assert "**inconclusive** (a difference of about" in sentence and sentence.endswith(".")
    assert set(ABLATION_VERDICTS) == {HIGHER, LOWER, INCONCLUSIVE}


def test_reaching_the_goal_is_counted_on_mountain_car_with_fisher():
    reach = [run([50.0] * 4, seed=k, lengths=[999, 300, 200, 100]) for k in range(5)]
    never = [run([-5.0] * 4, seed=k, noise_mu=0.0) for k in range(5)]
    result = compare_ablation(reach, never, "gated")
    assert result.reached == (0, 5)
    assert result.reached_p == pytest.approx(stats.fisher_exact([[0, 5], [5, 0]]).pvalue)
    assert "reached the goal in 0 of 5 runs against 5 of 5" in ablation_sentence(result)
    assert "(one setting: noise_mu 0.4 → 0.0)" in ablation_sentence(result)
    landers = [run([250.0, 100.0], seed=k, env="lunarlander", lengths=[300, 300]) for k in range(2)]
    crashers = [run([-100.0, -50.0], seed=k, env="lunarlander", lengths=[300, 300], sigma=0.1) for k in range(2)]
    landing = compare_ablation(landers, crashers, "gated")
    assert landing.reached == (0, 2) and "landed (a test return of 200 or more) in 0 of 2 runs" in ablation_sentence(
        landing
    )


def test_too_few_runs_or_a_budget_beyond_the_records_are_refused():
    with pytest.raises(ValueError, match="1 preset and 2 ablation runs, need at least 2"):
        compare_ablation(grid([1.0]), grid([1.0, 2.0], sigma=0.1), "gated")
    with pytest.raises(ValueError, match="0 preset and 0 ablation runs"):
        compare_ablation(grid([1.0, 2.0]), grid([1.0, 2.0]), "baseline")
    with pytest.raises(ValueError, match="9 episodes asked, but a run has only 4"):
        compare_ablation(grid([1.0, 2.0]), grid([1.0, 2.0], sigma=0.1), "gated", episodes=9)


def test_the_book_reads_every_finished_ablation_folder_and_leaves_unfinished_ones_out(tmp_path, monkeypatch):
    from minimm.book import ablation_findings, ablation_results, ablation_summary
    from minimm.run.records import run_name

    def write(folder, runs):
        folder.mkdir(parents=True)
        for r in runs:
            (folder / f"{run_name(r.config)}.json").write_text(r.to_json())

    root = tmp_path / "results" / "ablations"
    write(root / "sigma-0.1" / "mountaincar", grid([5.0, 9.0], sigma=0.1))
    unfinished = grid([5.0, 9.0], noise_mu=0.0)
    unfinished[1].truncate(2)  # one run still training
    write(root / "noise-mu-0" / "mountaincar", unfinished)
    write(root / "sigma-0.1" / "lunarlander", [run([1.0] * 4, env="lunarlander", seed=k) for k in range(2)])
    monkeypatch.chdir(tmp_path)  # where a chapter runs: book/, beside results/
    lines = ablation_findings(grid([1.0, 3.0]), "mountaincar")
    assert len(lines) == 1 and lines[0].startswith("`sigma-0.1`, meta-critic gated (one setting: sigma 0.01 → 0.1)")
    assert ablation_findings(grid([1.0, 3.0]), "mountaincar", only=["noise-mu-0"]) == []
    assert ablation_findings(grid([1.0, 3.0]), "mountaincar", skip=["sigma-0.1"]) == []
    ((name, result),) = ablation_results(grid([1.0, 3.0]), "mountaincar")
    low, high = result.interval
    assert name == "sigma-0.1" and result.difference == 5.0  # means 7 and 2
    assert ablation_summary([(name, result)]) == (
        f"`sigma-0.1` (meta-critic gated) +5.0 [{low:.1f}, {high:.1f}], p = {result.p_value:.2g}, *inconclusive*"
    )


ABLATION_FOLDERS = sorted(
    p for p in (Path(__file__).resolve().parents[1] / "book" / "results" / "ablations").glob("*/*") if p.is_dir()
)


@pytest.mark.parametrize("folder", ABLATION_FOLDERS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_committed_ablation_folder_loads_with_minimm_table(folder, capsys):
    from minimm.cli import main

    assert main(["table", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "95 % CI of the mean" in out and folder.name in out  # the table of that environment's runs
