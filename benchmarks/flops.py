"""The update's floating-point work against what this CPU's matrix products attain, in float32.

For each configuration (by default the Half Cheetah preset's four agent kinds in populations of 15, as a
grid's worker holds them; ``--full`` adds populations of 1 and 5, the grid's mixed population and the
Mountain Car gated agent at P = 40, ``throughput.py``'s configuration):

* **FLOPs per agent-step**, counted by ``torch.utils.flop_counter.FlopCounterMode`` on one eager update of
  the population (what ``PopulationAgent.observe`` hands to ``FastUpdate``): the DDPG critic (its target
  and its fit), the actor, the modules' forward pass on the DDPG minibatch (the intrinsic reward), the
  modules' own step, and the acting forward pass the update makes for the next action, forward and
  backward, at the preset's minibatches (64 rows each). Each part is counted on its own by calling the
  functions the update composes, and the parts must add up to the whole count. FlopCounterMode counts
  matrix products only; Adam and the soft target updates (elementwise) are estimated by hand beside them.
  Mountain Car's first layers (2 or 3 inputs) are broadcast products, not matrix products
  (``minimm.core.networks.linear``), so they are not in the count; the count with them computed as matrix
  products is given beside it. ``tests/test_flops.py`` checks the counts against the formulas by hand.
* **The attainable rate**: ``torch.mm`` of two 1024 × 1024 matrices (the peak), and the update's own batched
  matrix products (every ``torch.bmm`` one eager update makes, recorded with their shapes and strides,
  replayed one after the other into preallocated outputs: what those shapes attain called one by one), on
  one intra-op thread and on two. The forward product of each layer, ``[P, 64, in] @ [P, in, out]``, is
  timed on its own too (one thread).
* **The bound and the achieved rate**: the update's FLOPs at its replayed products' rate is the time below
  which the update cannot go with these kernels (per agent-step: on one thread; two threads of one process;
  two workers of one thread, as a grid runs on two cores). Against it: the measured time of one update per
  agent, compiled (as the grid's workers run it: ``configure_worker_torch``, inductor's C++ launcher) and
  eager; ``observe``, which adds the host side (storing the transition, drawing the rows, copies) and is
  what ``halfcheetah_profile.py`` reports as the update. Where the rest goes: the eager update's operators
  that run a kernel (counted with a dispatch mode), the time beyond the products per such operator, the cost
  of one dispatch (a 1 × 1 product), dynamo's guards, and for the ``--profile`` cases ``torch.profiler``
  over the compiled update with every generated kernel an event of its own: time and launches per update,
  per operator.

All measurements of a configuration are interleaved: each round times the peak, the replayed products and
the updates one after another, and the ratios are taken within a round, then their median over rounds.
With ``--isa both`` two worker processes take turns round by round: one with the kernels pinned to AVX2
(the environment variables the project's committed records need; the default alone), one with PyTorch's
native choice (AVX-512 on a CPU that has it); the native one compiles only the configurations of
``--native-compiled``.

Usage (measure with nothing else running: timings under load are not the code's rate)::

    python benchmarks/flops.py                 # 2-3 minutes of CPU with compilation, less from inductor's cache
    python benchmarks/flops.py --quick         # smoke check: gated P = 1, two short rounds
    python benchmarks/flops.py --quick --no-compile   # the tests' check: eager only, no compilation
    python benchmarks/flops.py --full --isa both      # the issue's whole table, many minutes
    python benchmarks/flops.py --table         # the README's tables from benchmarks/results/flops.json

Cold, ``torch.compile`` of each configuration takes a minute or more (twice for a profiled one, whose
kernels are compiled again to be profiled); inductor's cache (``TORCHINDUCTOR_CACHE_DIR``) keeps them for
the next run.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import statistics
import subprocess
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "results" / "flops.json"
#: The environment variables that pin PyTorch's, MKL's and oneDNN's kernels to AVX2.
PIN = {
    "ATEN_CPU_CAPABILITY": "avx2",
    "MKL_ENABLE_INSTRUCTIONS": "AVX2",
    "MKL_CBWR": "AVX2",
    "ONEDNN_MAX_CPU_ISA": "AVX2",
}
#: Rows in each agent's replay buffer before timing: beyond both minibatches, and enough that a gather
#: reads rows spread over megabytes, as in a grid's buffers.
FILLED_ROWS = 5000
PEAK_SIZE = 1024
#: FLOPs of Adam per parameter (``minimm.core.optim.adam_step``: lerp 3, second moment 4, denominator 3,
#: step 3; the ``where`` selects none) and of a soft target update per target parameter (one lerp).
ADAM_FLOPS_PER_PARAM = 13
SOFT_UPDATE_FLOPS_PER_PARAM = 3


@dataclass(frozen=True)
class Case:
    """One configuration: a population of ``population`` agents of ``kind`` with ``env``'s preset; the kind
    ``mixed`` is the preset grid's three kinds in turn (baseline, forward_model, gated), as one grid worker
    of Half Cheetah holds them."""

    env: str
    kind: str
    population: int

    def kinds(self) -> list[str]:
        if self.kind == "mixed":
            return [MIXED[i % len(MIXED)] for i in range(self.population)]
        return [self.kind] * self.population

    @property
    def label(self) -> str:
        return f"{self.env} {self.kind} P={self.population}"


def parse_cases(text: str) -> list[Case]:
    """``"halfcheetah:gated:1,5,15;mountaincar:gated:40"`` → the cases it names."""
    cases = []
    for item in filter(None, text.split(";")):
        env, kind, sizes = item.split(":")
        cases += [Case(env, kind, int(p)) for p in sizes.split(",")]
    return cases


MIXED = ("baseline", "forward_model", "gated")
#: The Half Cheetah preset's four agent kinds in a population of 15, as a grid's worker holds them.
DEFAULT_CASES = "halfcheetah:baseline:15;halfcheetah:forward_model:15;halfcheetah:meta_critic:15;halfcheetah:gated:15"
#: ``--full``: the four kinds at P = 1, 5 and 15, the grid's mixed population, Mountain Car gated at P = 40.
FULL_CASES = (
    "halfcheetah:baseline:1,5,15;halfcheetah:forward_model:1,5,15;halfcheetah:meta_critic:1,5,15;"
    "halfcheetah:gated:1,5,15;halfcheetah:mixed:15;mountaincar:gated:40"
)
DEFAULT_NATIVE_COMPILED = "halfcheetah:gated:15;halfcheetah:mixed:15;mountaincar:gated:40"
#: Cases profiled per operator and kernel (a compilation of their own, with every kernel a profiler event).
DEFAULT_PROFILED = "halfcheetah:gated:15"
QUICK_CASES = "halfcheetah:gated:1"
#: Thread counts at which the products (the peak and the update's replayed products) are timed.
THREADS = (1, 2)


# ------------------------------------------------------------------------------------------ the agents
def env_dims(env: str) -> tuple[int, int]:
    """The state and action sizes of ``env``'s population environment."""
    from minimm.envs import make_population_env

    e = make_population_env(env, [0])
    try:
        return e.observation_dim, e.action_dim
    finally:
        e.close()


