"""Look at a dataset: counts, histograms, integrity, and a contact sheet of a few frames."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from sim.core.bins import OCCLUSION_EDGES, clip_occlusion
from sim.dataset.instances import read_instances
from sim.dataset.shards import check_shard, frame_cameras, frame_intrinsics, open_shard


@dataclass
class ClassOcclusion:
    """The O of one object's instances that show at least one pixel, and how many show none
    (no O: left out of the histograms on both sides, counted here)."""

    values: np.ndarray
    no_pixels: int


@dataclass
class DatasetReport:
    frames: int = 0
    instances: int = 0
    shards: int = 0
    per_class: dict[str, int] = field(default_factory=dict)
    per_camera: dict[str, int] = field(default_factory=dict)  # frames by camera
    target_occlusion: np.ndarray = field(default_factory=lambda: np.zeros(0))
    target_occlusion_trunc: np.ndarray = field(default_factory=lambda: np.zeros(0))
    damaged: dict[str, str] = field(default_factory=dict)

    def markdown(self) -> str:
        lines = [f"**{self.frames} frames, {self.instances} instances in {self.shards} shards**",
                 "", "cameras (frames): " + ", ".join(f"{name} {n}" for name, n in
                                                    sorted(self.per_camera.items())),
                 "", "| class | instances |", "|---|---|"]
        lines += [f"| {name} | {n} |" for name, n in sorted(self.per_class.items())]
        o, clipped = clip_occlusion(self.target_occlusion)
        hist, edges = np.histogram(o, OCCLUSION_EDGES)
        lines += ["", f"| target O (in-frame, clipped to [0, 1]: {clipped}) | count |",
                  "|---|---|"]
        lines += [f"| {lo:.1f}-{hi:.1f} | {n} |" for n, lo, hi in zip(hist, edges, edges[1:])]
        lines += ["", "integrity: " + ("all shards whole" if not self.damaged else
                                       "; ".join(f"{k}: {v}" for k, v in self.damaged.items()))]
        return "\n".join(lines)


def inspect_dataset(root: Path) -> DatasetReport:
    """Read every shard's instance table; check each shard against its sidecar."""
    manifest = json.loads((root / "manifest.json").read_text())
    report = DatasetReport()
    occ, occ_t = [], []
    fps = manifest["frames_per_shard"]
    n_shards = -(-manifest["frames"] // fps)
    for k in range(n_shards):
        path = root / f"shard-{k:05d}.h5"
        expected = min(fps, manifest["frames"] - k * fps)
        check = check_shard(path, expected)
        if not check.ok:
            report.damaged[path.name] = check.reason
            continue
        with open_shard(path) as h5:
            classes = json.loads(h5.attrs["classes"])
            table = read_instances(h5, ("class_id", "occlusion", "occlusion_trunc",
                                        "is_target"))
            report.frames += expected
            report.shards += 1
            for name in frame_cameras(h5):
                report.per_camera[name] = report.per_camera.get(name, 0) + 1
            report.instances += len(table["class_id"])
            ids, counts = np.unique(table["class_id"], return_counts=True)
            for cid, n in zip(ids, counts):
                name = classes[str(cid)]
                report.per_class[name] = report.per_class.get(name, 0) + int(n)
            target = table["is_target"]
            occ.append(table["occlusion"][target])
            occ_t.append(table["occlusion_trunc"][target])
    if occ:
        report.target_occlusion = np.concatenate(occ)
        report.target_occlusion_trunc = np.concatenate(occ_t)
    return report


def plot_histograms(report: DatasetReport, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    bins = np.linspace(0, 1, 21)
    a.hist(clip_occlusion(report.target_occlusion)[0], bins, alpha=0.7,
           label="in-frame O (paper)")
    a.hist(clip_occlusion(report.target_occlusion_trunc)[0], bins, histtype="step", lw=2,
           label="truncation-aware O")
    a.axvline(0.2, color="k", ls="--", lw=1)
    a.text(0.21, a.get_ylim()[1] * 0.9, "low | moderate", fontsize=8)
    a.set(xlabel="occlusion factor O of target instances", ylabel="instances",
          title=f"target occlusion (n = {len(report.target_occlusion)})")
    a.legend()
    names = sorted(report.per_class, key=report.per_class.get)
    b.barh(names, [report.per_class[n] for n in names])
    b.set(xlabel="instances", title="instances per class")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def contact_sheet(root: Path, path: Path, count: int = 4) -> None:
    """Rows = frames; columns = RGB, depth, instance, and the target's full silhouette
    (re-rendered from its stored pose) with its visible part: green visible, red occluded."""
    from sim.assets import load_catalog
    from sim.core.camera import Intrinsics
    from sim.render.renderer import Renderer, to_render_mesh

    manifest = json.loads((root / "manifest.json").read_text())
    catalog = load_catalog(manifest["config"].get("assets"))
    shard = sorted(root.glob("shard-*.h5"))[0]
    rows = []
    with open_shard(shard) as h5:
        Ks = frame_intrinsics(h5)
        classes = json.loads(h5.attrs["classes"])
        table = read_instances(h5)
        frames = np.linspace(0, h5["instance"].shape[0] - 1, min(count, h5["instance"].shape[0]))
        renderers: dict[Intrinsics, Renderer] = {}  # one per camera of the frames shown
        try:
            for f in np.unique(frames.astype(int)):
                K = Intrinsics.from_matrix(Ks[f], h5.attrs["width"], h5.attrs["height"])
                if K not in renderers:
                    renderers[K] = Renderer(K)
                renderer = renderers[K]
                rows.append(_sheet_row(h5, table, int(f), renderer, catalog, classes,
                                       to_render_mesh))
        finally:
            for renderer in renderers.values():
                renderer.close()
    sheet = np.concatenate(rows, axis=0)
    small = cv2.resize(sheet, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(path), cv2.cvtColor(small, cv2.COLOR_RGB2BGR))


def _sheet_row(h5, table, f, renderer, catalog, classes, to_render_mesh) -> np.ndarray:
    instance = h5["instance"][f]
    depth = h5["depth"][f]
    rgb = h5["rgb"][f] if "rgb" in h5 else np.zeros((*depth.shape, 3), np.uint8)
    dep = cv2.applyColorMap(cv2.convertScaleAbs(depth, alpha=255 / max(1, depth.max())),
                            cv2.COLORMAP_VIRIDIS)[..., ::-1]
    palette = np.random.default_rng(0).integers(40, 255, (256, 3)).astype(np.uint8)
    palette[0], palette[255] = 0, 90
    inst = palette[instance]
    rows = np.flatnonzero(table["frame"] == f)
    target = rows[table["is_target"][rows]][0]
    asset = catalog.get(classes[str(table["class_id"][target])])
    node = renderer.add(to_render_mesh(asset.mesh), table["pose"][target].astype(float))
    try:
        full = renderer.silhouettes(np.eye(4), [node]) & 1
    finally:
        renderer.remove(node)
    overlay = (rgb * 0.35).astype(np.uint8)
    overlay[full > 0] = (220, 40, 40)
    overlay[instance == table["instance_id"][target]] = (40, 210, 40)
    label = (f"frame {f}: {asset.name} O={table['occlusion'][target]:.2f} "
             f"(visible {table['visible_px'][target]} / full {table['full_px'][target]} px)")
    overlay = cv2.putText(overlay, label, (8, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                          (255, 255, 255), 1, cv2.LINE_AA)
    return np.concatenate([rgb, dep, inst, overlay], axis=1)


def per_class_occlusion(report_rows: dict[str, list[dict]]) -> dict[int, ClassOcclusion]:
    """class id -> O of its visible instances, from an occlusion table (frame id -> records);
    an object the meta lists but the label does not show counts under ``no_pixels``."""
    values: dict[int, list[float]] = {}
    empty: dict[int, int] = {}
    for records in report_rows.values():
        for r in records:
            values.setdefault(r["class_id"], [])
            if r["visible_px"] > 0:
                values[r["class_id"]].append(r["occlusion"])
            else:
                empty[r["class_id"]] = empty.get(r["class_id"], 0) + 1
    return {k: ClassOcclusion(np.array(v, float), empty.get(k, 0))
            for k, v in sorted(values.items())}


def synthetic_class_occlusion(root: Path) -> dict[int, ClassOcclusion]:
    """class id -> O of every visible instance in a synthetic dataset (``no_pixels``: the
    instances with visible_px == 0)."""
    values: dict[int, list[np.ndarray]] = {}
    empty: dict[int, int] = {}
    for path in sorted(root.glob("shard-*.h5")):
        with open_shard(path) as h5:
            t = read_instances(h5, ("visible_px", "class_id", "occlusion"))
            seen = t["visible_px"] > 0
            cls, occ = t["class_id"], t["occlusion"]
            for c in np.unique(cls):
                values.setdefault(int(c), []).append(occ[(cls == c) & seen])
                empty[int(c)] = empty.get(int(c), 0) + int(np.count_nonzero((cls == c) & ~seen))
    return {k: ClassOcclusion(np.concatenate(v).astype(float), empty[k])
            for k, v in sorted(values.items())}


def compare_occlusion(real: dict[int, ClassOcclusion],
                      synthetic: dict[int, ClassOcclusion] | None,
                      names: dict[int, str], path: Path) -> str:
    """Per-object histograms of real (YCB-Video) and synthetic O; returns a Markdown table.

    One rule on both sides: an instance with no visible pixel has no O and is counted in the
    "no pixels" column; the others are binned on O clipped to [0, 1] (bins of 0.05, the last
    one including 1), and the table's mean O and O >= 0.2 are of the clipped values, with the
    number clipped."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    classes = sorted(set(real) | set(synthetic or {}))
    cols = min(4, len(classes))
    rows_n = -(-len(classes) // cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(3.2 * cols, 2.6 * rows_n), squeeze=False)
    bins = np.linspace(0.0, 1.0, 21)
    lines = ["| object | YCB-Video n | mean O | O >= 0.2 | clipped | no pixels | synthetic n | "
             "mean O | O >= 0.2 | clipped | no pixels |", "|---" * 11 + "|"]
    none = ClassOcclusion(np.zeros(0), 0)
    for ax, c in zip(axes.ravel(), classes):
        r, r_clipped = clip_occlusion(real.get(c, none).values)
        s, s_clipped = clip_occlusion((synthetic or {}).get(c, none).values)
        if len(r):
            ax.hist(r, bins, density=True, alpha=0.6, color="C0", label=f"YCB-Video (n={len(r)})")
        if len(s):
            ax.hist(s, bins, density=True, histtype="step", lw=2, color="C1",
                    label=f"synthetic (n={len(s)})")
        ax.set_title(names.get(c, str(c)), fontsize=9)
        ax.set_xlabel("O", fontsize=8)
        ax.legend(fontsize=7)
        synth = ([len(s), _mean(s), _frac(s), s_clipped, synthetic.get(c, none).no_pixels]
                 if synthetic is not None else [""] * 5)
        lines.append(f"| {names.get(c, c)} | {len(r)} | {_mean(r)} | {_frac(r)} | {r_clipped} | "
                     f"{real.get(c, none).no_pixels} | " + " | ".join(map(str, synth)) + " |")
    for ax in axes.ravel()[len(classes):]:
        ax.axis("off")
    fig.suptitle("occlusion factor per object: real frames vs synthetic data")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return "\n".join(lines)


def _mean(x: np.ndarray) -> str:
    return f"{x.mean():.3f}" if len(x) else "-"


def _frac(x: np.ndarray) -> str:
    return f"{(x >= 0.2).mean():.2f}" if len(x) else "-"


def plot_sweep(root: Path, sweep: dict, path: Path) -> None:
    """Achieved target O per level of a sweep: every instance (jittered), the level and its
    tolerance band."""
    import matplotlib.pyplot as plt

    from sim.dataset.instances import target_occlusion

    tol = sweep["tolerance"]
    fig, ax = plt.subplots(figsize=(6, 4))
    rng = np.random.default_rng(0)
    for e in sweep["levels"]:
        o = target_occlusion(root / e["dir"])
        x = e["level"] + rng.uniform(-0.012, 0.012, len(o))
        ax.scatter(x, o, s=4, alpha=0.5, color="tab:blue")
        ax.plot([e["level"] - 0.03, e["level"] + 0.03], [e["level"]] * 2, "k-", lw=1)
        ax.fill_between([e["level"] - 0.03, e["level"] + 0.03], e["level"] - tol,
                        e["level"] + tol, color="tab:green", alpha=0.25, lw=0)
    ax.set(xlabel="requested level", ylabel="achieved O of target instances",
           title=f"occlusion sweep (band: +-{tol})", xlim=(-0.05, 1.0), ylim=(0, 1))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
