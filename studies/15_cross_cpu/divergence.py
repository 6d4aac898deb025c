"""Where does the same sim-generate command diverge between CPUs, and does a replay of its
scene file?

On one machine, each switch below makes a part of the stack run other machine code, as another
CPU would. Per switch: (1) hashes of the stages before the physics (numpy's and libm's
transcendental functions, the random draws, the start and camera poses sampled from them) and of
the settled poses, (2) a fresh ``sim-generate`` run compared array by array with the default's,
(3) a replay of the default run's scene file compared likewise (poses, instance tables, the
largest |O| difference, the smallest mask IoU).

    .venv/bin/python -m studies.15_cross_cpu.divergence --work /tmp/cross_cpu \\
        [--readme studies/15_cross_cpu/README.md]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

#: name -> environment: each makes one part of the stack take other code paths
SWITCHES = {
    "default": {},
    "numpy without AVX2/FMA (NPY_DISABLE_CPU_FEATURES=X86_V3)": {
        "NPY_DISABLE_CPU_FEATURES": "X86_V3"},
    "OpenBLAS as a Prescott (OPENBLAS_CORETYPE)": {"OPENBLAS_CORETYPE": "Prescott"},
    "llvmpipe 128-bit vectors (LP_NATIVE_VECTOR_WIDTH)": {"LP_NATIVE_VECTOR_WIDTH": "128"},
    "llvmpipe SSE4.1 only (GALLIUM_OVERRIDE_CPU_CAPS)": {"GALLIUM_OVERRIDE_CPU_CAPS": "sse4.1"},
    "glibc libm without FMA (GLIBC_TUNABLES)": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-FMA"},
}
ALL = {k: v for env in SWITCHES.values() for k, v in env.items()}
COMMAND = ["--objects", "pitcher", "--frames", "50", "--frames-per-shard", "50", "--seed", "1",
           "--workers", "1"]
GEOMETRY = ("frame", "instance_id", "class_id", "pose", "is_target", "occlusion_target",
            "attempts", "placed_occluder", "floating_occluder", "left_bin")

STAGES = r"""
import hashlib, json, math
import numpy as np
from scipy.spatial.transform import Rotation
from sim.assets import load_catalog
from sim.core.camera import ViewSampler
from sim.scene.clutter import SceneConfig, build_scene, drop_poses, make_support
h = lambda a: hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:10]
x = np.linspace(-50, 50, 200001)
out = {"numpy sin/exp/log": h(np.concatenate([np.sin(x), np.exp(x / 10), np.log1p(np.abs(x))])),
       "libm sin (math.sin)": h(np.array([math.sin(t) for t in x[::10]]))}
rng = np.random.default_rng(5)
out["draws (Rotation.random, normal)"] = h(np.concatenate([
    Rotation.random(100, random_state=rng).as_matrix().ravel(), rng.normal(size=100)]))
cat = load_catalog(None)
support = make_support("table", rng)
out["start poses"] = h(drop_poses([cat.get(n) for n in cat.names[:8]], support[0].size[:2] / 2,
                                  rng))
out["camera poses"] = h(np.stack([ViewSampler().sample(rng, np.zeros(3)) for _ in range(50)]))
scene = build_scene(cat, SceneConfig(targets=(cat.resolve("pitcher"),)),
                    np.random.default_rng(5))
