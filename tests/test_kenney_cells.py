"""benchmarks/kenney_cells.py: cells cut from Kenney's sheet are the data folder's pose files,
with each part's true placement (skipped without the third-party data folder)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent


def _module():
    spec = importlib.util.spec_from_file_location(
        "kenney_cells", HERE.parent / "benchmarks" / "kenney_cells.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["kenney_cells"] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_cell_names_are_checked():
    kc = _module()
    assert kc.parse_cell("r1c7") == (1, 7)
    for bad in ("r3c0", "r0c9", "x1", "r1"):
        with pytest.raises(ValueError):
            kc.parse_cell(bad)


def test_cut_cells_match_the_derived_pose_files(tmp_path):
    kc = _module()
    if not kc.SHEET.is_file():
        pytest.skip(f"third-party data not here: {kc.SHEET} (see ../shared/data/SOURCES.md)")
    from toonrig.core.svg import read_svg

    written = kc.cut_cells(kc.SHEET, ["r0c0", "r1c0"], tmp_path)
    truth = json.loads((tmp_path / "player_cells_gt.json").read_text())
    derived_gt = json.loads((kc.DATA / "player_parts_gt.json").read_text())
    for cell in ("r0c0", "r1c0"):
        mine, theirs = read_svg(written[cell]), read_svg(kc.DATA / f"player_{cell}.svg")
        assert mine.n_curves == theirs.n_curves == 247
        a = np.sort(mine.curves.reshape(-1, 8), axis=0)
        b = np.sort(theirs.curves.reshape(-1, 8), axis=0)
        assert np.abs(a - b).max() < 1e-9  # the same geometry, the sheet's own
        parts = {e["part"]: e["matrix_abcdef"] for e in truth[f"player_{cell}.svg"]}
        assert set(parts) == {"legLeft", "legRight", "body", "armLeft", "handLeft",
                              "armRight", "handRight", "head"}
        for entry in derived_gt[f"player_{cell}.svg"]:
            assert np.allclose(parts[entry["part"]], entry["matrix_abcdef"], atol=1e-5)
    assert not any(Path(p).is_relative_to(HERE.parent) for p in written.values())
