"""report.md from an EvalResult: the prose is a template (eval/templates/report.md), the
tables are rendered here (Table-1 style, then by bins of 0.1, sweep level and occluder)."""

from __future__ import annotations

import math
from pathlib import Path
from string import Template

from eval.binning import FINE_BINS, BinStats
from eval.results import EvalResult, GroupBins, MethodSummary
from sim.dataset.instances import OCCLUDERS

TEMPLATE = Path(__file__).with_name("templates") / "report.md"
#: a sweep level no case of a method fell in
NO_CASES = BinStats("", 0.0, 1.0, 0, 0, math.nan, math.nan, math.nan)


def cell(b: BinStats) -> str:
    """``mean ± ci95 (n; k no output)``, ``- (n)`` when no case has a pose."""
    missed = f"; {b.no_output} no output" if b.no_output else ""
    if b.n == b.no_output:
        return f"- ({b.n}{missed})"
    ci = "" if math.isnan(b.ci95) else f" ± {b.ci95:.1f}"
    return f"{b.mean:.1f}{ci} ({b.n}{missed})"


def _number(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.1f}"


def _table(header: str, labels: list[str], rows: list[tuple[str, list[BinStats]]]) -> list[str]:
    return ["", header, "", "| method | " + " | ".join(labels) + " |",
            "|---|" + "---|" * len(labels),
            *(f"| {name} | " + " | ".join(cell(c) for c in cells) + " |" for name, cells in rows)]


def error_tables(methods: tuple[MethodSummary, ...], key: str) -> list[str]:
    """The tables of one error kind: paper bins with AUCs, fine bins, and (for a sweep or a
    benchmark) by level or part, and by level or part and occluder."""
    title = "symmetry-aware rotation error" if key == "rot_err_sym_deg" else "rotation error"
    lines = [f"### {title} (degrees)", "",
             "| method | low (O < 0.2) | moderate (O ≥ 0.2) | all | median | no output | "
             "VOCap AUC 0-180° | ADD VOCap AUC | ADD-S VOCap AUC |",
             "|---|---|---|---|---|---|---|---|---|"]
    for m in methods:
        s = m.errors[key]
        lines.append(f"| {m.method} | {cell(s.paper_bin('low'))} | "
                     f"{cell(s.paper_bin('moderate'))} | {cell(s.all)} | "
                     f"{_number(s.all.median)} | {s.all.no_output} | "
                     f"{s.vocap_auc_rotation_180:.3f} | {s.vocap_auc_add:.3f} | "
                     f"{s.vocap_auc_adds:.3f} |")
    fine = [label for label, _, _ in FINE_BINS]
    lines += _table("By occlusion factor (achieved O), bins of 0.1:", fine,
                    [(m.method, list(m.errors[key].bins.fine_bins)) for m in methods])
    groups = sorted({g for m in methods for g in m.errors[key].bins.groups})
    if groups:
        def by_level(bins: GroupBins) -> list[BinStats]:
            return [bins.groups.get(g, NO_CASES) for g in groups]

        lines += _table("By sweep level or benchmark part (a level is nominal, the target "
                        "occlusion asked for):", groups,
                        [(m.method, by_level(m.errors[key].bins)) for m in methods])
        split = [(f"{m.method} ({mode})", bins) for m in methods
                 for mode, bins in m.errors[key].occluders.items()]
        if split:
            lines += _table("By level or part and occluder (how each frame reached its level):",
                            groups, [(name, by_level(bins)) for name, bins in split])
            lines += _table("By achieved O and occluder, bins of 0.1:", fine,
                            [(name, list(bins.fine_bins)) for name, bins in split])
    return lines + [""]


def _score(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.3f}"


