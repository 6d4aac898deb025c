"""The paper's networks: PointNet (PN) and a dynamic-graph CNN (DG), rotation regressors.

Input: (B, N, C) point segments (C = 3 for XYZ, 6 with RGB), translation removed. Output:
(B, 3) axis-angle (the paper's) or (B, 6) for the continuous 6D representation; ``to_rotmat``
turns either into (B, 3, 3). Batch norm on every layer, no dropout. ``width`` scales every
layer's channels (1.0 = the paper's sizes); tests use a narrow copy of the same code.

Two forms of the same mathematics (``fused``, the default, and the direct form, kept as the
test reference; ``set_fused`` switches a built model):

- A layer followed by a max (over the points, or over the k neighbours of an EdgeConv) takes
  the max *before* batch norm and the activation; before the max pool over the points, the
  batch mean and variance of y = W x come from x's: W mean(x) and diag(W cov(x) W^T). Batch
  norm is a per-channel affine map and ReLU / LeakyReLU are monotone, so max commutes with
  them where the scale is positive. The channels whose batch-norm weight is negative are
  computed with the weight rows negated (the max of -y is minus the min of y), which makes
  every scale positive.
- EdgeConv's batch-norm statistics over the (B, N, k, C) edges e_ij = a_i + b_j follow from
  per-point sums over the kNN graph: sum_ij e_ij = k sum_i a_i + sum_j deg_j b_j, and for the
  centred values sum_ij (a'_i + b'_j)^2 = k sum_i a'_i^2 + 2 sum_i a'_i S'_i + sum_j deg_j b'_j^2,
  where S'_i is the sum of b' over i's neighbours and deg_j how often j is a neighbour. So no
  per-edge batch norm, activation or their gradients are computed, and the (B, N, k, C) edge
  tensor is never formed: the max and the sum over neighbours are gathered and reduced in
  one kernel each (``embedding_bag``), and so are their gradients (``NeighbourMax``,
  ``NeighbourSum``).
"""

from __future__ import annotations

from functools import cached_property

import torch
import torch.distributed as dist
from torch import nn
from torch.distributed.nn.functional import all_reduce
from torch.nn import functional as F

from learn.rotations import rotation_6d_to_rotmat, rotvec_to_rotmat

OUTPUT_SIZE = {"axis_angle": 3, "6d": 6}


def _c(channels: int, width: float) -> int:
    return max(4, int(round(channels * width)))


def max_over(x: torch.Tensor, dim: int) -> torch.Tensor:
    """Max over one dimension (the points or the neighbours). Two kernels with the same values:
    in training ``max`` (its backward is a scatter, 3x faster than ``amax``'s), otherwise
    ``amax`` (10x faster forward: no indices)."""
    return x.max(dim=dim).values if torch.is_grad_enabled() else x.amax(dim=dim)


def _signs(weight: torch.Tensor) -> torch.Tensor:
    """(C,) +1 where the batch-norm weight is >= 0, -1 where it is negative (no gradient)."""
    return torch.where(weight.detach() < 0, -1.0, 1.0).to(weight.dtype)


def _global_moments(mean: torch.Tensor, var: torch.Tensor, count: int
                    ) -> tuple[torch.Tensor, torch.Tensor, float]:
    """(mean, biased variance, count) over all ranks under torchrun, from each rank's own
    (C,) moments over ``count`` values (two autograd-aware reductions, no cancellation);
    unchanged in a single process. Batch norm statistics of the global batch, as
    learn.distributed.SyncBatchNorm1d gives the direct form."""
    if not (dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1):
        return mean, var, count
    total = all_reduce(torch.cat([mean * count, mean.new_tensor([float(count)])]))
    n = total[-1]
    global_mean = total[:-1] / n
    m2 = all_reduce(count * (var + (mean - global_mean) ** 2))
    return global_mean, m2 / n, float(n)


