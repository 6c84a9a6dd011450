"""Rig file (version 1): round trips, relative paths, and every refusal is one RigFileError line."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.errors import RigFileError
from toonrig.core.pose import Pose
from toonrig.core.rig import build_rig
from toonrig.core.rigfile import load_rig, save_rig

sys.path.insert(0, str(Path(__file__).parent))
import rigkit  # noqa: E402


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rig")
    _, _, ref, de, res = rigkit.write_arm(folder)
    rig = build_rig(ref, de, res, Config(seed=3))
    path = save_rig(rig, folder / "arm.rig.json")
    return rig, path


def _copy(made, tmp_path) -> Path:
    _, path = made
    for name in ("ref.svg", "def.svg", path.name):
        shutil.copy(path.parent / name, tmp_path / name)
    return tmp_path / path.name


def test_round_trip_restores_everything(made) -> None:
    rig, path = made
    data = json.loads(path.read_text())
    assert data["format"] == "toonrig.rig" and data["version"] == 1
    assert data["reference"]["path"] == "ref.svg" and len(data["reference"]["sha256"]) == 64
    assert len(data["weights"]) == len(data["labels"]) == len(data["correspondence"]) == 40
    assert set(data["handles"][0]) == {"matrix", "pivot", "parent"}
    assert set(data["samples"]["reference"]) == {"xy", "curve", "t"}
    back = load_rig(path)
    assert back.config == rig.config
    for a, b in [(back.weights, rig.weights), (back.control_weights, rig.control_weights),
                 (back.result.handles, rig.result.handles), (back.pivots, rig.pivots),
                 (back.result.ref_samples.xy, rig.result.ref_samples.xy),
                 (back.result.def_samples.t, rig.result.def_samples.t)]:
        assert np.array_equal(a, b)
    assert np.array_equal(back.result.correspondence, rig.result.correspondence)
    assert np.array_equal(back.result.ref_labels, rig.result.ref_labels)
    np.testing.assert_allclose(back.result.ref_samples.tangent, rig.result.ref_samples.tangent,
                               atol=1e-9)
    assert back.pose is None
    np.testing.assert_allclose(back.frame(0.5), rig.frame(0.5), atol=1e-12)


def test_pose_round_trip_and_relative_paths(made, tmp_path) -> None:
    rig, path = made
    pose = Pose.identity(2).rotated(1, 0.4, rig.pivots[1]).moved(0, 1.5, 2.0)
    sub = tmp_path / "rigs"
    sub.mkdir()
    for name in ("ref.svg", "def.svg"):
        shutil.copy(path.parent / name, tmp_path / name)
    ref = rig.reference.__class__(**{**rig.reference.__dict__, "source": tmp_path / "ref.svg"})
    de = rig.deformed.__class__(**{**rig.deformed.__dict__, "source": tmp_path / "def.svg"})
    moved = rig.__class__(ref, de, rig.config, rig.result, rig.weights, rig.control_weights,
                          pose)
    out = save_rig(moved, sub / "posed.rig.json")
    assert json.loads(out.read_text())["deformed"]["path"] == "../def.svg"
    # the folder moves as a whole: relative paths still resolve
    shutil.move(str(tmp_path), str(tmp_path.parent / (tmp_path.name + "_moved")))
    moved = tmp_path.parent / (tmp_path.name + "_moved") / "rigs" / "posed.rig.json"
    with pytest.raises(RigFileError, match="outside the rig file's folder"):
        load_rig(moved)
    back = load_rig(moved, allow_outside=True)
    assert np.array_equal(back.pose.transforms, pose.transforms)


def test_missing_control_weights_are_recomputed_and_unknown_keys_ignored(made, tmp_path) -> None:
    rig, _ = made
    path = _copy(made, tmp_path)
    data = json.loads(path.read_text())
    del data["control_weights"]
    data["from_the_future"] = {"anything": [1, 2]}
    path.write_text(json.dumps(data))
    back = load_rig(path)
    np.testing.assert_allclose(back.control_weights, rig.control_weights, atol=1e-12)


def _refused(path: Path, match: str) -> str:
    with pytest.raises(RigFileError, match=match) as info:
        load_rig(path)
    message = str(info.value)
    assert "\n" not in message and path.name in message
    return message


@pytest.mark.parametrize("damage, match", [
    (lambda t: "hello", "not JSON"),
    (lambda t: t[: len(t) // 2], "truncated"),
    (lambda t: "", "not JSON"),
    (lambda t: "[1, 2]", "not a toonrig rig file"),
    (lambda t: t.replace('"version":1', '"version":2'), "newer toonrig"),
    (lambda t: t.replace('"version":1', '"version":"1"'), "bad version"),
])
def test_corrupt_truncated_newer_files_are_refused(made, tmp_path, damage, match) -> None:
    path = _copy(made, tmp_path)
    path.write_text(damage(path.read_text()))
    _refused(path, match)


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["weights"].pop(), "weights: 39 rows for 40 samples"),
    (lambda d: d["handles"][0].__setitem__("matrix", [[1, 0], [0, 1]]), r"handles\[0\]\.matrix"),
    (lambda d: d["labels"].__setitem__(0, 7), r"labels: index 7 out of range"),
    (lambda d: d["correspondence"].__setitem__(0, 10**6),
     r"correspondence\[0\]: should be at most 200000"),
    (lambda d: d["weights"][0].__setitem__(0, -0.5), r"weights\[0\]\[0\]: should be at least 0"),
    (lambda d: d["weights"][0].__setitem__(0, "x"), r"weights\[0\]\[0\]: should be a number"),
    (lambda d: d["samples"]["reference"]["curve"].__setitem__(0, 99), "curves its SVG"),
    (lambda d: d.__setitem__("samples", None), "samples: should be an object"),
    (lambda d: d.__setitem__("reference", "ref.svg"), "reference: should be an object"),
    (lambda d: d["params"].__setitem__("iterations", 0),
     r"params\.iterations: should be at least 1"),
    (lambda d: d.__setitem__("pose", {"transforms": [[1]]}), "pose.transforms"),
])
def test_wrong_shapes_are_refused(made, tmp_path, edit, match) -> None:
    path = _copy(made, tmp_path)
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))
    _refused(path, match)


def test_changed_or_missing_svgs_are_refused(made, tmp_path) -> None:
    path = _copy(made, tmp_path)
    ref = tmp_path / "ref.svg"
    ref.write_text(ref.read_text().replace("</svg>", "<!-- edited --></svg>"))
    message = _refused(path, "not the file the rig was made from")
    assert "reference" in message and "sha256" in message
    ref.unlink()  # missing gives the very same message: a rig file is no oracle
    assert _refused(path, "reference SVG") == message
    ref.mkdir()
    assert _refused(path, "reference SVG") == message


def test_missing_and_unreadable_rig_file(tmp_path) -> None:
    _refused(tmp_path / "nothing.rig.json", "no such rig file")
    (tmp_path / "folder.rig.json").mkdir()
    _refused(tmp_path / "folder.rig.json", "is a folder")


def test_saving_needs_drawings_from_files() -> None:
    ref, de, res = rigkit.arm()
    rig = build_rig(ref, de, res, Config())
    with pytest.raises(RigFileError, match="not read from a file"):
        save_rig(rig, "/tmp/never.rig.json")


def test_a_rig_file_with_a_huge_integer_is_one_line(tmp_path) -> None:
    from toonrig.core.rigfile import load_rig

    bad = tmp_path / "digits.rig.json"
    bad.write_text('{"version": ' + "9" * 5000 + "}")  # past Python's 4,300-digit limit
    with pytest.raises(RigFileError, match="digits.rig.json: corrupt or truncated rig file"):
        load_rig(bad)
