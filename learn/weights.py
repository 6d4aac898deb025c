"""Released weights (``weights/``): a trained network without its optimiser, in half precision.

A weights file is a ``torch.save`` dict (read with ``weights_only=True``) of format
``rotsim.weights/1``: the network's learned parameters in float16 (its batch-norm running
statistics stay float32: they are a fraction of a percent of the file, and a running variance
can fall below float16's normal range), the training settings (``config``, ``config_hash``,
``recipe``, ``arch``), the object identity with its model points, the epochs trained, the
training data's identity (``training_data``: folder name, seed, config hash, frames, git
revision, from its manifest.json) and ``tensors_sha256``, a digest of every tensor's name, dtype,
shape and bytes. Loading recomputes the digest, so a damaged file is refused by name even where
torch's reader does not notice; a truncated one fails to unpickle, also by name.

    python -m learn.weights --checkpoint runs/pn_drill/last.pt --train-data data/drill_train \\
        --out weights/pn_drill.pt

``--pretrained ARCH:OBJECT[-VARIANT]`` (eval-run) names ``weights/ARCH_OBJECT[_VARIANT].pt``,
VARIANT one of VARIANTS: ``sym`` for the symmetric loss (``pn:clamp-sym``), ``sl`` and
``scan-sl`` for training on structured-light depth of the built-in and of the registered scan
(studies/14_real_drill/sensor_models.sh: ``pn:drill-scan-sl`` names
``weights/pn_drill_scan_sl.pt``).
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import torch

from learn.checkpoint import FORMAT as CHECKPOINT_FORMAT
from learn.checkpoint import (
    CheckpointError,
    load_checkpoint,
    read_torch_file,
    rotsim_version,
)

FORMAT = "rotsim.weights/1"
#: The folder of the released files, in a clone of the repository (an editable install).
WEIGHTS_DIR = Path(__file__).resolve().parents[1] / "weights"
#: A file of ours stays under this (bytes): the issue's and weights/README.md's promise.
MAX_BYTES = 5 * 1024 * 1024
#: The suffixes of a --pretrained name after ARCH:OBJECT, "_" in its file's name for "-".
VARIANTS = ("sym", "sl", "scan-sl")
PRETRAINED = re.compile(rf"^(pn|dg):([a-z]+)(?:-({'|'.join(VARIANTS)}))?$")
STATISTICS = ("running_mean", "running_var", "num_batches_tracked")


@dataclass(frozen=True)
class TrainingData:
    """Where a network's training segments came from: a sim-generate dataset."""

    name: str
    seed: int
    config_hash: str
    frames: int
    git_revision: str | None

    @classmethod
    def of_dataset(cls, folder: Path) -> TrainingData:
        path = Path(folder) / "manifest.json"
        try:
            m = json.loads(path.read_text())
            return cls(Path(folder).name, int(m["config"]["seed"]), str(m["config_hash"]),
                       int(m["frames"]), m.get("git_revision"))
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise CheckpointError(f"--train-data {folder}: expected a sim-generate dataset "
                                  f"with manifest.json ({exc.__class__.__name__})") from exc


def is_statistic(name: str) -> bool:
    """Whether a state-dict entry is a batch-norm running statistic, not a learned weight."""
    return name.rsplit(".", 1)[-1] in STATISTICS


