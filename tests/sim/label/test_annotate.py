"""Boxes resolved to the catalogue's names, filtered by --objects; bad names named."""

from __future__ import annotations

import warnings

import pytest

from sim.assets import load_catalog
from sim.label.annotate import resolve_boxes
from sim.label.frames import LabelError

BOXES = {"000001": {"drill": (0, 0, 10, 10), "banana": (5, 5, 20, 20)},
         "000002": {"soup_can": (1, 1, 9, 9)}}


@pytest.fixture(scope="module")
def catalog(ycb_sample):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the sample's missing textures
        return load_catalog(ycb_sample)


def test_aliases_become_the_models_names(catalog):
    boxes = resolve_boxes(BOXES, catalog, None)
    assert boxes == {"000001": {"035_power_drill": (0, 0, 10, 10),
                                "011_banana": (5, 5, 20, 20)},
                     "000002": {"005_tomato_soup_can": (1, 1, 9, 9)}}


def test_objects_keep_their_boxes_and_frames_without_them_go(catalog):
    boxes = resolve_boxes(BOXES, catalog, ("banana",))
    assert boxes == {"000001": {"011_banana": (5, 5, 20, 20)}}


def test_unknown_or_unboxed_objects_are_named(catalog):
    with pytest.raises(LabelError, match="--objects: no box in --boxes for 019_pitcher_base"):
        resolve_boxes(BOXES, catalog, ("pitcher",))
    with pytest.raises(LabelError, match="--boxes frame 000002: unknown object 'tin'"):
        resolve_boxes({"000002": {"tin": (0, 0, 2, 2)}}, catalog, None)
