"""DG's gather kernels, in C on the CPU, with torch's kernels as the fallback: EdgeConv's
max over each point's neighbours with its batch norm and LeakyReLU in the same pass (and the
backward of the three), the kNN, and the sort into bags that the written-out backward passes
of learn/fused.py use.

learn/kernels.c is compiled at first use with the system C compiler (``$CC``, else ``cc``;
-O3 -march=native, pthreads) into ``$ROTSIM_CACHE/kernels`` (default ~/.cache/rotsim), keyed
by the source, the flags and the CPU. Without a compiler the torch kernels are used, with one
warning (a failed compile is not tried again in that process). ``ROTSIM_KERNELS`` picks the
backend: ``auto`` (the default: C where it compiles), ``c`` (a missing compiler is an error)
or ``torch``; another value is a ConfigError (``check_backend``, and at any kernel call). The
C path takes contiguous float32 CPU tensors (and k <= 64 for the kNN); anything else (CUDA,
other dtypes) goes to torch under every backend. The two agree to float rounding
(tests/learn/test_kernels.py and tests/learn/test_fused.py check them against each other
and against dense formulas); among equal values C takes the first, torch its own choice.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from functools import cache
from pathlib import Path

import torch
from torch.nn import functional as F

from sim.core.errors import ConfigError

BACKENDS = ("auto", "c", "torch")
MAX_K = 64  # learn/kernels.c's nearest_k keeps the k best on the stack
SOURCE = Path(__file__).with_name("kernels.c")
FLAGS = ("-O3", "-march=native", "-shared", "-fPIC", "-pthread")

_backend = os.environ.get("ROTSIM_KERNELS", "auto")


def set_backend(name: str) -> None:
    """Choose ``auto``, ``c`` or ``torch`` for the rest of the process (tests, benchmarks)."""
    global _backend
    _backend = _checked(name)


def check_backend() -> str:
    """The backend ``ROTSIM_KERNELS`` chose; ConfigError for another value. learn-train and
    eval-run call it before they start anything (DataLoader workers alive at an error's exit
    would print their own tracebacks)."""
    return _checked(_backend)


def _checked(name: str) -> str:
    if name not in BACKENDS:
        raise ConfigError(f"ROTSIM_KERNELS: expected one of {', '.join(BACKENDS)}, "
                          f"got {name!r}")
    return name


def _cpu_key() -> str:
    """The CPU's model and flags (what -march=native compiles for)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return os.uname().machine
    return "".join(sorted({line for line in lines if line.startswith(("model name", "flags"))}))


_failure: OSError | None = None  # why the library cannot be had, once found (not retried)


def _library() -> ctypes.CDLL:
    """learn/kernels.c compiled (once per source, flags and CPU) and loaded; OSError if it
    cannot be, raised again on every later call without trying again."""
    global _failure
    if _failure is not None:
        raise _failure
    try:
        return _loaded()
    except OSError as error:
        _failure = error
        raise


def reset_library() -> None:
    """Forget the loaded library and any failure (tests that change $CC or $ROTSIM_CACHE)."""
    global _failure
    _failure = None
    _loaded.cache_clear()
    _warn_once.cache_clear()


@cache
def _loaded() -> ctypes.CDLL:
    compiler = shutil.which(os.environ.get("CC", "cc"))
    if compiler is None:
        raise OSError(f"no C compiler ({os.environ.get('CC', 'cc')}) on PATH")
    source = SOURCE.read_bytes()
    key = hashlib.sha256(b"\0".join([source, " ".join(FLAGS).encode(), compiler.encode(),
                                     _cpu_key().encode()])).hexdigest()[:16]
    folder = Path(os.environ.get("ROTSIM_CACHE", Path.home() / ".cache" / "rotsim")) / "kernels"
    library = folder / f"kernels-{key}.so"
    if not library.exists():
        _compile(compiler, library)
    try:
        lib = ctypes.CDLL(str(library))
    except OSError:  # a damaged file in the cache: built again, once
        library.unlink(missing_ok=True)
        _compile(compiler, library)
        lib = ctypes.CDLL(str(library))
    i64, ptr = ctypes.c_int64, ctypes.c_void_p
    f32, threads = ctypes.c_float, ctypes.c_int
    lib.edge_layer.argtypes = [ptr, ptr, ptr, i64, i64, i64, ptr, ptr, f32, ptr, ptr, ptr,
                               threads]
    lib.edge_layer_backward.argtypes = [ptr, ptr, ptr, ptr, ptr, i64, i64, f32, ptr, ptr, ptr,
                                        ptr, threads]
    lib.nearest_k.argtypes = [ptr, ptr, i64, i64, i64, ptr, threads]
    lib.bags_by_row.argtypes = [ptr, i64, i64, ptr, ptr]
    for function in (lib.edge_layer, lib.edge_layer_backward, lib.nearest_k, lib.bags_by_row):
        function.restype = None
    return lib


