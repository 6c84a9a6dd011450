"""``Config.descriptor_cap``: the shape-context term of the data costs bounded per sample.

* off (0, the default) the costs are those without the option, bit for bit;
* on, every path (compiled, dense numpy, per-entry numpy) gives the same costs, bit for bit;
* a cost never rises with the cap, drops only where the context disagrees by more than the
  cap, and stays at least the cost without the context term;
* the value is validated.
"""

from __future__ import annotations

import numpy as np
import pytest

from toonrig.core import geometry as geo
from toonrig.core.config import Config
from toonrig.core.drawing import drawing_from_curves
from toonrig.core.solver import candidates as cand
from toonrig.core.solver import kernels, stages
from toonrig.core.solver.state import prepare
from toonrig.core.testing.drawings import grid_strokes

CAP = 0.3


@pytest.fixture(scope="module")
def problem():
    ref = grid_strokes(30, seed=3)
    dfm = ref.copy()
    left = ref[..., 0].mean(1) < 30.0
    dfm[left] = geo.apply(geo.rigid(0.6, np.array([2.0, 1.0])), ref[left])
    dfm[:3, :, 1] *= -1.0  # mirrored candidates and contexts too
    config = Config(mirror_filled_only=False)
    setup = prepare(drawing_from_curves(ref), drawing_from_curves(dfm), config)
    pool = stages.initial_pool(setup, config, np.random.default_rng(0), None)
    assert pool is not None and pool.mirror.any()
    return setup, config, pool


def costs(problem, monkeypatch, path: str, **changes) -> np.ndarray:
    setup, config, pool = problem
    config = config.replace(**changes)
    monkeypatch.setattr(kernels, "wanted", lambda entries, threshold: path == "compiled")
    monkeypatch.setattr(cand, "_dense_wanted", lambda query, field, entries: path == "dense")
    out = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, config, None,
                           setup.p_desc)
    assert out is not None
    return out


PATHS = ["dense", "per-entry"] + (["compiled"] if kernels.available() else [])


@pytest.mark.parametrize("path", PATHS)
def test_no_cap_is_the_default_and_changes_nothing(problem, monkeypatch, path):
    assert Config().descriptor_cap == 0.0 and Config().context_cap == float("inf")
    plain = costs(problem, monkeypatch, path)
    np.testing.assert_array_equal(costs(problem, monkeypatch, path, descriptor_cap=0.0), plain)
    # a cap at the most an L1 of two histograms can be changes nothing either
    np.testing.assert_array_equal(costs(problem, monkeypatch, path, descriptor_cap=2.0), plain)


def test_every_path_gives_the_same_capped_costs(problem, monkeypatch):
    first = costs(problem, monkeypatch, PATHS[0], descriptor_cap=CAP)
    for path in PATHS[1:]:
        np.testing.assert_array_equal(costs(problem, monkeypatch, path, descriptor_cap=CAP),
                                      first)


def test_the_cap_bounds_only_the_context_term(problem, monkeypatch):
    config = problem[1]
    plain = costs(problem, monkeypatch, "dense")
    capped = costs(problem, monkeypatch, "dense", descriptor_cap=CAP)
    bare = costs(problem, monkeypatch, "dense", descriptor_weight=0.0)
    assert (capped <= plain).all()
    assert (capped >= bare - 1e-5).all()
    # the context term now adds at most descriptor_weight * cap (where the cap is not hit)
    open_ = plain < config.data_cost_cap
    added = (capped - bare)[open_]
    assert added.max() <= config.descriptor_weight * CAP + 1e-5
    lowered = capped < plain
    assert lowered.any() and (~lowered & open_).any()  # some contexts disagree, some agree


@pytest.mark.parametrize("value", [-0.1, float("nan"), float("inf")])
def test_descriptor_cap_is_validated(value):
    with pytest.raises(ValueError, match="descriptor_cap"):
        Config(descriptor_cap=value)
