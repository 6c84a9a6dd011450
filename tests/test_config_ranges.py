"""Every setting is checked where it is made (``--set``, rig files): NaN and infinity
anywhere, and sizes, counts and energies out of range, are one-line errors, not failures deep
inside a stage (found by fuzzing ``toonrig rig --set``)."""

from __future__ import annotations

import math
from dataclasses import fields

import pytest

from toonrig.core.config import DEFAULT_CONFIG, Config


def test_the_defaults_are_in_range() -> None:
    assert DEFAULT_CONFIG._range_problems() == []


@pytest.mark.parametrize("name", [f.name for f in fields(Config)
                                  if isinstance(getattr(DEFAULT_CONFIG, f.name), float)])
def test_no_float_setting_takes_nan_or_infinity(name) -> None:
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match=name):
            DEFAULT_CONFIG.replace(**{name: bad})


@pytest.mark.parametrize("name, bad", [
    ("descriptor_rings", 0), ("descriptor_sectors", -1), ("score_points", 0),
    ("local_support", 0), ("repair_contact_points", 0), ("arclength_resolution", 1),
    ("distance_grid", 10**12), ("max_local_candidates", -1), ("seed", -1),
    ("descriptor_radius", -1.0), ("descriptor_spacing", 0.0), ("scale_size", 0.0),
    ("svg_arc_max_degrees", 0.0), ("label_cost", 1e308), ("smooth_weight", 1e15),
    ("data_cost_cap", 1e300), ("min_extent", -1.0),
])
def test_sizes_counts_and_energies_out_of_range_are_refused(name, bad) -> None:
    with pytest.raises(ValueError, match=f"{name} must be"):
        DEFAULT_CONFIG.replace(**{name: bad})
