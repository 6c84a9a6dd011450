"""Progress inside the solver's stages, and cancelling from inside them."""

from __future__ import annotations

import threading

import numpy as np

from toonrig.core.config import Config
from toonrig.core.drawing import drawing_from_curves
from toonrig.core.geometry import apply, rigid
from toonrig.core.solver import iter_solve
from toonrig.core.solver.progress import Progress, Watch, checkpoint, sub


def pair():
    t = np.linspace(0, 1, 4)[:, None]
    curves = np.stack([np.hstack([t * 10 + 12 * k, np.sin(t * 3 + k)]) for k in range(8)])
    moved = curves.copy()
    moved[4:] = apply(rigid(0.4, np.array([2.0, 1.0])), curves[4:])
    return drawing_from_curves(curves), drawing_from_curves(moved)


def run(config: Config, cancel=None, on_event=None):
    events: list[Progress] = []

    def callback(event: Progress) -> None:
        events.append(event)
        if on_event is not None:
            on_event(event)

    gen = iter_solve(*pair(), config, cancel, progress=callback)
    snaps = []
    while True:
        try:
            snaps.append(next(gen))
        except StopIteration as stop:
            return stop.value, snaps, events


def test_every_stage_reports_and_overall_progress_only_grows() -> None:
    config = Config(iterations=2)
    result, snaps, events = run(config)
    assert result is not None
    stages = [e.stage for e in events]
    for name in ("sampling", "candidates", "forward", "reverse", "bidirectional", "refit"):
        assert name in stages
    overall = [e.overall for e in events]
    assert all(0.0 <= x <= 1.0 for x in overall)
    assert all(b >= a - 1e-12 for a, b in zip(overall, overall[1:], strict=False))
    assert all(0.0 <= e.fraction <= 1.0 for e in events)
    # the events sit between the snapshots on the same scale
    assert overall[-1] <= snaps[-1].progress + 1e-12
    # 2 whole-curve iterations and the hybrid's iterations with labels below the curve
    assert {e.iteration for e in events} == set(range(2 + config.sample_label_iterations))


def test_cancel_from_inside_a_stage_stops_before_its_snapshot() -> None:
    cancel = threading.Event()

    def on_event(event: Progress) -> None:
        if event.stage == "reverse":
            cancel.set()

    result, snaps, _ = run(Config(iterations=3), cancel, on_event)
    assert result is None
    assert [s.stage for s in snaps] == ["candidates", "forward"]


def test_cancel_inside_candidates_yields_nothing() -> None:
    cancel = threading.Event()
    result, snaps, _ = run(Config(iterations=1), cancel,
                           lambda e: cancel.set() if e.stage == "candidates" else None)
    assert result is None and snaps == []


def test_watch_throttles_and_maps_fractions() -> None:
    got: list[Progress] = []
    watch = Watch(None, got.append, interval=3600.0)
    assert not watch.stage("candidates", 0.2, 0.4)
    assert not watch(0.5) and not watch(0.75)  # throttled: only the stage start reported
    assert [(e.stage, e.fraction, e.overall) for e in got] == [("candidates", 0.0, 0.2)]
    watch.interval = 0.0
    part = sub(watch, 0.5, 1.0)
    assert not checkpoint(part, 0.5)
    assert got[-1].fraction == 0.75 and abs(got[-1].overall - 0.35) < 1e-12
    cancel = threading.Event()
    watch = Watch(cancel)
    assert not watch.is_set()
    cancel.set()
    assert watch.is_set() and checkpoint(watch, 0.1) and checkpoint(cancel, 0.1)
    assert not checkpoint(None, 0.3)
