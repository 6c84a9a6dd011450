"""The app's Qt-free models: no Qt import, change events, colours that follow the clusters."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from toonrig.app.colouring import ColouringModel, rig_colours
from toonrig.app.events import Event, EventedModel
from toonrig.app.palette import PALETTE
from toonrig.app.session_model import SessionModel
from toonrig.app.throttle import DisplayThrottle
from toonrig.core.sampling import Samples

MODELS = ("toonrig.app.events", "toonrig.app.session_model", "toonrig.app.colouring",
          "toonrig.app.corrections_model", "toonrig.app.throttle", "toonrig.app.palette")


def test_models_import_no_qt() -> None:
    code = ("import sys\n"
            f"for name in {MODELS!r}:\n"
            "    __import__(name)\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('PySide6', 'shiboken6', 'PyQt5', 'PyQt6'))\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "", f"a model imports Qt: {out.stdout.strip()}"


def test_event_connect_emit_disconnect_and_block() -> None:
    got: list = []
    ev = Event("x")
    ev.connect(got.append)
    ev.connect(got.append)  # once only
    ev.emit(1)
    with ev.blocked():
        ev.emit(2)
    ev.disconnect(got.append)
    ev.emit(3)
    assert got == [1]


class _Model(EventedModel):
    FIELDS = ("a", "b")

    def __init__(self) -> None:
        super().__init__()
        self.a = 0
        self.b = None


def test_evented_model_emits_on_change_only() -> None:
    m = _Model()
    seen: list = []
    m.events.a.connect(lambda v: seen.append(("a", v)))
    m.events.changed.connect(lambda name, v: seen.append(("changed", name, v)))
    m.a = 0  # same value: nothing
    m.a = 5
    m.b = np.arange(3)
    m.b = np.arange(3)  # an equal array: nothing
    assert [e[:2] for e in seen] == [("a", 5), ("changed", "a"), ("changed", "b")]
    with pytest.raises(AttributeError):
        m.update(c=1)


def test_session_model_transitions(examples) -> None:
    from toonrig.core.svg import read_svg

    m = SessionModel()
    fields: list[str] = []
    m.events.changed.connect(lambda name, _v: fields.append(name))
    ref = read_svg(examples / "arm_ref.svg")
    m.open_drawings(ref, None)
    assert m.reference is ref and not m.both_open and m.current_rig() is None
    assert "reference" in fields
    m.path, m.dirty = None, True
    m.drop_rig()
    assert not m.dirty and m.target is None


def _samples(curves: list[int]) -> Samples:
    c = np.asarray(curves, dtype=np.int64)
    xy = np.stack([c.astype(float), np.zeros(len(c))], 1)
    return Samples(xy=xy, curve=c, t=np.zeros(len(c)), tangent=np.zeros((len(c), 2)))


def test_colouring_keeps_colours_of_kept_clusters_across_snapshots_and_samplings() -> None:
    model = ColouringModel()
    redraws: list = []
    model.redraw.connect(lambda: redraws.append(1))
    ref = _samples([0, 0, 1, 1, 2, 2, 3, 3])
    model.set_samples(ref, ref)
    labels = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    model.show_labels(labels, labels, 4, 4)
    first = model.handle_colours(2).tolist()
    # the solver renumbers the same two clusters: they keep their colours
    model.show_labels(1 - labels, 1 - labels, 4, 4)
    assert model.handle_colours(2).tolist() == first[::-1]
    # a re-solve with other samples (another sampling) and a third cluster split off
    model.clear(keep=True)
    assert model.sample_colours is None
    fine = _samples([0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3])
    model.set_samples(fine, fine)
    new = np.array([2, 2, 2, 2, 2, 2, 0, 0, 0, 1, 1, 1])
    model.show_labels(new, new, 4, 4)
    colours = model.handle_colours(3).tolist()
    assert colours[2] == first[0]          # curves 0-1 kept their cluster's colour
    assert colours[0] == first[1] or colours[1] == first[1]  # the split part keeps one
    assert len(set(colours)) == 3 and len(redraws) == 4


def test_a_cluster_keeps_its_colour_in_both_panes_when_one_frame_is_relabelled() -> None:
    """Mid-iteration the solver labels one frame with new candidate labels (same numbering
    space): the same cluster has label 0 in one frame and 2 in the other."""
    model = ColouringModel()
    s = _samples([0, 0, 1, 1])
    model.set_samples(s, s)
    model.show_labels(np.array([0, 0, 1, 1]), np.array([0, 0, 1, 1]), 2, 2)
    before = model.ref_curves.tolist(), model.def_curves.tolist()
    model.show_labels(np.array([2, 2, 3, 3]), np.array([0, 0, 1, 1]), 2, 2)  # forward stage
    assert (model.ref_curves.tolist(), model.def_curves.tolist()) == before
    # a finished solve: every handle its own colour, still the clusters' colours
    from toonrig.core.solver.result import SolveResult

    res = SolveResult(s, s, np.zeros((2, 2, 3)), np.zeros((2, 2)), np.array([1, 1, 0, 0]),
                      np.array([1, 1, 0, 0]), np.arange(4), (1.0,), {})
    model.show_result(res, 2, 2)
    assert (model.ref_curves.tolist(), model.def_curves.tolist()) == before


def test_one_sided_pictures_never_shift_the_colours_of_the_next_coherent_one() -> None:
    model = ColouringModel()
    s = _samples([0, 0, 1, 1, 2, 2])
    model.set_samples(s, s)
    a = np.array([0, 0, 1, 1, 2, 2])
    model.show_labels(a, a, 3, 3)
    base = model.ref_curves.tolist()
    # a forward stage merges curves 0-1 into the first cluster in the reference only
    model.show_labels(np.array([3, 3, 3, 3, 4, 4]), a, 3, 3, as_base=False)
    assert model.ref_curves.tolist()[:2] == [base[0]] * 2
    # the next coherent picture (renumbered) is matched against the last coherent one
    c = np.array([2, 2, 0, 0, 1, 1])
    model.show_labels(c, c, 3, 3)
    assert model.ref_curves.tolist() == base and model.def_curves.tolist() == base


def test_display_throttle_drops_intermediate_and_keeps_the_last() -> None:
    now = [0.0]
    th: DisplayThrottle[int] = DisplayThrottle(0.06, clock=lambda: now[0])
    shown = []
    for k in range(10):  # a snapshot every 10 ms
        now[0] = 0.01 * k
        item = th.offer(k)
        if item is None:
            item = th.take()
        if item is not None:
            shown.append(item)
    last = th.flush()
    assert shown == [0, 6] and last == 9
    assert th.offered == 10 and th.shown == 3
    assert th.due() == float("inf")


def test_rig_colours_are_stored_or_a_function_of_the_rig(arm_rig) -> None:
    from dataclasses import replace

    derived = rig_colours(arm_rig)
    assert rig_colours(arm_rig).tolist() == derived.tolist()
    assert len(set(derived.tolist())) == arm_rig.n_handles
    chosen = tuple(PALETTE[(7 + h) % len(PALETTE)] for h in range(arm_rig.n_handles))
    assert [PALETTE[c] for c in rig_colours(replace(arm_rig, colours=chosen))] == list(chosen)


@pytest.fixture(scope="module")
def arm_rig():
    from toonrig.core.config import Config
    from toonrig.core.rig import build_rig
    from toonrig.core.solver import solve
    from toonrig.core.svg import read_svg
    from toonrig.resources import example_pairs

    ref_path, def_path = example_pairs()["arm"]
    config = Config(samples_per_curve=4, iterations=2)
    ref, dfm = read_svg(ref_path, config), read_svg(def_path, config)
    return build_rig(ref, dfm, solve(ref, dfm, config), config)
