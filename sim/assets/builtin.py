"""The built-in catalogue: procedural look-alikes of YCB-Video objects at their real size.

Sizes (metres) are the real objects': measured on the scans in ``shared/ycb_sample`` (drill,
banana, mustard bottle, soup can, cracker box: oriented bounding box) and otherwise the published
YCB dimensions (Calli et al., "The YCB object and model set", 2015; scissors 87 x 200 x 14 mm,
82 g). Masses are the published
ones. Each object is built in its own frame (z up, bounding-box centre at the origin); the
frames are not YCB-Video's (docs/design.md, "Synthetic to real").
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sim.assets.shapes import (
    Part,
    box,
    cylinder,
    extrude_xy,
    revolve,
    rounded_box,
    tube,
)
from sim.assets.symmetry import (
    BOX_GROUP,
    CYLINDER_FLIP,
    IDENTITY,
    ROT_Y_180,
    ROT_Z_180,
    SQUARE_PRISM_GROUP,
)

BLACK = (0.08, 0.08, 0.09)
GREY = (0.55, 0.56, 0.58)


def power_drill() -> list[Part]:
    """035: barrel along +x (chuck forward), pistol grip down, battery pack at the bottom."""
    body = (0.05, 0.45, 0.55)
    z_barrel = 0.060
    return [
        Part(cylinder(0.0285, 0.13, (-0.030, 0, z_barrel), "x"), body),
        Part(rounded_box((0.05, 0.05, 0.05), 0.012, (-0.070, 0, z_barrel + 0.005)), body),
        Part(cylinder(0.019, 0.030, (0.050, 0, z_barrel), "x", radius_top=0.017), GREY),
        Part(cylinder(0.014, 0.025, (0.077, 0, z_barrel), "x", radius_top=0.010), BLACK),
        Part(cylinder(0.003, 0.010, (0.0935, 0, z_barrel), "x"), GREY),
        Part(_grip(), BLACK),
        Part(rounded_box((0.010, 0.012, 0.028), 0.003, (-0.004, 0, 0.016)), (0.7, 0.1, 0.1)),
        Part(rounded_box((0.100, 0.057, 0.040), 0.008, (-0.035, 0, -0.0735)), BLACK),
    ]


def _grip():
    import manifold3d as m3

    top = rounded_box((0.045, 0.036, 0.02), 0.008, (-0.032, 0, 0.040))
    bottom = rounded_box((0.050, 0.040, 0.02), 0.008, (-0.042, 0, -0.052))
    return m3.Manifold.batch_hull([top, bottom])


def banana() -> list[Part]:
    """011: a curved tube in the x-y plane, thin stem at one end, blunt dark tip at the other."""
    t = np.linspace(0.0, 1.0, 25)
    angle = np.deg2rad(-49 + 98 * t)
    radius_of_curve = 0.1135
    path = np.stack([radius_of_curve * np.sin(angle), radius_of_curve * np.cos(angle),
                     np.zeros_like(t)], axis=1)
    radii = 0.0060 + 0.0125 * np.sin(np.pi * np.clip((t - 0.12) / 0.88, 0, 1)) ** 0.6
    radii[t < 0.12] = 0.0060
    stem_dir = path[0] - path[1]
    stem_dir /= np.linalg.norm(stem_dir)
    stem = np.stack([path[0] + s * stem_dir for s in (0.0, 0.012)])
    return [
        Part(tube(path[1:], radii[1:]), (0.93, 0.80, 0.20)),
        Part(tube(stem, np.array([0.0050, 0.0045])), (0.35, 0.28, 0.12)),
        Part(tube(np.stack([path[-1], path[-1] + 0.004 * (path[-1] - path[-2]) /
                            np.linalg.norm(path[-1] - path[-2])]), np.array([0.005, 0.004])),
             (0.25, 0.20, 0.10)),
    ]


def pitcher_base() -> list[Part]:
    """019: a tall open jug (tapered towards the top), handle on -x, spout on +x."""
    height, wall = 0.235, 0.004
    outer = [(0.054, 0.0), (0.054, 0.10), (0.050, 0.18), (0.045, height)]
    inner = [(0.045 - wall, height), (0.050 - wall, 0.18), (0.054 - wall, 0.10),
             (0.054 - wall, 0.010)]
    profile = [(0.0, 0.0)] + outer + inner + [(0.0, 0.010)]
    jug = revolve(profile).translate((0, 0, -height / 2))
    s = np.linspace(0, 1, 13)
    handle_path = np.stack([-0.050 - 0.032 * np.sin(np.pi * s), np.zeros_like(s),
                            0.085 - 0.15 * s], axis=1)
    import manifold3d as m3

    spout = m3.Manifold.hull_points(np.array([
        [0.040, -0.022, 0.020], [0.040, 0.022, 0.020], [0.035, -0.030, 0.1175],
        [0.035, 0.030, 0.1175], [0.074, -0.006, 0.1175], [0.074, 0.006, 0.1175],
        [0.050, 0.0, 0.005]]))
    spout = m3.Manifold.batch_boolean([spout, cylinder(0.045 - wall, 0.2, (0, 0, 0.04))],
                                      m3.OpType.Subtract)
    blue = (0.45, 0.65, 0.85)
    return [Part(jug, blue), Part(tube(handle_path, np.full(len(s), 0.012)), blue),
            Part(spout, blue)]


def spring_clamp(size: tuple[float, float, float]) -> list[Part]:
    """051/052: an A-shaped spring clamp in the x-y plane (jaws at +y), thickness along z.

    Two mirrored arms and a pivot along x: exactly symmetric under a half turn about y (the
    YCB clamps' 2-fold symmetry), and under nothing else.
    """
    w, h, t = size
    hw, hh = w / 2, h / 2
    arm = [(0.004, hh), (0.010, hh), (0.016, 0.25 * hh), (hw, -hh + 0.03),
           (hw - 0.024, -hh), (0.008, 0.05 * hh), (0.004, 0.25 * hh)]
    grip = [(0.55 * hw, -0.15 * hh), (0.3 * hw, -0.35 * hh), (hw - 0.024, -hh),
            (hw, -hh + 0.03)]
    jaw_y = (0.55 * hh, hh)
    parts: list[Part] = []
    for side in (1.0, -1.0):
        parts += [
            Part(extrude_xy(_mirrored(arm, side), 0.55 * t), (0.95, 0.45, 0.05)),
            Part(box((0.012, jaw_y[1] - jaw_y[0], t), (side * 0.0115, np.mean(jaw_y), 0)), BLACK),
            Part(extrude_xy(_mirrored(grip, side), t), BLACK),
        ]
    parts.append(Part(cylinder(0.006, 0.05, (0, 0.1 * hh, 0), "x"), GREY))
    return parts


def _mirrored(polygon: list[tuple[float, float]], side: float) -> list[tuple[float, float]]:
    """The polygon scaled by ``side`` (+1 or -1) in x: the right arm or its mirror image."""
    return [(side * x, y) for x, y in polygon]


def can(diameter: float, height: float, rgb) -> list[Part]:
    """A food can: a cylinder with slightly raised rims."""
    r = diameter / 2
    return [Part(cylinder(r - 0.002, height, (0, 0, 0)), rgb),
            Part(cylinder(r, 0.006, (0, 0, height / 2 - 0.003)), GREY),
            Part(cylinder(r, 0.006, (0, 0, -height / 2 + 0.003)), GREY)]


def plain_box(size, rgb) -> list[Part]:
    """A carton with a light stripe across one face (a label)."""
    sx, sy, sz = size
    return [Part(box(size), rgb),
            Part(box((sx * 0.6, sy + 0.001, sz * 0.25), (0, 0, sz * 0.15)), (0.95, 0.95, 0.9))]


def mustard_bottle() -> list[Part]:
    """006: oval bottle, shoulder, and an off-centre tilted nozzle cap."""
    import manifold3d as m3

    yellow = (0.95, 0.80, 0.10)
    body = cylinder(0.0285, 0.14, (0, 0, -0.025)).scale((1.0, 0.096 / 0.057, 1.0))
    shoulder = m3.Manifold.batch_hull([
        cylinder(0.0285, 0.002, (0, 0, 0.045)).scale((1.0, 0.096 / 0.057, 1.0)),
        cylinder(0.016, 0.002, (0, 0.012, 0.068))])
    cap = cylinder(0.014, 0.02, (0, 0.012, 0.078))
    nozzle = cylinder(0.006, 0.018, radius_top=0.003).rotate((-20, 0, 0))
    nozzle = nozzle.translate((0, 0.015, 0.094))
    return [Part(body, yellow), Part(shoulder, yellow), Part(cap, (0.9, 0.2, 0.1)),
            Part(nozzle, (0.9, 0.2, 0.1))]


def bleach_bottle() -> list[Part]:
    """021: rectangular bottle with a cap offset towards one side."""
    import manifold3d as m3

    body = rounded_box((0.065, 0.098, 0.20), 0.015, (0, 0, -0.02))
    neck = m3.Manifold.batch_hull([rounded_box((0.06, 0.09, 0.01), 0.012, (0, 0, 0.075)),
                                   cylinder(0.015, 0.005, (0, 0.025, 0.10))])
    cap = cylinder(0.016, 0.025, (0, 0.025, 0.1125))
    return [Part(body, (0.92, 0.92, 0.95)), Part(neck, (0.92, 0.92, 0.95)),
            Part(cap, (0.2, 0.35, 0.8))]


def bowl() -> list[Part]:
    """024: a shallow open bowl with a foot ring."""
    prof = [(0.0, 0.0), (0.035, 0.0), (0.04, 0.004), (0.0795, 0.053), (0.0755, 0.053),
            (0.037, 0.008), (0.0, 0.008)]
    return [Part(revolve(prof).translate((0, 0, -0.0265)), (0.85, 0.25, 0.2))]


def mug() -> list[Part]:
    """025: an open cylindrical mug with a side handle (on +x)."""
    r, h = 0.040, 0.082
    prof = [(0.0, 0.0), (r, 0.0), (r, h), (r - 0.004, h), (r - 0.004, 0.006), (0.0, 0.006)]
    s = np.linspace(0, 1, 11)
    handle = np.stack([r - 0.002 + 0.032 * np.sin(np.pi * s), np.zeros_like(s),
                       0.025 - 0.05 * s], axis=1)
    red = (0.80, 0.15, 0.15)
    return [Part(revolve(prof).translate((0, 0, -h / 2)), red),
            Part(tube(handle, np.full(len(s), 0.006)), red)]


def marker() -> list[Part]:
    """040: a pen along x with a wider cap at +x."""
    return [Part(cylinder(0.0075, 0.090, (-0.0155, 0, 0), "x"), (0.95, 0.95, 0.95)),
            Part(cylinder(0.009, 0.031, (0.045, 0, 0), "x"), BLACK)]


def scissors() -> list[Part]:
    """037: closed scissors in the x-y plane, blades along +x, thickness along z.

    Two blades stacked in z, a round thumb loop (+y) and a longer finger loop (-y) of
    different sizes: no rotation maps it onto itself.
    """
    import manifold3d as m3

    t = 0.014
    upper = extrude_xy([(-0.012, 0.007), (0.100, 0.0015), (0.100, -0.001), (-0.012, -0.003)],
                       0.0028).translate((0, 0, 0.0014))
    lower = extrude_xy([(-0.012, 0.003), (0.094, 0.0025), (0.088, -0.0045), (-0.012, -0.007)],
                       0.0028).translate((0, 0, -0.0014))
    thumb = m3.Manifold.batch_boolean(
        [cylinder(0.0185, t, (-0.052, 0.0250, 0)), cylinder(0.0125, 2 * t, (-0.052, 0.0250, 0))],
        m3.OpType.Subtract)
    finger = m3.Manifold.batch_boolean(
        [cylinder(0.020, t).scale((1.6, 1.0, 1.0)), cylinder(0.013, 2 * t).scale((1.9, 1.0, 1.0))],
        m3.OpType.Subtract).translate((-0.068, -0.0235, 0))
    arms = [tube(np.array([[-0.038, 0.016, 0.0], [-0.004, 0.002, 0.0]]), np.full(2, 0.0045)),
            tube(np.array([[-0.041, -0.016, 0.0], [-0.004, -0.003, 0.0]]), np.full(2, 0.0045))]
    handle = (0.10, 0.25, 0.75)
    return [Part(upper, GREY), Part(lower, GREY), Part(thumb, handle), Part(finger, handle),
            *[Part(a, handle) for a in arms],
            Part(cylinder(0.004, 0.008, (0, 0, 0)), BLACK)]


def potted_meat_can() -> list[Part]:
    """010: a rounded rectangular tin with a lid rim."""
    return [Part(rounded_box((0.05, 0.097, 0.076), 0.01, (0, 0, -0.003)), (0.2, 0.35, 0.7)),
            Part(rounded_box((0.052, 0.099, 0.006), 0.002, (0, 0, 0.038)), GREY)]


# name -> (builder, mass in kg, symmetry as (discrete group, continuous axis))
Spec = tuple[Callable[[], list[Part]], float, tuple]
_Z = np.array([0.0, 0.0, 1.0])
_X = np.array([1.0, 0.0, 0.0])


def _can_spec(diameter: float, height: float, rgb: tuple, mass: float) -> Spec:
    """A cylindrical can (metres, kg): free rotation about z, and the flip."""
    return (lambda: can(diameter, height, rgb)), mass, (CYLINDER_FLIP, _Z)


def _carton_spec(size: tuple, rgb: tuple, mass: float) -> Spec:
    """A labelled carton (``plain_box``) of ``size`` (metres) and mass (kg): the box group."""
    return (lambda: plain_box(size, rgb)), mass, (BOX_GROUP, None)


def _block_spec(size: tuple, rgb: tuple, mass: float, group: np.ndarray) -> Spec:
    """A bare block of ``size`` (metres) and mass (kg) with the symmetry ``group``."""
    return (lambda: [Part(box(size), rgb)]), mass, (group, None)


def _clamp_spec(size: tuple, mass: float) -> Spec:
    """A spring clamp of bounding ``size`` (metres): the half turn about y."""
    return (lambda: spring_clamp(size)), mass, (np.stack([np.eye(3), ROT_Y_180]), None)


BUILTIN_SPECS: dict[str, Spec] = {
    "002_master_chef_can": _can_spec(0.102, 0.139, (0.15, 0.3, 0.6), 0.414),
    "003_cracker_box": _carton_spec((0.164, 0.072, 0.214), (0.85, 0.15, 0.1), 0.411),
    "004_sugar_box": _carton_spec((0.089, 0.038, 0.175), (0.95, 0.9, 0.55), 0.514),
    "005_tomato_soup_can": _can_spec(0.067, 0.102, (0.8, 0.1, 0.1), 0.349),
    "006_mustard_bottle": (mustard_bottle, 0.603, (IDENTITY, None)),
    "007_tuna_fish_can": _can_spec(0.085, 0.033, (0.3, 0.5, 0.8), 0.171),
    "008_pudding_box": _carton_spec((0.110, 0.035, 0.089), (0.55, 0.35, 0.2), 0.187),
    "009_gelatin_box": _carton_spec((0.085, 0.028, 0.073), (0.9, 0.3, 0.5), 0.097),
    "010_potted_meat_can": (potted_meat_can, 0.370, (np.stack([np.eye(3), ROT_Z_180]), None)),
    "011_banana": (banana, 0.066, (IDENTITY, None)),
    "019_pitcher_base": (pitcher_base, 0.178, (IDENTITY, None)),
    "021_bleach_cleanser": (bleach_bottle, 1.131, (IDENTITY, None)),
    "024_bowl": (bowl, 0.147, (IDENTITY, _Z)),
    "025_mug": (mug, 0.118, (IDENTITY, None)),
    "035_power_drill": (power_drill, 0.895, (IDENTITY, None)),
    "036_wood_block": _block_spec((0.085, 0.085, 0.200), (0.8, 0.65, 0.4), 0.729,
                                  SQUARE_PRISM_GROUP),
    "037_scissors": (scissors, 0.082, (IDENTITY, None)),
    "040_large_marker": (marker, 0.016, (IDENTITY, _X)),
    "051_large_clamp": _clamp_spec((0.125, 0.165, 0.032), 0.125),
    "052_extra_large_clamp": _clamp_spec((0.165, 0.213, 0.037), 0.202),
    "061_foam_brick": _block_spec((0.075, 0.050, 0.050), (0.85, 0.2, 0.15), 0.028, BOX_GROUP),
}
