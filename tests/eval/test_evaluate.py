"""eval-run end to end: scoring a model of the built-in on scenes of a registered scan, and the
--object and --out defaults."""

from __future__ import annotations

import json

from eval.cli import main as eval_main
from tests.helpers import ROOT


def test_a_registered_scan_is_scored_only_with_its_registration(tiny_runs, scan_scenes,
                                                                 tmp_path, capsys):
    reg, data = scan_scenes
    args = ["--checkpoint", str(tiny_runs["pn"]), "--data", str(data), "--object", "drill"]
    assert eval_main([*args, "--out", str(tmp_path / "a")]) == 2
    assert "object frame" in capsys.readouterr().err
    assert eval_main([*args, "--registration", str(reg), "--out", str(tmp_path / "b")]) == 0
    metrics = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert metrics["object"]["points_hash"] == json.loads(reg.read_text())[
        "registered_points_hash"]
    wrong = json.loads(reg.read_text())
    wrong["builtin_points_hash"] = "0" * 64
    bad = tmp_path / "wrong.json"
    bad.write_text(json.dumps(wrong))
    assert eval_main([*args, "--registration", str(bad), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("eval-run: error: --registration")
    assert eval_main([*args, "--registration", str(tmp_path), "--out", str(tmp_path / "d")]) == 2
    assert "expected the registration.json" in capsys.readouterr().err
    assert not any((tmp_path / d).exists() for d in "acd")


def test_object_and_report_folder_default_to_the_models_and_the_test_set(
        tiny_runs, drill80, tmp_path, monkeypatch, capsys):
    """Without --object the test object is the one the models were trained on (they must
    agree); without --out the report goes into reports/NAME, NAME the test set's folder, and
    a second run there is refused rather than replacing the first report."""
    monkeypatch.chdir(tmp_path)
    run = ["--checkpoint", str(tiny_runs["pn"]), "--data", str(drill80)]
    assert eval_main(run) == 0
    report = tmp_path / "reports" / drill80.name / "metrics.json"
    metrics = json.loads(report.read_text())
    assert metrics["object"]["name"] == "035_power_drill"
    before = report.stat().st_mtime_ns
    capsys.readouterr()
    assert eval_main(run) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"eval-run: error: --out: reports/{drill80.name} already holds a report; "
                   f"give --out reports/{drill80.name} to replace it, or another folder")
    assert report.stat().st_mtime_ns == before
    assert eval_main([*run, "--out", f"reports/{drill80.name}"]) == 0  # asked for: replaced
    assert report.stat().st_mtime_ns != before
    assert eval_main(["--checkpoint", str(tiny_runs["pn"]), "--checkpoint",
                      str(ROOT / "weights/pn_banana.pt"), "--data", str(drill80)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("eval-run: error: --object: required when the models were trained on "
                   "different objects (011_banana, 035_power_drill)")