def make_agent(case: Case, dims: tuple[int, int], compile: bool, seed: int = 0) -> Any:
    """A population of ``case`` with every buffer holding FILLED_ROWS random transitions."""
    import numpy as np

    from minimm.agent.population import PopulationAgent
    from minimm.presets import preset

    configs = [preset(case.env, kind, seed=s, compile=compile) for s, kind in enumerate(case.kinds())]
    agent = PopulationAgent(configs, *dims)
    rng = np.random.default_rng(seed)
    done = np.zeros(case.population, np.float32)
    for buffer in {id(b): b for b in (agent.buffer, agent.motivation_buffer)}.values():
        for _ in range(FILLED_ROWS):
            buffer.add(*transition(rng, case.population, dims)[:-1], done)
    return agent


def transition(rng: Any, population: int, dims: tuple[int, int]) -> tuple[Any, ...]:
    """One random transition per agent: the arguments of ``PopulationAgent.observe``."""
    import numpy as np

    obs_dim, action_dim = dims
    return (
        np.arange(population),
        rng.standard_normal((population, obs_dim), dtype=np.float32),
        rng.uniform(-1, 1, (population, action_dim)).astype(np.float32),
        rng.standard_normal(population).astype(np.float32),
        rng.standard_normal((population, obs_dim), dtype=np.float32),
        np.zeros(population, bool),
    )


def update_call(agent: Any, rng: Any, dims: tuple[int, int]) -> tuple[Any, ...]:
    """The arguments ``observe`` passes to the update (``agent.fast``), from one ``observe`` call (whose
    update runs)."""
    fast, seen = agent.fast, []

    def recorder(*args: Any) -> Any:
        seen.append(args)
        return fast(*args)

    agent.fast = recorder
    try:
        agent.observe(*transition(rng, agent.population, dims))
    finally:
        agent.fast = fast
    return seen[0]


# ------------------------------------------------------------------------------------------ FLOPs
@contextmanager
def counted(into: dict[str, int], name: str) -> Iterator[None]:
    """Add the FLOPs that FlopCounterMode counts inside the block to ``into[name]``."""
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with counter:
        yield
    into[name] = into.get(name, 0) + counter.get_total_flops()


PARTS = ("critic", "actor", "intrinsic reward", "modules' step", "acting")


def count_parts(agent: Any, call: tuple[Any, ...]) -> dict[str, int]:
    """FLOPs of one update of the population, by part (PARTS) and whole (``"update"``), counted by
    FlopCounterMode. The parts come from the functions :func:`minimm.core.update.update` composes, called
    as it calls them; a ValueError says so where they do not add up to the whole.

    * ``critic``: the target ``y`` (target actor and critic on s'), the critic's loss, gradient and Adam step;
    * ``actor``: ``-Q(s, π(s))`` and its gradient with respect to the actor, through the updated critic;
    * ``intrinsic reward``: the forward model and meta-critic on the DDPG minibatch;
    * ``modules' step``: the modules' ``learn`` (online or from their replay minibatches);
    * ``acting``: the actor on each agent's next state (the next action, computed inside the update).
    """
    import torch

    from minimm.core.ddpg import actor_loss, critic_loss, critic_target
    from minimm.core.networks import layerwise_grad, mlp_forward
    from minimm.core.optim import AdamFactors, adam_stepper

    nets, opt, rows, replay_rows, current, _codes, ddpg_mask, motivation_mask, adam = call
    fast = agent.fast
    s, specs = fast.settings, fast.settings.specs
    out: dict[str, int] = {}
    with torch.no_grad(), counted(out, "update"):
        fast(*call)
    factors = {name: AdamFactors(adam.step_size[k], adam.bias2_sqrt[k]) for k, name in enumerate(fast.optimised)}
    step = adam_stepper(s.rates, factors)
    batch = fast.buffer.gather(fast.buffer.data, rows)
    mask, modules_mask = torch.from_numpy(ddpg_mask), torch.from_numpy(motivation_mask)
    if s.motivation.trains:
        with counted(out, "intrinsic reward"):
            s.motivation.modules.signals(nets, specs, batch["obs"], batch["action"], batch["next_obs"])
    with counted(out, "critic"):
        y = critic_target(
            nets["actor_target"], nets["critic_target"], specs["actor"], specs["critic"], batch, 0.0, s.ddpg.gamma
        )
        g, _ = layerwise_grad(critic_loss, has_aux=True)(
            nets["critic"], specs["critic"], batch["obs"], batch["action"], y
        )
        critic, _ = step("critic", nets["critic"], g, opt["critic"], mask)
    with counted(out, "actor"):
        g = layerwise_grad(actor_loss)(nets["actor"], specs["actor"], critic, specs["critic"], batch["obs"])
        step("actor", nets["actor"], g, opt["actor"], mask)
    if s.motivation.trains:
        replay = None
        learned = {k: v.expand(-1, 2, -1) for k, v in current.items()}  # online: FastUpdate's two equal rows
        if replay_rows is not None:
            data = fast.motivation_buffer.data
            replay = {k: fast.motivation_buffer.gather(data, r) for k, r in replay_rows.items()}
            learned = current
        with counted(out, "modules' step"):
            s.motivation.modules.learn(nets, opt, specs, learned, replay, modules_mask, step)
    with torch.no_grad(), counted(out, "acting"):
        mlp_forward(nets["actor"], specs["actor"], current["next_obs"])
    parts = sum(out.get(p, 0) for p in PARTS)
    if parts != out["update"]:
        raise ValueError(
            f"the parts of the update count {parts:,} FLOPs, the whole update {out['update']:,}: "
            "count_parts no longer calls what minimm.core.update.update does"
        )
    return out


