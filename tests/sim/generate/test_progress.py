"""The generator's progress bar (sim/generate/progress.py): it opens at the kept frames and
says what a resume keeps."""

from sim.generate.config import GenerateConfig
from sim.generate.driver import Plan
from sim.generate.progress import GenerateProgress


def test_bar_starts_at_the_kept_frames_and_reports_damage(tmp_path, capsys):
    config = GenerateConfig(objects=("drill",), frames=10, frames_per_shard=4,
                            out=str(tmp_path / "d"))
    plan = Plan(todo=(1, 2), reasons={1: "missing", 2: "sha256 mismatch (damaged)"},
                num_shards=3)
    assert plan.kept == [0]
    progress = GenerateProgress(config)
    progress.on_plan(plan)
    assert progress.bar.n == 4 and progress.bar.total == 10
    progress.on_frames(4)
    progress.on_frames(2)
    assert progress.bar.n == 10
    progress.close()
    err = capsys.readouterr()
    assert ("resuming: 1 complete shards kept, 2 to generate (shard 2: sha256 mismatch "
            "(damaged))") in err.out + err.err


def test_a_fresh_run_says_nothing_about_resuming(tmp_path, capsys):
    config = GenerateConfig(objects=("drill",), frames=4, out=str(tmp_path / "d"))
    progress = GenerateProgress(config)
    progress.on_plan(Plan(todo=(0,), reasons={0: "missing"}, num_shards=1))
    progress.close()
    captured = capsys.readouterr()
    assert "resuming" not in captured.out + captured.err
