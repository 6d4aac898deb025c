"""scripts/bench_realism.py on the shipped real frames: the tables, the JSON, the order of the
models' agreement with the real sensor (none < edge-dropout < structured-light), the edge
profile's sides and the noise's grain."""

import json
import sys

from tests.helpers import script_main


def test_the_models_are_ranked_against_the_real_frames(tmp_path, monkeypatch, capsys):
    out = tmp_path / "realism.json"
    monkeypatch.setattr(sys, "argv", ["bench_realism", "--seeds", "1", "--json", str(out)])
    script_main("bench_realism")()
    result = json.loads(out.read_text())
    iou = {m: result[m]["missing_iou"] for m in ("none", "edge-dropout", "structured-light")}
    assert iou["none"] == 0.0 < iou["edge-dropout"] < iou["structured-light"]
    assert result["none"]["median_band_px"] is None  # no model, no missing depth
    real, ours = result["real"]["median_band_px"], result["structured-light"]["median_band_px"]
    assert 5 <= real <= 12 and 0.67 <= ours / real <= 1.5
    assert result["edge-dropout"]["median_band_px"] < real  # the old model's thin outlines
    table = capsys.readouterr().out
    assert "| structured-light | " in table and "goal >= 2" in table
    # the real frames lose the near surface's right border (near surface on the left) far more
    # than its left one, and structured-light drops it too
    offsets = result["real"]["edge_profile"]["offsets"]
    near = offsets.index(-2)
    real, sl = result["real"]["edge_profile"], result["structured-light"]["edge_profile"]
    assert real["near_left"][near] > 2 * real["near_right"][near]
    assert sl["near_left"][near] > 0.9 and "| real | left | " in table
    # correlated errors: the real ones and structured-light's, not edge-dropout's pixel draws
    corr = {m: result[m]["residual_correlation"]["1 px"] for m in ("real", "edge-dropout",
                                                                   "structured-light")}
    assert corr["real"] > 0.5 and corr["structured-light"] > 0.4 > abs(corr["edge-dropout"])
    assert result["structured_light_params"]["version"] == 2
