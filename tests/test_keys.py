"""Many keys, one rig (issue 14): the solver over keys, time across keys, rig file v2, CLI.

The drawings are a small articulated figure (tests/keykit.py) posed with known rigid part
motions per key, each key an independent SVG (paths shuffled, reversed, started elsewhere).
"""

from __future__ import annotations

import json
import shutil
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).parent))
import keykit  # noqa: E402

from toonrig.core import cli  # noqa: E402
from toonrig.core.config import DEFAULT_CONFIG  # noqa: E402
from toonrig.core.geometry import IDENTITY, bezier_points, rigid  # noqa: E402
from toonrig.core.interpolate import interpolate_handles  # noqa: E402
from toonrig.core.rig import build_key_rig  # noqa: E402
from toonrig.core.rigfile import load_rig, rig_to_dict, save_rig  # noqa: E402
from toonrig.core.solver.keys import UnrelatedKeyError, iter_solve_keys, solve_keys  # noqa: E402
from toonrig.core.svg import read_svg  # noqa: E402
from toonrig.core.timeline import (  # noqa: E402
    Timing,
    interpolate_between,
    locate,
    sequence_times,
)

FIXTURES = Path(__file__).parent / "fixtures"
SHIFTS = [(5.0, 0.0), (10.0, 2.0), (15.0, 0.0)]


# --- time across keys (pure) ----------------------------------------------------------------

def test_locate_puts_key_times_at_segment_ends() -> None:
    assert locate(0.0, 4, False) == (0, 0.0)
    assert locate(1.0, 4, False) == (0, 1.0)
    assert locate(2.5, 4, False) == (2, 0.5)
    assert locate(3.0, 4, False) == (2, 1.0)
    assert locate(7.0, 4, False) == (2, 1.0)  # clamped to the last key
    assert locate(3.5, 4, True) == (3, 0.5)  # the loop segment: last key -> reference
    assert locate(4.0, 4, True) == (3, 1.0)
    with pytest.raises(ValueError):
        locate(float("nan"), 4, False)


def test_sequence_times_cover_every_segment_once() -> None:
    two = sequence_times(2, Timing(), 3)
    assert np.array_equal(two, np.arange(5) / 4)  # exactly the two-key frames
    four = sequence_times(4, Timing(inbetweens=(1, 0, 3)))
    assert np.allclose(four, [0, 0.5, 1, 2, 2.25, 2.5, 2.75, 3])
    cycle = sequence_times(3, Timing(loop=True), 1)
    assert np.allclose(cycle, [0, 0.5, 1, 1.5, 2, 2.5])  # the reference does not repeat
    with pytest.raises(ValueError):
        Timing(easings=("bouncy",))


def test_interpolate_between_ends_exactly_and_extends_the_pair() -> None:
    rng = np.random.default_rng(3)
    start = rigid(rng.normal(size=3), rng.normal(size=(3, 2)) * 10)
    end = rigid(rng.normal(size=3), rng.normal(size=(3, 2)) * 10)
    pivots = rng.normal(size=(3, 2)) * 20
    parents = np.array([-1, 0, 1])
    assert np.array_equal(interpolate_between(start, end, pivots, 0.0, parents), start)
    assert np.array_equal(interpolate_between(start, end, pivots, 1.0, parents), end)
    ident = np.broadcast_to(IDENTITY, (3, 2, 3)).copy()
    assert np.array_equal(interpolate_between(ident, end, pivots, 0.3, parents),
                          interpolate_handles(end, pivots, 0.3, parents))


def test_a_child_keeps_its_joint_between_two_non_reference_keys() -> None:
    # parent turns about the origin; child hangs at (10, 0) and turns about it as well
    pivots = np.array([[0.0, 0.0], [10.0, 0.0]])
    parents = np.array([-1, 0])

    def keyed(a: float, b: float) -> np.ndarray:
        parent = rigid(a, np.zeros(2), pivot=pivots[0])
        child_local = rigid(b, np.zeros(2), pivot=pivots[1])
        return np.stack([parent, np.concatenate([parent[:, :2] @ child_local[:, :2],
                                                 (parent[:, :2] @ child_local[:, 2]
                                                  + parent[:, 2])[:, None]], 1)])

    start, end = keyed(0.3, -0.4), keyed(0.9, 0.5)
    for s in np.linspace(0.0, 1.0, 7):
        m = interpolate_between(start, end, pivots, float(s), parents)
        joint_by_parent = m[0, :, :2] @ pivots[1] + m[0, :, 2]
        joint_by_child = m[1, :, :2] @ pivots[1] + m[1, :, 2]
        assert np.allclose(joint_by_parent, joint_by_child, atol=1e-9)


# --- the solver over keys -------------------------------------------------------------------

