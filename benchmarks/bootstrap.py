"""The stratified bootstrap of the chapters' aggregate tables, one resample at a time and all at once.

    python benchmarks/bootstrap.py             # 30 runs per agent, 10,000 resamples, 5 repeats
    python benchmarks/bootstrap.py --runs 10 --repeats 3

``iqm_interval`` and ``improvement_interval`` hand :func:`minimm.analysis.aggregate.stratified_bootstrap`
a statistic that takes every resample at once; the same call with the one-resample functions (``iqm``,
``probability_of_improvement``) applies them resample by resample, as rliable does. Both draw the same rows,
so the intervals must be equal: the script asserts it, then prints the best of ``--repeats`` timings of
each side by side and their ratio. A chapter's table (``markdown_aggregates``) is one IQM interval per agent
and one improvement interval per agent but the reference.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from minimm.analysis.aggregate import (
    improvement_interval,
    iqm,
    iqm_interval,
    probability_of_improvement,
    stratified_bootstrap,
)


def best_of(repeats: int, work) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return min(times)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30, help="runs per agent (default 30)")
    parser.add_argument("--resamples", type=int, default=10_000, help="bootstrap resamples (default 10,000)")
    parser.add_argument("--repeats", type=int, default=5, help="timings of each, the best kept (default 5)")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    agent, reference = rng.normal(40, 30, size=args.runs), rng.normal(25, 30, size=args.runs)
    n = args.resamples

    def one_at_a_time():
        return (
            stratified_bootstrap(iqm, agent, resamples=n),
            stratified_bootstrap(probability_of_improvement, agent, reference, resamples=n),
        )

    def all_at_once():
        return iqm_interval(agent, resamples=n), improvement_interval(agent, reference, resamples=n)

    assert one_at_a_time() == all_at_once(), "the two bootstraps disagree"
    slow, fast = best_of(args.repeats, one_at_a_time), best_of(args.repeats, all_at_once)
    print(
        f"one agent's IQM and improvement intervals, {args.runs} runs each, {n:,} resamples "
        f"(best of {args.repeats}, load average {os.getloadavg()[0]:.2f}):"
    )
    print(f"  resample by resample  {slow * 1e3:8.1f} ms")
    print(f"  all resamples at once {fast * 1e3:8.1f} ms   {slow / fast:.0f}x")


if __name__ == "__main__":
    main()
