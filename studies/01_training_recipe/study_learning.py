"""The recipe comparison behind the default recipe (docs/learning.md): train PN (and DG) with
the paper's recipe and with variants of the default one on the same small dataset, one run at a
time, and score each on one held-out test set (another seed) by occlusion bin.

    .venv/bin/sim-generate --objects drill --frames 600 --views-per-scene 5 \\
        --frames-per-shard 100 --modalities points --seed 0 --out study/train
    .venv/bin/sim-generate --objects drill --frames 200 --views-per-scene 5 \\
        --frames-per-shard 100 --modalities points --seed 1 --out study/test
    nice .venv/bin/python -m studies.01_training_recipe.study_learning \\
        --train study/train --test study/test \\
        --runs study/runs [--quick]

Writes ``results.json`` in --runs, the plots into --plots (default docs/img) and the results
section of --doc (default: the README.md beside this script, between its study markers).
``--quick``: narrow networks, few epochs, into a scratch document (a check that the script
works, not a result)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from eval.curves import plot_learning_curves
from eval.markdown import replace_section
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

BEGIN, END = "<!-- study:begin -->", "<!-- study:end -->"


VARIANTS = [
    Variant("paper", "pn", "paper"),
    Variant("paper + warm-up, cosine, clip", "pn", "paper",
            dict(schedule="cosine", warmup_epochs=2.0, clip_grad=1.0)),
    Variant("stable, axis-angle", "pn", "stable", dict(rotation_output="axis_angle")),
    Variant("stable (default)", "pn", "stable"),
    Variant("stable at lr 0.008", "pn", "stable", dict(lr=0.008)),
    Variant("DG, stable (default)", "dg", "stable", epochs_factor=0.34),
]


def plot(results: list[dict], path: Path) -> None:
    plot_learning_curves([(r["name"], r["history"]) for r in results], path)


def markdown(results: list[dict], command: str, plot_rel: str) -> str:
    rows = [f"| run | flags | epochs | samples | {RUN_COLUMNS} |",
            "|---|---|---|---|" + "---|" * RUN_COLUMNS.count("|") + "---|"]
    for r in results:
        samples = sum(h["samples"] for h in r["history"])
        rows.append(f"| {r['name']} | `{r['flags']}` | {len(r['history'])} | {samples} | "
                    f"{run_cells(r)} |")
    return "\n".join(["", f"Command: `{command}`", "", test_set_note(results), "",
                      *rows, "", f"![learning curves]({plot_rel})", ""])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--train", type=Path, required=True, help="training dataset (sim-generate)")
    p.add_argument("--test", type=Path, required=True, help="held-out test set (another seed)")
    p.add_argument("--runs", type=Path, required=True, help="folder for the runs")
    p.add_argument("--epochs", type=int, default=30, help="PN epochs (DG: a third)")
    p.add_argument("--width", type=float, default=0.5, help="channel multiplier of every run")
    p.add_argument("--points", type=int, default=128, help="points per segment")
    p.add_argument("--only", nargs="*", help="run only the variants with these names")
    p.add_argument("--doc", type=Path, default=Path(__file__).with_name("README.md"))
    p.add_argument("--plots", type=Path, default=Path("docs/img"))
    p.add_argument("--quick", action="store_true", help="tiny networks, 2 epochs, scratch doc")
    args = p.parse_args()
    keep_freed_memory()  # as learn-train does
    if args.quick:
        args.epochs = 2
        args.doc = args.runs / "learning_quick.md"
        args.plots = args.runs
    size = dict(width=args.width, points=args.points)
    if args.quick:
        size = dict(width=0.25, points=64, batch_size=32)
    args.runs.mkdir(parents=True, exist_ok=True)
    saved = args.runs / "results.json"
    results = {r["name"]: r for r in json.loads(saved.read_text())} if saved.exists() else {}
    for v in VARIANTS:
        if args.only and v.name not in args.only:
            continue
        if v.name in results and not args.quick:
            continue  # done in an earlier invocation (runs one at a time, resumable)
        run_dir = args.runs / v.name.replace(" ", "_").replace(",", "").replace("(", "") \
            .replace(")", "").replace("+", "plus").replace(".", "")
        print(f"== {v.name}: {v.flags()}", flush=True)
        r = train(v, args.train, run_dir, args.epochs, size)
        r.update(name=v.name, flags=v.flags(), test=score(run_dir / "best.pt", args.test))
        results[v.name] = r
        saved.write_text(json.dumps(list(results.values()), indent=1))
        print(f"   {r['seconds'] / 60:.1f} min, test low O {r['test']['low']['mean']:.1f}, "
              f"moderate {r['test']['moderate']['mean']:.1f} deg", flush=True)
    ordered = [results[v.name] for v in VARIANTS if v.name in results]
    plot_path = args.plots / "learning_recipes.png"
    plot(ordered, plot_path)
    command = (f"python -m studies.01_training_recipe.study_learning "
               f"--train {args.train} --test {args.test} "
               f"--runs {args.runs} --epochs {args.epochs} --width {args.width} "
               f"--points {args.points}" + (" --quick" if args.quick else ""))
    replace_section(args.doc, markdown(ordered, command, relative_to_doc(plot_path, args.doc)),
                  BEGIN, END)
    print(f"study: {len(ordered)} runs; {args.doc}, {plot_path}")


if __name__ == "__main__":
    main()