@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """The 4-key cycle solved once: (folder, paths, drawings, snapshots, KeysResult, rig)."""
    folder = tmp_path_factory.mktemp("walk")
    paths = keykit.write_keys(folder, keykit.WALK, SHIFTS)
    drawings = [read_svg(p, DEFAULT_CONFIG) for p in paths]
    gen = iter_solve_keys(drawings[0], drawings[1:], DEFAULT_CONFIG)
    snaps = []
    while True:
        try:
            snaps.append(next(gen))
        except StopIteration as stop:
            solved = stop.value
            break
    rig = build_key_rig(drawings[0], drawings[1:], solved, DEFAULT_CONFIG)
    return folder, paths, drawings, snaps, solved, rig


def _parts(drawing) -> np.ndarray:
    return np.array([drawing.elements[e].id for e in drawing.curve_element])


def _true_key(rig, k: int) -> np.ndarray:
    true = keykit.pose(keykit.WALK[k - 1], SHIFTS[k - 1])
    parts = _parts(rig.reference)
    return np.stack([c @ true[p][:, :2].T + true[p][:, 2]
                     for c, p in zip(rig.reference.curves, parts, strict=True)])


def _shape_distance(a: np.ndarray, b: np.ndarray) -> float:
    t = np.broadcast_to(np.linspace(0, 1, 32), (a.shape[0], 32))
    gap, _ = cKDTree(bezier_points(b, t).reshape(-1, 2)).query(bezier_points(a, t).reshape(-1, 2))
    return float(gap.max())


def test_snapshots_name_their_key_and_progress_runs_once(walk) -> None:
    _, _, _, snaps, _, _ = walk
    keys = [s.key for s in snaps]
    assert keys == sorted(keys) and set(keys) == {1, 2, 3}
    assert all(s.n_keys == 4 for s in snaps)
    progress = [s.progress for s in snaps]
    assert progress == sorted(progress) and progress[-1] == pytest.approx(1.0)
    firsts = [s for s in snaps if s.ref_samples is not None]
    assert [s.key for s in firsts] == [1, 2, 3]  # each pair's first snapshot has its samples


def test_one_handle_per_part_that_moves_in_any_key(walk) -> None:
    _, _, drawings, _, solved, rig = walk
    # alone, key 1 sees 3 parts (arms), key 2 two (left leg); together: every part
    assert solved.pairwise_handles[:2] == (3, 2)
    assert rig.n_handles == 6 and rig.n_keys == 4
    part = _parts(drawings[0])[rig.result.ref_samples.curve]
    for h in range(rig.n_handles):
        assert len(set(part[rig.result.ref_labels == h])) == 1  # no handle spans two parts
    # the right leg and the head move in key 3 only, and still get their own handles
    assert len({tuple(part[rig.result.ref_labels == h][:1]) for h in range(6)}) == 6
    for result in solved.results:  # one set of handles shared by every key
        assert np.array_equal(result.ref_labels, rig.result.ref_labels)
        assert np.array_equal(result.pivots, rig.pivots)


def test_a_leg_moving_in_one_key_only_splits_from_the_torso(tmp_path) -> None:
    paths = keykit.write_keys(tmp_path, [{"arm_l": 40.0}, {"leg_l": 30.0}])
    drawings = [read_svg(p, DEFAULT_CONFIG) for p in paths]
    solved = solve_keys(drawings[0], drawings[1:], DEFAULT_CONFIG.replace(iterations=3))
    assert solved is not None
    part = _parts(drawings[0])[solved.results[0].ref_samples.curve]
    labels = solved.results[0].ref_labels
    leg = set(labels[part == "leg_l"].tolist())
    assert len(leg) == 1 and leg.isdisjoint(labels[part == "torso"].tolist())
    # the right leg never moves: it stays with the torso
    assert set(labels[part == "leg_r"].tolist()) == set(labels[part == "torso"].tolist())
    assert solved.n_handles == 3


def test_t_equal_k_is_key_k_and_t_zero_the_reference(walk) -> None:
    _, _, drawings, _, _, rig = walk
    assert np.array_equal(rig.frame(0.0), drawings[0].curves)
    diag = float(np.hypot(*np.ptp(drawings[0].curves.reshape(-1, 2), axis=0)))
    for k in range(1, rig.n_keys):
        frame = rig.frame(float(k))
        assert np.array_equal(frame, rig.posed_curves(rig.key_pose(k)))
        assert _shape_distance(frame, _true_key(rig, k)) < 0.005 * diag
    # in-betweens are continuous across keys and the loop comes back to the reference
    cyc = replace(rig, timing=Timing(loop=True))
    assert np.array_equal(cyc.frame(4.0), drawings[0].curves)
    for k in (1, 2, 3):
        assert np.abs(rig.frame(k - 1e-7) - rig.frame(k + 1e-7 if k < 3 else k)).max() < 1e-3