def elementwise_estimate(agent: Any) -> int:
    """FLOPs of Adam over every optimised network and of the two soft target updates, one update of the
    population, by hand (ADAM_FLOPS_PER_PARAM, SOFT_UPDATE_FLOPS_PER_PARAM)."""
    trained = agent.opt if agent.fast.settings.motivation.trains else ("actor", "critic")  # modules idle
    adam = sum(agent.nets[name].numel() for name in trained)
    soft = agent.nets["actor_target"].numel() + agent.nets["critic_target"].numel()
    return ADAM_FLOPS_PER_PARAM * adam + SOFT_UPDATE_FLOPS_PER_PARAM * soft


@contextmanager
def first_layers_as_products() -> Iterator[None]:
    """Inside the block, every layer is a ``torch.bmm`` (Mountain Car's first layers too)."""
    import minimm.core.networks as networks

    kept = networks.POINTWISE_MAX_FAN_IN
    networks.POINTWISE_MAX_FAN_IN = 0
    try:
        yield
    finally:
        networks.POINTWISE_MAX_FAN_IN = kept


MATMUL_OPS = ("bmm", "mm", "baddbmm", "addmm")


def matmul_calls(fn: Callable[[], Any]) -> list[dict[str, Any]]:
    """Every matrix product ``fn()`` dispatches: operator, operand shapes and strides."""
    import torch
    from torch.utils._python_dispatch import TorchDispatchMode

    calls: list[dict[str, Any]] = []

    class Record(TorchDispatchMode):
        def __torch_dispatch__(self, func, types, args=(), kwargs=None):  # noqa: ANN001
            name = func.overloadpacket.__name__
            if name in MATMUL_OPS:
                tensors = [a for a in args if isinstance(a, torch.Tensor)]
                calls.append(
                    dict(op=name, shapes=[list(t.shape) for t in tensors], strides=[list(t.stride()) for t in tensors])
                )
            return func(*args, **(kwargs or {}))

    with torch.no_grad(), Record():
        fn()
    return calls


#: Operators that only describe a tensor anew (no kernel runs for them).
VIEW_OPS = frozenset(
    {
        "view",
        "_unsafe_view",
        "expand",
        "t",
        "transpose",
        "permute",
        "unsqueeze",
        "squeeze",
        "slice",
        "select",
        "as_strided",
        "alias",
        "detach",
        "unbind",
        "split",
        "split_with_sizes",
        "chunk",
        "narrow",
        "reshape",
        "lift_fresh",
        "_reshape_alias",
    }
)


def dispatched_ops(fn: Callable[[], Any]) -> dict[str, int]:
    """How many ATen operators ``fn()`` dispatches, by name: in the eager update each is a kernel of its own,
    its cost one dispatch at least (see ``"dispatch"`` in :class:`Worker`)."""
    import torch
    from torch.utils._python_dispatch import TorchDispatchMode

    counts: dict[str, int] = {}

    class Count(TorchDispatchMode):
        def __torch_dispatch__(self, func, types, args=(), kwargs=None):  # noqa: ANN001
            name = func.overloadpacket.__name__
            counts[name] = counts.get(name, 0) + 1
            return func(*args, **(kwargs or {}))

    with torch.no_grad(), Count():
        fn()
    return dict(sorted(counts.items(), key=lambda kv: -kv[1]))


#: The smallest product, [1, 1, 1] @ [1, 1, 1]: its time is the cost of one call from Python.
TINY = dict(op="bmm", shapes=[[1, 1, 1], [1, 1, 1]], strides=[[1, 1, 1], [1, 1, 1]])


def skip_guards(fn: Callable[..., Any], call: tuple[Any, ...]) -> Any:
    """``fn(*call)`` with dynamo's guards on the compiled graph's inputs not evaluated."""
    import torch

    with torch.compiler.set_stance(skip_guard_eval_unsafe=True):
        return fn(*call)


def bmm_flops(shape_a: list[int], shape_b: list[int]) -> int:
    """2·b·n·k·m for ``[b, n, k] @ [b, k, m]``."""
    b, n, k = shape_a
    return 2 * b * n * k * shape_b[-1]


