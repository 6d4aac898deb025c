"""scripts/plot_run.py: a run's learning curve tabled from its metrics.csv, a checkpoint or a
weights file."""

import subprocess
import sys

from tests.helpers import ROOT, script_main


def test_plot_run_tables_a_runs_epochs_cumulatively(tmp_path):
    run = tmp_path / "pn"
    run.mkdir()
    (run / "metrics.csv").write_text(
        "epoch,samples,train_loss_deg,val_error_deg,val_sym_error_deg,samples_per_s,seconds\n"
        "1,100,90.0,100.0,100.0,50.0,2.0\n2,100,45.04,60.0,60.0,25.0,4.0\n")
    out = subprocess.run([sys.executable, str(ROOT / "scripts/plot_run.py"), str(run), "--out",
                          str(tmp_path / "c.png")], capture_output=True, text=True, check=True)
    assert "| 2 | 200 | 45.0 | 60.0 | 25 | 0.1 |" in out.stdout.splitlines()
    assert (tmp_path / "c.png").stat().st_size > 0


def test_plot_run_reads_the_history_a_checkpoint_or_weights_file_records(tmp_path, capsys):
    """A learn-train checkpoint's history and a shipped weights file's (its run's 15 epochs
    of 140 steps of 128 segments) are tabled like a run folder's metrics.csv, the
    symmetry-aware validation error in a column of its own where it differs; a file that is
    not ours, or records no epoch, is a one-line error naming it."""
    from learn.checkpoint import save_checkpoint

    epoch = {"epoch": 1, "samples": 100, "train_loss_deg": 90.0, "val_error_deg": 100.0,
             "val_sym_error_deg": 100.0, "samples_per_s": 50.0, "seconds": 2.0}
    save_checkpoint(tmp_path / "last.pt", {"history": [
        epoch, {**epoch, "epoch": 2, "train_loss_deg": 45.04, "val_sym_error_deg": 20.0}]})
    shipped = ROOT / "weights/pn_drill.pt"
    main = script_main("plot_run")
    assert main([str(tmp_path / "last.pt"), str(shipped), "--out", str(tmp_path / "c.png")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "| 2 | 200 | 45.0 | 100.0 | 20.0 | 50 | 0.1 |" in lines
    assert lines[lines.index("pn_drill:") + 2] == ("| epoch | samples seen | train loss (deg) | "
                                                   "val error (deg) | samples/s | minutes |")
    assert [line.split(" | ")[1] for line in lines if line.startswith("| 15 |")] == ["268,800"]
    bad = tmp_path / "notes.pt"
    bad.write_text("not a checkpoint")
    save_checkpoint(tmp_path / "empty.pt", {})
    for path, why in ((bad, "not a readable checkpoint, truncated or damaged (UnpicklingError)"),
                      (tmp_path / "empty.pt", "records no epoch (not a learn-train checkpoint "
                                              "or weights file)")):
        assert main([str(path), "--out", str(tmp_path / "d.png")]) == 2
        assert capsys.readouterr().err.strip() == f"plot_run: RUN {path}: {why}"
    assert not (tmp_path / "d.png").exists()
