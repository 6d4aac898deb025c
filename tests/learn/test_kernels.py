"""learn/kernels.py: the C kernels against torch's (the fallback), and against plain formulas
worked out with dense tensors; the fallback when no compiler is found; the allocator policy of
learn/memory.py, by the page faults it saves. (The chunked max over the points and the
written-out moment gradients of learn/fused.py are tests/learn/test_fused.py's.)"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest
import torch

from learn import kernels


def graph_inputs(seed: int, samples: int = 3, n: int = 40, k: int = 7, channels: int = 24):
    """(a (R, C), b (R, C), index (R, k) flat kNN rows, scale > 0 (C,), shift (C,))."""
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(samples, n, 5, generator=g)
    index = (kernels.knn(x, k) + (torch.arange(samples) * n)[:, None, None]).reshape(-1, k)
    rows = samples * n
    a, b = torch.randn(rows, channels, generator=g), torch.randn(rows, channels, generator=g)
    scale = torch.rand(channels, generator=g) + 0.2
    return a, b, index, scale, torch.randn(channels, generator=g)


def dense_edge_layer(a, b, index, scale, shift, slope):
    """The definition with the (R, k, C) gathered tensor formed."""
    top = b[index].max(dim=1).values
    return torch.nn.functional.leaky_relu((a + top) * scale + shift, slope)


@pytest.mark.parametrize("slope", [0.2, 0.0])  # 0: ReLU (the TensorFlow DGCNN's)
def test_edge_layer_equals_the_dense_definition_with_gradients(backend, slope):
    a, b, index, scale, shift = graph_inputs(0)
    weights = torch.randn(a.shape)
    grads = []
    for form in (kernels.edge_layer, dense_edge_layer):
        leaves = [t.clone().requires_grad_(True) for t in (a, b, scale, shift)]
        y = form(leaves[0], leaves[1], index, leaves[2], leaves[3], slope)
        (y * weights).sum().backward()
        grads.append((y.detach(), [t.grad for t in leaves]))
    (y_kernel, g_kernel), (y_dense, g_dense) = grads
    torch.testing.assert_close(y_kernel, y_dense, atol=1e-6, rtol=1e-6)
    for name, got, want in zip(("base", "b", "scale", "shift"), g_kernel, g_dense):
        torch.testing.assert_close(got, want, atol=1e-4, rtol=1e-5, msg=name)
    with torch.no_grad():  # eval mode: no arg-max rows kept, same values
        torch.testing.assert_close(kernels.edge_layer(a, b, index, scale, shift, slope),
                                   y_dense, atol=1e-6, rtol=1e-6)


def test_edge_layer_sends_the_gradient_to_the_first_of_equal_maxima():
    """Two neighbours with equal values (duplicate points): the whole gradient goes to one
    row, as the direct form's max does; not split, not doubled."""
    b = torch.tensor([[1.0], [3.0], [3.0]], requires_grad=True)
    index = torch.tensor([[0, 1, 2]])
    try:
        kernels._library()
    except OSError as exc:
        pytest.skip(f"no C kernels here: {exc}")
    kernels.set_backend("c")
    try:
        y = kernels.edge_layer(torch.zeros(1, 1), b, index, torch.ones(1), torch.zeros(1), 0.2)
    finally:
        kernels.set_backend("auto")
    y.sum().backward()
    assert y.item() == 3.0
    assert b.grad.flatten().tolist() == [0.0, 1.0, 0.0]


def test_at_a_zero_pre_activation_the_gradient_takes_the_slope(backend):
    """As torch's leaky_relu (and so the direct form): y = 0 passes slope x the gradient."""
    base, b = torch.zeros(2, 3, requires_grad=True), torch.zeros(2, 3, requires_grad=True)
    index = torch.tensor([[0, 1], [1, 0]])
    y = kernels.edge_layer(base, b, index, torch.ones(3), torch.zeros(3), 0.2)
    y.sum().backward()
    assert (y == 0).all()
    assert torch.allclose(base.grad, torch.full((2, 3), 0.2))
    assert torch.allclose(b.grad.sum(0), torch.full((3,), 0.4))  # each row's max is one of them