out["settled poses (pybullet)"] = h(scene.poses) + f" ({scene.settle_steps} steps)"
print(json.dumps(out))
"""


def run(argv: list[str], env: dict) -> subprocess.CompletedProcess:
    return subprocess.run(argv, capture_output=True, text=True, timeout=1200,
                          env={**os.environ, "HDF5_USE_FILE_LOCKING": "FALSE", **env})


def stage_hashes(env: dict) -> dict:
    done = run([sys.executable, "-c", STAGES], env)
    if done.returncode != 0:
        raise SystemExit(f"divergence: the stage probe failed: {done.stderr[-400:]}")
    return json.loads(done.stdout)


def arrays(out: Path) -> dict[str, np.ndarray]:
    data = {}
    with h5py.File(out / "shard-00000.h5", "r") as h5:
        for name in ("rgb", "depth", "instance", "K", "camera"):
            data[name] = h5[name][()]
        for name, column in h5["instances"].items():
            data[f"instances/{name}"] = column[()]
    return data


def differing(a: dict, b: dict) -> list[str]:
    return [k for k in a if a[k].shape != b[k].shape
            or not np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f")]


def pose_change(a: dict, b: dict) -> str:
    """How many of the instance poses' numbers differ between two runs, of how many, and the
    largest difference (m or rotation entry); "other scenes" when their rows differ."""
    pa, pb = a["instances/pose"], b["instances/pose"]
    if pa.shape != pb.shape:
        return "other scenes"
    d = np.abs(pa.astype(float) - pb)
    return f"{np.count_nonzero(d)} of {d.size}, {d.max():.1e}"


def mask_iou(a: dict, b: dict) -> float:
    """The smallest IoU of one instance's mask between two runs of the same frames."""
    worst = 1.0
    for f in range(len(a["instance"])):
        for i in np.unique(a["instance"][f]):
            if i in (0, 255):
                continue
            ma, mb = a["instance"][f] == i, b["instance"][f] == i
            worst = min(worst, np.count_nonzero(ma & mb) / np.count_nonzero(ma | mb))
    return worst


def generate(argv: list[str], env: dict) -> None:
    done = run([sys.executable, "-m", "sim.cli.generate", *argv], env)
    if done.returncode != 0:
        raise SystemExit(f"divergence: sim-generate {' '.join(argv)} failed: "
                         f"{done.stderr[-400:]}")


def cpu_model() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor()


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--work", type=Path, required=True)
    p.add_argument("--readme", type=Path, help="rewrite this README's divergence section")
    args = p.parse_args()
    switches = {**SWITCHES, "all of them": ALL}
    base = args.work / "default"
    generate([*COMMAND, "--out", str(base)], {})
    reference = arrays(base)
    stages = {name: stage_hashes(env) for name, env in switches.items()}
    names = list(stages["default"])
    lines = ["| switch | " + " | ".join(names) + " | fresh run: arrays differing | fresh run: "
             "pose numbers differing, largest difference | replay: geometry differing | "
             "replay: max abs(O diff) | replay: min mask IoU |",
             "|---|" + "---|" * (len(names) + 5)]
    for i, (name, env) in enumerate(switches.items()):
        fresh = args.work / f"fresh{i}"
        again = args.work / f"replay{i}"
        generate([*COMMAND, "--out", str(fresh)], env)
        generate(["--scenes", str(base / "scenes.jsonl.gz"), "--out", str(again), "--workers",
                  "1"], env)
        f, r = arrays(fresh), arrays(again)
        geometry = [k for k in differing(reference, r) if k.split("/")[-1] in GEOMETRY]
        d_o = float(np.max(np.abs(reference["instances/occlusion"] - r["instances/occlusion"])))
        cells = ["same" if stages[name][k] == stages["default"][k] else
                 "**differs**" + "".join(f" {x}" for x in stages[name][k].split()[1:])
                 for k in names]  # the settle's steps follow its hash
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {len(differing(reference, f))} "
                     f"of {len(reference)} | {pose_change(reference, f)} | {len(geometry)} | "
                     f"{d_o:.1e} | {mask_iou(reference, r):.4f} |")
    poses = hashlib.sha256(reference["instances/pose"].tobytes()).hexdigest()[:16]
    settle = stages["default"]["settled poses (pybullet)"].split(" ", 1)[1]
    lines += ["", f"The default's settle: {settle}. Machine: {cpu_model()} "
                  f"(`{' '.join(COMMAND)}`: shard 0's poses digest "
                  f"`{poses}`, {len(reference['instances/frame'])} instance rows)."]
    table = "\n".join(lines)
    print(table)
    if args.readme:
        from eval.markdown import replace_section

        replace_section(args.readme, table, "<!-- divergence:begin -->",
                        "<!-- divergence:end -->")
    return 0


if __name__ == "__main__":
    sys.exit(main())
