"""One colour per method kind in every plot (eval/report.py method_colours), whatever the
order the methods come in: the 80,000-frame plots once gave PN and DG each other's."""

from eval.report import method_colours


def test_pn_and_dg_keep_their_colours_in_any_order():
    assert method_colours(["dg80k", "pn80k"]) == {"dg80k": "C1", "pn80k": "C0"}
    assert method_colours(["pn", "dg"]) == {"pn": "C0", "dg": "C1"}
    assert method_colours(["PN_drill", "PoseCNN", "PoseCNN+ICP"]) == {
        "PN_drill": "C0", "PoseCNN": "C2", "PoseCNN+ICP": "C3"}


def test_other_methods_take_the_next_colours():
    assert method_colours(["baseline", "pn", "other"]) == {"baseline": "C4", "pn": "C0",
                                                           "other": "C5"}
    # a second run of a kind is told apart from the first
    assert method_colours(["pn", "pn80k", "dg"]) == {"pn": "C0", "pn80k": "C4", "dg": "C1"}
