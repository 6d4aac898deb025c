"""Option values (sim/core/flags.py): "A:B" pairs and Literal modes, errors naming the flag."""

from typing import Literal

import pytest

from sim.core.errors import ConfigError
from sim.core.flags import check_choice, options_text, parse_pair

Mode = Literal["inframe", "trunc"]


def test_parse_pair_casts_and_names_the_flag():
    assert parse_pair("0.2:0.4", "--occlusion") == (0.2, 0.4)
    assert parse_pair("3:8", "--distractors", int) == (3, 8)
    with pytest.raises(ConfigError, match=r"^--occlusion: expected LO:HI \(two numbers\), "
                                          r"got '0\.2'$"):
        parse_pair("0.2", "--occlusion")
    with pytest.raises(ConfigError, match="--distractors: expected MIN:MAX"):
        parse_pair("3:x", "--distractors", int, "MIN:MAX (two integers)")


def test_check_choice_lists_the_choices():
    assert options_text(Mode) == "inframe or trunc"
    assert options_text(Literal["a", "b", "c"]) == "a, b or c"
    check_choice("--occlusion-variant", "trunc", Mode, ConfigError)
    with pytest.raises(ConfigError, match="^--occlusion-variant: expected inframe or trunc, "
                                          "got amodal$"):
        check_choice("--occlusion-variant", "amodal", Mode, ConfigError)