# ------------------------------------------------------------------------------------------ timing
def seconds_per_call(fn: Callable[[], Any], min_seconds: float, warm: bool = True) -> float:
    """Seconds per call of ``fn``, from as many calls as fill ``min_seconds`` (after one untimed call where
    ``warm``)."""
    if warm:
        fn()
    calls, started = 0, time.perf_counter()
    while True:
        fn()
        calls += 1
        elapsed = time.perf_counter() - started
        if elapsed >= min_seconds:
            return elapsed / calls


def operand(shape: list[int], stride: list[int]) -> Any:
    """A random tensor of this shape and these strides (transposed, expanded or a view, as recorded)."""
    import torch

    size = 1 + sum((n - 1) * s for n, s in zip(shape, stride))
    return torch.randn(size).as_strided(shape, stride)


def replayer(calls: list[dict[str, Any]]) -> Callable[[], None]:
    """One pass of ``calls`` (``bmm`` only), each into a preallocated output."""
    import torch

    if any(c["op"] != "bmm" for c in calls):
        raise ValueError(f"only bmm is replayed; the update also makes {sorted({c['op'] for c in calls} - {'bmm'})}")
    ops = []
    for c in calls:
        a, b = (operand(sh, st) for sh, st in zip(c["shapes"], c["strides"]))
        ops.append((a, b, torch.empty(a.shape[0], a.shape[1], b.shape[2])))

    def run() -> None:
        for a, b, o in ops:
            torch.bmm(a, b, out=o)

    return run


def layer_products(case_layers: list[tuple[int, int, int]]) -> dict[str, Callable[[], None]]:
    """The forward product ``[P, 64, in] @ [P, in, out]`` of each layer (P, in, out), into a preallocated
    output."""
    import torch

    out = {}
    for p, fan_in, fan_out in case_layers:
        a, b, o = torch.randn(p, 64, fan_in), torch.randn(p, fan_in, fan_out), torch.empty(p, 64, fan_out)
        out[f"P={p} 64x{fan_in}x{fan_out}"] = lambda a=a, b=b, o=o: torch.bmm(a, b, out=o)
    return out


def peak_product() -> Callable[[], None]:
    import torch

    a, b, o = (torch.randn(PEAK_SIZE, PEAK_SIZE) for _ in range(3))
    return lambda: torch.mm(a, b, out=o)


# ------------------------------------------------------------------------------------------ the worker
class Worker:
    """Everything one process measures: its cases built, compiled and counted; then one round at a time."""

    def __init__(
        self,
        cases: list[Case],
        compiled: list[Case],
        eager: bool,
        count: bool,
        min_seconds: float,
        kernel_profile: bool = False,
    ) -> None:
        import numpy as np
        import torch
        import torch._inductor.config as inductor_config

        from minimm.grid.local import configure_worker_torch

        configure_worker_torch()  # one thread, inductor's C++ launcher: as the grid's workers
        if kernel_profile:  # the Python launcher, each generated kernel a profiler event of its own
            inductor_config.cpp_wrapper = False
            inductor_config.cpp.enable_kernel_profile = True
        self.min_seconds = min_seconds
        self.rng = np.random.default_rng(1)
        self.dims = {env: env_dims(env) for env in {c.env for c in cases}}
        self.peak = peak_product()
        self.compiled_agents: dict[Case, tuple[Any, tuple[Any, ...]]] = {}
        self.info: dict[str, Any] = dict(
            capability=torch.backends.cpu.get_cpu_capability(),
            threads=torch.get_num_threads(),
            torch=torch.__version__,
            cases={},
        )
        self.cases, self.items = cases, {}
        for case in cases:
            dims = self.dims[case.env]
            started = time.perf_counter()
            eager_agent = make_agent(case, dims, compile=False)
            call = update_call(eager_agent, self.rng, dims)
            info: dict[str, Any] = {}
            if count:
                info["flops"] = count_parts(eager_agent, call)
                with first_layers_as_products():
                    info["flops_first_layers_as_products"] = count_parts(eager_agent, call)["update"]
                info["elementwise_estimate"] = elementwise_estimate(eager_agent)
                info["params_per_agent"] = {n: int(p.shape[1]) for n, p in eager_agent.nets.items()}
            calls = matmul_calls(lambda: eager_agent.fast(*call))
            ops = dispatched_ops(lambda: eager_agent.fast(*call))
            info["eager_ops"] = sum(ops.values())
            info["eager_kernels"] = sum(n for k, n in ops.items() if k not in VIEW_OPS)
            info["eager_ops_by_name"] = ops
            info["matmuls"] = len(calls)
            info["matmul_flops"] = sum(bmm_flops(*c["shapes"]) for c in calls)
            layers = sorted(
                {
                    (case.population, fi, fo)
                    for spec in eager_agent.specs.values()
                    for fi, fo in spec.layer_shapes()
                    if fi > 4
                }
            )
            replay = replayer(calls)
            items: dict[str, Callable[[], Any]] = {"peak": self.peak, "replay": replay, "dispatch": replayer([TINY])}
            for n in THREADS[1:]:
                items[f"peak, {n} threads"], items[f"replay, {n} threads"] = self.peak, replay
            items.update({f"layer {k}": v for k, v in layer_products(layers).items()})
            if eager:
                items["update eager"] = lambda a=eager_agent, c=call: a.fast(*c)
            if case in compiled:
                agent = make_agent(case, dims, compile=True)
                compiled_call = update_call(agent, self.rng, dims)  # compiles
                agent.fast(*compiled_call)
                items["update compiled"] = lambda a=agent, c=compiled_call: a.fast(*c)
                items["update compiled, guards skipped"] = lambda a=agent, c=compiled_call: skip_guards(a.fast, c)
                items["observe compiled"] = lambda a=agent, d=dims: a.observe(*transition(self.rng, a.population, d))
                self.compiled_agents[case] = (agent, compiled_call)
            info["setup_s"] = time.perf_counter() - started
            self.info["cases"][case.label] = info
            self.items[case] = items

    def round(self) -> dict[str, dict[str, float]]:
        """Seconds per call of every item of every case, the peak first within each case."""
        return {
            case.label: {name: self.time(name, fn) for name, fn in items.items()} for case, items in self.items.items()
        }

    def time(self, name: str, fn: Callable[[], Any]) -> float:
        """Seconds per call of the item ``name``; ``"…, N threads"`` on N intra-op threads, the others on one."""
        import torch

        threads = int(name.split(", ")[1].split()[0]) if name.endswith(" threads") else 1
        torch.set_num_threads(threads)
        try:
            if name.startswith("peak"):  # one product of a fraction of a second, its operands hot from the last call
                return seconds_per_call(fn, 0.0)
            if name.startswith("layer "):
                return seconds_per_call(fn, self.min_seconds / 3)
            return seconds_per_call(fn, self.min_seconds)
        finally:
            torch.set_num_threads(1)

    def profile(self, label: str, calls: int) -> list[dict[str, Any]]:
        """torch.profiler over ``calls`` compiled updates of the case ``label``: per operator, self time."""
        from torch.profiler import ProfilerActivity, profile

        case = next(c for c in self.items if c.label == label)
        agent, call = self.compiled_agents[case]
        for _ in range(5):
            agent.fast(*call)
        with profile(activities=[ProfilerActivity.CPU], record_shapes=False) as prof:
            started = time.perf_counter()
            for _ in range(calls):
                agent.fast(*call)
            wall = time.perf_counter() - started
        rows = [
            dict(op=e.key, calls=e.count / calls, self_us=e.self_cpu_time_total / calls)
            for e in prof.key_averages()
            if e.self_cpu_time_total > 0
        ]
        rows.sort(key=lambda r: -r["self_us"])
        return [dict(op="(wall time per update, profiler on)", calls=1, self_us=1e6 * wall / calls), *rows]


