"""YCB-Video's objects: names, class ids (1..21, the first id after them for other objects),
command-line aliases and the paper's targets (docs/design.md, "Object identity")."""

from __future__ import annotations

#: YCB-Video class id (1..21) -> object name, as in the dataset's classes.txt.
YCBV_CLASSES: dict[int, str] = {
    1: "002_master_chef_can",
    2: "003_cracker_box",
    3: "004_sugar_box",
    4: "005_tomato_soup_can",
    5: "006_mustard_bottle",
    6: "007_tuna_fish_can",
    7: "008_pudding_box",
    8: "009_gelatin_box",
    9: "010_potted_meat_can",
    10: "011_banana",
    11: "019_pitcher_base",
    12: "021_bleach_cleanser",
    13: "024_bowl",
    14: "025_mug",
    15: "035_power_drill",
    16: "036_wood_block",
    17: "037_scissors",
    18: "040_large_marker",
    19: "051_large_clamp",
    20: "052_extra_large_clamp",
    21: "061_foam_brick",
}
YCBV_IDS: dict[str, int] = {name: cid for cid, name in YCBV_CLASSES.items()}

#: First class id given to objects outside the YCB-Video set.
FIRST_EXTRA_ID = 22

#: Short command-line names.
ALIASES: dict[str, str] = {
    "drill": "035_power_drill",
    "banana": "011_banana",
    "pitcher": "019_pitcher_base",
    "clamp": "052_extra_large_clamp",
    "large_clamp": "051_large_clamp",
    "master_chef_can": "002_master_chef_can",
    "cracker_box": "003_cracker_box",
    "sugar_box": "004_sugar_box",
    "soup_can": "005_tomato_soup_can",
    "mustard": "006_mustard_bottle",
    "tuna_can": "007_tuna_fish_can",
    "pudding_box": "008_pudding_box",
    "gelatin_box": "009_gelatin_box",
    "potted_meat_can": "010_potted_meat_can",
    "bleach": "021_bleach_cleanser",
    "bowl": "024_bowl",
    "mug": "025_mug",
    "wood_block": "036_wood_block",
    "scissors": "037_scissors",
    "marker": "040_large_marker",
    "foam_brick": "061_foam_brick",
}
ALIAS_OF: dict[str, str] = {name: alias for alias, name in ALIASES.items()}

#: The objects of the paper (the four rotation-regression targets).
PAPER_TARGETS = ("035_power_drill", "011_banana", "019_pitcher_base", "052_extra_large_clamp")


def canonical_name(name_or_alias: str) -> str:
    """Return the full object name for an alias (``drill``) or a full name; others unchanged."""
    return ALIASES.get(name_or_alias, name_or_alias)