def test_segment_easings_apply_per_segment(walk) -> None:
    rig = walk[5]
    eased = replace(rig, timing=Timing(easings=("linear", "ease-in", "linear")))
    assert np.array_equal(eased.frame(0.5), rig.frame(0.5))
    assert np.array_equal(eased.frame(1.5), rig.frame(1.25))  # ease-in(0.5) = 0.25
    assert np.array_equal(eased.frame(1.5, "linear"), rig.frame(1.5))  # one for all


def test_rig_file_v2_round_trip(walk, tmp_path) -> None:
    folder, _, _, _, _, rig = walk
    timed = replace(rig, timing=Timing(("ease-in-out",), (2, 5), True))
    path = save_rig(timed, folder / "walk.rig.json")
    data = json.loads(path.read_text())
    assert data["version"] == 2 and len(data["more_keys"]) == 2
    assert data["more_keys"][0]["path"] == "key2.svg"
    back = load_rig(path)
    assert back.n_keys == 4 and back.timing == timed.timing and back.n_handles == rig.n_handles
    for t in (0.0, 0.3, 1.0, 1.5, 2.0, 2.7, 3.0, 3.6, 4.0):
        assert np.array_equal(back.frame(t), timed.frame(t))
    assert rig_to_dict(back, folder) == rig_to_dict(timed, folder)
    # a changed key is refused by name, like the reference
    (folder / "key3.svg").write_text((folder / "key3.svg").read_text() + " ")
    try:
        with pytest.raises(Exception, match="key 3 SVG key3.svg"):
            load_rig(path)
    finally:
        (folder / "key3.svg").write_text((folder / "key3.svg").read_text()[:-1])


def test_rig_file_v2_is_schema_checked(walk) -> None:
    folder, _, _, _, _, rig = walk
    bad = folder / "bad.rig.json"
    for change, message in (
            (lambda d: d["more_keys"][1].update(transforms=d["more_keys"][1]["transforms"][:-1]),
             "more_keys[1].transforms: 5 for 6 handles"),
            (lambda d: d["timing"].update(easings=["wobbly"]), "timing.easings[0]: Input should"),
            (lambda d: d["timing"].update(inbetweens=[1, 2, 3, 4, 5]),
             "timing.inbetweens: 5 for at most 4 segments"),
            (lambda d: d["more_keys"][0].update(correspondence=[10**5] * 144),
             "more_keys[0].correspondence: index 100000 out of range")):
        data = rig_to_dict(replace(rig, timing=Timing(loop=True)), folder)
        change(data)
        bad.write_text(json.dumps(data))
        with pytest.raises(Exception) as info:
            load_rig(bad)
        assert message in str(info.value)


def test_a_real_version_1_rig_still_loads(tmp_path) -> None:
    # written by toonrig before many keys (commit 2235ed8) from the bundled "simple" pair
    for name in ("simple.rig.json", "simple_ref.svg", "simple_def.svg"):
        shutil.copy(FIXTURES / "rig_v1" / name, tmp_path / name)
    rig = load_rig(tmp_path / "simple.rig.json")
    assert rig.n_keys == 2 and rig.more_keys == () and rig.timing == Timing()
    assert np.array_equal(rig.frame(0.0), rig.reference.curves)
    assert np.array_equal(rig.frame(1.0), rig.posed_curves(rig.solved_pose))
    old = json.loads((tmp_path / "simple.rig.json").read_text())
    again = rig_to_dict(rig, tmp_path)
    assert again["version"] == 1  # a plain pair is still written as version 1
    for key in old:
        if key != "params":
            assert again[key] == old[key], key


# --- the command line -----------------------------------------------------------------------

def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def cli_rig(tmp_path_factory):
    folder = tmp_path_factory.mktemp("keys_cli")
    paths = keykit.write_keys(folder, [{"arm_l": 35.0}, {"leg_r": -30.0}])
    out = folder / "three.rig.json"
    code = cli.main(["rig", *map(str, paths), "-o", str(out), "--iterations", "3",
                     "--easings", "ease-in-out", "-q"])
    assert code == 0
    return folder, paths, out