def test_edge_layer_refuses_bad_slopes_shapes_and_rows():
    a, b, index, scale, shift = graph_inputs(1)
    with pytest.raises(ValueError, match="slope must be >= 0"):
        kernels.edge_layer(a, b, index, scale, shift, -0.1)
    with pytest.raises(ValueError, match=r"expected base \(R, C\)"):
        kernels.edge_layer(a, b[:, :-1], index, scale, shift, 0.2)
    with pytest.raises(ValueError, match=r"rows must be in \[0, 120\), got 0..120"):
        kernels.edge_layer(a, b, index.clone().fill_(0).index_fill_(1, torch.tensor([0]), 120),
                           scale, shift, 0.2)
    with pytest.raises(ValueError, match="targets: rows must be in"):
        kernels.bags_by_row(torch.tensor([0, 3]), 3)
    with pytest.raises(ValueError, match=r"expected targets \(E,\)"):
        kernels.bags_by_row(torch.tensor([[0, 1]]), 3)
    with pytest.raises(ValueError, match=r"index \(R, k >= 1\)"):
        kernels.edge_layer(a, b, index[:, :0], scale, shift, 0.2)
    with pytest.raises(ValueError, match=r"expected \(B, N, C\)"):
        kernels.knn(torch.randn(5, 3), 2)


@pytest.mark.parametrize("shape", [(1, 12, 3), (4, 33, 7), (2, 64, 130)])
def test_knn_equals_the_sorted_distances(backend, shape):
    g = torch.Generator().manual_seed(sum(shape))
    x = torch.randn(*shape, generator=g)
    k = 6
    got = kernels.knn(x, k)
    assert got.shape == (*shape[:2], k) and got.dtype == torch.int64
    dist = torch.cdist(x.double(), x.double())  # float64, another formula
    expected = dist.argsort(dim=-1)[..., :k]
    torch.testing.assert_close(dist.gather(-1, got), dist.gather(-1, expected),
                               atol=1e-5, rtol=0)  # the same distances, nearest first
    assert (got[..., 0] == torch.arange(shape[1])).all()  # each point is its own nearest


def test_knn_refuses_more_neighbours_than_points():
    with pytest.raises(ValueError, match="k must be in 1..5"):
        kernels.knn(torch.randn(2, 5, 3), 6)


def test_knn_outside_the_c_kernel_takes_torch():
    """float64 and non-contiguous inputs (and k > 64) go to torch: the same neighbours, as
    distances (a near tie may swap two of them)."""
    x = torch.randn(2, 80, 4, dtype=torch.float64, generator=torch.Generator().manual_seed(7))
    dist = torch.cdist(x, x)
    expected = dist.gather(-1, kernels.knn(x.float(), 5))
    strided = x.float().transpose(0, 1).contiguous().transpose(0, 1)
    assert not strided.is_contiguous()
    for got in (kernels.knn(x, 5), kernels.knn(strided, 5)):
        torch.testing.assert_close(dist.gather(-1, got), expected, atol=1e-5, rtol=0)
    assert kernels.knn(x.float(), 70).shape == (2, 80, 70)


def test_bags_by_row_hold_each_entry_once_in_its_row(backend):
    targets = torch.tensor([3, 0, 3, 1, 3, 0, 5])
    order, offsets = kernels.bags_by_row(targets, 6)
    assert offsets.tolist() == [0, 2, 3, 3, 6, 6]  # rows 2 and 4 are empty
    ends = offsets.tolist()[1:] + [len(targets)]
    for row, (start, end) in enumerate(zip(offsets.tolist(), ends)):
        assert sorted(order[start:end].tolist()) == [i for i, t in enumerate(targets) if t == row]


def test_without_a_compiler_torch_is_used_with_one_warning(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))
    kernels.reset_library()
    try:
        x = torch.randn(2, 30, 3)
        with pytest.warns(UserWarning, match="no C compiler"):
            first = kernels.knn(x, 4)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the second call is silent
            second = kernels.knn(x, 4)
        assert torch.equal(first, second)
        kernels.set_backend("c")
        with pytest.raises(OSError, match="no C compiler"):
            kernels.knn(x, 4)
    finally:
        kernels.set_backend("auto")
        kernels.reset_library()


