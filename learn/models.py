"""The paper's networks: PointNet (PN) and a dynamic-graph CNN (DG), rotation regressors.

Input: (B, N, C) point segments, B samples of N points, C = 3 (XYZ, metres, translation
removed; 6 with RGB). Output: (B, 3) axis-angle (radians, the paper's) or (B, 6) for the
continuous 6D representation; ``to_rotmat`` turns either into (B, 3, 3). Batch norm on every
layer, no dropout. ``width`` scales every layer's channels (1.0 = the paper's sizes); tests use
a narrow copy of the same code. ``forward`` checks its input's shape first: (5, 4) points for
a network of 3 channels raise ``ValueError("points: expected (*, *, 3), got (5, 4)")``.

The per-point layers and EdgeConv, in their fused and direct forms, are learn/fused.py's;
``set_fused`` and ``set_precision`` switch a built network's form and product precision.
"""

from __future__ import annotations

import torch
from torch import nn

from learn.fused import (
    EdgeConv,
    FusedLayer,
    MaxAvgPooledPointLinear,
    PointLinear,
    PooledPointLinear,
)
from learn.precision import DTYPES, Precision
from learn.rotations import rotation_6d_to_rotmat, rotvec_to_rotmat
from sim.core.checks import check_shape

OUTPUT_SIZE = {"axis_angle": 3, "6d": 6}
#: DG's global pooling: the layer after the EdgeConvs and the factor of its output's channels
POOLS = {"max": (PooledPointLinear, 1), "max+avg": (MaxAvgPooledPointLinear, 2)}

#: WangYueFt/dgcnn's two classification models, by their EdgeConv widths and the negative slope
#: of every activation before the head: ``pytorch`` (pytorch/model.py: 64-64-128-256, LeakyReLU
#: 0.2; ours by default) and ``tensorflow`` (models/dgcnn.py: 64-64-64-128, ReLU; without its
#: input transform net, which is not built here). Both concatenate the EdgeConv outputs
#: (512 or 320 channels) into the 1024-channel layer.
DGCNN_VARIANTS = {"pytorch": ((64, 64, 128, 256), 0.2), "tensorflow": ((64, 64, 64, 128), 0.0)}


def _c(channels: int, width: float) -> int:
    return max(4, int(round(channels * width)))


def regression_head(cin: int, out: int, width: float) -> nn.Sequential:
    """512-256-out MLP with batch norm (the paper's head): (B, cin) -> (B, out)."""
    a, b = _c(512, width), _c(256, width)
    return nn.Sequential(nn.Linear(cin, a, bias=False), nn.BatchNorm1d(a), nn.ReLU(),
                         nn.Linear(a, b, bias=False), nn.BatchNorm1d(b), nn.ReLU(),
                         nn.Linear(b, out))


class RotationNet(nn.Module):
    """Base: a feature extractor to a global feature, then the regression head."""

    def __init__(self, in_channels: int, output: str):
        super().__init__()
        if output not in OUTPUT_SIZE:
            raise ValueError(f"--rotation-output: expected axis_angle or 6d, got {output}")
        self.in_channels, self.output = in_channels, output

    def check_points(self, points: torch.Tensor) -> None:
        """ValueError unless ``points`` is (B, N, in_channels)."""
        check_shape(points, "points", (None, None, self.in_channels))

    def to_rotmat(self, y: torch.Tensor) -> torch.Tensor:
        """(B, 3 or 6) network output -> (B, 3, 3) rotation matrices."""
        check_shape(y, "y", (None, OUTPUT_SIZE[self.output]))
        match self.output:
            case "axis_angle":
                return rotvec_to_rotmat(y)
            case "6d":
                return rotation_6d_to_rotmat(y)
        raise AssertionError(f"unchecked rotation output {self.output!r}")

    def set_precision(self, precision: Precision) -> RotationNet:
        """The fused form's products in float32 or bfloat16 (learn/precision.py)."""
        if precision not in DTYPES:
            raise ValueError(f"--precision: expected fp32 or bf16, got {precision!r}")
        for module in self.modules():
            if isinstance(module, FusedLayer):
                module.dtype = DTYPES[precision]
        return self

    def set_fused(self, fused: bool) -> RotationNet:
        """Switch every layer between the fused and the direct form (same parameters)."""
        for module in self.modules():
            if isinstance(module, FusedLayer):
                module.fused = fused
        return self


