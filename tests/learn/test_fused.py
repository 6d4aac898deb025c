"""learn/fused.py: the fused forms of PN and DG (max before batch norm, EdgeConv statistics
from per-point sums) against the direct form, the test reference: outputs within 1e-5 and
gradients within 1e-4 in float32, in training and in eval mode, running statistics included,
with each of learn/kernels.py's backends; the chunked max over the points and the written-out
moment gradients against plain formulas."""

from __future__ import annotations

import copy

import pytest
import torch

import learn.fused
from learn.fused import EdgeMoments, Moments, NeighbourGraph, linear_max_over_points
from learn.models import build_model
from tests.learn.test_kernels import graph_inputs
from tests.learn.test_models import points

#: the networks the forms are compared on: PN, DG, and DG after WangYueFt/dgcnn's TensorFlow
#: model (ReLU, whose zero slope the C kernels take too)
NETWORKS = ["pn", "dg", "dg:tensorflow"]


def twins(network: str, seed: int = 0):
    """(fused, direct): one network in both forms, batch-norm weights of both signs."""
    arch, _, variant = network.partition(":")
    torch.manual_seed(seed)
    fused = build_model(arch, width=0.25, k=6, **({"dgcnn": variant} if variant else {}))
    with torch.no_grad():
        for module in fused.modules():
            if isinstance(module, torch.nn.BatchNorm1d):
                module.weight.uniform_(-1.5, 1.5)  # negative scales take the min branch
                module.bias.uniform_(-0.5, 0.5)
    direct = copy.deepcopy(fused).set_fused(False)
    return fused, direct


@pytest.mark.parametrize("arch", NETWORKS)
def test_fused_equals_direct_in_training(arch, backend):
    fused, direct = twins(arch)
    for step in range(3):  # several steps: running statistics accumulate alike
        x = points(step)
        outs = []
        for model in (fused, direct):
            model.train()
            model.zero_grad()
            y = model(x)
            (y * torch.arange(1.0, y.shape[1] + 1)).sum().backward()
            outs.append(y)
        torch.testing.assert_close(outs[0], outs[1], atol=1e-5, rtol=0)
        for (name, p), q in zip(fused.named_parameters(), direct.parameters()):
            scale = max(1.0, float(q.grad.abs().max()))
            torch.testing.assert_close(p.grad, q.grad, atol=1e-4 * scale, rtol=0, msg=name)
    for (name, a), b in zip(fused.named_buffers(), direct.buffers()):
        torch.testing.assert_close(a.float(), b.float(), atol=1e-5, rtol=1e-5, msg=name)


@pytest.mark.parametrize("arch", NETWORKS)
def test_fused_equals_direct_in_eval(arch, backend):
    fused, direct = twins(arch, seed=1)
    for model in (fused, direct):  # running statistics that are not the initial ones
        model.train()
        with torch.no_grad():
            model(points(10))
        model.eval()
    x = points(11, batch=5)
    with torch.no_grad():
        torch.testing.assert_close(fused(x), direct(x), atol=1e-5, rtol=0)
    x.requires_grad_(True)
    gf, = torch.autograd.grad(fused(x).sum(), x)
    gd, = torch.autograd.grad(direct(x).sum(), x)
    torch.testing.assert_close(gf, gd, atol=1e-4, rtol=0)


def test_negative_scale_takes_the_min():
    """A layer whose batch-norm weights are all negative: the fused max equals the direct
    one only because it negates those channels (the max of the raw values would be wrong)."""
    fused, direct = twins("pn", seed=2)
    for model in (fused, direct):
        with torch.no_grad():
            model.features[-1].bn.weight.fill_(-1.0)
    x = points(3)
    with torch.no_grad():
        expected = direct.features(x)  # (B, C) features up to ~5: 1e-5 relative
        torch.testing.assert_close(fused.features(x), expected, atol=1e-5, rtol=1e-5)
        layer = fused.features[-1]
        y = layer.linear(fused.features[:-1](x))  # (B, N, C) raw pre-activation values
        var, mean = torch.var_mean(y, dim=(0, 1), correction=0)
        naive = layer.act(-(y.amax(1) - mean) / (var + layer.bn.eps).sqrt() + layer.bn.bias)
    assert (naive - expected).abs().max() > 0.5


@pytest.mark.parametrize("with_index", [True, False])
def test_chunked_max_over_points_equals_one_product(monkeypatch, with_index):
    monkeypatch.setattr(learn.fused, "CACHE_BYTES", 3 * 50 * 16 * 4)  # 3 samples a chunk
    g = torch.Generator().manual_seed(4)
    x, weight = torch.randn(8, 50, 6, generator=g), torch.randn(16, 6, generator=g)
    values, index = linear_max_over_points(x, weight, with_index)
    expected = (x @ weight.T).max(dim=1)
    torch.testing.assert_close(values, expected.values, atol=1e-6, rtol=0)
    if with_index:
        assert torch.equal(index, expected.indices)
    else:
        assert index is None


def test_moment_gradients_equal_autograd_of_the_formulas():
    g = torch.Generator().manual_seed(5)
    x = torch.randn(30, 4, dtype=torch.float64, generator=g, requires_grad=True)
    assert torch.autograd.gradcheck(Moments.apply, (x,))
    a, b, index, _, _ = graph_inputs(6, samples=2, n=12, k=4, channels=3)
    a, b = (t.double().requires_grad_(True) for t in (a, b))
    graph = NeighbourGraph(index)
    assert torch.autograd.gradcheck(lambda a, b: EdgeMoments.apply(a, b, graph), (a, b))
    mean, var = EdgeMoments.apply(a, b, graph)
    edges = a[:, None, :] + b[index]  # (R, k, C): the definition
    torch.testing.assert_close(mean, edges.mean((0, 1)))
    torch.testing.assert_close(var, edges.var((0, 1), unbiased=False))
