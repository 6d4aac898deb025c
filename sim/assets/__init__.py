"""The object catalogue: built-in procedural objects and real models loaded from a folder.

>>> from sim.assets import load_catalog
>>> catalog = load_catalog()              # the built-ins
>>> drill = catalog.get("drill")          # by alias or by full name
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from sim.assets.asset import Asset, AssetError, Symmetry
from sim.core.ycbv_classes import ALIAS_OF, YCBV_IDS, canonical_name

__all__ = ["Asset", "AssetError", "Catalog", "Symmetry", "builtin_asset", "load_catalog"]

MODEL_POINTS = 2620  # as many as a YCB-Video points.xyz holds
#: the built-ins (sim/assets/builtin.py): one look-alike of every YCB-Video object. Named here so
#: that the catalogue lists, resolves and numbers them without importing the mesh libraries
#: (trimesh, manifold3d, scipy), which sim-generate's driver does not need.
BUILTIN_NAMES = tuple(YCBV_IDS)


@cache
def builtin_asset(name: str) -> Asset:
    """Build one built-in object by full name (deterministic: same mesh and points every time)."""
    import trimesh

    from sim.assets.builtin import BUILTIN_SPECS
    from sim.assets.shapes import assemble

    builder, mass, (group, axis) = BUILTIN_SPECS[name]
    mesh, collision = assemble(builder())
    seed = YCBV_IDS[name]
    points, _ = trimesh.sample.sample_surface(mesh, MODEL_POINTS, seed=seed)
    return Asset(name, YCBV_IDS[name], mesh, collision, mass, Symmetry(group, axis), points)


class Catalog:
    """Objects by name: the built-ins, overridden and extended by the models of a folder, with
    one class id each (sim/assets/class_table.py)."""

    def __init__(self, assets_dir: str | Path | None = None):
        self.assets_dir = Path(assets_dir) if assets_dir else None
        self._loaded: dict[str, Asset] = {}
        self._replaces: dict[str, str] = {}  # built-in name -> the loaded model in its place
        if self.assets_dir is not None:
            from sim.assets.class_table import class_table
            from sim.assets.loader import is_bop_folder, load_models_folder

            table = class_table(load_models_folder(self.assets_dir), self.assets_dir,
                                is_bop_folder(self.assets_dir))
            self._loaded = {a.name: a for a in table.assets}
            self._replaces = table.replaces

    @property
    def names(self) -> list[str]:
        return sorted((set(BUILTIN_NAMES) - set(self._replaces)) | set(self._loaded))

    def alias(self, name: str) -> str:
        """The command-line names of an object besides its own: its alias (``drill``), and for a
        model in a built-in's place that built-in's name and alias."""
        built_in = next((b for b, n in self._replaces.items() if n == name), None)
        if built_in is None:
            return ALIAS_OF.get(name, "")
        return ", ".join(x for x in (ALIAS_OF.get(built_in), built_in) if x)

    def builtin_of(self, name: str) -> str:
        """The built-in a loaded model stands in place of (itself when it has a built-in's
        name); AssetError when there is none."""
        built_in = next((b for b, n in self._replaces.items() if n == name), None)
        built_in = built_in or (name if name in BUILTIN_NAMES else None)
        if built_in is None:
            raise AssetError(f"{name} is not in a built-in's place (no built-in to compare)")
        return built_in

    def source(self, name: str) -> str:
        return str(self.assets_dir) if name in self._loaded else "builtin"

    def resolve(self, name_or_alias: str) -> str:
        """The full name of an object, or AssetError listing the valid names."""
        name = canonical_name(name_or_alias)
        name = self._replaces.get(name, name)
        if name not in self.names:
            valid = ", ".join(f"{n} ({ALIAS_OF[n]})" if n in ALIAS_OF else n for n in self.names)
            raise AssetError(f"unknown object {name_or_alias!r}; valid names: {valid}")
        return name

    def get(self, name_or_alias: str) -> Asset:
        name = self.resolve(name_or_alias)
        return self._loaded[name] if name in self._loaded else builtin_asset(name)

    def class_table(self) -> dict[int, str]:
        """class id -> name of every object, without building the built-ins' meshes."""
        return {(self._loaded[n].class_id if n in self._loaded else YCBV_IDS[n]): n
                for n in self.names}

    def __iter__(self):
        return (self.get(n) for n in self.names)


def load_catalog(assets_dir: str | Path | None = None) -> Catalog:
    """The catalogue: built-ins, plus the YCB-Video or BOP models folder ``assets_dir``."""
    return Catalog(assets_dir)

