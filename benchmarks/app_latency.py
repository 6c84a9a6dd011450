"""Event-loop latency of the app during a solve (does the window stay responsive?).

A 10 ms QTimer ping runs on the main thread while the window solves a bundled example and
recolours both panes at every snapshot; the report gives how late the ping fired (max, p99,
median) for the solver in a child process (the app's default) and, for comparison, the same
solver iterated in a worker thread (where its C extensions hold the GIL).

    python benchmarks/app_latency.py [--example person] [--repeat 3] [--offscreen]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time


def measure(example: str, mode: str, step_delay_ms: int) -> dict[str, float]:
    """One solve in a fresh window; returns latency figures in ms and the solve time in s."""
    from PySide6.QtCore import QSettings, QTimer
    from PySide6.QtWidgets import QApplication

    from toonrig.app.latency import LatencyProbe
    from toonrig.app.window import MainWindow
    from toonrig.core.solver import iter_solve
    from toonrig.resources import example_pairs

    app = QApplication.instance() or QApplication(sys.argv[:1])
    settings = QSettings(os.devnull, QSettings.Format.IniFormat)
    window = MainWindow(settings=settings, solver=iter_solve if mode == "thread" else None)
    window.show_error = lambda *a: print("error:", *a[:2], file=sys.stderr)  # type: ignore
    window.resize(1280, 720)
    window.show()
    window.open_pair(*example_pairs()[example])
    window.panel.step_delay.setValue(step_delay_ms)
    probe = LatencyProbe()
    snaps: list = []
    window.snapshot_received.connect(snaps.append)
    done: dict[str, float] = {}
    window.solve_finished.connect(lambda r: (done.setdefault("t", time.perf_counter()),
                                             QTimer.singleShot(30, app.quit)))
    window.solve_failed.connect(lambda m: QTimer.singleShot(0, app.quit))
    app.processEvents()
    probe.start()
    start = time.perf_counter()
    QTimer.singleShot(0, window.run_solve)
    app.exec()
    probe.stop()
    window.wait_for_threads()
    window.close()
    delays = probe.delays_ms or [0.0]
    return {"max_ms": max(delays), "p99_ms": probe.percentile_ms(99),
            "median_ms": statistics.median(delays), "solve_s": done.get("t", start) - start,
            "snapshots": float(len(snaps))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--example", default="person")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--step-delay-ms", type=int, default=0,
                        help="the app's 'show each step' pause (0: as fast as the solver)")
    parser.add_argument("--offscreen", action="store_true", help="QT_QPA_PLATFORM=offscreen")
    args = parser.parse_args()
    if args.offscreen:
        os.environ["QT_QPA_PLATFORM"] = "offscreen"
    print(f"example {args.example}, step delay {args.step_delay_ms} ms, {args.repeat} runs each;"
          f" platform {os.environ.get('QT_QPA_PLATFORM', 'default')}")
    # As run() does at start-up: start the solver's fork server before the first solve (starting
    # it forks the GUI process once, a one-off pause of tens of ms that the app takes while idle).
    from toonrig.app import solve_process

    solve_process.warm_up()
    print(f"{'mode':8} {'max ms':>8} {'p99 ms':>8} {'median':>8} {'solve s':>8} {'snaps':>6}")
    for mode in ("process", "thread"):
        for _ in range(args.repeat):
            r = measure(args.example, mode, args.step_delay_ms)
            print(f"{mode:8} {r['max_ms']:8.1f} {r['p99_ms']:8.1f} {r['median_ms']:8.2f} "
                  f"{r['solve_s']:8.2f} {int(r['snapshots']):6d}")


if __name__ == "__main__":  # required: the solver's child processes import the main module
    main()
