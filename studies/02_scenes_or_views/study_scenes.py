"""The learning curve against the number of distinct scenes at a fixed frame count
(this folder's README.md): PN with the demo's settings (default recipe, full
width, 256 points, 25 epochs) trained on training sets of the same number of frames rendered
from more or fewer scenes (``--views-per-scene``), each scored on one held-out test set
(another seed).

    for v in 1 5 25; do .venv/bin/sim-generate --objects drill --frames 2000 \\
        --views-per-scene $v --frames-per-shard 200 --modalities points --seed 0 \\
        --out scenes/v$v; done
    .venv/bin/python -m studies.02_scenes_or_views.study_scenes \\
        --train scenes/v25 scenes/v5 scenes/v1 \\
        --test demo_out/drill_test --runs scenes/runs [--arch pn] [--epochs 25] \
        [--batch-size 128]

Writes ``results.json`` in --runs (a rerun skips the sets already done), the plot into --plots
(default docs/img) and the section of --doc (default: the README.md beside this script) between
its scenes markers."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from eval.curves import plot_learning_curves
from eval.markdown import replace_section
from learn.data import DataError, read_manifest
from learn.memory import keep_freed_memory
from studies.common import (
    RUN_COLUMNS,
    Variant,
    relative_to_doc,
    run_cells,
    score,
    test_set_note,
    train,
)

BEGIN, END = "<!-- scenes:begin -->", "<!-- scenes:end -->"


def scenes_of(dataset: Path) -> tuple[int, int, int]:
    """(frames, scenes, views per scene) of a sim-generate dataset, from its manifest."""
    manifest = read_manifest(dataset)
    frames, views = manifest["frames"], manifest["config"]["views_per_scene"]
    return frames, -(-frames // views), views


def plot(results: list[dict], path: Path) -> None:
    """Held-out test mean error (low and moderate O) against the number of scenes, and the
    validation curves (plot_run.plot_curves) beside it in a second file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = [r["scenes"] for r in results]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for label in ("low", "moderate"):
        ax.plot(scenes, [r["test"][label]["mean"] for r in results], marker="o",
                label=f"{label} O, mean")
        ax.plot(scenes, [r["test"][label]["median"] for r in results], marker=".",
                linestyle="--", label=f"{label} O, median")
    ax.set_xscale("log")
    ax.set_xlabel(f"distinct scenes ({results[0]['frames']} frames in all)")
    ax.set_ylabel("held-out rotation error (deg)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    plot_learning_curves([(f"{r['scenes']} scenes x {r['views']} views", r["history"])
                 for r in results], path.with_name(path.stem + "_curves.png"))


def markdown(results: list[dict], command: str, plot_rel: str) -> str:
    rows = [f"| scenes x views | frames | segments seen | {RUN_COLUMNS} |",
            "|---|---|---|" + "---|" * RUN_COLUMNS.count("|") + "---|"]
    for r in results:
        seen = sum(h["samples"] for h in r["history"])
        rows.append(f"| {r['scenes']} x {r['views']} | {r['frames']} | {seen} | {run_cells(r)} |")
    curves = plot_rel.replace(".png", "_curves.png")
    return "\n".join(["", f"Command: `{command}`", "", test_set_note(results), "",
                      *rows, "", f"![test error against scenes]({plot_rel})",
                      f"![validation curves]({curves})", ""])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--train", type=Path, nargs="+", required=True,
                   help="training sets of one frame count, fewest scenes first")
    p.add_argument("--test", type=Path, required=True, help="held-out test set (another seed)")
    p.add_argument("--runs", type=Path, required=True, help="folder for the runs")
    p.add_argument("--arch", choices=("pn", "dg"), default="pn")
    p.add_argument("--epochs", type=int, default=25)
    p.add_argument("--batch-size", type=int, default=128)
    p.add_argument("--doc", type=Path, default=Path(__file__).with_name("README.md"))
    p.add_argument("--plots", type=Path, default=Path("docs/img"))
    args = p.parse_args()
    keep_freed_memory()  # as learn-train does
    try:
        sets = {dataset: scenes_of(dataset) for dataset in args.train}
    except DataError as exc:
        p.error(f"--train: {exc}")
    if len({frames for frames, _, _ in sets.values()}) != 1:
        p.error(f"--train: the sets must have one frame count, got "
                f"{sorted(frames for frames, _, _ in sets.values())}")
    args.runs.mkdir(parents=True, exist_ok=True)
    saved = args.runs / "results.json"
    results = {r["train"]: r for r in json.loads(saved.read_text())} if saved.exists() else {}
    variant = Variant(f"{args.arch}, stable (default)", args.arch, "stable")
    for dataset, (frames, scenes, views) in sets.items():
        if str(dataset) in results:
            continue  # done in an earlier invocation
        run_dir = args.runs / f"{args.arch}_{dataset.name}"
        print(f"== {dataset}: {scenes} scenes x {views} views", flush=True)
        try:
            r = train(variant, dataset, run_dir, args.epochs, {"batch_size": args.batch_size})
        except DataError as exc:
            sys.exit(f"study_scenes: {exc}")
        r.update(train=str(dataset), scenes=scenes, views=views, frames=frames,
                 flags=variant.flags(), test=score(run_dir / "best.pt", args.test))
        results[str(dataset)] = r
        saved.write_text(json.dumps(list(results.values()), indent=1))
        print(f"   {r['seconds'] / 60:.1f} min, test low O {r['test']['low']['mean']:.1f}, "
              f"moderate {r['test']['moderate']['mean']:.1f} deg", flush=True)
    ordered = sorted((results[str(d)] for d in args.train), key=lambda r: r["scenes"])
    plot_path = args.plots / f"learning_scenes_{args.arch}.png"
    plot(ordered, plot_path)
    command = (f"python -m studies.02_scenes_or_views.study_scenes "
               f"--train {' '.join(map(str, args.train))} "
               f"--test {args.test} --runs {args.runs} --arch {args.arch} "
               f"--epochs {args.epochs} --batch-size {args.batch_size}")
    replace_section(args.doc, markdown(ordered, command, relative_to_doc(plot_path, args.doc)),
                  BEGIN, END)
    print(f"study: {len(ordered)} runs; {args.doc}, {plot_path}; "
          f"mean low O by scenes: {np.round([r['test']['low']['mean'] for r in ordered], 1)}")


if __name__ == "__main__":
    main()
