"""studies/07_occlusion_mix/occlusion_gap.py: resting occluders against natural clutter at the
same O."""

import json
import subprocess

from eval.results import Score
from eval.samples import write_samples
from tests.helpers import study_command


def test_occlusion_gap_compares_resting_occluders_with_natural_clutter_at_the_same_o(tmp_path):
    def scores(rows):  # (group, occluder, O, error)
        return [Score("pn", f"f{i}", g, occ, "035_power_drill", o, True, e, e)
                for i, (g, occ, o, e) in enumerate(rows)]
    sweep = tmp_path / "sweep.csv"
    write_samples(sweep, scores([
        ("O=0.00", "none", 0.0, 1.0),       # level 0: not a level of the table
        ("O=0.20", "resting", 0.21, 4.0), ("O=0.20", "resting", 0.19, 6.0),
        ("O=0.20", "resting", 0.30, 100.0),  # outside 0.2 +- 0.05
        ("O=0.20", "none", 0.20, 50.0),      # natural clutter reached the level: not resting
        ("O=0.40", "resting", 0.40, 9.0)]))
    test = tmp_path / "test.csv"
    write_samples(test, scores([("", "", 0.22, 2.0), ("", "", 0.18, 3.0), ("", "", 0.41, 3.0),
                                ("", "", 0.9, 99.0)]))
    script = [*study_command("occlusion_gap")]
    out = subprocess.run([*script, "--pair", "pn", str(sweep), str(test), "--json",
                          str(tmp_path / "gap.json"), "--plot", str(tmp_path / "gap.png")],
                         capture_output=True, text=True, check=True)
    assert (tmp_path / "gap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| pn | 0.20 | 5.00 / 5.00 (2) | 2.50 / 2.50 (2) | +2.50 | 2.00 |" in out.stdout
    assert "| pn | 0.40 | 9.00 / 9.00 (1) | 3.00 / 3.00 (1) | +6.00 | 3.00 |" in out.stdout
    doc = json.loads((tmp_path / "gap.json").read_text())
    assert [(g["level"], g["sweep"]["n"], g["test"]["n"], g["ratio"]) for g in doc] == [
        (0.2, 2, 2, 2.0), (0.4, 1, 1, 3.0)]
    for bad, named in (([*script, "--pair", "pn", str(test), str(test)], str(test)),
                       ([*script, "--pair", "pn", str(sweep), str(tmp_path / "no.csv")], "no.csv"),
                       ([*script, "--pair", "pn", str(sweep), str(test), "--half-width", "0"],
                        "--half-width")):
        done = subprocess.run(bad, capture_output=True, text=True)
        assert done.returncode == 2 and done.stderr.startswith("occlusion_gap: "), done.stderr
        assert len(done.stderr.strip().splitlines()) == 1 and named in done.stderr
