"""studies/12_sensor_fit/sweep.py: each setting reaches the realism benchmark's model, and the
near surface's drops are what lift its agreement with the real frames."""

from tests.helpers import study_module


def test_a_setting_is_the_benchmarks_model_and_the_near_drops_raise_the_iou(tmp_path):
    sweep = study_module("sweep")
    without = sweep.score({"near_px": 0, "edge_px": 3}, 1, tmp_path)
    default = sweep.score({}, 1, tmp_path)
    assert without["structured_light_params"]["near_px"] == 0
    assert without["structured_light_params"]["edge_px"] == 3
    assert default["structured_light_params"]["near_px"] == 8
    iou = {name: r["structured-light"]["missing_iou"] for name, r in
           (("without", without), ("default", default))}
    assert iou["without"] < iou["default"]
    assert default["goals"]["iou_ratio_new_over_old"] >= 2
