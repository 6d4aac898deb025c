"""The fused forms of PN and DG (max before batch norm, EdgeConv statistics from per-point
sums) against the direct form, the test reference: outputs within 1e-5 and gradients within
1e-4 in float32, in training and in eval mode, running statistics included, with each of
learn/kernels.py's backends."""

from __future__ import annotations

import copy

import pytest
import torch

from learn.models import build_model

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


def points(seed: int, batch: int = 6, n: int = 48) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.randn(batch, n, 3, generator=g) * 0.05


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


def test_max_avg_pooling_concatenates_the_max_and_the_mean_of_the_points():
    """DG with ``pool="max+avg"`` (WangYueFt/dgcnn's PyTorch model): the head sees the max
    and the mean over the points of the 1024-channel layer, an independent recomputation."""
    torch.manual_seed(0)
    model = build_model("dg", width=0.25, k=6, pool="max+avg").eval()
    x = points(1)
    seen = {}
    model.head.register_forward_hook(lambda m, inp, out: seen.update(x=inp[0]))
    model(x)
    fuse = model.fuse
    feats, h = [], x
    for layer in model.edges:
        h = layer(h)
        feats.append(h)
    per_point = fuse.act(fuse.bn(fuse.linear(torch.cat(feats, -1)).reshape(-1, 256))).view(
        x.shape[0], x.shape[1], 256)
    expected = torch.cat([per_point.amax(1), per_point.mean(1)], -1)
    assert seen["x"].shape == (6, 512)
    torch.testing.assert_close(seen["x"], expected, rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="--pool"):
        build_model("pn", pool="max+avg")


def test_the_tensorflow_dgcnn_has_its_widths_and_relu():
    """``dgcnn="tensorflow"`` (WangYueFt/dgcnn's models/dgcnn.py): EdgeConv 64-64-64-128 (320
    concatenated) and ReLU, so every EdgeConv output (a max of ReLUs) is >= 0; the PyTorch
    layout's LeakyReLU(0.2) gives negative ones."""
    torch.manual_seed(0)
    tf, pt = build_model("dg", dgcnn="tensorflow").eval(), build_model("dg").eval()
    assert [e.centre.out_features for e in tf.edges] == [64, 64, 64, 128]
    assert [e.centre.out_features for e in pt.edges] == [64, 64, 128, 256]
    assert (tf.fuse.linear.in_features, pt.fuse.linear.in_features) == (320, 512)
    x = points(2)
    with torch.no_grad():
        for model, negative in ((tf, False), (pt, True)):
            h = x
            for layer in model.edges:
                h = layer(h)
                assert bool((h < 0).any()) == negative
    with pytest.raises(ValueError, match="--dgcnn"):
        build_model("pn", dgcnn="tensorflow")
    with pytest.raises(ValueError, match="--dgcnn: expected one of pytorch, tensorflow"):
        build_model("dg", dgcnn="keras")
