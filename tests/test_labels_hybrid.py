"""Labels below the curve after whole-curve iterations (issue 12): ``sample_label_iterations``
and the stay margin of ``stages.stay_hook``."""

from __future__ import annotations

import numpy as np

from toonrig.core.config import Config
from toonrig.core.geometry import rigid
from toonrig.core.solver import candidates as cand
from toonrig.core.solver.stages import stay_hook
from toonrig.core.solver.state import State


def _pool():
    mirror = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return cand.from_matrices(np.stack([rigid(0.0, np.zeros(2)), rigid(0.5, np.ones(2)),
                                        mirror]))


def test_a_sample_leaves_its_label_only_for_a_clearly_better_fit():
    pool = _pool()
    state = State(pool=pool, ref_ids=np.array([0, 0, 2, -1]), def_ids=np.array([1]))
    hook = stay_hook(state, margin=3.0, free_cost=2.0, keep_flipped=10.0)
    assert hook is not None
    costs = np.array([[1.0, 0.5, 4.0],    # fits its own label well: the others cost 3 more
                      [5.0, 1.0, 4.0],    # poorly fit by its own: free to move
                      [9.0, 0.0, 8.0],    # on a mirrored label: the others cost 10 more
                      [2.0, 2.0, 2.0]])   # no label yet: unchanged
    out = hook(costs, pool, False)
    np.testing.assert_allclose(out, [[1.0, 3.5, 7.0], [5.0, 1.0, 4.0], [19.0, 10.0, 8.0],
                                     [2.0, 2.0, 2.0]])
    # the reverse direction uses the deformed labels
    np.testing.assert_allclose(hook(np.array([[0.0, 1.0, 0.0]]), pool.inverse(), True),
                               [[3.0, 1.0, 3.0]])
    assert np.argmin(out[0]) == 0 and np.argmin(out[1]) == 1 and np.argmin(out[2]) == 2
    assert stay_hook(state, margin=0.0) is None


def test_locked_samples_keep_their_label_whatever_their_fit():
    """``locked`` (``sample_label_targeted_only``: samples without elastic targets) pay
    ``keep_flipped`` for any other label, even a poorly fit one, in their own direction."""
    pool = _pool()
    state = State(pool=pool, ref_ids=np.array([0, 0]), def_ids=np.array([1, 1]))
    locked = (np.array([False, True]), np.array([True, False]))
    hook = stay_hook(state, margin=3.0, free_cost=2.0, keep_flipped=10.0, locked=locked)
    costs = np.array([[5.0, 1.0, 4.0], [5.0, 1.0, 4.0]])  # both poorly fit by their own
    np.testing.assert_allclose(hook(costs, pool, False), [[5.0, 1.0, 4.0], [5.0, 11.0, 14.0]])
    np.testing.assert_allclose(hook(np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]),
                                    pool.inverse(), True),
                               [[10.0, 1.0, 10.0], [3.0, 1.0, 3.0]])


def test_with_targeted_only_a_cut_out_keeps_whole_curves():
    """The bundled ``person`` is short cut-out parts, none with elastic targets: bent softly,
    the plain hybrid splits some of its curves between handles; with
    ``sample_label_targeted_only`` none is split."""
    from toonrig.core.solver import solve
    from toonrig.core.svg import read_svg
    from toonrig.core.testing.soft import make_soft_case
    from toonrig.resources import example_pairs

    plain = Config(sample_label_iterations=2, sample_label_targeted_only=False)
    case = make_soft_case(read_svg(example_pairs()["person"][0], plain), 0, style="cut-out",
                          config=plain)

    def split_curves(config: Config) -> int:
        result = solve(case.reference, case.deformed, config)
        curve, labels = result.ref_samples.curve, result.ref_labels
        return sum(np.unique(labels[curve == c]).size > 1 for c in np.unique(curve))

    assert split_curves(plain) >= 1
    assert split_curves(plain.replace(sample_label_targeted_only=True)) == 0


def test_the_margin_composes_with_the_pins_hook():
    pool = _pool()
    state = State(pool=pool, ref_ids=np.array([1]), def_ids=np.array([1]))
    seen = []

    def pins(costs, labels, reverse, cancel=None):
        seen.append(reverse)
        return costs + np.array([0.0, 0.0, 5.0])

    hook = stay_hook(state, margin=1.0, free_cost=np.inf, then=pins)
    np.testing.assert_allclose(hook(np.zeros((1, 3)), pool, False), [[1.0, 0.0, 6.0]])
    assert seen == [False]


def test_the_config_checks_its_fields():
    import pytest

    from toonrig.core.errors import ToonrigError

    for bad in ({"sample_label_iterations": -1}, {"sample_label_margin": -1.0},
                {"sample_label_free_cost": float("nan")}):
        with pytest.raises((ToonrigError, ValueError)):
            Config(**bad)
