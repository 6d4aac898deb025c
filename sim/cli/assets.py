"""``sim-assets``: list, export and preview the object catalogue, and register a scanned model
to a built-in one.

    sim-assets list
    sim-assets --assets tests/data/ycb_sample/models register drill --out data/scans_registered
    sim-generate --assets data/scans_registered --objects drill ...   # the scan, built-in frame
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim.assets import AssetError, load_catalog
from sim.core.errors import fail
from sim.formats.ycbv_writer import write_models


def main(argv: list[str] | None = None) -> int:
    # --assets is accepted before and after the command (the later one wins)
    assets = argparse.ArgumentParser(add_help=False)
    assets.add_argument("--assets", metavar="DIR", default=argparse.SUPPRESS,
                        help="a YCB-Video or BOP models folder, beside the built-ins")
    parser = argparse.ArgumentParser(prog="sim-assets", description=__doc__, parents=[assets])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="a table of the objects", parents=[assets])
    export = sub.add_parser("export", help="write the catalogue as a YCB-Video models/ folder",
                            parents=[assets])
    export.add_argument("--out", required=True, metavar="DIR")
    show = sub.add_parser("show", help="render a 4-view turntable PNG of one object",
                          parents=[assets])
    show.add_argument("name")
    show.add_argument("--out", required=True, metavar="PNG")
    register = sub.add_parser(
        "register", parents=[assets],
        help="move the --assets model of an object into its built-in's frame (rigid ICP)")
    register.add_argument("name", help="the object (e.g. drill): --assets' model and the built-in")
    register.add_argument("--out", required=True, metavar="DIR",
                          help="a models folder to write <name>/ and registration.json into")
    args = parser.parse_args(argv)
    try:
        catalog = load_catalog(getattr(args, "assets", None))
        if args.command == "list":
            print(list_table(catalog))
        elif args.command == "export":
            export_models(catalog, Path(args.out))
        elif args.command == "register":
            register_model(catalog, args.name, Path(args.out))
        else:
            show_png(catalog, args.name, Path(args.out))
    except AssetError as exc:
        return fail("sim-assets", exc)
    return 0


def list_table(catalog) -> str:
    """A Markdown table: name, alias, YCB id, extents (cm), symmetry, source."""
    rows = ["| name | alias | id | extents (cm) | symmetry | source |",
            "|---|---|---|---|---|---|"]
    for a in catalog:
        ext = " x ".join(f"{e * 100:.1f}" for e in a.extents)
        rows.append(f"| {a.name} | {catalog.alias(a.name)} | {a.class_id} | {ext} | "
                    f"{a.symmetry.describe()} | {catalog.source(a.name)} |")
    return "\n".join(rows)


def export_models(catalog, out: Path) -> None:
    """The catalogue as a YCB-Video models folder (``sim.formats.ycbv_writer.write_models``:
    ``<name>/textured.obj``, ``points.xyz`` and ``models_info.json`` with the symmetries)."""
    write_models(out, list(catalog), catalog.source)
    print(f"wrote {len(catalog.names)} models to {out}")


def register_model(catalog, name: str, out: Path) -> None:
    """The --assets model of ``name`` registered to the built-in of the same name and written
    to ``out`` (sim/assets/registration.py), with the residual printed."""
    from sim.assets import builtin_asset
    from sim.assets.registration import register, write_registered

    full = catalog.resolve(name)
    if catalog.source(full) == "builtin":
        raise AssetError(f"register {name}: --assets has no model of {full} (a YCB-Video "
                         "models folder with <name>/textured.obj) to register")
    scan, builtin = catalog.get(full), builtin_asset(catalog.builtin_of(full))
    if scan.source is None or not (Path(scan.source) / "textured.obj").is_file():
        raise AssetError(f"register {name}: {scan.source} is not a YCB-Video model folder")
    reg = register(scan.mesh, builtin.mesh)
    folder = write_registered(Path(scan.source), out, reg, builtin.points_hash(),
                              scan.points_hash())
    j = reg.to_json()
    print(f"registered {full} to the built-in {builtin.name}: mean surface distance "
          f"{j['scan_to_builtin_mm']['mean']:.2f} mm scan to built-in, "
          f"{j['builtin_to_scan_mm']['mean']:.2f} mm built-in to scan (90 %: "
          f"{j['scan_to_builtin_mm']['p90']:.1f} / {j['builtin_to_scan_mm']['p90']:.1f} mm); "
          f"the best other pose ({j['runner_up_angle_deg']:.0f} deg away) fits "
          f"{reg.ratio:.2f}x worse; wrote {folder}")


def show_png(catalog, name: str, out: Path) -> None:
    import cv2

    from sim.render.preview import turntable

    sheet = turntable(catalog.get(name))
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