class PointNet(RotationNet):
    """PointNet without T-Nets: shared MLP 64-64-64-128-1024, max pool, 512-256-3 head."""

    def __init__(self, in_channels: int = 3, output: str = "axis_angle", width: float = 1.0):
        super().__init__(in_channels, output)
        sizes = [in_channels] + [_c(c, width) for c in (64, 64, 64, 128, 1024)]
        pairs = list(zip(sizes[:-1], sizes[1:]))
        self.features = nn.Sequential(*[PointLinear(a, b) for a, b in pairs[:-1]],
                                      PooledPointLinear(*pairs[-1]))
        self.head = regression_head(sizes[-1], OUTPUT_SIZE[output], width)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """(B, N, C) points -> (B, 3 or 6)."""
        self.check_points(points)
        return self.head(self.features(points))  # features: (B, 1024) after the max pool


class DGCNN(RotationNet):
    """Dynamic graph CNN: EdgeConv 64-64-128-256 (graph recomputed in feature space at each
    layer), concatenated to 512, 1024 per-point layer, LeakyReLU 0.2, max pool (or
    ``pool="max+avg"``: max and mean concatenated, 2048), 512-256-3 head; ``variant``
    ``tensorflow``: EdgeConv 64-64-64-128 to 320, ReLU (``DGCNN_VARIANTS``)."""

    def __init__(self, in_channels: int = 3, output: str = "axis_angle", width: float = 1.0,
                 k: int = 10, pool: str = "max", variant: str = "pytorch"):
        super().__init__(in_channels, output)
        if pool not in POOLS:
            raise ValueError(f"--pool: expected one of {', '.join(POOLS)}, got {pool!r}")
        if variant not in DGCNN_VARIANTS:
            raise ValueError(f"--dgcnn: expected one of {', '.join(DGCNN_VARIANTS)}, "
                             f"got {variant!r}")
        widths, slope = DGCNN_VARIANTS[variant]
        sizes = [in_channels] + [_c(c, width) for c in widths]
        self.edges = nn.ModuleList([EdgeConv(a, b, k, slope)
                                    for a, b in zip(sizes[:-1], sizes[1:])])
        top = _c(1024, width)
        layer, factor = POOLS[pool]
        self.fuse = layer(sum(sizes[1:]), top, nn.LeakyReLU(slope))
        self.head = regression_head(factor * top, OUTPUT_SIZE[output], width)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """(B, N, C) points -> (B, 3 or 6)."""
        self.check_points(points)
        x, outs = points, []
        for layer in self.edges:
            x = layer(x)  # (B, N, C_i): the graph of each layer's input
            outs.append(x)
        return self.head(self.fuse(torch.cat(outs, dim=-1)))  # fuse: (B, 1024) after max pool


def build_model(arch: str, in_channels: int = 3, output: str = "axis_angle",
                width: float = 1.0, k: int = 10, fused: bool = True, pool: str = "max",
                dgcnn: str = "pytorch") -> RotationNet:
    """PN or DG; for DG only, ``pool``: ``max`` (ours, the paper's) or ``max+avg``, and
    ``dgcnn``: which of WangYueFt/dgcnn's models its layers follow (``DGCNN_VARIANTS``).
    learn/config.py's ``ModelConfig.build`` makes a run's network with it."""
    match arch:
        case "pn":
            if pool != "max":
                raise ValueError(f"--pool {pool}: PN pools by max only")
            if dgcnn != "pytorch":
                raise ValueError(f"--dgcnn {dgcnn}: for DG only")
            model = PointNet(in_channels, output, width)
        case "dg":
            model = DGCNN(in_channels, output, width, k, pool, dgcnn)
        case _:
            raise ValueError(f"--arch: expected pn or dg, got {arch!r}")
    return model.set_fused(fused)
