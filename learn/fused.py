"""The fused layers: per-point layers and EdgeConv in two forms of the same mathematics, and
the autograd functions of the fused form.

Shapes, channels last: point features (B, N, C) for B samples of N points (the input's C = 3
are XYZ in metres, translation removed); an EdgeConv's kNN graph (B N, k) flat rows; a pooled
layer's output (B, C). Batch-norm statistics are per channel (C,) over all B N points (or all
B N k edges) of the global batch. ``fused`` (the default) and the direct form, kept as the
test reference, share their parameters; ``RotationNet.set_fused`` (learn/models.py) switches
a built network, ``dtype`` is the fused form's product precision (learn/precision.py).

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
  tensor is never formed: the sums over neighbours are one ``embedding_bag`` each, forward
  and backward (``EdgeMoments``), and the max over neighbours, batch norm and the activation
  are one pass of a C kernel, and so is their backward (learn/kernels.py).
- The pooled layer's product is taken a few samples at a time, so its max reads it from
  the CPU's cache (``linear_max_over_points``).
"""

from __future__ import annotations

from functools import cached_property

import torch
import torch.distributed as dist
from torch import nn
from torch.distributed.nn.functional import all_reduce
from torch.nn import functional as F

from learn.kernels import bags_by_row, edge_layer, knn
from learn.precision import centred, centred_product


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


class Moments(torch.autograd.Function):
    """(mean (Cin,), biased covariance (Cin, Cin)) of the rows of x (n, Cin). The backward is
    written out: with c = x - mean the centred rows, d/dx = (g_mean + c (G + G^T)) / n, one
    (n, Cin) x (Cin, Cin) product where autograd's runs two (DG's 512-channel fuse layer:
    17 GFLOP a step fewer)."""

    @staticmethod
    def forward(ctx, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mean = x.mean(0)
        centred = x - mean
        ctx.save_for_backward(centred)
        return mean, centred.T @ centred / len(x)

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_mean: torch.Tensor | None, grad_cov: torch.Tensor | None):
        (centred,) = ctx.saved_tensors
        grad = centred.new_zeros(centred.shape) if grad_cov is None \
            else centred @ (grad_cov + grad_cov.T)
        if grad_mean is not None:
            grad += grad_mean
        return grad / len(centred)


class FusedLayer(nn.Module):
    """A layer in two forms with the same parameters: ``fused`` (the default) or the direct
    one (the test reference); ``dtype``: of the fused form's products (learn/precision.py)."""

    fused = True
    dtype = torch.float32


class PointLinear(FusedLayer):
    """A shared per-point layer on channels-last (..., C) tensors: linear (no bias), batch
    norm over every point of the batch, activation. Equal to a 1x1 convolution, but a plain
    matrix product on the CPU. Fused form: the batch statistics of y = W x come from x's
    moments (W mean(x), diag(W cov(x) W^T)) and batch norm is folded into the product
    (one ``addmm`` with weight scale * W and bias shift), so no pass over y normalises it."""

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
        if self.dtype == torch.float32:
            return self.act(F.linear(x, weight * scale[:, None], shift))
        return self.act(centred_product(x, weight * scale[:, None], self.dtype) + shift)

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
            x_mean, cov = Moments.apply(flat)
            mean_s, var = weight @ x_mean, ((weight @ cov) * weight).sum(1).clamp_min(0.0)
        scale, shift = _positive_affine(self.bn, mean_s, var, len(flat), s)
        return weight, scale, shift


CACHE_BYTES = 4 << 20  # a product chunk this size stays in the CPU's cache between two passes


