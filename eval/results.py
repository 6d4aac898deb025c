"""Typed evaluation results and how they are computed from the scores: a ``Score`` per
(method, case), ``BinStats`` per bin (eval/binning.py), an ``ErrorSummary`` per method and
error kind, a ``MethodSummary`` per method and an ``EvalResult`` for the whole test set.

``to_json`` gives the layout of eval-run's ``metrics.json`` (docs/reproduce.md, "What the
report computes"); ``from_json`` reads it back.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from eval.binning import FINE_BINS, PAPER_BINS, BinStats, bin_errors, clip_occlusion, describe
from eval.bop_summary import BOPSummary
from eval.metrics import ADD_MAX, vocap_auc
from sim.dataset.instances import OCCLUDERS

#: the errors of a score; all ``inf`` for a miss
ERROR_KEYS = ("rot_err_deg", "rot_err_sym_deg", "add_m", "adds_m", "t_err_m")
#: the error kinds a summary is made of: the rotation error, and the symmetry-aware one for an
#: object with a declared symmetry
ROTATION_ERRORS = ("rot_err_deg", "rot_err_sym_deg")


def json_fields(result: object) -> dict:
    """A dataclass instance's fields as a dict for json.dumps, NaN as None (JSON has no NaN)."""
    return {k: None if isinstance(v, float) and math.isnan(v) else v
            for k, v in asdict(result).items()}


@dataclass(frozen=True)
class Score:
    """One method's pose for one case, scored: rotation errors in degrees (plain and
    symmetry-aware), ADD and ADD-S and the translation error in metres, all ``inf`` for a miss
    (``output`` False); ``R_pred`` (3x3) and ``t_pred`` (3,) as lists, None for a miss."""

    method: str
    frame_id: str
    group: str
    occluder: str
    object: str
    occlusion: float
    output: bool
    rot_err_deg: float = math.inf
    rot_err_sym_deg: float = math.inf
    add_m: float = math.inf
    adds_m: float = math.inf
    t_err_m: float = math.inf
    R_pred: list | None = None
    t_pred: list | None = None

    def error(self, key: str) -> float:
        """The error named ``key`` (one of ERROR_KEYS)."""
        if key not in ERROR_KEYS:
            raise KeyError(f"{key}: expected one of {', '.join(ERROR_KEYS)}")
        return getattr(self, key)


@dataclass(frozen=True)
class GroupBins:
    """Errors of some scores by fine bin of clipped O, and by sweep level (``group``)."""

    fine_bins: tuple[BinStats, ...]
    groups: dict[str, BinStats]

    def to_json(self) -> dict:
        return {"fine_bins": [asdict(b) for b in self.fine_bins],
                "groups": {g: asdict(b) for g, b in self.groups.items()}}

    @classmethod
    def from_json(cls, d: dict) -> GroupBins:
        return cls(tuple(BinStats(**b) for b in d["fine_bins"]),
                   {g: BinStats(**b) for g, b in d["groups"].items()})


@dataclass(frozen=True)
class ErrorSummary:
    """One method's statistics of one error kind: overall, by the paper's bins, by fine bin
    of clipped O and sweep level (``bins``), the same split by occluder, and the VOCap AUCs
    (rotation up to 180 degrees, ADD and ADD-S up to ADD_MAX)."""

    all: BinStats
    paper_bins: tuple[BinStats, ...]
    bins: GroupBins
    occluders: dict[str, GroupBins]
    vocap_auc_rotation_180: float
    vocap_auc_add: float
    vocap_auc_adds: float

    def paper_bin(self, label: str) -> BinStats:
        """The paper's bin ``low`` or ``moderate``."""
        for b in self.paper_bins:
            if b.label == label:
                return b
        raise KeyError(f"paper bin {label!r}: expected one of "
                       f"{', '.join(b.label for b in self.paper_bins)}")

    def to_json(self) -> dict:
        return {**self.bins.to_json(), "all": asdict(self.all),
                "paper_bins": [asdict(b) for b in self.paper_bins],
                "occluders": {m: s.to_json() for m, s in self.occluders.items()},
                "vocap_auc_rotation_180": self.vocap_auc_rotation_180,
                "vocap_auc_add": self.vocap_auc_add, "vocap_auc_adds": self.vocap_auc_adds}

    @classmethod
    def from_json(cls, d: dict) -> ErrorSummary:
        return cls(BinStats(**d["all"]), tuple(BinStats(**b) for b in d["paper_bins"]),
                   GroupBins.from_json(d),
                   {m: GroupBins.from_json(s) for m, s in d["occluders"].items()},
                   d["vocap_auc_rotation_180"], d["vocap_auc_add"], d["vocap_auc_adds"])