def _compile(compiler: str, library: Path) -> None:
    """learn/kernels.c -> ``library``, written whole or not at all (concurrent processes)."""
    library.parent.mkdir(parents=True, exist_ok=True)
    fd, partial = tempfile.mkstemp(suffix=".so", dir=library.parent)
    os.close(fd)
    try:
        done = subprocess.run([compiler, *FLAGS, str(SOURCE), "-o", partial],
                              capture_output=True, text=True)
        if done.returncode != 0:
            raise OSError(f"{compiler} failed on {SOURCE.name}: {done.stderr.strip()[-300:]}")
        os.replace(partial, library)
    finally:
        Path(partial).unlink(missing_ok=True)


def _c_library(floats: tuple[torch.Tensor, ...], indices: tuple[torch.Tensor, ...] = ()
               ) -> ctypes.CDLL | None:
    """The C library where the backend and the tensors allow it (contiguous CPU tensors,
    float32 values and int64 indices), else None (use torch)."""
    if check_backend() == "torch":
        return None
    tensors = floats + indices
    if not (all(t.device.type == "cpu" and t.is_contiguous() for t in tensors)
            and all(t.dtype == torch.float32 for t in floats)
            and all(t.dtype == torch.int64 for t in indices)):
        return None
    try:
        return _library()
    except OSError as error:
        if _backend == "c":
            raise
        _warn_once(str(error))
        return None


@cache
def _warn_once(reason: str) -> None:
    warnings.warn(f"learn.kernels: {reason}; using torch's kernels (slower)", stacklevel=3)


def _check_rows(index: torch.Tensor, rows: int, name: str) -> None:
    """Indices into ``rows`` rows (the C kernels read and write through them unchecked)."""
    if index.numel() and not (0 <= int(index.min()) and int(index.max()) < rows):
        raise ValueError(f"{name}: rows must be in [0, {rows}), got "
                         f"{int(index.min())}..{int(index.max())}")


def _edge_forward(base, b, index, scale, shift, slope: float, train: bool):
    """learn/kernels.c's edge_layer: (out, base + top, arg-max rows), the last two only if
    ``train``."""
    rows, k = index.shape
    out = b.new_empty(rows, b.shape[1])
    t = torch.empty_like(out) if train else None
    arg = torch.empty(out.shape, dtype=torch.int64) if train else None
    _library().edge_layer(base.data_ptr(), b.data_ptr(), index.data_ptr(), rows, k,
                          b.shape[1], scale.data_ptr(), shift.data_ptr(), slope, out.data_ptr(),
                          t.data_ptr() if train else None, arg.data_ptr() if train else None,
                          torch.get_num_threads())
    return out, t, arg


class _EdgeLayer(torch.autograd.Function):
    """edge_layer in C, forward and backward (learn/kernels.c)."""

    @staticmethod
    def forward(ctx, base, b, index, scale, shift, slope: float):
        out, t, arg = _edge_forward(base, b, index, scale, shift, slope, train=True)
        ctx.save_for_backward(out, t, arg, scale)
        ctx.slope, ctx.rows_b = slope, b.shape[0]
        return out

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad):
        out, t, arg, scale = ctx.saved_tensors
        grad = grad.contiguous()
        rows, channels = out.shape
        grad_base = torch.empty_like(out)
        grad_b = out.new_zeros(ctx.rows_b, channels)
        sums = torch.zeros(2, channels, dtype=torch.float64)  # scale's, shift's
        _library().edge_layer_backward(
            grad.data_ptr(), out.data_ptr(), t.data_ptr(), arg.data_ptr(), scale.data_ptr(),
            rows, channels, ctx.slope, grad_base.data_ptr(), grad_b.data_ptr(),
            sums[0].data_ptr(), sums[1].data_ptr(), torch.get_num_threads())
        grad_scale, grad_shift = sums.to(out.dtype)
        return grad_base, grad_b, None, grad_scale, grad_shift, None


