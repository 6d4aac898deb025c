"""studies/16_occ_v1_baselines/baselines.py: which models it scores, the figures it reads from
a report, and its refusal of a folder that is not a render of the benchmark."""

import subprocess

from tests.helpers import ROOT, study_command, study_module


def baselines():
    return study_module("baselines")


def test_the_shipped_models_of_an_object_leave_out_the_scans():
    from eval.table1 import read_table

    script = baselines()
    table = read_table(ROOT / "docs/results/table1.json")
    drill = [stem for stem, _, _ in script.shipped_models(table, "drill")]
    assert {"pn_drill", "dg_drill", "pn_drill_sl"} <= set(drill)
    assert "pn_drill_scan_sl" not in drill and len(drill) == len(set(drill))
    assert {stem for stem, _, _ in script.shipped_models(table, "clamp")} >= {"pn_clamp_sym"}


def test_a_methods_figures_come_from_its_report():
    script = baselines()
    fine = [{"label": "0.0-0.1", "n": 3, "mean": 2.0}, {"label": "0.1-0.2", "n": 0,
                                                         "mean": float("nan")}]
    metrics = {"methods": {"pn_drill": {
        "rot_err_deg": {"paper_bins": [{"label": "low", "mean": 2.5, "n": 4},
                                       {"label": "moderate", "mean": 9.0, "n": 6}],
                        "all": {"mean": 6.4, "median": 5.0}, "fine_bins": fine},
        "bop": {"ar": 0.9}}}}
    s = script.summary(metrics, script.label_of(metrics, "pn_drill"))
    assert (s["low"], s["moderate"], s["all"], s["ar"]) == (2.5, 9.0, 6.4, 0.9)
    assert s["curve"][0] == ["0.0-0.1", 3, 2.0]
    table = script.markdown("x@1", {"drill": {"pn_drill": s}})
    assert "| drill | pn_drill | 2.5 | 9.0 | 6.4 | - | 0.900 |" in table


def test_a_folder_that_is_not_a_render_is_refused(tmp_path):
    run = subprocess.run([*study_command("baselines"), "--bench", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode != 0 and "is not a render of rotsim-occ-v1@" in run.stderr
