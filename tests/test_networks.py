"""The layer primitives behind every network: ``linear``'s two paths, per-layer gradients, flattening."""

import numpy as np
import pytest
import torch
from torch.func import grad

from minimm.core.networks import (
    POINTWISE_MAX_FAN_IN,
    critic_spec,
    flatten_layers,
    forward_model_spec,
    init_mlp,
    layers,
    layerwise_grad,
    linear,
    mlp_forward,
    tree_grad,
)


@pytest.mark.parametrize("fan_in", [1, 2, POINTWISE_MAX_FAN_IN, POINTWISE_MAX_FAN_IN + 1, 30])
def test_linear_is_x_times_w_plus_b_on_both_paths(fan_in):
    """Small fan-in takes the sum-of-products path, larger the bmm path: both are x @ w + b per agent."""
    g = np.random.default_rng(fan_in)
    x, w, b = (torch.tensor(g.normal(size=s)) for s in ((3, 5, fan_in), (3, fan_in, 7), (3, 1, 7)))
    out = linear(x, w, b)
    assert out.shape == (3, 5, 7)
    for i in range(3):
        np.testing.assert_allclose(out[i].numpy(), x[i].numpy() @ w[i].numpy() + b[i].numpy(), rtol=1e-12, atol=1e-14)


def test_flatten_layers_inverts_layers_and_checks_the_count():
    spec = critic_spec(2, 1, (6, 5))
    params = init_mlp(spec, [np.random.default_rng(s) for s in range(2)], torch.float64)
    pieces = layers(params, spec)
    assert torch.equal(flatten_layers(pieces, spec), params)
    pieces["w1"] = pieces["w1"][:, :-1]
    with pytest.raises(ValueError, match="parameters per agent"):
        flatten_layers(pieces, spec)


def test_layerwise_grad_equals_the_gradient_of_the_flat_parameters():
    spec = forward_model_spec(3, 2, (8, 6))
    params = init_mlp(spec, [np.random.default_rng(s) for s in range(3)], torch.float64)
    g = np.random.default_rng(7)
    x, y = torch.tensor(g.normal(size=(3, 10, 5))), torch.tensor(g.normal(size=(3, 10, 3)))

    def loss(p, spec, x, y):
        err = (mlp_forward(p, spec, x) - y).pow(2).mean(dim=(1, 2))
        return err.sum(), err.detach()

    flat, aux_flat = grad(loss, has_aux=True)(params, spec, x, y)
    by_layer, aux = layerwise_grad(loss, has_aux=True)(params, spec, x, y)
    assert by_layer.shape == params.shape
    torch.testing.assert_close(by_layer, flat, rtol=1e-13, atol=1e-15)
    assert torch.equal(aux, aux_flat)
    plain = layerwise_grad(lambda p, spec, x, y: loss(p, spec, x, y)[0])(params, spec, x, y)
    assert torch.equal(plain, by_layer)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_the_eager_gradient_is_torch_func_grads_bit_for_bit(dtype):
    """Outside compilation layerwise_grad takes one torch.autograd.grad; it gives torch.func.grad's bits,
    also inside torch.no_grad (where the update runs), with a layer the loss never reads (its gradient zero)
    and a second network that is only read, as the actor's loss reads the critic."""
    spec = forward_model_spec(3, 2, (8, 6))
    params, other = (init_mlp(spec, [np.random.default_rng(s + k) for s in range(3)], dtype) for k in (0, 10))
    g = np.random.default_rng(7)
    x, y = torch.tensor(g.normal(size=(3, 10, 5)), dtype=dtype), torch.tensor(g.normal(size=(3, 10, 3)), dtype=dtype)

    def loss(pieces, spec, x, y, other):
        out = mlp_forward(pieces, spec, x) + mlp_forward(other, spec, x)
        err = (out - y).pow(2).mean(dim=(1, 2)) + 0.0 * pieces["b2"].sum()
        return err.sum(), err.detach()

    def skip_last_bias(pieces, spec, x, y, other):  # reads every piece but b2
        h = torch.relu(torch.relu(x @ pieces["w0"] + pieces["b0"]) @ pieces["w1"] + pieces["b1"])
        return (h @ pieces["w2"] - y).pow(2).sum()

    with torch.no_grad():
        eager, aux = layerwise_grad(loss, has_aux=True)(params, spec, x, y, other)
        unused = layerwise_grad(skip_last_bias)(params, spec, x, y, other)
    # what the compiled update traces: torch.func.grad with respect to the layers, then flattened
    ref, ref_aux = grad(lambda pc, *a: loss(pc, spec, *a), has_aux=True)(layers(params, spec), x, y, other)
    assert torch.equal(eager, flatten_layers(ref, spec)) and torch.equal(aux, ref_aux) and not aux.requires_grad
    ref_unused = grad(lambda pc, *a: skip_last_bias(pc, spec, *a))(layers(params, spec), x, y, other)
    assert torch.equal(unused, flatten_layers(ref_unused, spec))
    assert torch.count_nonzero(layers(unused, spec)["b2"]) == 0 and torch.count_nonzero(unused) > 0
    assert not params.requires_grad and not other.requires_grad  # nothing of the inputs is left tracking
    # two networks' layers in one dict, ICM's joint loss: tree_grad outside compilation, torch.func.grad's bits
    nested = {"a": layers(params, spec), "b": layers(other, spec)}

    def joint(trees):
        err = (mlp_forward(trees["a"], spec, x) * mlp_forward(trees["b"], spec, x) - y).pow(2).mean(dim=(1, 2))
        return err.sum(), (err.detach(), err.sum())

    with torch.no_grad():
        got, (got_aux, total) = tree_grad(joint, nested, has_aux=True)
    want, (want_aux, want_total) = grad(joint, has_aux=True)(nested)
    assert torch.equal(got_aux, want_aux) and torch.equal(total, want_total) and not total.requires_grad
    for net in ("a", "b"):
        assert all(torch.equal(got[net][k], want[net][k]) for k in want[net]), net