def test_cli_rig_pose_export_over_keys(cli_rig, capsys) -> None:
    folder, _, rig_path = cli_rig
    rig = load_rig(rig_path)
    assert rig.n_keys == 3 and rig.timing.easings == ("ease-in-out", "ease-in-out")
    code, _, err = run(["pose", rig_path, "--t", "1.5", "-o", folder / "p.svg"], capsys)
    assert code == 0 and "t = 1.5" in err
    code, _, err = run(["pose", rig_path, "--t", "2.5", "-o", folder / "q.svg"], capsys)
    assert code == 2 and err.count("\n") == 1 and "[0, 2]" in err and "3 keys" in err
    code, _, _ = run(["pose", rig_path, "--t", "2.5", "--loop", "-o", folder / "q.svg"], capsys)
    assert code == 0
    code, _, err = run(["export", rig_path, "-o", folder / "frames", "--inbetweens", "3"],
                       capsys)
    assert code == 0 and "9 SVG frames" in err
    code, _, err = run(["export", rig_path, "-o", folder / "cycle", "--inbetweens", "3",
                        "--loop", "-q"], capsys)
    assert code == 0 and len(list((folder / "cycle").glob("frame_*.svg"))) == 12
    first = read_svg(folder / "cycle" / "frame_0000.svg", DEFAULT_CONFIG)
    assert np.allclose(first.curves, rig.reference.curves, atol=1e-6)
    key2 = read_svg(folder / "frames" / "frame_0008.svg", DEFAULT_CONFIG)
    assert np.allclose(key2.curves, rig.frame(2.0), atol=1e-6)
    code, _, err = run(["export", rig_path, "-o", folder / "anim.json", "--format", "lottie",
                        "--inbetweens", "2", "-q"], capsys)
    assert code == 0 and json.loads((folder / "anim.json").read_text())["op"] > 0


def test_cli_bad_keys_are_one_line_errors(cli_rig, tmp_path, capsys) -> None:
    folder, paths, _ = cli_rig
    (folder / "notes.svg").write_text("this is not an SVG")
    code, _, err = run(["rig", paths[0], paths[1], folder / "notes.svg", "-o",
                        folder / "x.rig.json"], capsys)
    assert code == 1 and err.count("\n") == 1 and "notes.svg" in err
    assert not (folder / "x.rig.json").exists()
    code, _, err = run(["rig", paths[0], paths[1], "--easings", "linear,linear,linear",
                        "-o", folder / "x.rig.json"], capsys)
    assert code == 2 and "3 values for 1 segments" in err


def test_a_key_with_nothing_in_common_is_refused(tmp_path, capsys) -> None:
    paths = keykit.write_keys(tmp_path, [{"arm_l": 35.0}])
    other = tmp_path / "fish.svg"
    from toonrig.resources import example_pairs

    other.write_bytes(Path(example_pairs()["fish"][1]).read_bytes())
    code, _, err = run(["rig", *paths, other, "-o", tmp_path / "x.rig.json", "--iterations",
                        "2", "-q"], capsys)
    assert code == 1 and err.count("\n") == 1
    assert "fish.svg: key 2 shares nothing plausible with the reference" in err
    assert not (tmp_path / "x.rig.json").exists()
    drawings = [read_svg(p, DEFAULT_CONFIG) for p in (paths[0], other)]
    with pytest.raises(UnrelatedKeyError):  # the API refuses it too (with another key)
        solve_keys(drawings[0], [read_svg(paths[1], DEFAULT_CONFIG), drawings[1]],
                   DEFAULT_CONFIG.replace(iterations=2))


def test_cli_from_and_corrections_over_keys(cli_rig, capsys) -> None:
    folder, _, rig_path = cli_rig
    fixes = folder / "fixes.json"
    fixes.write_text(json.dumps({"version": 1, "together": [["arm_l", "torso"]],
                                 "names": {"leg_r": "right leg"}}))
    out = folder / "again.rig.json"
    code, _, err = run(["rig", "--from", rig_path, "--corrections", fixes, "-o", out,
                        "--iterations", "2", "-q"], capsys)
    assert code == 0, err
    rig = load_rig(out)
    assert rig.n_keys == 3 and rig.timing.easings == ("ease-in-out", "ease-in-out")
    part = _parts(rig.reference)[rig.result.ref_samples.curve]
    labels = rig.result.ref_labels
    assert set(labels[part == "arm_l"].tolist()) == set(labels[part == "torso"].tolist())
    leg = int(labels[part == "leg_r"][0])
    assert rig.handle_label(leg) == "right leg" and rig.n_handles >= 2


def test_a_plain_pair_is_only_warned_about_below_pair_min_fit(tmp_path, capsys) -> None:
    import rigkit

    # a real pair whose quick one-iteration rig fits only about half (52 % when measured)
    ref, de, *_ = rigkit.write_arm(tmp_path)
    out = tmp_path / "x.rig.json"
    code, _, err = run(["rig", ref, de, "-o", out, "--iterations", "1", "-q"], capsys)
    assert code == 0 and err == "" and out.exists()  # no warning below key_min_fit
    code, _, err = run(["rig", ref, de, "-o", out, "--iterations", "1", "-q",
                        "--set", "pair_min_fit=0.95"], capsys)
    assert code == 0 and out.exists()  # never refused, but said
    assert "shares nothing plausible" in err and "pair_min_fit = 0.95" in err