def serve(conn: Any, args: tuple[Any, ...]) -> None:
    """A worker process: build, report, then answer ``("round",)``, ``("profile", label, calls)``, ``("stop",)``."""
    import traceback

    try:
        worker = Worker(*args)
        conn.send(("ok", worker.info))
        while True:
            message = conn.recv()
            if message[0] == "stop":
                return
            if message[0] == "round":
                conn.send(("ok", worker.round()))
            elif message[0] == "profile":
                conn.send(("ok", worker.profile(*message[1:])))
    except BaseException:  # noqa: BLE001 - reported to the driver, which must not wait forever
        conn.send(("error", traceback.format_exc()))


class Remote:
    """A worker process started with ``env`` in place of this process's environment variables."""

    def __init__(self, name: str, env: dict[str, str | None], args: tuple[Any, ...]) -> None:
        self.name = name
        ctx = mp.get_context("spawn")
        self.conn, child = ctx.Pipe()
        kept = {k: os.environ.get(k) for k in env}
        try:
            for k, v in env.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
            self.process = ctx.Process(target=serve, args=(child, args), daemon=True)
            self.process.start()
        finally:
            for k, v in kept.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v

    def ask(self, *message: Any) -> Any:
        if message:
            self.conn.send(message)
        status, value = self.conn.recv()
        if status != "ok":
            raise RuntimeError(f"the {self.name} worker failed:\n{value}")
        return value

    def stop(self) -> None:
        self.conn.send(("stop",))
        self.process.join(30)


# ------------------------------------------------------------------------------------------ the driver
def machine() -> dict[str, Any]:
    model = "unknown"
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        model = next(line.split(":", 1)[1].strip() for line in lscpu.splitlines() if line.startswith("Model name"))
        flags = next(line for line in lscpu.splitlines() if line.startswith("Flags"))
    except (OSError, subprocess.CalledProcessError, StopIteration):
        flags = ""
    return dict(
        cpu=model,
        cores=os.cpu_count(),
        avx512f=" avx512f" in flags,
        python=platform.python_version(),
        nice=os.nice(0),
        load_average_start=os.getloadavg(),
    )


#: The timed calls of an update, and their names in the summary.
UPDATE_ITEMS = {
    "update compiled": "update_compiled",
    "update compiled, guards skipped": "update_unguarded",
    "update eager": "update_eager",
    "observe compiled": "observe_compiled",
}