def test_a_compiler_that_fails_is_tried_once(tmp_path, monkeypatch):
    """A cc that exists but fails: one attempt and one warning for the process, not one
    compile a kernel call."""
    calls = tmp_path / "calls"
    compiler = tmp_path / "failing-cc"
    compiler.write_text(f"#!/bin/sh\necho x >> {calls}\necho 'fatal: no headers' >&2\nexit 1\n")
    compiler.chmod(0o755)
    monkeypatch.setenv("CC", str(compiler))
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))
    kernels.reset_library()
    try:
        x = torch.randn(2, 30, 3)
        with pytest.warns(UserWarning, match="failing-cc failed on kernels.c: fatal: no headers"):
            kernels.knn(x, 4)
        kernels.knn(x, 4)
        kernels.bags_by_row(torch.tensor([1, 0]), 2)
        assert calls.read_text().count("x") == 1
        assert not list((tmp_path / "cache" / "kernels").iterdir())  # no partial file left
    finally:
        kernels.reset_library()


def test_an_unknown_backend_is_refused():
    with pytest.raises(ValueError, match="ROTSIM_KERNELS: expected one of auto, c, torch"):
        kernels.set_backend("fast")


def test_the_library_is_compiled_into_the_cache_once(tmp_path, monkeypatch):
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path))
    kernels.reset_library()
    try:
        kernels._library()
        built = list((tmp_path / "kernels").glob("kernels-*.so"))
        assert len(built) == 1
        stamp = built[0].stat().st_mtime_ns
        kernels.reset_library()
        kernels._library()  # a new process would load it, not compile again
        assert built[0].stat().st_mtime_ns == stamp
        assert list((tmp_path / "kernels").iterdir()) == built  # no partial files left
    finally:
        kernels.reset_library()


def test_keep_freed_memory_saves_the_page_faults_of_the_next_steps():
    """In a fresh process, steps that allocate tensors of 4 to 128 MB (kept, then freed in
    reverse, as a training step's activations are): under glibc's default policy every step
    faults its pages in again; with learn.memory's, the steps after the first few reuse the
    freed heap: at most a 64 MB block's pages now and then (seen: none, or 16,384 every other
    step), against all 89,000 a step."""
    thp = Path("/sys/kernel/mm/transparent_hugepage/enabled")
    if thp.exists() and "[always]" in thp.read_text():
        pytest.skip("transparent huge pages always on: glibc's default faults 2 MB at a time")
    script = textwrap.dedent("""
        import resource, sys, torch
        from learn.memory import keep_freed_memory
        if sys.argv[1] == "keep":
            assert keep_freed_memory()
        def faults():
            return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        counts = [0] * 10
        for step in range(10):
            before = faults()
            kept = [torch.ones(n << 18) for n in (40, 64, 4, 40, 128, 8, 64)]  # MB
            while kept:
                kept.pop()
            counts[step] = faults() - before
        print(sum(counts[5:]))
    """)
    faults = {}
    for mode in ("default", "keep"):
        done = subprocess.run([sys.executable, "-c", script, mode], capture_output=True,
                              text=True, check=True)
        faults[mode] = int(done.stdout.split()[-1])
    assert faults["default"] > 5 * 80_000  # 348 MB a step: 89,000 pages of 4 KiB
    assert faults["keep"] < 0.15 * faults["default"], faults


@pytest.mark.parametrize("variable, value, expected", [
    ("ROTSIM_KERNELS", "fast", "ROTSIM_KERNELS: expected one of auto, c, torch, got 'fast'"),
    ("ROTSIM_KEEP_FREED_MEMORY", "yes", "ROTSIM_KEEP_FREED_MEMORY: expected 0 or 1, got 'yes'"),
])
def test_a_bad_environment_value_is_a_one_line_error_of_learn_train(tmp_path, variable, value,
                                                                     expected, drill80):
    env = {**os.environ, variable: value}
    done = subprocess.run([sys.executable, "-m", "learn.cli", "--data", str(drill80),
                           "--object", "drill", "--arch", "dg", "--width", "0.25", "--epochs",
                           "1", "--batch-size", "16", "--out", str(tmp_path / "run")],
                          capture_output=True, text=True, env=env)
    assert done.returncode == 2, done.stderr[-1500:]
    assert expected in done.stderr and "Traceback" not in done.stderr
