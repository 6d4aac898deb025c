"""studies/06_table1_reading/segment_sizes.py: how many points the shards hold per segment."""

import subprocess

import numpy as np

from tests.helpers import ROOT, study_command


def test_segment_sizes_counts_what_the_shards_hold(drill80):
    import h5py

    out = subprocess.run([*study_command("segment_sizes"), "--data",
                          str(drill80), "--object", "drill", "--points", "1500"],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    rows = {line.split("|")[1].strip(): line.split("|")[2:-1]
            for line in out.stdout.splitlines() if line.startswith("| ")}
    # read the shards here with h5py alone: per target row, its stored point count and its O
    sizes, occlusion = [], []
    for shard in sorted(drill80.glob("shard-*.h5")):
        with h5py.File(shard, "r") as h5:
            t = h5["instances"]
            counts = np.diff(t["points_offsets"][:])
            keep = t["is_target"][:].astype(bool) & (counts > 0)
            sizes += list(counts[keep])
            occlusion += list(t["occlusion"][:][keep])
    sizes, low = np.array(sizes), np.clip(occlusion, 0, 1) < 0.2
    for label, sel in (("low", low), ("moderate", ~low)):
        n, median, _, under = rows[label]
        assert int(n) == sel.sum() and abs(float(median) - np.median(sizes[sel])) <= 0.5
        assert int(under.split()[0]) == np.count_nonzero(sizes[sel] < 1500)