def summarise(
    info: dict[str, Any], rounds: list[dict[str, dict[str, float]]], counts: dict[str, Any], population: dict[str, int]
) -> dict[str, Any]:
    """Per case: medians over rounds of every item's time, and of the rates and ratios taken within a round."""
    out: dict[str, Any] = {}
    for label in info["cases"]:
        p = population[label]
        flops = counts[label]["flops"]["update"]
        peak_flops = 2 * PEAK_SIZE**3
        per_round = [r[label] for r in rounds]
        case: dict[str, Any] = {"seconds": {k: statistics.median(r[k] for r in per_round) for k in per_round[0]}}
        case["peak_gflops"] = statistics.median(peak_flops / r["peak"] / 1e9 for r in per_round)
        case["replay_gflops"] = statistics.median(
            info["cases"][label]["matmul_flops"] / r["replay"] / 1e9 for r in per_round
        )
        matmuls = info["cases"][label]["matmuls"]
        case["dispatch_us"] = 1e6 * case["seconds"]["dispatch"]
        case["replay_dispatch_share"] = statistics.median(matmuls * r["dispatch"] / r["replay"] for r in per_round)
        for item, key in UPDATE_ITEMS.items():
            if item in per_round[0]:
                case[f"{key}_us_per_agent_step"] = 1e6 * case["seconds"][item] / p
                case[f"{key}_gflops"] = statistics.median(flops / r[item] / 1e9 for r in per_round)
                case[f"{key}_vs_replay"] = statistics.median(
                    (flops / r[item]) / (info["cases"][label]["matmul_flops"] / r["replay"]) for r in per_round
                )
                case[f"{key}_vs_peak"] = statistics.median(
                    (flops / r[item]) / (peak_flops / r["peak"]) for r in per_round
                )
        for n in THREADS[1:]:
            case[f"peak_{n}t_gflops"] = statistics.median(peak_flops / r[f"peak, {n} threads"] / 1e9 for r in per_round)
            case[f"replay_{n}t_gflops"] = statistics.median(
                info["cases"][label]["matmul_flops"] / r[f"replay, {n} threads"] / 1e9 for r in per_round
            )
        # the bound: the update's products at the rate the same products attain called one by one, per
        # agent-step; on one thread, on N threads of one process, and on N workers of one thread each
        bound_1t = statistics.median(r["replay"] for r in per_round) * flops / info["cases"][label]["matmul_flops"]
        case["bound_us_per_agent_step"] = {"1 thread": 1e6 * bound_1t / p}
        for n in THREADS[1:]:
            bound = (
                statistics.median(r[f"replay, {n} threads"] for r in per_round)
                * flops
                / info["cases"][label]["matmul_flops"]
            )
            case["bound_us_per_agent_step"][f"{n} threads"] = 1e6 * bound / p
            case["bound_us_per_agent_step"][f"{n} workers of 1 thread"] = 1e6 * bound_1t / p / n
        # what the update spends beyond its products' time; eager, per operator that runs a kernel
        for item, key in (("update compiled", "compiled"), ("update eager", "eager")):
            if item in per_round[0]:
                case[f"{key}_beyond_products_us_per_update"] = 1e6 * (case["seconds"][item] - bound_1t)
        if "update eager" in per_round[0]:
            case["eager_beyond_products_us_per_kernel"] = (
                case["eager_beyond_products_us_per_update"] / info["cases"][label]["eager_kernels"]
            )
        case["layers_gflops"] = {}
        if "update compiled, guards skipped" in per_round[0]:
            case["guards_us_per_update"] = statistics.median(
                1e6 * (r["update compiled"] - r["update compiled, guards skipped"]) for r in per_round
            )
        for k in per_round[0]:
            if k.startswith("layer "):
                _, fan_in, fan_out = k.split()[-1].split("x")
                f = 2 * p * 64 * int(fan_in) * int(fan_out)
                case["layers_gflops"][k[len("layer ") :]] = statistics.median(f / r[k] / 1e9 for r in per_round)
        out[label] = case
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--cases",
        default=DEFAULT_CASES,
        help="env:kind:P,P;… (default: the Half Cheetah preset's four kinds at P = 15)",
    )
    parser.add_argument("--full", action="store_true", help=f"the cases {FULL_CASES}")
    parser.add_argument(
        "--isa",
        choices=("avx2", "native", "both"),
        default="avx2",
        help="kernels pinned to AVX2 (default, as the committed records run), PyTorch's native "
        "choice, or both taking turns",
    )
    parser.add_argument(
        "--native-compiled",
        default=DEFAULT_NATIVE_COMPILED,
        help="the cases the native worker compiles (the others: eager only)",
    )
    parser.add_argument(
        "--native-cache-dir",
        default="/tmp/inductor-flops-native",
        help="TORCHINDUCTOR_CACHE_DIR of the native worker (kept apart from the pinned kernels)",
    )
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default 5)")
    parser.add_argument("--seconds", type=float, default=0.12, help="timed seconds per item per round")
    parser.add_argument("--no-eager", action="store_true", help="time the compiled update only")
    parser.add_argument(
        "--no-compile",
        action="store_true",
        help="time the eager update only (no compilation, no profile): the tests' smoke check",
    )
    parser.add_argument("--profile-calls", type=int, default=200, help="updates profiled per case")
    parser.add_argument(
        "--profile",
        default=DEFAULT_PROFILED,
        help="cases profiled per operator and kernel ('' for none; default: gated P = 15)",
    )
    parser.add_argument("--quick", action="store_true", help="smoke check: gated P = 1, two short rounds")
    parser.add_argument("--json", default=str(DEFAULT_JSON), help="where to write the results")
    parser.add_argument("--table", action="store_true", help="print the README's tables from --json and stop")
    args = parser.parse_args(argv)
    if args.table:
        print(tables(json.loads(Path(args.json).read_text())))
        return 0
    if args.full:
        args.cases = FULL_CASES
    if args.quick:
        args.cases, args.native_compiled, args.profile = QUICK_CASES, QUICK_CASES, QUICK_CASES
        args.rounds, args.seconds, args.profile_calls = 2, 0.05, min(args.profile_calls, 20)
    if args.no_compile:
        args.native_compiled, args.profile, args.no_eager = "", "", False
    if not os.environ.get("TORCHINDUCTOR_CACHE_DIR"):
        print(
            "note: TORCHINDUCTOR_CACHE_DIR is not set; inductor's default cache serves the pinned worker",
            file=sys.stderr,
        )
    cases = parse_cases(args.cases)
    started = time.perf_counter()
    result: dict[str, Any] = dict(
        machine=machine(),
        settings=dict(
            rounds=args.rounds,
            seconds=args.seconds,
            peak_size=PEAK_SIZE,
            filled_rows=FILLED_ROWS,
            batch=64,
            pinned_env={k: os.environ.get(k) for k in PIN},
        ),
    )
    workers: dict[str, Remote] = {}
    if args.isa in ("avx2", "both"):
        print("building and compiling the pinned (AVX2) worker's cases ...", file=sys.stderr, flush=True)
        compiled = [] if args.no_compile else cases
        workers["avx2"] = Remote("avx2", dict(PIN), (cases, compiled, not args.no_eager, True, args.seconds))
        workers["avx2"].info = workers["avx2"].ask()
    if args.isa in ("native", "both"):
        print("building and compiling the native worker's cases ...", file=sys.stderr, flush=True)
        native_compiled = [c for c in parse_cases(args.native_compiled) if c in cases]
        env: dict[str, str | None] = {k: None for k in PIN}
        env["TORCHINDUCTOR_CACHE_DIR"] = args.native_cache_dir
        # the grid's workers run compiled: the native worker times the eager update only when alone
        workers["native"] = Remote(
            "native",
            env,
            (cases, native_compiled, args.isa == "native" and not args.no_eager, args.isa == "native", args.seconds),
        )
        workers["native"].info = workers["native"].ask()
    counts = workers["avx2" if "avx2" in workers else "native"].info["cases"]
    rounds: dict[str, list[Any]] = {name: [] for name in workers}
    for k in range(args.rounds):
        print(f"round {k + 1} of {args.rounds} ...", file=sys.stderr, flush=True)
        for name, w in workers.items():
            rounds[name].append(w.ask("round"))
    population = {c.label: c.population for c in cases}
    result["workers"] = {}
    for name, w in workers.items():
        summary = summarise(w.info, rounds[name], counts, population)
        result["workers"][name] = dict(
            capability=w.info["capability"],
            threads=w.info["threads"],
            torch=w.info["torch"],
            cases=summary,
            rounds=rounds[name],
            setup_s={k: v["setup_s"] for k, v in w.info["cases"].items()},
        )
    result["counts"] = {label: {k: v for k, v in c.items() if k != "setup_s"} for label, c in counts.items()}
    for w in workers.values():
        w.stop()
    # where the compiled update's time goes: the profile, per operator, in a worker whose compiled kernels
    # are each a profiler event (inductor's Python launcher)
    result["profiles"] = {}
    profiled = [c for c in parse_cases(args.profile) if c in cases]
    if profiled and args.profile_calls > 0:
        print(f"profiling {', '.join(c.label for c in profiled)} ...", file=sys.stderr, flush=True)
        env = (
            dict(PIN)
            if "avx2" in workers
            else {**{k: None for k in PIN}, "TORCHINDUCTOR_CACHE_DIR": args.native_cache_dir}
        )
        profiler = Remote("profiler", env, (profiled, profiled, False, False, args.seconds, True))
        profiler.ask()
        for c in profiled:
            result["profiles"][c.label] = profiler.ask("profile", c.label, args.profile_calls)
        profiler.stop()
    result["machine"]["load_average_end"] = os.getloadavg()
    result["wall_s"] = time.perf_counter() - started
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    print(tables(result))
    print(f"written {args.json}; {result['wall_s']:.0f} s in all")
    return 0