def _positive_affine(bn: nn.BatchNorm1d, mean_s: torch.Tensor | None, var: torch.Tensor | None,
                     count: int, signs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(scale >= 0, shift), each (C,), of ``bn`` applied to sign-flipped channels s * y.

    In training, mean_s and var are the batch mean of s * y and the (biased) variance over
    ``count`` values, and bn's running statistics are updated as nn.BatchNorm1d does (running
    variance unbiased); in eval mode bn's running statistics are used.
    """
    if bn.training:
        mean_s, var, count = _global_moments(mean_s, var, count)
        with torch.no_grad():
            bn.num_batches_tracked += 1
            momentum = bn.momentum if bn.momentum is not None else \
                1.0 / float(bn.num_batches_tracked)
            bn.running_mean.lerp_(signs * mean_s, momentum)
            bn.running_var.lerp_(var * (count / max(count - 1, 1)), momentum)
    else:
        mean_s, var = signs * bn.running_mean, bn.running_var
    scale = bn.weight.abs() * torch.rsqrt(var + bn.eps)
    return scale, bn.bias - mean_s * scale


class PointLinear(nn.Module):
    """A shared per-point layer on channels-last (..., C) tensors: linear (no bias), batch
    norm over every point of the batch, activation. Equal to a 1x1 convolution, but a plain
    matrix product on the CPU. Fused form: the batch statistics of y = W x come from x's
    moments (W mean(x), diag(W cov(x) W^T)) and batch norm is folded into the product
    (one ``addmm`` with weight scale * W and bias shift), so no pass over y normalises it."""

    fused = True

    def __init__(self, cin: int, cout: int, act: nn.Module | None = None):
        super().__init__()
        self.linear = nn.Linear(cin, cout, bias=False)
        self.bn = nn.BatchNorm1d(cout)
        self.act = act if act is not None else nn.ReLU()
        if not isinstance(self.act, (nn.ReLU, nn.LeakyReLU)):
            raise TypeError("PointLinear: the activation must be monotone (ReLU, LeakyReLU)")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.fused:
            return self.act(self.normalise(self.linear(x)))
        weight, scale, shift = self.folded(x)
        return self.act(F.linear(x, weight * scale[:, None], shift))

    def normalise(self, y: torch.Tensor) -> torch.Tensor:
        return self.bn(y.reshape(-1, y.shape[-1])).view(y.shape)

    def signed_weight(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(signs (C,), this layer's weight with the rows of negative batch-norm weight
        negated)."""
        s = _signs(self.bn.weight)
        return s, self.linear.weight * s[:, None]

    def folded(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(signed weight (C, Cin), scale >= 0 (C,), shift (C,)) with
        act(bn(W x)) = act(scale * (signed weight @ x) + shift), for x (..., Cin)."""
        s, weight = self.signed_weight()
        mean_s = var = None
        flat = x.reshape(-1, x.shape[-1])
        if self.bn.training:  # moments of y = W x from those of x: matrix products only
            x_mean = flat.mean(0)
            centred = flat - x_mean
            cov = centred.T @ centred / len(flat)  # (Cin, Cin)
            mean_s, var = weight @ x_mean, ((weight @ cov) * weight).sum(1).clamp_min(0.0)
        scale, shift = _positive_affine(self.bn, mean_s, var, len(flat), s)
        return weight, scale, shift


def bags_by_row(targets: torch.Tensor, rows: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Group the entries of ``targets`` (E,), each a row in [0, rows), by that row, as bags for
    ``embedding_bag``: (order (E,), the entries sorted by row; offsets (rows,), where each
    row's bag starts in ``order``; an empty bag sums to 0)."""
    keys, order = targets.sort()
    return order, torch.searchsorted(keys, torch.arange(rows, device=targets.device))


class LinearMaxOverPoints(torch.autograd.Function):
    """max over the points of x W^T: (B, N, Cin), (C, Cin) -> (B, C), with the gradient of
    the max written out. Only the arg-max point n(b, c) of each (sample, channel) receives
    gradient g(b, c), so both gradients are weighted sums of rows, each one ``embedding_bag``:
    dW[c] = sum_b g(b, c) x[b, n(b, c)], and dx[b, n] = sum of g(b, c) W[c] over the channels
    c whose arg-max is n. No (B, N, C) gradient and no (B, C, Cin) product is formed; the
    values are those of the two matrix products autograd would run."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
        values, index = (x @ weight.T).max(dim=1)
        ctx.save_for_backward(x, weight, index)
        return values

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad: torch.Tensor):
        x, weight, index = ctx.saved_tensors
        B, N, cin = x.shape
        rows = index + (torch.arange(B, device=x.device) * N)[:, None]  # (B, C) rows of x
        grad_x = grad_w = None
        if ctx.needs_input_grad[0]:  # bag of (b, n): the channels whose arg-max row it is
            order, offsets = bags_by_row(rows.reshape(-1), B * N)
            grad_x = F.embedding_bag(order % weight.shape[0], weight, offsets, mode="sum",
                                     per_sample_weights=grad.reshape(-1)[order])
            grad_x = grad_x.view(B, N, cin)
        if ctx.needs_input_grad[1]:  # bag of c: its arg-max row in every sample
            grad_w = F.embedding_bag(rows.T, x.reshape(B * N, cin), mode="sum",
                                     per_sample_weights=grad.T.contiguous())
        return grad_x, grad_w


class PooledPointLinear(PointLinear):
    """PointLinear, then the max over the points: (B, N, Cin) -> (B, Cout). Fused form: the
    max is taken on the signed product, before batch norm and the activation."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.fused:
            return max_over(super().forward(x), 1)
        weight, scale, shift = self.folded(x)
        if torch.is_grad_enabled() and (x.requires_grad or weight.requires_grad):
            top = LinearMaxOverPoints.apply(x, weight)
        else:
            top = F.linear(x, weight).amax(1)
        return self.act(top * scale + shift)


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
        match self.output:
            case "axis_angle":
                return rotvec_to_rotmat(y)
            case "6d":
                return rotation_6d_to_rotmat(y)
        raise AssertionError(f"unchecked rotation output {self.output!r}")

    def set_fused(self, fused: bool) -> RotationNet:
        """Switch every layer between the fused and the direct form (same parameters)."""
        for module in self.modules():
            if isinstance(module, (PointLinear, EdgeConv)):
                module.fused = fused
        return self


class PointNet(RotationNet):
    """PointNet without T-Nets: shared MLP 64-64-64-128-1024, max pool, 512-256-3 head."""

    def __init__(self, in_channels: int = 3, output: str = "axis_angle", width: float = 1.0):
        super().__init__(output)
        sizes = [in_channels] + [_c(c, width) for c in (64, 64, 64, 128, 1024)]
        pairs = list(zip(sizes[:-1], sizes[1:]))
        self.features = nn.Sequential(*[PointLinear(a, b) for a, b in pairs[:-1]],
                                      PooledPointLinear(*pairs[-1]))
        self.head = regression_head(sizes[-1], OUTPUT_SIZE[output], width)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(points))  # features: (B, 1024) after the max pool