def edge_layer(base: torch.Tensor, b: torch.Tensor, index: torch.Tensor, scale: torch.Tensor,
               shift: torch.Tensor, slope: float) -> torch.Tensor:
    """(R, C): LeakyReLU_slope(scale * (base + top) + shift), with top[i, c] the max over j of
    b[index[i, j], c], for base (R, C), b (M, C), index (R, k) int64 rows of b, scale and
    shift (C,): an EdgeConv's output with the max over its neighbours taken before batch norm
    and the activation (learn/fused.py). Differentiable in base, b, scale and shift; the C
    kernels form no (R, C) intermediate but the output (and, for the backward, the arg-max
    rows and base + top)."""
    if slope < 0:  # a negative slope is not monotone: the max would not commute with it
        raise ValueError(f"edge_layer: the LeakyReLU slope must be >= 0, got {slope}")
    if base.ndim != 2 or b.ndim != 2 or index.ndim != 2 or b.shape[1] != base.shape[1] \
            or index.shape[0] != base.shape[0] or index.shape[1] < 1 \
            or scale.shape != base.shape[1:] or shift.shape != base.shape[1:]:
        raise ValueError(f"edge_layer: expected base (R, C), b (M, C), index (R, k >= 1), scale "
                         f"and shift (C,); got {tuple(base.shape)}, {tuple(b.shape)}, "
                         f"{tuple(index.shape)}, {tuple(scale.shape)}, {tuple(shift.shape)}")
    _check_rows(index, b.shape[0], "edge_layer: index")
    if _c_library((base, b, scale, shift), (index,)) is None:
        top = F.embedding_bag(index, b, mode="max")
        return F.leaky_relu((base + top) * scale + shift, slope)
    if torch.is_grad_enabled() and any(t.requires_grad for t in (base, b, scale, shift)):
        return _EdgeLayer.apply(base, b, index, scale, shift, slope)
    return _edge_forward(base, b, index, scale, shift, slope, train=False)[0]


def knn(x: torch.Tensor, k: int) -> torch.Tensor:
    """(B, N, C) features -> (B, N, k) int64 indices of each point's k nearest points of its
    sample (itself included), nearest first. Ranked by |x_j|^2 - 2 x_i . x_j, the squared
    distance less |x_i|^2, which is the same for every j of a row; C: one ``bmm`` and
    nearest_k on its (B, N, N) products (no distance matrix written); torch: ``baddbmm`` and
    ``topk``."""
    if x.ndim != 3:
        raise ValueError(f"knn: expected (B, N, C) features, got shape {tuple(x.shape)}")
    B, N, _ = x.shape
    if not 0 < k <= N:
        raise ValueError(f"knn: k must be in 1..{N} (the points per sample), got {k}")
    squares = (x * x).sum(-1)
    lib = _c_library((x,)) if k <= MAX_K else None
    if lib is None:
        dist = torch.baddbmm(squares[:, None, :], x, x.transpose(1, 2), alpha=-2)
        return dist.topk(k, dim=-1, largest=False).indices
    dots = torch.bmm(x, x.transpose(1, 2))
    out = torch.empty(B, N, k, dtype=torch.int64)
    lib.nearest_k(dots.data_ptr(), squares.data_ptr(), B * N, N, k, out.data_ptr(),
                  torch.get_num_threads())
    return out


def bags_by_row(targets: torch.Tensor, rows: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Group the entries of ``targets`` (E,) int64, each a row in [0, rows), by that row, as
    bags for ``embedding_bag``: (order (E,), the entries sorted by row; offsets (rows,), where
    each row's bag starts in ``order``; an empty bag sums to 0). C: a stable counting sort;
    torch: ``sort`` and ``searchsorted``."""
    if targets.ndim != 1:
        raise ValueError(f"bags_by_row: expected targets (E,), got shape {tuple(targets.shape)}")
    _check_rows(targets, rows, "bags_by_row: targets")
    lib = _c_library((), (targets,))
    if lib is None:
        keys, order = targets.sort()
        return order, torch.searchsorted(keys, torch.arange(rows, device=targets.device))
    order = torch.empty_like(targets)
    offsets = torch.empty(rows, dtype=torch.int64)
    lib.bags_by_row(targets.data_ptr(), targets.numel(), rows, order.data_ptr(),
                    offsets.data_ptr())
    return order, offsets
