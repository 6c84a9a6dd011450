"""Drag latency: re-skin + redraw time per mouse-move while dragging a handle.

For each bundled example: solve (default settings), build the rig, show it in the app's main
window and feed a drag of 200 mouse moves to the posing editor; each move is timed from the
event to the end of a synchronous repaint of the posed pane (re-skin with the precomputed
Skinner, painter paths updated in place, handles moved, the view painted). Also times the
autosave written after each drag. Target: under 16 ms per move (60 frames/s).

Run: ``QT_QPA_PLATFORM=offscreen /work/venv/bin/python benchmarks/drag_latency.py``
(or under Xvfb for a real window system).
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> int:
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from PySide6.QtCore import QPointF, QSettings
    from PySide6.QtWidgets import QApplication

    from toonrig.app.window import MainWindow
    from toonrig.core.config import Config
    from toonrig.core.rig import build_rig
    from toonrig.core.rigfile import save_rig
    from toonrig.core.solver import solve
    from toonrig.core.svg import read_svg
    from toonrig.resources import example_pairs

    app = QApplication.instance() or QApplication(sys.argv[:1])
    tmp = Path(tempfile.mkdtemp())
    print(f"{'example':8} {'curves':>6} {'handles':>7} {'moves':>5} {'median ms':>9} "
          f"{'p95 ms':>7} {'max ms':>7} {'skin ms':>7} {'autosave ms':>11}")
    for name, (ref_path, def_path) in example_pairs().items():
        config = Config()
        ref, dfm = read_svg(ref_path, config), read_svg(def_path, config)
        rig = build_rig(ref, dfm, solve(ref, dfm, config), config)
        window = MainWindow(settings=QSettings(str(tmp / f"{name}.ini"),
                                               QSettings.Format.IniFormat),
                            autosave_path=tmp / f"{name}.autosave.rig.json")
        window.resize(1280, 720)
        window.show()
        app.processEvents()
        window.studio.load_session(rig)
        app.processEvents()
        editor, view = window.studio.editor, window.def_pane
        h = int(np.argmax(np.bincount(rig.curve_handles(), minlength=rig.n_handles)))
        centre = editor.handles[h].pos()
        times, skins = [], []
        editor.begin_drag(h, "move", centre)
        for i in range(200):
            a = 2 * math.pi * i / 200
            p = QPointF(centre.x() + 40 * math.sin(a), centre.y() + 25 * math.sin(2 * a))
            start = time.perf_counter()
            editor.drag_to(p)
            view.viewport().repaint()
            times.append(time.perf_counter() - start)
            s0 = time.perf_counter()
            rig.skinner.skin(editor.pose.transforms)
            skins.append(time.perf_counter() - s0)
        editor.end_drag()
        s0 = time.perf_counter()
        save_rig(window.studio.rig, tmp / f"{name}.rig.json")
        autosave = time.perf_counter() - s0
        ms = np.array(times) * 1000
        print(f"{name:8} {ref.n_curves:6d} {rig.n_handles:7d} {len(ms):5d} "
              f"{np.median(ms):9.2f} {np.percentile(ms, 95):7.2f} {ms.max():7.2f} "
              f"{np.median(skins) * 1000:7.3f} {autosave * 1000:11.1f}")
        window.studio.undo.setClean()
        window.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
