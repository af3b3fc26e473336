"""The four networks of the paper (actor, critic, forward model, meta-critic) with a population axis.

Chapter 5 introduces the networks, appendix E the population axis.

Every network is a two-hidden-layer perceptron (paper §V, "two-layer neural networks"). All its
parameters live in one flat tensor ``[P, n_params]`` stacked on a leading population axis ``P``; the
weights ``[P, in, out]`` and biases ``[P, 1, out]`` are views into it (:func:`layers`). One tensor per
network keeps the optimiser to a dozen operations, and a layer is one batched matrix product
(:func:`linear`) that runs all P agents at once; agent i only ever touches row i, so agents stay independent.

Initialisation follows the authors' 2020 code (the book's settings appendix): Xavier-uniform hidden weights,
output weights uniform in ±``out_init`` (3e-3 for the critic, 0.3 for the others), biases as PyTorch's
default ``U(±1/sqrt(fan_in))``. Each agent draws its weights from its own generator, so agent i of a population
starts exactly as agent i alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Literal, Sequence

import numpy as np
import torch
from torch import Tensor
from torch.func import grad
from torch.utils._pytree import tree_flatten, tree_map, tree_unflatten

#: The parameters of one network for the whole population: a flat ``[P, n_params]`` tensor.
Params = Tensor
#: The same parameters split by layer (:func:`layers`): ``w0, b0, w1, b1, w2, b2``.
Layers = dict[str, Tensor]


@dataclass(frozen=True)
class MLPSpec:
    """Shape of one network. Introduced in chapter 5.

    Attributes
    ----------
    in_dim: input size of the first layer.
    hidden: sizes of the two hidden layers.
    out_dim: output size.
    out_init: output weights are drawn from U(-out_init, out_init).
    side_dim: size of an input joined after the first hidden layer (the critic's action), 0 for none.
    output: ``"tanh"`` (the actor, actions in [-1, 1]) or ``"linear"``.
    """

    in_dim: int
    hidden: tuple[int, int]
    out_dim: int
    out_init: float
    side_dim: int = 0
    output: Literal["linear", "tanh"] = "linear"

    def layer_shapes(self) -> list[tuple[int, int]]:
        """(fan_in, fan_out) of the three linear layers."""
        h0, h1 = self.hidden
        return [(self.in_dim, h0), (h0 + self.side_dim, h1), (h1, self.out_dim)]

    @property
    def n_params(self) -> int:
        """Parameters of one agent's network."""
        return sum(fi * fo + fo for fi, fo in self.layer_shapes())


@dataclass(frozen=True)
class StateSpec(MLPSpec):
    """Not a network: values a module carries from step to step beside its networks (RND's running
    statistics, :mod:`minimm.core.rnd`), ``len(initial)`` per agent. Listed among a kind's networks with no
    learning rate, they are stored, checkpointed and handed to its ``learn`` as the networks are; they start
    at ``initial`` in float64 (as running statistics are kept in their authors' code), nothing is drawn for
    them, so the init stream goes on as without them, and only the module's own ``learn`` changes them."""

    in_dim: int = 0
    hidden: tuple[int, int] = (0, 0)
    out_dim: int = 0
    out_init: float = 0.0
    initial: tuple[float, ...] = ()

    def layer_shapes(self) -> list[tuple[int, int]]:
        """None: no layers."""
        return []

    @property
    def n_params(self) -> int:
        """Values per agent."""
        return len(self.initial)


def actor_spec(obs_dim: int, action_dim: int, hidden: tuple[int, int]) -> MLPSpec:
    """Actor π(s): state → action in [-1, 1] (tanh output). Introduced in chapter 5."""
    return MLPSpec(obs_dim, hidden, action_dim, out_init=0.3, output="tanh")


def critic_spec(obs_dim: int, action_dim: int, hidden: tuple[int, int]) -> MLPSpec:
    """Critic Q(s, a): the state passes the first layer, the action joins its output. Introduced in chapter 5."""
    return MLPSpec(obs_dim, hidden, 1, out_init=3e-3, side_dim=action_dim)


def forward_model_spec(obs_dim: int, action_dim: int, hidden: tuple[int, int]) -> MLPSpec:
    """Forward model Π(s, a) = ŝ' (eq. 1): predicts the next state itself, from [s, a]. Introduced in chapter 6."""
    return MLPSpec(obs_dim + action_dim, hidden, obs_dim, out_init=0.3)


def meta_critic_spec(obs_dim: int, action_dim: int, hidden: tuple[int, int]) -> MLPSpec:
    """Meta-critic MetaΠ(s, a) = ẽ (eq. 4): estimates the forward model's error, linear output.
    Introduced in chapter 7.
    """
    return MLPSpec(obs_dim + action_dim, hidden, 1, out_init=0.3)


def layers(params: Params, spec: MLPSpec) -> dict[str, Tensor]:
    """Views ``w0, b0, w1, b1, w2, b2`` into the flat parameters: weights ``[P, in, out]``, biases
    ``[P, 1, out]``. Introduced in chapter 5."""
    if params.dim() != 2 or params.shape[1] != spec.n_params:
        raise ValueError(f"parameters have shape {tuple(params.shape)}, expected (P, {spec.n_params})")
    out: dict[str, Tensor] = {}
    offset = 0
    for k, (fan_in, fan_out) in enumerate(spec.layer_shapes()):
        out[f"w{k}"] = params[:, offset : offset + fan_in * fan_out].view(-1, fan_in, fan_out)
        offset += fan_in * fan_out
        out[f"b{k}"] = params[:, offset : offset + fan_out].view(-1, 1, fan_out)
        offset += fan_out
    return out


def flatten_layers(pieces: Layers, spec: MLPSpec) -> Params:
    """The inverse of :func:`layers`: one flat ``[P, n_params]`` tensor from the six pieces. Introduced in chapter 5."""
    population = pieces["w0"].shape[0]
    flat = torch.cat(
        [pieces[f"{kind}{k}"].reshape(population, -1) for k in range(len(spec.layer_shapes())) for kind in ("w", "b")],
        dim=1,
    )
    if flat.shape[1] != spec.n_params:
        raise ValueError(f"layers hold {flat.shape[1]} parameters per agent, expected {spec.n_params}")
    return flat


def layerwise_grad(loss: Callable[..., Any], has_aux: bool = False) -> Callable[..., Any]:
    """``torch.func.grad(loss)`` with respect to its first argument, flat parameters ``[P, n_params]``,
    where ``loss(params, spec, *args)`` takes the network's spec second.

    The gradient is taken with respect to each layer and then concatenated. Taken with respect to the flat
    tensor directly, autograd assembles it from six zero-padded slices, which the CPU compiler turns into
    one masked loop fused with Adam (benchmarks/README.md). The values are the same either way.
    Outside compilation the same gradient comes from one ``torch.autograd.grad`` call (``_eager_grad``).
    Introduced in chapter 5.
    """

    def wrapped(params: Params, spec: MLPSpec, *args: Any) -> Any:
        pieces = layers(params, spec)
        if torch.compiler.is_compiling():
            result = grad(lambda p, *rest: loss(p, spec, *rest), has_aux=has_aux)(pieces, *args)
        else:
            result = _eager_grad(lambda p: loss(p, spec, *args), pieces, has_aux)
        if has_aux:
            pieces, aux = result
            return flatten_layers(pieces, spec), aux
        return flatten_layers(result, spec)

    return wrapped


def tree_grad(fn: Callable[[Any], Any], tree: Any, has_aux: bool = False) -> Any:
    """``torch.func.grad(fn, has_aux=has_aux)(tree)`` for a dict of tensors, or a dict of such dicts: while
    compiling, that call itself; otherwise one ``torch.autograd.grad`` call (``_eager_grad``), the same
    values."""
    if torch.compiler.is_compiling():
        return grad(fn, has_aux=has_aux)(tree)
    return _eager_grad(fn, tree, has_aux)


def _eager_grad(fn: Callable[[Any], Any], tree: Any, has_aux: bool) -> Any:
    """What ``torch.func.grad(fn, has_aux=has_aux)(tree)`` returns, from one plain ``torch.autograd.grad``
    call: the same backward kernels, so the same values, without the functional transform's wrapping of
    every tensor, which costs the eager update (compile off: the tests, fast mode) more than its arithmetic
    on networks this small. An auxiliary output comes back detached, as from ``torch.func.grad``."""
    flat, structure = tree_flatten(tree)
    leaves = [t.detach().requires_grad_(True) for t in flat]
    with torch.enable_grad():
        out = fn(tree_unflatten(leaves, structure))
    value, aux = out if has_aux else (out, None)
    grads = tree_unflatten(list(torch.autograd.grad(value, leaves, materialize_grads=True)), structure)
    if not has_aux:
        return grads
    return grads, tree_map(lambda x: x.detach() if isinstance(x, Tensor) else x, aux)


def init_mlp(spec: MLPSpec, generators: Sequence[np.random.Generator], dtype: torch.dtype) -> Params:
    """Stacked parameters ``[len(generators), n_params]``, agent i drawn from ``generators[i]``.
    Introduced in chapter 5.

    Values are drawn in float64 and then cast, so a float32 and a float64 run start from the same weights
    up to rounding. A :class:`StateSpec` gives its initial values instead, in float64, drawing nothing.
    """
    if isinstance(spec, StateSpec):  # a module's state, not weights: nothing drawn
        return torch.tensor([spec.initial] * len(generators), dtype=torch.float64)
    shapes = spec.layer_shapes()
    rows = []
    for rng in generators:
        parts = []
        for k, (fan_in, fan_out) in enumerate(shapes):
            w_bound = spec.out_init if k == len(shapes) - 1 else math.sqrt(6.0 / (fan_in + fan_out))
            b_bound = 1.0 / math.sqrt(fan_in)
            parts.append(rng.uniform(-w_bound, w_bound, size=fan_in * fan_out))
            parts.append(rng.uniform(-b_bound, b_bound, size=fan_out))
        rows.append(np.concatenate(parts))
    return torch.as_tensor(np.stack(rows), dtype=dtype)


#: Layers with at most this many inputs are computed as a sum of products rather than by ``torch.bmm``.
POINTWISE_MAX_FAN_IN = 4


def linear(x: Tensor, w: Tensor, b: Tensor) -> Tensor:
    """``x @ w + b`` for every agent: ``x [P, B, in]``, ``w [P, in, out]``, ``b [P, 1, out]``.
    Introduced in appendix E.

    Two choices for the CPU (measured in benchmarks/README.md): ``bmm`` then a bias add rather than
    ``baddbmm``, which first copies the bias into its output (compiled, the add fuses into the next ReLU);
    and for a first layer with only a few inputs (Mountain Car's 2 or 3) a sum of broadcast products, which
    the compiler fuses into one loop, where a batched matrix product with so short an inner dimension
    spends its time on overhead.
    """
    fan_in = w.shape[1]
    if fan_in <= POINTWISE_MAX_FAN_IN:
        out = b
        for k in range(fan_in):
            out = out + x[..., k : k + 1] * w[:, k : k + 1, :]
        return out
    return torch.bmm(x, w) + b


def mlp_forward(params: Params | Layers, spec: MLPSpec, x: Tensor, side: Tensor | None = None) -> Tensor:
    """Apply the network to ``x`` of shape ``[P, B, in_dim]``; ``side`` is ``[P, B, side_dim]``.
    Introduced in chapter 5.

    ``params`` is the flat tensor or its :func:`layers`. Returns ``[P, B, out_dim]``.
    """
    p = params if isinstance(params, dict) else layers(params, spec)
    h = torch.relu(linear(x, p["w0"], p["b0"]))
    if spec.side_dim:
        if side is None:
            raise ValueError("this network takes a side input (the critic's action); none was given")
        h = torch.cat([h, side], dim=-1)
    h = torch.relu(linear(h, p["w1"], p["b1"]))
    out = linear(h, p["w2"], p["b2"])
    return torch.tanh(out) if spec.output == "tanh" else out