# ------------------------------------------------------------------------------------------ tables
def profile_category(op: str) -> str:
    """The part of a compiled update a profiler event belongs to."""
    if op.split("::")[-1] in MATMUL_OPS:
        return "matrix products (aten::bmm, mm)"
    if "cpp_fused" in op or op.startswith("cpp_") or "kernel" in op:
        return "generated kernels (cpp_fused_*)"
    if "Cache Lookup" in op:
        return "dynamo's guards (TorchDynamo Cache Lookup)"
    if any(k in op for k in ("CompiledFxGraph", "Compiled Region", "AOTDispatcher", "Pregraph", "CompiledFunction")):
        return "the graph's launcher (inductor's Python wrapper, AOT runtime)"
    return "other operators (allocation, views, copies)"


def profile_summary(rows: list[dict[str, Any]]) -> dict[str, tuple[float, float]]:
    """Self time (µs) and events (calls) per update by :func:`profile_category`."""
    out: dict[str, tuple[float, float]] = {}
    for r in rows[1:]:
        k = profile_category(r["op"])
        us, calls = out.get(k, (0.0, 0.0))
        out[k] = (us + r["self_us"], calls + r["calls"])
    return dict(sorted(out.items(), key=lambda kv: -kv[1][0]))


def where_it_sits(name: str, w: dict[str, Any], counts: dict[str, Any], profiles: dict[str, Any]) -> list[str]:
    """The table of each case's update against its bound: the time its products take at the rate they
    attain called one by one, on one thread, two threads of one process, and two workers of one thread."""
    n = THREADS[-1]
    lines = [
        "",
        f"The update against its products, {name} worker: µs per agent-step; the bound is the update's "
        f"FLOPs at the rate its own products attain replayed (1 thread; {n} threads of one process; {n} workers "
        "of one thread); kernels per update: eager operators that run a kernel (of them products), and "
        "the compiled update's launches where profiled; beyond products: the update's time less its "
        "bound (1 thread), per eager kernel and per compiled launch:",
        "",
        f"| configuration | MFLOP | products, GFLOP/s (1 / {n} threads) | bound (1 / {n} threads / {n} workers) | "
        "compiled update | × bound (1 thread) | observe | kernels per update (eager, products; compiled) | "
        "beyond products, µs per kernel (eager; compiled) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, c in w["cases"].items():
        p = int(label.split("P=")[1])
        b = c["bound_us_per_agent_step"]
        compiled = c.get("update_compiled_us_per_agent_step")
        launches, per_launch = "–", "–"
        if label in profiles:
            summary = profile_summary(profiles[label])
            k = sum(k for cat, (_, k) in summary.items() if cat.startswith(("matrix", "generated")))
            launches = f"{k:,.0f}"
            if "compiled_beyond_products_us_per_update" in c:
                per_launch = f"{c['compiled_beyond_products_us_per_update'] / k:.1f}"
        info = counts[label]
        lines.append(
            " | ".join(
                [
                    f"| {label}",
                    f"{counts[label]['flops']['update'] / p / 1e6:.2f}",
                    f"{c['replay_gflops']:.1f} / {c[f'replay_{n}t_gflops']:.1f}",
                    f"{b['1 thread']:,.0f} / {b[f'{n} threads']:,.0f} / {b[f'{n} workers of 1 thread']:,.0f}",
                    "–" if compiled is None else f"{compiled:,.0f}",
                    "–" if compiled is None else f"{compiled / b['1 thread']:.1f}",
                    f"{c['observe_compiled_us_per_agent_step']:,.0f}"
                    if "observe_compiled_us_per_agent_step" in c
                    else "–",
                    f"{info['eager_kernels']:,} ({info['matmuls']:,}); {launches}",
                    (
                        f"{c['eager_beyond_products_us_per_kernel']:.1f}"
                        if "eager_beyond_products_us_per_kernel" in c
                        else "–"
                    )
                    + f"; {per_launch}",
                ]
            )
            + " |"
        )
    return lines


def tables(result: dict[str, Any]) -> str:
    """The README's tables from a results file."""
    lines = []
    m = result["machine"]
    lines.append(
        f"{m['cpu']}, {m['cores']} cores, AVX-512 {'present' if m['avx512f'] else 'absent'}; nice "
        f"{m['nice']}; load average {m['load_average_start'][0]:.1f} at the start, "
        f"{m['load_average_end'][0]:.1f} at the end; {result['settings']['rounds']} rounds, "
        f"{result['wall_s']:.0f} s"
    )
    lines += [
        "",
        "FLOPs per agent-step (FlopCounterMode: matrix products; batch 64), millions:",
        "",
        "| configuration | critic | actor | intrinsic reward | modules' step | acting | update | "
        "Adam, soft updates (by hand) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, c in result["counts"].items():
        p = int(label.split("P=")[1])
        f = c["flops"]
        cells = [f"{f[k] / p / 1e6:.2f}" if f.get(k) else "–" for k in PARTS]
        extra = ""
        if c["flops_first_layers_as_products"] != f["update"]:
            extra = f" ({c['flops_first_layers_as_products'] / p / 1e6:.2f} with the first layers)"
        lines.append(
            f"| {label} | {' | '.join(cells)} | **{f['update'] / p / 1e6:.2f}**{extra} | "
            f"{c['elementwise_estimate'] / p / 1e6:.2f} |"
        )
    for name, w in result["workers"].items():
        lines += where_it_sits(name, w, result["counts"], result.get("profiles", {}))
    for name, w in result["workers"].items():
        lines += [
            "",
            f"Rates, {name} worker ({w['capability']} kernels, {w['threads']} thread), GFLOP/s; medians "
            "over rounds of ratios taken within a round:",
            "",
            f"| configuration | peak, {PEAK_SIZE}² mm (1 thread; {THREADS[-1]}) | update's bmm replayed | compiled update | µs per agent-step "
            "| / replayed | / peak | guards, µs per update | eager update | / replayed | observe, µs per "
            "agent-step |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for label, c in w["cases"].items():

            def cell(key: str, fmt: str, c: dict[str, Any] = c) -> str:
                return format(c[key], fmt) if key in c else "–"

            lines.append(
                " | ".join(
                    [
                        f"| {label}",
                        f"{c['peak_gflops']:.1f}; {c[f'peak_{THREADS[-1]}t_gflops']:.1f}",
                        f"{c['replay_gflops']:.1f}",
                        cell("update_compiled_gflops", ".1f"),
                        cell("update_compiled_us_per_agent_step", ",.0f"),
                        cell("update_compiled_vs_replay", ".2f"),
                        cell("update_compiled_vs_peak", ".2f"),
                        cell("guards_us_per_update", ",.0f"),
                        cell("update_eager_gflops", ".1f"),
                        cell("update_eager_vs_replay", ".2f"),
                        cell("observe_compiled_us_per_agent_step", ",.0f"),
                    ]
                )
                + " |"
            )
    for name, w in result["workers"].items():
        seen: dict[str, float] = {}
        for c in w["cases"].values():
            seen.update(c["layers_gflops"])
        by_p: dict[str, list[str]] = {}
        for k, v in sorted(seen.items(), key=lambda kv: (int(kv[0].split()[0][2:]), kv[0])):
            p, shape = k.split()
            by_p.setdefault(p, []).append(f"{shape[3:]} {v:.0f}")
        lines += [
            "",
            f"Each layer's forward product [P, 64, in] @ [P, in, out] alone, {name} worker, GFLOP/s (in×out rate):",
            "",
        ]
        lines += [f"- {p}: " + ", ".join(v) for p, v in by_p.items()]
    for label, rows in result.get("profiles", {}).items():
        total = sum(r["self_us"] for r in rows[1:])
        lines += [
            "",
            f"Profile of the compiled update, {label} (Python launcher, kernels as events): "
            f"{rows[0]['self_us']:,.0f} µs per update with the profiler on, events {total:,.0f} µs:",
            "",
        ]
        summary = profile_summary(rows)
        lines += [
            f"- {k}: {us:,.0f} µs ({100 * us / total:.0f} %), {calls:,.0f} events" for k, (us, calls) in summary.items()
        ]
        launches = sum(calls for k, (_, calls) in summary.items() if k.startswith(("matrix", "generated")))
        lines += ["", f"  kernels launched per update (products and generated kernels): {launches:,.0f}"]
        lines += [
            "",
            "  largest events: "
            + "; ".join(f"{r['op'][:40]} ×{r['calls']:.0f} {r['self_us']:,.0f} µs" for r in rows[1:9]),
        ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
