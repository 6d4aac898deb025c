"""Prediction API: load a checkpoint and predict rotations for point segments.

>>> predictor = Predictor.load("weights/pn_drill.pt")          # or a run's best.pt
>>> R = predictor.predict([segment_a, segment_b], seed=0)   # (2, 3, 3)

Segments are (P, 3) camera-frame points (metres) with the translation already removed; each is
sampled to the network's point count with a generator seeded by (seed, i), so a prediction is
repeatable.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch

from learn.checkpoint import ObjectIdentity
from learn.config import TrainConfig
from learn.models import RotationNet
from learn.precision import Precision
from learn.segments import sample_points
from learn.weights import load_model_file


@dataclass
class Predictor:
    model: RotationNet
    identity: ObjectIdentity
    config: dict
    path: str

    @classmethod
    def load(cls, path: str | Path, precision: Precision = "fp32") -> Predictor:
        """From a learn-train checkpoint or a released weights file (learn/weights.py), the
        per-point products in ``precision`` (learn/precision.py)."""
        ckpt = load_model_file(path)
        c = ckpt["config"]  # the run's flat settings (learn/config.py)
        model = replace(TrainConfig.from_dict(c).model, precision=precision).build()
        model.load_state_dict(ckpt["model"])
        model.eval()
        return cls(model, ObjectIdentity(**ckpt["object"]), c, str(path))

    @property
    def points(self) -> int:
        return int(self.config["points"])

    @torch.no_grad()
    def predict(self, segments: list[np.ndarray], seed: int = 0,
                batch_size: int = 256) -> np.ndarray:
        """(B, 3, 3) float64 object-to-camera rotations for B segments of (P_i, 3) points."""
        batch = np.stack([sample_points(s, self.points, np.random.default_rng([seed, i]))
                          for i, s in enumerate(segments)]).astype(np.float32)
        out = []
        for a in range(0, len(batch), batch_size):
            y = self.model(torch.from_numpy(batch[a:a + batch_size]))
            out.append(self.model.to_rotmat(y).double().numpy())
        return np.concatenate(out) if out else np.zeros((0, 3, 3))
