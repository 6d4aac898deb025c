"""studies/10_error_tails/error_tail.py: the tail of the error in one occlusion bin of a
samples.csv."""

import subprocess

from tests.helpers import samples_csv, study_command


def test_error_tail_reads_the_low_occlusion_cases_of_samples_csv(tmp_path):
    rows = [(0.05, 1.0), (0.1, 2.0), (0.15, 40.0), (0.19, 170.0), (0.5, 99.0), (-0.1, 3.0)]
    csv_path = samples_csv(tmp_path / "samples.csv",
                           [("pn", f"f{i}", "", o, e) for i, (o, e) in enumerate(rows)]
                           + [("dg", "f0", "", 0.05, 7.0)])
    script = [*study_command("error_tail"), str(csv_path)]
    out = subprocess.run(script, capture_output=True, text=True, check=True)
    # five pn cases below O = 0.2 (the negative O clipped to 0): 1, 2, 3, 40, 170
    assert out.stdout.startswith("pn, low O: n 5, median 3.0, 90 % 118.0, over 30: 40.0 %, "
                                 "over 90: 20.0 %, over 150: 20.0 %")
    out = subprocess.run([*script, "--method", "dg"], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("dg, low O: n 1, median 7.0,")
    out = subprocess.run([*script, "--bin", "moderate"], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("pn, moderate O: n 1, median 99.0, 90 % 99.0, over 30: 100.0 %, "
                                 "over 90: 100.0 %, over 150: 0.0 %")
    done = subprocess.run([*script, "--method", "dg", "--bin", "moderate"],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "no case with a pose at O >= 0.2" in done.stderr
    (tmp_path / "not.csv").write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    for bad in ([*script, "--method", "yolo"], script[:3] + [str(tmp_path / "not.csv")]):
        done = subprocess.run(bad, capture_output=True, text=True)
        assert done.returncode == 2 and done.stderr.startswith("error_tail: ")
        assert len(done.stderr.strip().splitlines()) == 1 and bad[3] in done.stderr
