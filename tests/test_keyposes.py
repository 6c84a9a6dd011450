"""The animator's poses over many keys (core/keyposes.py): posed keys and breakdowns on the
timeline, known answers from the key-to-key interpolation; the rig file and the CLI."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import keykit  # noqa: E402

from toonrig.core import cli  # noqa: E402
from toonrig.core.config import DEFAULT_CONFIG  # noqa: E402
from toonrig.core.geometry import rigid  # noqa: E402
from toonrig.core.interpolate import ease  # noqa: E402
from toonrig.core.keyposes import EMPTY_POSES, KeyPoses, posed_transforms  # noqa: E402
from toonrig.core.pose import Pose  # noqa: E402
from toonrig.core.rigfile import load_rig, save_rig  # noqa: E402
from toonrig.core.svg import read_svg  # noqa: E402
from toonrig.core.timeline import interpolate_between  # noqa: E402

PIVOTS = np.array([[0.0, 0.0], [10.0, 0.0]])
PARENTS = np.array([-1, 0])


def _pose(*angles_shifts):
    return Pose(np.stack([rigid(math.radians(a), np.array(s, float)) for a, s in angles_shifts]))


KEYS = (Pose.identity(2), _pose((20, (5, 0)), (40, (5, 0))), _pose((-10, (0, 8)), (-60, (0, 8))),
        _pose((5, (3, 3)), (0, (3, 3))))
EASINGS = ("linear", "ease-in-out", "linear", "linear")


def _at(posed, t, loop=False):
    return posed_transforms(KEYS, posed, PIVOTS, t, EASINGS, loop, PARENTS)


def _between(a, b, s):
    return interpolate_between(a.transforms, b.transforms, PIVOTS, s, PARENTS)


def test_no_poses_is_the_keys_timeline():
    for t, (a, b, s) in {0.0: (0, 1, 0.0), 0.3: (0, 1, 0.3), 1.0: (0, 1, 1.0),
                         1.4: (1, 2, ease(0.4, "ease-in-out")), 2.5: (2, 3, 0.5),
                         3.0: (2, 3, 1.0)}.items():
        assert np.allclose(_at(EMPTY_POSES, t), _between(KEYS[a], KEYS[b], s)), t
    # a cycle: the last segment returns to the reference
    assert np.allclose(_at(EMPTY_POSES, 3.5, loop=True), _between(KEYS[3], KEYS[0], 0.5))
    assert np.allclose(_at(EMPTY_POSES, 4.0, loop=True), KEYS[0].transforms)


def test_a_posed_key_replaces_the_solved_key_and_can_be_set_aside():
    mine = _pose((90, (0, 0)), (90, (1, 1)))
    posed = EMPTY_POSES.with_pose(2.0, mine)
    assert posed.is_posed(2) and not posed.is_posed(1)
    assert np.allclose(_at(posed, 2.0), mine.transforms)
    assert np.allclose(_at(posed, 2.5), _between(mine, KEYS[3], 0.5))
    assert np.allclose(_at(posed, 1.0), KEYS[1].transforms)
    aside = posed.set_posed(2, False)
    assert not aside.is_posed(2) and aside.at(2.0) is mine
    assert np.allclose(_at(aside, 2.0), KEYS[2].transforms)
    assert aside.set_posed(2, True).is_posed(2)
    # dragging a set-aside key poses it again
    assert aside.with_pose(2.0, mine).is_posed(2)


def test_a_breakdown_is_passed_through_exactly_at_its_time_under_easing():
    bd = _pose((0, (20, -20)), (-30, (20, -20)))
    posed = EMPTY_POSES.with_pose(1.25, bd)  # on the ease-in-out segment 1 -> 2
    assert np.allclose(_at(posed, 1.25), bd.transforms)
    assert np.allclose(_at(posed, 1.0), KEYS[1].transforms)
    assert np.allclose(_at(posed, 2.0), KEYS[2].transforms)
    e_b = ease(0.25, "ease-in-out")
    e = ease(0.1, "ease-in-out")
    assert np.allclose(_at(posed, 1.1), _between(KEYS[1], bd, e / e_b))
    e = ease(0.7, "ease-in-out")
    assert np.allclose(_at(posed, 1.7), _between(bd, KEYS[2], (e - e_b) / (1 - e_b)))
    # continuous through the breakdown; other segments untouched
    assert np.allclose(_at(posed, 1.25 - 1e-7), _at(posed, 1.25 + 1e-7), atol=1e-4)
    assert np.allclose(_at(posed, 2.5), _at(EMPTY_POSES, 2.5))
    # two breakdowns in one segment, then one removed
    two = posed.with_pose(1.75, KEYS[3])
    assert two.times == (1.25, 1.75)
    assert np.allclose(_at(two, 1.75), KEYS[3].transforms)
    assert two.without(1.75).times == (1.25,)


def test_bad_posed_times_are_refused():
    with pytest.raises(ValueError):
        KeyPoses(((0.0, KEYS[1]),))  # the reference is never posed
    with pytest.raises(ValueError):
        KeyPoses(((2.0, KEYS[1]), (1.0, KEYS[2])))
    posed = EMPTY_POSES.with_pose(3.0, KEYS[1]).with_pose(1.0, KEYS[2])
    assert posed.times == (1.0, 3.0)  # kept sorted
    assert posed.with_pose(1.0 + 1e-9, KEYS[3]).times == (1.0, 3.0)  # the same time


# --- the rig file and the command line -------------------------------------------------------

def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    folder = tmp_path_factory.mktemp("keyposes")
    paths = keykit.write_keys(folder, [{"arm_l": 35.0}, {"leg_r": -30.0}])
    out = folder / "three.rig.json"
    assert cli.main(["rig", *map(str, paths), "-o", str(out), "--iterations", "2", "-q"]) == 0
    return folder, out


def test_posed_keys_round_trip_the_rig_file_and_drive_pose_and_export(three, capsys):
    folder, path = three
    rig = load_rig(path)
    h = int(np.bincount(rig.curve_handles(), minlength=rig.n_handles).argmax())
    key2 = rig.key_pose(2).moved(h, 12.0, -7.0, rig.parents)
    bd = Pose(rig.transforms_at(0.5)).rotated(h, 0.4, rig.pivots[h], rig.parents)
    posed = EMPTY_POSES.with_pose(2.0, key2).with_pose(0.5, bd)
    out = save_rig(replace(rig, posed_keys=posed), folder / "posed.rig.json")
    doc = json.loads(out.read_text())
    assert [p["t"] for p in doc["posed_keys"]["poses"]] == [0.5, 2.0]
    again = load_rig(out)
    assert again.posed_keys.times == (0.5, 2.0)
    assert np.allclose(again.frame(2.0), rig.skinner.skin(key2.transforms), atol=1e-9)
    assert np.allclose(again.frame(0.5), rig.skinner.skin(bd.transforms), atol=1e-9)
    # the CLI: --posed goes through the animator's poses, without it the solved keys
    code, _, _ = run(["pose", out, "--t", "2", "--posed", "-o", folder / "posed.svg", "-q"],
                     capsys)
    assert code == 0
    got = read_svg(folder / "posed.svg", DEFAULT_CONFIG).curves
    assert np.allclose(got, rig.skinner.skin(key2.transforms), atol=1e-5)
    code, _, _ = run(["pose", out, "--t", "2", "-o", folder / "solved.svg", "-q"], capsys)
    assert code == 0
    assert np.allclose(read_svg(folder / "solved.svg", DEFAULT_CONFIG).curves, rig.frame(2.0),
                       atol=1e-5)
    code, _, _ = run(["export", out, "--posed", "--inbetweens", "1", "-o", folder / "f", "-q"],
                     capsys)
    assert code == 0
    frames = sorted((folder / "f").glob("frame_*.svg"))
    assert len(frames) == 5
    assert np.allclose(read_svg(frames[1], DEFAULT_CONFIG).curves,
                       rig.skinner.skin(bd.transforms), atol=1e-5)
    # --posed on a rig with no posed keys: one line
    code, _, err = run(["pose", path, "--t", "1", "--posed", "-o", folder / "x.svg"], capsys)
    assert code != 0 and err.count("\n") == 1 and "no posed keys" in err
    # a posed time beyond the last key is a corrupt file, named
    doc["posed_keys"]["poses"][1]["t"] = 7.0
    bad = folder / "bad.rig.json"
    bad.write_text(json.dumps(doc))
    code, _, err = run(["pose", bad, "--t", "1", "-o", folder / "y.svg"], capsys)
    assert code != 0 and "posed_keys" in err and err.count("\n") == 1
