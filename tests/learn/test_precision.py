"""bf16 products (learn/precision.py) against float32, the reference: the identity behind the
centring, and PN's and DG's outputs and gradients within stated bounds.

The bounds come from measurements on these inputs (32 clouds of 256 points, each its own
rotation, anisotropic size of 1-11 cm and offset; width-0.25 networks, 6D output, training
mode; measured once, the perturbation figures by a one-off probe outside the suite): PN's
output moves by 2.4 % (relative norm) and its gradient keeps a cosine of 0.973
with float32's; DG's by 10 % and 0.906. The same networks in float32 with their inputs
perturbed by a relative 2^-9 (bfloat16's rounding) move by 0.9 % / 0.998 (PN) and 18 % /
0.875 (DG): DG's kNN graph makes it as sensitive to rounding-sized changes of its input as
bf16 makes it, so its bound is as wide as that sensitivity. Each bound below is about twice
the measured deviation."""

from __future__ import annotations

import copy

import pytest
import torch
from scipy.spatial.transform import Rotation

from learn.models import build_model
from learn.precision import centred, centred_product

BOUNDS = {"pn": (0.05, 0.94), "dg": (0.25, 0.80)}  # (output relative error, gradient cosine)


def clouds(batch: int = 32, n: int = 256, seed: int = 1) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    R = torch.tensor(Rotation.random(batch, random_state=seed).as_matrix(), dtype=torch.float32)
    size = torch.rand(batch, 1, 3, generator=g) * torch.tensor([0.1, 0.05, 0.02]) + 0.01
    x = torch.randn(batch, n, 3, generator=g) * size
    return torch.einsum("bij,bnj->bni", R, x) + (torch.rand(batch, 1, 3, generator=g) - 0.5) * 0.04


@pytest.mark.parametrize("dtype", [torch.float32, torch.bfloat16])
def test_centred_product_is_the_product(dtype):
    """W (x - m) + W m = W x: exact in float32, within bfloat16's rounding of the centred
    rows otherwise, even for rows far from the origin (where rounding x itself would not be:
    the offset 100 against a spread of 1 would leave 0.4 of error)."""
    g = torch.Generator().manual_seed(0)
    x = torch.randn(4, 50, 8, generator=g) + 100.0
    w = torch.randn(16, 8, generator=g)
    exact = x.double() @ w.double().T
    got = centred_product(x, w, dtype)
    assert got.dtype == torch.float32 and got.shape == (4, 50, 16)
    spread = (exact - exact.mean((0, 1))).abs().max()
    tol = 1e-4 if dtype == torch.float32 else 2 ** -7
    assert ((got.double() - exact).abs().max() / spread) < tol
    rows, offset = centred(x, w, dtype)  # the same split, for products taken elsewhere
    chunked = (rows.float() @ w.to(dtype).float().T) + offset
    assert rows.dtype == dtype and ((chunked - got).abs().max() / spread) < tol


@pytest.mark.parametrize("arch", ["pn", "dg"])
def test_bf16_outputs_and_gradients_stay_near_float32(arch):
    torch.manual_seed(0)
    ref = build_model(arch, width=0.25, output="6d")
    x = clouds()
    outs, grads = [], []
    for precision in ("fp32", "bf16"):
        model = copy.deepcopy(ref).set_precision(precision).train()
        y = model(x)
        y.square().sum().backward()
        outs.append(y.detach())
        grads.append(torch.cat([p.grad.reshape(-1) for p in model.parameters()]))
    rel = float((outs[1] - outs[0]).norm() / outs[0].norm())
    cos = float(torch.nn.functional.cosine_similarity(grads[0], grads[1], dim=0))
    max_rel, min_cos = BOUNDS[arch]
    assert rel < max_rel and cos > min_cos, (rel, cos)
    assert rel > 0  # the bf16 products were taken (not silently float32)


def test_bf16_inference_of_the_trained_drill_model(drill80):
    """The shipped PN drill (weights/pn_drill.pt) on drill80's target segments: bf16 and
    float32 predictions within 0.5 degree of each other on average. On its 2,000-frame test
    set (eval-run --precision bf16, docs/learning.md) the low / moderate errors were 2.736 /
    14.743 degrees against float32's 2.733 / 14.810."""
    from eval.metrics import rotation_error_deg
    from learn.data import SegmentOptions, ShardSegments
    from learn.predict import Predictor
    from learn.weights import WEIGHTS_DIR

    data = ShardSegments(drill80, "drill", SegmentOptions(min_points=1))
    segments = [data.stored_points(i) - data.items[i].pose[:3, 3] for i in range(len(data))]
    R = [Predictor.load(WEIGHTS_DIR / "pn_drill.pt", p).predict(segments, seed=0)
         for p in ("fp32", "bf16")]
    diff = rotation_error_deg(R[1], R[0])
    assert 0 < diff.mean() < 0.5


def test_an_unknown_precision_is_refused():
    with pytest.raises(ValueError, match="--precision: expected fp32 or bf16"):
        build_model("pn").set_precision("fp16")