def knn(x: torch.Tensor, k: int) -> torch.Tensor:
    """(B, N, C) features -> (B, N, k) indices of each point's k nearest (itself included).
    Ranked by |x_j|^2 - 2 x_i . x_j, the squared distance less |x_i|^2, which is the same for
    every j of a row: one ``baddbmm`` instead of three passes over the (B, N, N) matrix."""
    sq = (x * x).sum(-1)
    dist = torch.baddbmm(sq[:, None, :], x, x.transpose(1, 2), alpha=-2)
    return dist.topk(k, dim=-1, largest=False).indices


class NeighbourGraph:
    """A kNN graph over B N points, flat: ``index`` (BN, k) the flat rows of each point's
    neighbours. Built on first use (training only): ``degree`` (BN,), how many points have j
    as a neighbour, and the transposed graph as bags for ``embedding_bag``, point j's bag
    holding those points (``transposed``: members, offsets)."""

    def __init__(self, index: torch.Tensor):
        self.index = index

    @cached_property
    def degree(self) -> torch.Tensor:
        return torch.bincount(self.index.reshape(-1), minlength=self.index.shape[0])

    @cached_property
    def transposed(self) -> tuple[torch.Tensor, torch.Tensor]:
        rows, k = self.index.shape
        order, offsets = bags_by_row(self.index.reshape(-1), rows)
        return order // k, offsets


class NeighbourSum(torch.autograd.Function):
    """(BN, C) features -> (BN, C): each point's sum over its k neighbours. Backward: the
    transposed graph's sums (one ``embedding_bag`` again, instead of its dense backward)."""

    @staticmethod
    def forward(ctx, b: torch.Tensor, graph: NeighbourGraph) -> torch.Tensor:
        ctx.graph = graph
        return F.embedding_bag(graph.index, b, mode="sum")

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad: torch.Tensor):
        members, offsets = ctx.graph.transposed
        return F.embedding_bag(members, grad, offsets, mode="sum"), None


class NeighbourMax(torch.autograd.Function):
    """(BN, C) features -> (BN, C): each point's per-channel max over its k neighbours.
    Backward: the gradient added to each (arg-max row, channel), one ``scatter_add_``
    (embedding_bag's own max backward loops over the channels)."""

    @staticmethod
    def forward(ctx, b: torch.Tensor, graph: NeighbourGraph) -> torch.Tensor:
        rows, k = graph.index.shape
        offsets = torch.arange(0, rows * k, k, device=b.device)
        top, _, _, arg = torch.embedding_bag(b, graph.index.reshape(-1), offsets, False, 2)
        ctx.save_for_backward(arg)  # mode 2 = max; arg: (BN, C) rows of b
        ctx.rows = b.shape[0]
        return top

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad: torch.Tensor):
        (arg,) = ctx.saved_tensors
        return grad.new_zeros(ctx.rows, grad.shape[1]).scatter_add_(0, arg, grad), None