def bop_tables(methods: tuple[MethodSummary, ...]) -> list[str]:
    """The BOP section: each method's AR by the paper's bins and overall, its three average
    recalls and median re / te overall, then AR by bins of 0.1 (none when no method has BOP
    scores)."""
    scored = [m for m in methods if m.bop is not None]
    if not scored:
        return []
    lines = ["### BOP scores (average recall, BOP 2019+ protocol)", "",
             "AR = mean of AR_VSD, AR_MSSD and AR_MSPD, each the mean recall over its "
             "thresholds (MSSD 0.05-0.5 of the diameter, MSPD 5-50 px x width / 640, VSD "
             "tau 0.05-0.5 of the diameter and thresholds 0.05-0.5, delta 15 mm); a case "
             "without an estimate is a miss. Cells: AR (n).", "",
             "| method | low (O < 0.2) | moderate (O ≥ 0.2) | all | AR_VSD | AR_MSSD | "
             "AR_MSPD | median re (°) | median te (mm) |", "|---|---|---|---|---|---|---|---|---|"]
    for m in scored:
        b = m.bop
        cells = [f"{_score(x.ar)} ({x.n})" for x in (b.paper_bin("low"),
                                                     b.paper_bin("moderate"), b.all)]
        lines.append(f"| {m.method} | " + " | ".join(cells) + f" | {_score(b.all.ar_vsd)} | "
                     f"{_score(b.all.ar_mssd)} | {_score(b.all.ar_mspd)} | "
                     f"{_number(b.all.re_median_deg)} | {_number(b.all.te_median_m * 1e3)} |")
    fine = [label for label, _, _ in FINE_BINS]
    lines += ["", "AR by occlusion factor, bins of 0.1:", "",
              "| method | " + " | ".join(fine) + " |", "|---|" + "---|" * len(fine)]
    lines += [f"| {m.method} | " + " | ".join(f"{_score(x.ar)} ({x.n})"
                                              for x in m.bop.fine_bins) + " |" for m in scored]
    return lines + [""]


def occluder_counts(cases: list[tuple[str, str]]) -> str:
    """Which frames used which occluder, per sweep level, from (group, occluder) per case
    (empty when not recorded)."""
    parts = []
    for g in sorted({group for group, _ in cases}):
        used = [o for group, o in cases if group == g and o]
        counts = [f"{used.count(m)} {m}" for m in OCCLUDERS if m in used]
        if counts:
            parts.append(f"{g or 'all'}: {', '.join(counts)}")
    return ("Occluders placed by occlusion control (target instances): " + "; ".join(parts)
            + " (per frame in samples.csv, column occluder).") if parts else ""


def report_markdown(result: EvalResult, cases: list[tuple[str, str]],
                    overlays: dict[str, str]) -> str:
    """report.md: the template's prose filled in, the tables of every error kind, and the
    overlay figure of each method (method -> file name). ``cases``: (group, occluder) of every
    case of the test set."""
    skipped = {k: v for k, v in result.skipped.items() if v}
    tables = [line for key in result.error_keys for line in error_tables(result.methods, key)]
    tables += bop_tables(result.methods)
    figures = [line for method, name in overlays.items() for line in (
        f"Overlays, {method} (best, median and worst case per occlusion bin):", "",
        f"![overlays {method}]({name})", "")]
    occluders = occluder_counts(cases)
    text = Template(TEMPLATE.read_text()).substitute(
        object=result.object["name"], test_data=result.test_data, cases=result.cases,
        skipped=(f"skipped: {', '.join(f'{v} {k}' for k, v in skipped.items())}" if skipped
                 else "none skipped"),
        asset_source=result.object["asset_source"], symmetry=result.object["symmetry"]["kind"],
        clipped=result.clipped_below_0 + result.clipped_above_1, below=result.clipped_below_0,
        above=result.clipped_above_1, occluders="\n" + occluders if occluders else "",
        tables="\n".join(tables), overlays="\n".join(figures))
    return text.rstrip("\n") + "\n"


def replace_section(doc: Path, section: str, begin: str, end: str) -> None:
    """Replace the part of the Markdown file ``doc`` from the marker ``begin`` to ``end`` (both
    kept) by ``section``, or append the markers and ``section`` where the file has none (a
    missing file is created). The markers are HTML comments, e.g. ``<!-- table1:begin -->``."""
    block = f"{begin}\n{section.strip(chr(10))}\n{end}"
    text = doc.read_text() if doc.exists() else ""
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        text = head + block + rest.split(end, 1)[1]
    else:
        text = (text.rstrip("\n") + "\n\n" if text.strip() else "") + block + "\n"
    doc.write_text(text)
