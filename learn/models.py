"""The paper's networks: PointNet (PN) and a dynamic-graph CNN (DG), rotation regressors.

Input: (B, N, C) point segments (C = 3 for XYZ, 6 with RGB), translation removed. Output:
(B, 3) axis-angle (the paper's) or (B, 6) for the continuous 6D representation; ``to_rotmat``
turns either into (B, 3, 3). Batch norm on every layer, no dropout. ``width`` scales every
layer's channels (1.0 = the paper's sizes); tests use a narrow copy of the same code.
"""

from __future__ import annotations

import torch
from torch import nn

from learn.rotations import rotation_6d_to_rotmat, rotvec_to_rotmat

OUTPUT_SIZE = {"axis_angle": 3, "6d": 6}


def _c(channels: int, width: float) -> int:
    return max(4, int(round(channels * width)))


class PointLinear(nn.Module):
    """A shared per-point layer on channels-last (..., C) tensors: linear (no bias), batch
    norm over every point of the batch, activation. Equal to a 1x1 convolution, but a plain
    matrix product on the CPU."""

    def __init__(self, cin: int, cout: int, act: nn.Module | None = None):
        super().__init__()
        self.linear = nn.Linear(cin, cout, bias=False)
        self.bn = nn.BatchNorm1d(cout)
        self.act = act if act is not None else nn.ReLU()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.normalise(self.linear(x)))

    def normalise(self, y: torch.Tensor) -> torch.Tensor:
        return self.bn(y.reshape(-1, y.shape[-1])).view(y.shape)


def regression_head(cin: int, out: int, width: float) -> nn.Sequential:
    """512-256-out MLP with batch norm (the paper's head)."""
    a, b = _c(512, width), _c(256, width)
    return nn.Sequential(nn.Linear(cin, a, bias=False), nn.BatchNorm1d(a), nn.ReLU(),
                         nn.Linear(a, b, bias=False), nn.BatchNorm1d(b), nn.ReLU(),
                         nn.Linear(b, out))


class RotationNet(nn.Module):
    """Base: a feature extractor to a global feature, then the regression head."""

    def __init__(self, output: str):
        super().__init__()
        if output not in OUTPUT_SIZE:
            raise ValueError(f"--rotation-output: expected axis_angle or 6d, got {output}")
        self.output = output

    def to_rotmat(self, y: torch.Tensor) -> torch.Tensor:
        """(B, 3 or 6) network output -> (B, 3, 3) rotation matrices."""
        return rotvec_to_rotmat(y) if self.output == "axis_angle" else rotation_6d_to_rotmat(y)


class PointNet(RotationNet):
    """PointNet without T-Nets: shared MLP 64-64-64-128-1024, max pool, 512-256-3 head."""

    def __init__(self, in_channels: int = 3, output: str = "axis_angle", width: float = 1.0):
        super().__init__(output)
        sizes = [in_channels] + [_c(c, width) for c in (64, 64, 64, 128, 1024)]
        self.features = nn.Sequential(*[PointLinear(a, b) for a, b in zip(sizes[:-1], sizes[1:])])
        self.head = regression_head(sizes[-1], OUTPUT_SIZE[output], width)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        x = self.features(points)  # (B, N, 1024)
        return self.head(max_over(x, 1))


def max_over(x: torch.Tensor, dim: int) -> torch.Tensor:
    """Max over one dimension (the points or the neighbours). Two kernels with the same values:
    in training ``max`` (its backward is a scatter, 3x faster than ``amax``'s), otherwise
    ``amax`` (10x faster forward: no indices)."""
    return x.max(dim=dim).values if torch.is_grad_enabled() else x.amax(dim=dim)


def knn(x: torch.Tensor, k: int) -> torch.Tensor:
    """(B, N, C) features -> (B, N, k) indices of each point's k nearest (itself included)."""
    sq = (x * x).sum(-1)
    dist = sq[:, :, None] - 2 * (x @ x.transpose(1, 2)) + sq[:, None, :]
    return dist.topk(k, dim=-1, largest=False).indices


class EdgeConv(nn.Module):
    """EdgeConv on [x_i, x_j - x_i] with the graph of the input features (k neighbours).

    Its linear part W [x_i, x_j - x_i] = (W1 - W2) x_i + W2 x_j is applied per point before the
    gather: the same layer at a fraction of the work. Then batch norm over the edges,
    LeakyReLU(0.2), max over the neighbours. Channels-last: (B, N, C) -> (B, N, C').
    """

    def __init__(self, cin: int, cout: int, k: int):
        super().__init__()
        self.k = k
        self.centre = nn.Linear(cin, cout, bias=False)  # W1 - W2
        self.neighbour = PointLinear(cin, cout, nn.LeakyReLU(0.2))  # W2, then BN + act
        self.act = nn.LeakyReLU(0.2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        B, N, _ = x.shape
        idx = knn(x, self.k) + (torch.arange(B, device=x.device) * N)[:, None, None]
        b = self.neighbour.linear(x)
        cout = b.shape[-1]
        gathered = b.reshape(B * N, cout)[idx.reshape(-1)].view(B, N, self.k, cout)
        edges = self.centre(x)[:, :, None, :] + gathered  # (B, N, k, C')
        return max_over(self.act(self.neighbour.normalise(edges)), 2)


class DGCNN(RotationNet):
    """Dynamic graph CNN: EdgeConv 64-64-128-256 (graph recomputed in feature space at each
    layer), concatenated to 512, 1024 per-point layer, max pool, 512-256-3 head."""

    def __init__(self, in_channels: int = 3, output: str = "axis_angle", width: float = 1.0,
                 k: int = 10):
        super().__init__(output)
        sizes = [in_channels] + [_c(c, width) for c in (64, 64, 128, 256)]
        self.edges = nn.ModuleList([EdgeConv(a, b, k) for a, b in zip(sizes[:-1], sizes[1:])])
        top = _c(1024, width)
        self.fuse = PointLinear(sum(sizes[1:]), top, nn.LeakyReLU(0.2))
        self.head = regression_head(top, OUTPUT_SIZE[output], width)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        x, outs = points, []
        for layer in self.edges:
            x = layer(x)
            outs.append(x)
        x = self.fuse(torch.cat(outs, dim=-1))  # (B, N, 1024)
        return self.head(max_over(x, 1))


def build_model(arch: str, in_channels: int = 3, output: str = "axis_angle",
                width: float = 1.0, k: int = 10) -> RotationNet:
    if arch == "pn":
        return PointNet(in_channels, output, width)
    if arch == "dg":
        return DGCNN(in_channels, output, width, k)
    raise ValueError(f"--arch: expected pn or dg, got {arch!r}")