@dataclass(frozen=True)
class MethodSummary:
    """A method's ErrorSummary per error kind (``rot_err_deg``, and ``rot_err_sym_deg`` for
    a symmetric object), and its BOP scores when computed (under ``bop`` in metrics.json)."""

    method: str
    errors: dict[str, ErrorSummary]
    bop: BOPSummary | None = None

    def to_json(self) -> dict:
        out = {k: s.to_json() for k, s in self.errors.items()}
        return out if self.bop is None else {**out, "bop": self.bop.to_json()}


@dataclass(frozen=True)
class EvalResult:
    """What eval-run computed on one test set: every score, each method's summary, and what
    the report says about the cases (how many, skipped by reason, O clipped)."""

    object: dict  # the test object's identity (ObjectIdentity.to_dict())
    test_data: str
    cases: int
    skipped: dict[str, int]
    clipped_below_0: int
    clipped_above_1: int
    error_keys: tuple[str, ...]
    methods: tuple[MethodSummary, ...]
    scores: tuple[Score, ...]

    def scores_of(self, method: str) -> list[Score]:
        return [s for s in self.scores if s.method == method]

    def to_json(self) -> dict:
        """metrics.json's content."""
        return {"object": self.object, "test_data": self.test_data, "cases": self.cases,
                "skipped": self.skipped,
                "occlusion_clipped": {"below_0": self.clipped_below_0,
                                      "above_1": self.clipped_above_1},
                "methods": {m.method: m.to_json() for m in self.methods}}


def _errors(scores: list[Score], key: str) -> np.ndarray:
    return np.array([s.error(key) for s in scores], float)


def _occlusion(scores: list[Score]) -> np.ndarray:
    return np.array([s.occlusion for s in scores], float)


def group_bins(scores: list[Score], key: str) -> GroupBins:
    """Fine bins of clipped O and sweep levels (``group``) of some scores."""
    err, occ = _errors(scores, key), _occlusion(scores)
    groups = sorted({s.group for s in scores if s.group})
    return GroupBins(tuple(bin_errors(err, occ, FINE_BINS)),
                     {g: describe(err[[s.group == g for s in scores]], g) for g in groups})


def summarise(scores: list[Score], key: str) -> ErrorSummary:
    """Statistics of one method's errors ``key`` (misses are ``inf``)."""
    err = _errors(scores, key)
    return ErrorSummary(
        describe(err), tuple(bin_errors(err, _occlusion(scores), PAPER_BINS)),
        group_bins(scores, key),
        {m: group_bins([s for s in scores if s.occluder == m], key)
         for m in OCCLUDERS if any(s.occluder == m for s in scores)},
        vocap_auc(err, 180.0), vocap_auc(_errors(scores, "add_m"), ADD_MAX),
        vocap_auc(_errors(scores, "adds_m"), ADD_MAX))


def evaluation_result(identity: dict, test_data: str, occlusion: list[float],
                      skipped: dict[str, int], scores: list[Score],
                      bop: dict[str, BOPSummary] | None = None) -> EvalResult:
    """Every method's summary over its scores (in the order the methods first appear), with
    its BOP scores from ``bop`` (method -> BOPSummary) when given; the symmetry-aware error
    is summarised for an object with a declared symmetry."""
    keys = ROTATION_ERRORS if identity["symmetry"]["kind"] != "none" else ROTATION_ERRORS[:1]
    methods = list(dict.fromkeys(s.method for s in scores))
    summaries = tuple(MethodSummary(m, {k: summarise([s for s in scores if s.method == m], k)
                                        for k in keys}, (bop or {}).get(m)) for m in methods)
    clipped = clip_occlusion(occlusion)[1]
    below = int(sum(o < 0 for o in occlusion))
    return EvalResult(identity, test_data, len(occlusion), dict(skipped), below,
                      clipped - below, keys, summaries, tuple(scores))