def linear_max_over_points(x: torch.Tensor, weight: torch.Tensor, with_index: bool,
                           dtype: torch.dtype = torch.float32
                           ) -> tuple[torch.Tensor, torch.Tensor | None]:
    """(values (B, C) float32, arg-max points (B, C) int64 or None) of the max over the points
    of x W^T, for x (B, N, Cin) and W (C, Cin), the products in ``dtype`` (on centred rows
    for bfloat16, learn/precision.py). On the CPU in chunks of samples whose (b, N, C)
    product fits in CACHE_BYTES: the max reads it from cache, not from memory (3x faster for
    PN's 128 -> 1024 layer at batch 128, the product's 134 MB written and read otherwise)."""
    B, N, _ = x.shape
    C = weight.shape[0]
    rows, offset = centred(x, weight, dtype)
    w = weight.to(dtype)
    chunk = B if x.device.type != "cpu" \
        else max(1, CACHE_BYTES // max(1, N * C * rows.element_size()))
    values = x.new_empty(B, C)
    index = torch.empty(B, C, dtype=torch.int64, device=x.device) if with_index else None
    for start in range(0, B, chunk):
        part = slice(start, start + chunk)
        product = rows[part] @ w.T
        if dtype != torch.float32:
            top = product.max(1) if with_index else (product.amax(1), None)
            values[part] = top[0]
            if with_index:
                index[part] = top[1]
        elif with_index:
            torch.max(product, 1, out=(values[part], index[part]))
        else:
            torch.amax(product, 1, out=values[part])
    return (values if dtype == torch.float32 else values + offset.detach()), index


class LinearMaxOverPoints(torch.autograd.Function):
    """max over the points of x W^T: (B, N, Cin), (C, Cin) -> (B, C), with the gradient of
    the max written out. Only the arg-max point n(b, c) of each (sample, channel) receives
    gradient g(b, c), so both gradients are weighted sums of rows, each one ``embedding_bag``:
    dW[c] = sum_b g(b, c) x[b, n(b, c)], and dx[b, n] = sum of g(b, c) W[c] over the channels
    c whose arg-max is n. No (B, N, C) gradient and no (B, C, Cin) product is formed; the
    values are those of the two matrix products autograd would run."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, weight: torch.Tensor,
                dtype: torch.dtype = torch.float32) -> torch.Tensor:
        values, index = linear_max_over_points(x, weight, True, dtype)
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
        return grad_x, grad_w, None


class PooledPointLinear(PointLinear):
    """PointLinear, then the max over the points: (B, N, Cin) -> (B, Cout). Fused form: the
    max is taken on the signed product, before batch norm and the activation."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.fused:
            return max_over(super().forward(x), 1)
        weight, scale, shift = self.folded(x)
        if torch.is_grad_enabled() and (x.requires_grad or weight.requires_grad):
            top = LinearMaxOverPoints.apply(x, weight, self.dtype)
        else:
            top, _ = linear_max_over_points(x, weight, False, self.dtype)
        return self.act(top * scale + shift)


class MaxAvgPooledPointLinear(PointLinear):
    """PointLinear, then the max and the mean over the points, concatenated: (B, N, Cin) ->
    (B, 2 Cout), as the PyTorch DGCNN of WangYueFt/dgcnn pools (``--pool max+avg``). The mean
    does not commute with the activation, so the per-point output is formed (either form)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = super().forward(x)
        return torch.cat([max_over(y, 1), y.mean(1)], dim=-1)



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


class EdgeMoments(torch.autograd.Function):
    """(mean (C,), biased variance (C,)) of the E = BN k edge values e_ij = a_i + b_j of a kNN
    graph, for a, b (BN, C), from per-point sums (module docstring): the (BN, k, C) edges are
    never formed. The backward is written out, with a' = a - mean(a), b' = b - sum_j deg_j
    b_j / E, S'_i the sum of b' over i's neighbours and T_j the sum of a' over the points
    that have j as a neighbour (the transposed graph):
    d mean / d a_i = 1 / BN, d mean / d b_j = deg_j / E,
    d var / d a_i = 2 (k a'_i + S'_i) / E, d var / d b_j = 2 (deg_j b'_j + T_j) / E
    (the terms through the mean vanish: the centred edges sum to zero)."""

    @staticmethod
    def forward(ctx, a: torch.Tensor, b: torch.Tensor, graph: NeighbourGraph):
        rows, k = graph.index.shape
        edges = rows * k
        degree = graph.degree.to(b.dtype)  # (BN,)
        a_mean, b_mean = a.mean(0), (degree @ b) / edges
        a_c, b_c = a - a_mean, b - b_mean
        s_c = F.embedding_bag(graph.index, b_c, mode="sum")  # (BN, C) b' over the neighbours
        var = ((a_c * (k * a_c + 2 * s_c)).sum(0) + degree @ (b_c * b_c)) / edges
        ctx.save_for_backward(a_c, b_c, s_c, degree)
        ctx.graph = graph
        return a_mean + b_mean, var.clamp_min(0.0)

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_mean: torch.Tensor | None, grad_var: torch.Tensor | None):
        a_c, b_c, s_c, degree = ctx.saved_tensors
        rows, k = ctx.graph.index.shape
        edges = rows * k
        grad_mean = torch.zeros_like(a_c[0]) if grad_mean is None else grad_mean
        w = (torch.zeros_like(a_c[0]) if grad_var is None else grad_var) * (2.0 / edges)
        members, offsets = ctx.graph.transposed
        t = F.embedding_bag(members, a_c, offsets, mode="sum")  # (BN, C) a' over T_j's points
        grad_a = (k * a_c + s_c).mul_(w).add_(grad_mean / rows)
        grad_b = (w * b_c).add_(grad_mean / edges).mul_(degree[:, None]).addcmul_(t, w)
        return grad_a, grad_b, None


class EdgeConv(FusedLayer):
    """EdgeConv on [x_i, x_j - x_i] with the graph of the input features (k neighbours).

    Its linear part W [x_i, x_j - x_i] = (W1 - W2) x_i + W2 x_j = a_i + b_j is applied per point
    before the gather: the same layer at a fraction of the work. Then batch norm over the
    edges, LeakyReLU (``slope``, 0.2; 0 is ReLU), max over the neighbours. Channels-last:
    (B, N, C) -> (B, N, C'). The fused form (module docstring) takes the max over neighbours
    first.
    """

    def __init__(self, cin: int, cout: int, k: int, slope: float = 0.2):
        super().__init__()
        self.k = k
        self.centre = nn.Linear(cin, cout, bias=False)  # W1 - W2
        self.neighbour = PointLinear(cin, cout, nn.LeakyReLU(slope))  # W2, then BN + act
        self.act = nn.LeakyReLU(slope)  # slope 0: ReLU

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
        a = centred_product(x, self.centre.weight * s[:, None], self.dtype).reshape(B * N, -1)
        b = centred_product(x, w_b, self.dtype).reshape(B * N, -1)  # (BN, C') each
        graph = NeighbourGraph(idx)
        mean_s, var = EdgeMoments.apply(a, b, graph) if self.neighbour.bn.training \
            else (None, None)
        scale, shift = _positive_affine(self.neighbour.bn, mean_s, var, B * N * self.k, s)
        return edge_layer(a, b, idx, scale, shift, self.act.negative_slope).view(B, N, -1)

