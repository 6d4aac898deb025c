"""The published drill row of rotsim-occ-v1 reproduced: its 600 frames rendered from the
shipped scene files match the published poses and O, and the shipped PN scores what
docs/results/benchmark.json publishes (slow: its reduced twin renders one level,
tests/sim/bench/test_render.py)."""

from __future__ import annotations

import json

import pytest

from eval.cli import main as eval_main
from sim.bench.definition import benchmark
from sim.bench.render import check, render
from tests.helpers import ROOT

#: how far the means may move on another machine, where a pixel of depth more or less changes
#: which points are drawn for a segment (on the machine that published them: 0)
DEGREES = 0.3


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_the_drill_row_is_reproduced(tmp_path):
    bench = benchmark("rotsim-occ-v1")
    parts = bench.select("drill")
    render(bench, tmp_path / "occ", parts, workers=2)
    assert check(bench, tmp_path / "occ", parts) is None
    out = tmp_path / "report"
    assert eval_main(["--pretrained", "pn:drill", "--data",
                      str(tmp_path / "occ" / "035_power_drill"), "--out", str(out)]) == 0
    (scored,) = json.loads((out / "metrics.json").read_text())["methods"].values()
    published = json.loads((ROOT / "docs/results/benchmark.json").read_text())
    assert published["benchmark"] == bench.label()
    row = published["results"]["drill"]["pn_drill"]
    bins = {b["label"]: b for b in scored["rot_err_deg"]["paper_bins"]}
    assert (bins["low"]["n"], bins["moderate"]["n"]) == (row["n_low"], row["n_moderate"])
    for key, value in (("low", bins["low"]["mean"]), ("moderate", bins["moderate"]["mean"]),
                       ("all", scored["rot_err_deg"]["all"]["mean"])):
        assert abs(value - row[key]) <= DEGREES, key
