"""The sample budget (sampling.sample_within_budget): the most samples per curve that fit
``max_samples``, found without sampling every rate in turn (a rate of 100,000 had hung)."""

from __future__ import annotations

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.drawing import drawing_from_curves
from toonrig.core.errors import LimitError
from toonrig.core.sampling import sample_curves, sample_within_budget


def drawing(n: int, seed: int):
    rng = np.random.default_rng(seed)
    start = rng.uniform(0, 100, (n, 1, 2))
    curves = start + np.cumsum(rng.uniform(-5, 15, (n, 4, 2)), axis=1)  # lengths vary
    return drawing_from_curves(curves)


def stepping_down(ref, dfm, config: Config) -> int:
    """The rate by the old loop: one lower at a time until both frames fit."""
    k = config.samples_per_curve
    while True:
        used = config.replace(samples_per_curve=k,
                              min_samples_per_curve=min(config.min_samples_per_curve, k))
        if (max(len(sample_curves(ref.curves, used)), len(sample_curves(dfm.curves, used)))
                <= config.max_samples or k <= config.budget_min_samples_per_curve):
            return k
        k -= 1


@pytest.mark.parametrize("adaptive", [True, False])
@pytest.mark.parametrize("budget", [200, 333, 1000, 5000])
def test_the_rate_is_the_largest_that_fits(adaptive, budget) -> None:
    ref, dfm = drawing(40, 1), drawing(37, 2)
    config = Config(samples_per_curve=60, max_samples=budget, adaptive_samples=adaptive)
    ref_s, def_s, k = sample_within_budget(ref, dfm, config)
    assert k == stepping_down(ref, dfm, config)
    assert max(len(ref_s), len(def_s)) <= budget


def test_a_huge_rate_is_lowered_at_once() -> None:
    ref, dfm = drawing(30, 3), drawing(30, 4)
    ref_s, def_s, k = sample_within_budget(ref, dfm, Config(samples_per_curve=10**7,
                                                             max_samples=3000))
    assert max(len(ref_s), len(def_s)) <= 3000 and k >= 50


def test_too_many_curves_even_at_the_floor_is_a_limit_error() -> None:
    ref, dfm = drawing(400, 5), drawing(400, 6)
    with pytest.raises(LimitError, match="exceed the limit of 100"):
        sample_within_budget(ref, dfm, Config(max_samples=100))
