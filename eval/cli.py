"""``eval-run``: rotation error binned by occlusion, on synthetic data or YCB-Video.

    eval-run --checkpoint runs/pn/best.pt --checkpoint runs/dg/best.pt \\
             --data data/drill_test --object drill --out reports/drill
    eval-run --pretrained pn:drill --data data/drill_test    # report in reports/drill_test
    eval-run --checkpoint runs/pn/best.pt --ycbv YCB_Video_Dataset \\
             --posecnn-results YCB_Video_Dataset/results_PoseCNN_RSS2018 \\
             --segmentation posecnn --translation posecnn --object drill --out reports/ycbv
    eval-run --checkpoint runs/pbr/best.pt --bop bop/ycbv --split test \\
             --targets bop/ycbv/test_targets_bop19.json --object drill --out reports/bop
    eval-run --pretrained pn:drill --data data/drill_scan_test \\
             --registration data/scans/035_power_drill/registration.json --object drill ...
    eval-run --model examples.principal_axes:factory --data data/drill_test --object drill \\
             --bop-scores --bop-results-out reports/drill_test/axes.csv
    eval-run --results cosypose_ycbv-test.csv --bop bop/ycbv --object drill --out reports/cp

--data takes a sim-generate dataset, a sim-sweep folder (one row per level) or an object's
folder of a sim-bench render (one row per part). --object defaults
to the object the models were trained on, --out to reports/NAME, NAME the test set's folder
(or YCB-Video or BOP root; refused when it already holds a report, which an explicit --out
replaces). Every method is
scored on every case; a method without a pose for a case (PoseCNN's missed detection, a segment
without points) scores a miss (infinite error), counted per method under "no output". Cases are
binned on O clipped to [0, 1]; AUCs are the YCB-Video toolbox's VOCap. Writes report.md,
metrics.json, samples.csv and PNG plots into --out (docs/reproduce.md: what is computed).

--model takes your own rotation regressor (eval/method.py), --results a BOP results CSV of
any method; --bop-scores adds BOP's VSD, MSSD, MSPD average recalls (docs/evaluation.md).
A --model that fails is left out of the report (written for the others) and named, exit 2.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path
from typing import get_args

from eval.bop_results import BOPResultsError, write_bop_results
from eval.bop_testset import bop_test_set
from eval.evaluate import MethodRun, bop_summaries, estimates, run_methods
from eval.method import ModelError
from eval.registration import in_registered_frame, read_registration
from eval.report import write_report
from eval.testsets import TestSet, synthetic_test_set, ycbv_test_set
from learn.checkpoint import CheckpointError
from learn.data import DataError
from learn.kernels import check_backend as check_kernel_backend
from learn.memory import keep_freed_memory
from learn.precision import Precision
from learn.weights import load_model_file, pretrained_path
from sim.assets import AssetError
from sim.core.errors import ConfigError, fail
from sim.dataset.shards import ShardError
from sim.formats.bop_reader import BOPError
from sim.formats.ycbv_reader import YCBVError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="eval-run", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add = p.add_argument
    add("--checkpoint", action="append", default=[], metavar="PT",
        help="a learn-train checkpoint or weights file (repeat to compare)")
    add("--pretrained", action="append", default=[], metavar="ARCH:OBJECT",
        help="a shipped model of weights/ (e.g. pn:drill, dg:banana, pn:clamp-sym, "
             "pn:drill-sl; repeat)")
    add("--model", action="append", default=[], metavar="MODULE:FACTORY",
        help="your rotation regressor: factory(object_name, model_points) -> predict "
             "(eval/method.py; e.g. examples.principal_axes:factory; repeat)")
    add("--results", action="append", default=[], metavar="CSV",
        help="a BOP challenge results file of any method, scored as one more method named "
             "after the file (implies --bop-scores; repeat)")
    add("--bop-scores", action="store_true",
        help="add BOP's average recalls (VSD, MSSD, MSPD, AR) per occlusion bin")
    add("--bop-results-out", metavar="CSV",
        help="write every method's estimates as a BOP results file (one method: CSV; "
             "several: CSV's name with _METHOD added)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--data", metavar="DIR",
                     help="a sim-generate dataset, sim-sweep folder or sim-bench object folder")
    src.add_argument("--ycbv", metavar="ROOT", help="a YCB-Video root")
    src.add_argument("--bop", metavar="ROOT", help="a BOP dataset (e.g. bop/ycbv), with --split")
    add("--split", default="test", help="BOP split folder (default test)")
    add("--targets", metavar="JSON", help="BOP targets file (e.g. test_targets_bop19.json)")
    add("--bop-occlusion", choices=["trunc", "inframe"], default="trunc",
        help="BOP O: 1 - visib_fract (default) or the paper's in-frame O, by rendering")
    add("--list", default="keyframe", help="YCB-Video frame list (default keyframe)")
    add("--posecnn-results", metavar="DIR", help="PoseCNN's results_PoseCNN_RSS2018 folder")
    add("--segmentation", choices=["gt", "posecnn"], default="gt")
    add("--translation", choices=["gt", "posecnn", "centroid"], default="gt")
    add("--registration", metavar="JSON",
        help="registration.json of sim-assets register: score models of the built-in on test "
             "scenes of the registered scan")
    add("--object", help="the test object (default: the one the models were trained on)")
    add("--out", metavar="REPORT",
        help="the report's folder, replaced when it holds one (default: reports/NAME, NAME "
             "the test set's folder, never over an earlier report)")
    add("--seed", type=int, default=0, help="seed of the test-time point sampling")
    add("--precision", choices=get_args(Precision), default="fp32",
        help="the networks' per-point products in float32 (default) or bfloat16")
    return p


def trained_object(checkpoints: list[str | Path]) -> str:
    """The object all the models were trained on (--object's default); DataError when there
    are none or they differ."""
    names = sorted({load_model_file(p)["object"]["name"] for p in checkpoints})
    if len(names) != 1:
        raise DataError("--object: required " + (
            f"when the models were trained on different objects ({', '.join(names)})" if names
            else "without a --checkpoint or --pretrained"))
    return names[0]


def default_out(source: str) -> Path:
    """--out's default: reports/NAME, NAME the test set's folder (its absolute path's last
    part, links not followed). DataError when that folder already holds a report, which an
    explicit --out replaces."""
    out = Path("reports") / (Path(os.path.abspath(source)).name or "report")
    if (out / "metrics.json").exists():
        raise DataError(f"--out: {out} already holds a report; give --out {out} to replace "
                        "it, or another folder")
    return out


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        keep_freed_memory()
        check_kernel_backend()
        checkpoints = args.checkpoint + [pretrained_path(n) for n in args.pretrained]
        if not (checkpoints or args.model or args.results or args.posecnn_results):
            raise DataError("give at least one --checkpoint, --pretrained, --model or "
                            "--results (or --posecnn-results for the PoseCNN rows alone)")
        obj = args.object or trained_object(checkpoints)
        out = Path(args.out) if args.out else default_out(args.data or args.bop or args.ycbv)
        if args.data:
            test = synthetic_test_set(args.data, obj, args.translation)
        elif args.bop:
            test = bop_test_set(args.bop, args.split, obj, args.targets,
                                args.translation, args.bop_occlusion)
        else:
            test = ycbv_test_set(args.ycbv, obj, args.list, args.segmentation,
                                 args.translation, args.posecnn_results)
        registration = read_registration(args.registration) if args.registration else None
        if registration is not None and (args.bop_scores or args.results
                                         or args.bop_results_out):
            raise DataError("--registration: BOP scores and results files are in the test "
                            "data's own object frame; leave out --bop-scores, --results and "
                            "--bop-results-out")
        if registration is not None:
            test = in_registered_frame(test, registration, args.translation)
        run = run_methods(checkpoints, test, args.seed, registration, args.precision,
                          args.model, args.results)
        if run.runs:
            bop = bop_summaries(test, run.runs) if args.bop_scores or args.results else None
            write_report(out, test, run.scores, bop)
            written = (write_estimates(args.bop_results_out, test, run.runs)
                       if args.bop_results_out else [])
    except (DataError, CheckpointError, AssetError, ShardError, YCBVError, BOPError,
            BOPResultsError, ModelError, ConfigError, KeyError) as exc:
        return fail("eval-run", exc)
    if run.runs:
        print(f"eval-run: {len(test.cases)} cases; report in {out / 'report.md'}"
              + "".join(f"; BOP results in {p}" for p in written))
    for failure in run.failures:
        fail("eval-run", ModelError(failure + (" (left out of the report)" if run.runs
                                               else "")))
    return 2 if run.failures else 0


def results_paths(path: str | Path, methods: list[str]) -> list[Path]:
    """--bop-results-out's file per method: the path itself for one method, else its name
    with ``_METHOD`` added (the method's letters, digits and dashes)."""
    p = Path(path)
    if len(methods) == 1:
        return [p]
    return [p.with_name(f"{p.stem}_{re.sub(r'[^A-Za-z0-9-]+', '-', m).strip('-')}{p.suffix}")
            for m in methods]


def write_estimates(path: str | Path, test: TestSet, runs: list[MethodRun]) -> list[Path]:
    """Every method's estimates as BOP results files (``results_paths``); DataError for a
    sweep (its levels share image ids)."""
    if any(c.group for c in test.cases):
        raise DataError("--bop-results-out: a sweep's levels (a benchmark's parts) share BOP "
                        "image ids; give one level's (part's) dataset")
    paths = results_paths(path, [r.name for r in runs])
    if len(set(paths)) < len(paths):
        raise DataError(f"--bop-results-out {path}: two methods would share a file name")
    for p, r in zip(paths, runs):
        write_bop_results(p, sorted((e for es in estimates(test, r).values() for e in es),
                                    key=lambda e: e.image))
    return paths


if __name__ == "__main__":
    sys.exit(main())