def half_state(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The state dict with its learned floating tensors in float16, statistics as they are."""
    return {k: v.half() if v.is_floating_point() and not is_statistic(k) else v.clone()
            for k, v in state.items()}


def tensors_digest(state: dict[str, torch.Tensor]) -> str:
    """sha256 over every tensor's name, dtype, shape and bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(state):
        t = state[name].detach().cpu().contiguous()
        h.update(f"{name}|{t.dtype}|{tuple(t.shape)}|".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
    return h.hexdigest()


def weights_payload(checkpoint: dict, data: TrainingData) -> dict:
    """A weights file's dict from a learn-train checkpoint's (``load_checkpoint``)."""
    state = half_state(checkpoint["model"])
    return {"format": FORMAT, "version": rotsim_version(), "config": checkpoint["config"],
            "config_hash": checkpoint["config_hash"], "recipe": checkpoint["recipe"],
            "arch": checkpoint["arch"], "object": checkpoint["object"],
            "epochs": len(checkpoint["history"]), "history": checkpoint["history"],
            "training_data": data.__dict__, "model": state,
            "tensors_sha256": tensors_digest(state)}


def export_weights(checkpoint: str | Path, train_data: str | Path, out: str | Path) -> Path:
    """Write the weights file of ``checkpoint`` to ``out``; refuses one over MAX_BYTES."""
    payload = weights_payload(load_checkpoint(checkpoint), TrainingData.of_dataset(train_data))
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    if buffer.tell() > MAX_BYTES:
        raise CheckpointError(f"--out {out}: {buffer.tell():,} bytes, over the "
                              f"{MAX_BYTES:,} of a released file")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_bytes(buffer.getvalue())
    tmp.replace(out)
    return out


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def float_model(payload: dict, path: str | Path) -> dict:
    """A weights file's dict with its model in float32, after checking the tensors' digest;
    CheckpointError naming the file when it is damaged."""
    if tensors_digest(payload["model"]) != payload.get("tensors_sha256"):
        raise CheckpointError(f"--checkpoint {path}: damaged (its tensors' sha256 differs "
                              "from the one recorded in the file)")
    model = {k: v.float() if v.is_floating_point() else v for k, v in payload["model"].items()}
    return {**payload, "model": model}


def load_model_file(path: str | Path) -> dict:
    """A learn-train checkpoint or a weights file, by its format, with its model in float32;
    CheckpointError naming the file when it is neither, or is truncated or damaged."""
    payload = read_torch_file(path)
    if payload.get("format") == FORMAT:
        return float_model(payload, path)
    if payload.get("format") == CHECKPOINT_FORMAT:
        return payload
    raise CheckpointError(f"--checkpoint {path}: not a rotsim checkpoint or weights file "
                          f"(expected format {CHECKPOINT_FORMAT} or {FORMAT})")


def pretrained_name(stem: str) -> str:
    """The --pretrained name of a weights file's stem: ``pn_drill_scan_sl`` ->
    ``pn:drill-scan-sl``."""
    return stem.replace("_", ":", 1).replace("_", "-")


def pretrained_path(name: str, folder: Path = WEIGHTS_DIR) -> Path:
    """The file of ``--pretrained ARCH:OBJECT[-VARIANT]`` (``pn:drill`` -> weights/pn_drill.pt,
    ``pn:drill-sl`` -> weights/pn_drill_sl.pt)."""
    m = PRETRAINED.match(name)
    shipped = sorted(p.stem for p in folder.glob("*.pt")) if folder.is_dir() else []
    names = ", ".join(pretrained_name(s) for s in shipped)
    if m is None:
        raise CheckpointError(f"--pretrained {name!r}: expected ARCH:OBJECT[-VARIANT], VARIANT "
                              f"one of {', '.join(VARIANTS)}, e.g. pn:drill "
                              f"(shipped: {names or 'none'})")
    variant = f"_{m[3].replace('-', '_')}" if m[3] else ""
    path = folder / f"{m[1]}_{m[2]}{variant}.pt"
    if not path.is_file():
        raise CheckpointError(f"--pretrained {name}: no {path} (shipped: {names or 'none'}; "
                              "the files are in a clone of the repository, weights/)")
    return path


def main(argv: list[str] | None = None) -> int:
    from sim.core.errors import fail

    p = argparse.ArgumentParser(prog="python -m learn.weights", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a learn-train checkpoint")
    p.add_argument("--train-data", required=True, help="the dataset it was trained on")
    p.add_argument("--out", required=True, help="the weights file to write (weights/*.pt)")
    args = p.parse_args(argv)
    try:
        out = export_weights(args.checkpoint, args.train_data, args.out)
    except CheckpointError as exc:
        return fail("learn.weights", exc)
    print(f"learn.weights: {out} ({out.stat().st_size:,} bytes, sha256 {file_sha256(out)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
