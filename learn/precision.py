"""The arithmetic of the networks' per-point products (``--precision fp32|bf16``).

``bf16`` takes the matrix products of the per-point layers, EdgeConv's and the pooled layer's
(nearly all of the FLOPs), in bfloat16 with float32 accumulation, and everything else in
float32: batch-norm statistics and the moments they come from, the kNN distances, the max and
its gradients, the regression head, the loss and the optimiser. The weights stay float32.

The products are taken on centred rows: W x = W (x - m) + W m, with m the batch mean of the
rows (over samples and points), the first term in bfloat16 and W m in float32. The identity
is exact, and it matters: training-mode batch norm subtracts the batch mean of W x per
channel, and where that mean is large against the spread (untrained features of small point
clouds), bfloat16's rounding of W x itself (2^-8 of its size) would be larger than what is
left after the subtraction. Rounded on centred rows, the error is relative to the spread.

float32 is the default and the tests' reference (tests/learn/test_precision.py bounds bf16
outputs and gradients against it); ``scripts/bench_train.py`` times both in one run.
"""

from __future__ import annotations

from typing import Literal

import torch
from torch.nn import functional as F

Precision = Literal["fp32", "bf16"]
DTYPES: dict[str, torch.dtype] = {"fp32": torch.float32, "bf16": torch.bfloat16}


def centred_product(x: torch.Tensor, weight: torch.Tensor, dtype: torch.dtype
                    ) -> torch.Tensor:
    """x W^T, (..., Cin) x (C, Cin) -> (..., C) float32, the product taken in ``dtype``:
    as it is for float32, on the centred rows plus W m (float32) otherwise."""
    if dtype == torch.float32:
        return F.linear(x, weight)
    mean = x.reshape(-1, x.shape[-1]).mean(0)
    return F.linear((x - mean).to(dtype), weight.to(dtype)).float() + weight @ mean


def centred(x: torch.Tensor, weight: torch.Tensor, dtype: torch.dtype
            ) -> tuple[torch.Tensor, torch.Tensor]:
    """(rows to multiply, in ``dtype``; (C,) float32 offset to add to their products): x and 0
    for float32, x - m and W m otherwise (for products taken elsewhere, e.g. in chunks)."""
    if dtype == torch.float32:
        return x, weight.new_zeros(weight.shape[0])
    mean = x.reshape(-1, x.shape[-1]).mean(0)
    return (x - mean).to(dtype), weight @ mean
