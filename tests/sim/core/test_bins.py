"""The occlusion bins (sim/core/bins.py): exact edges and clipping, worked by hand."""

import numpy as np

from sim.core.bins import OCCLUSION_EDGES, clip_occlusion


def test_edges_are_exact_tenths():
    assert OCCLUSION_EDGES.tolist() == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    assert OCCLUSION_EDGES[3] == 0.3  # not 0.30000000000000004: bins lo <= O < hi hold


def test_clip_counts_what_was_outside():
    clipped, outside = clip_occlusion(np.array([-0.02, 0.0, 0.5, 1.0, 1.0000001]))
    assert clipped.tolist() == [0.0, 0.0, 0.5, 1.0, 1.0]
    assert outside == 2
    assert clip_occlusion([])[1] == 0
