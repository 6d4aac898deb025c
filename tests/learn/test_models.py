"""learn/models.py: the networks' layouts (DG's pooling and its two WangYueFt/dgcnn variants)
and the shape checks at their boundary. Their fused forms against the direct form are
tests/learn/test_fused.py's."""

from __future__ import annotations

import pytest
import torch

from learn.models import build_model


def points(seed: int, batch: int = 6, n: int = 48) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.randn(batch, n, 3, generator=g) * 0.05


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


@pytest.mark.parametrize("arch", ["pn", "dg"])
def test_a_network_checks_the_shape_of_its_points_and_outputs(arch):
    model = build_model(arch, width=0.25, k=6, output="6d").eval()
    with torch.no_grad():
        assert model(points(0)).shape == (6, 6)
        with pytest.raises(ValueError, match=r"^points: expected \(\*, \*, 3\), got \(6, 48, 4\)"):
            model(torch.zeros(6, 48, 4))
        with pytest.raises(ValueError, match=r"^points: expected \(\*, \*, 3\), got \(48, 3\)"):
            model(torch.zeros(48, 3))
    with pytest.raises(ValueError, match=r"^y: expected \(\*, 6\), got \(2, 3\)"):
        model.to_rotmat(torch.zeros(2, 3))