class EdgeConv(nn.Module):
    """EdgeConv on [x_i, x_j - x_i] with the graph of the input features (k neighbours).

    Its linear part W [x_i, x_j - x_i] = (W1 - W2) x_i + W2 x_j = a_i + b_j is applied per point
    before the gather: the same layer at a fraction of the work. Then batch norm over the
    edges, LeakyReLU(0.2), max over the neighbours. Channels-last: (B, N, C) -> (B, N, C').
    The fused form (module docstring) takes the max over neighbours first.
    """

    fused = True

    def __init__(self, cin: int, cout: int, k: int):
        super().__init__()
        self.k = k
        self.centre = nn.Linear(cin, cout, bias=False)  # W1 - W2
        self.neighbour = PointLinear(cin, cout, nn.LeakyReLU(0.2))  # W2, then BN + act
        self.act = nn.LeakyReLU(0.2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        B, N, _ = x.shape
        idx = (knn(x, self.k) + (torch.arange(B, device=x.device) * N)[:, None, None])
        idx = idx.reshape(B * N, self.k)  # flat indices of each point's neighbours
        if not self.fused:
            b = self.neighbour.linear(x)
            cout = b.shape[-1]
            gathered = b.reshape(B * N, cout)[idx].view(B, N, self.k, cout)
            edges = self.centre(x)[:, :, None, :] + gathered  # (B, N, k, C')
            return max_over(self.act(self.neighbour.normalise(edges)), 2)
        s, w_b = self.neighbour.signed_weight()
        a = F.linear(x, self.centre.weight * s[:, None]).reshape(B * N, -1)  # (BN, C')
        b = F.linear(x, w_b).reshape(B * N, -1)
        graph = NeighbourGraph(idx)
        mean_s = var = None
        count = B * N * self.k
        if self.neighbour.bn.training:
            degree = graph.degree.to(b.dtype)  # (BN,)
            a_mean, b_mean = a.mean(0), (degree @ b) / count
            a_c, b_c = a - a_mean, b - b_mean
            s_c = NeighbourSum.apply(b, graph) - self.k * b_mean  # b_c over the neighbours
            var = (self.k * (a_c * a_c).sum(0) + 2 * (a_c * s_c).sum(0)
                   + degree @ (b_c * b_c)) / count
            mean_s = a_mean + b_mean
        scale, shift = _positive_affine(self.neighbour.bn, mean_s, var, count, s)
        top = a + NeighbourMax.apply(b, graph)  # max over the neighbours, no (BN, k, C')
        return self.act(top * scale + shift).view(B, N, -1)


class DGCNN(RotationNet):
    """Dynamic graph CNN: EdgeConv 64-64-128-256 (graph recomputed in feature space at each
    layer), concatenated to 512, 1024 per-point layer, max pool, 512-256-3 head."""

    def __init__(self, in_channels: int = 3, output: str = "axis_angle", width: float = 1.0,
                 k: int = 10):
        super().__init__(output)
        sizes = [in_channels] + [_c(c, width) for c in (64, 64, 128, 256)]
        self.edges = nn.ModuleList([EdgeConv(a, b, k) for a, b in zip(sizes[:-1], sizes[1:])])
        top = _c(1024, width)
        self.fuse = PooledPointLinear(sum(sizes[1:]), top, nn.LeakyReLU(0.2))
        self.head = regression_head(top, OUTPUT_SIZE[output], width)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        x, outs = points, []
        for layer in self.edges:
            x = layer(x)
            outs.append(x)
        return self.head(self.fuse(torch.cat(outs, dim=-1)))  # fuse: (B, 1024) after max pool


def build_model(arch: str, in_channels: int = 3, output: str = "axis_angle",
                width: float = 1.0, k: int = 10, fused: bool = True) -> RotationNet:
    match arch:
        case "pn":
            model = PointNet(in_channels, output, width)
        case "dg":
            model = DGCNN(in_channels, output, width, k)
        case _:
            raise ValueError(f"--arch: expected pn or dg, got {arch!r}")
    return model.set_fused(fused)
