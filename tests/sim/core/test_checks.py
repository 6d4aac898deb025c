"""Shape checks (sim/core/checks.py): patterns with free and fixed axes, one-line errors."""

import numpy as np
import pytest
import torch

from sim.core.checks import check_shape, matches


@pytest.mark.parametrize("shape, pattern, expected", [
    ((4, 4), (4, 4), True), ((2, 4, 4), (None, 4, 4), True), ((4, 3), (4, 4), False),
    ((3,), (None, 3), False), ((5, 3), (None, 3), True), ((), (), True),
    ((2, 5, 3), (..., 3), True), ((3,), (..., 3), True), ((), (..., 3), False),
    ((2, 5, 4), (..., 3), False)])
def test_matches(shape, pattern, expected):
    assert matches(shape, pattern) is expected


@pytest.mark.parametrize("make", [np.zeros, torch.zeros])
def test_check_shape_names_the_argument_and_both_shapes(make):
    check_shape(make((7, 3)), "points", (None, 3))
    with pytest.raises(ValueError) as caught:
        check_shape(make((7, 2)), "points", (None, 3))
    assert str(caught.value) == "points: expected (*, 3), got (7, 2)"
    with pytest.raises(ValueError, match=r"^R: expected \(\.\.\., 3, 3\), got \(3,\)$"):
        check_shape(make((3,)), "R", (..., 3, 3))
