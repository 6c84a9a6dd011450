"""Pins that name any key (issue 14 × 13): the corrections format (an optional key index per
pin, old files unchanged), routing each pin to its key's pairwise solve, and the solver
honouring a pin on key 2 while key 1's pair is untouched."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import keykit  # noqa: E402

from toonrig.core import cli  # noqa: E402
from toonrig.core.config import DEFAULT_CONFIG  # noqa: E402
from toonrig.core.corrections import (  # noqa: E402
    Corrections,
    CorrectionsError,
    Lock,
    Pin,
    check_keys,
    corrections_from_dict,
)
from toonrig.core.geometry import apply  # noqa: E402
from toonrig.core.solver import keys as keys_mod  # noqa: E402
from toonrig.core.svg import read_svg  # noqa: E402

SMALL = DEFAULT_CONFIG.replace(samples_per_curve=4, iterations=2)


def test_pin_key_in_the_file_format_is_optional_and_old_files_read_the_same():
    old = {"version": 1, "pins": [[1, 2, 3, 4]]}
    parsed = corrections_from_dict(old)
    assert parsed.pins == (Pin((1.0, 2.0), (3.0, 4.0)),) and parsed.pins[0].key == 1
    assert parsed.to_dict() == {"version": 1, "pins": [[1.0, 2.0, 3.0, 4.0]]}  # unchanged
    mixed = corrections_from_dict({"pins": [[1, 2, 3, 4], [5, 6, 7, 8, 3]]})
    assert [p.key for p in mixed.pins] == [1, 3] and mixed.pin_keys() == (1, 3)
    assert mixed.to_dict()["pins"] == [[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0, 3]]
    assert corrections_from_dict(json.loads(json.dumps(mixed.to_dict()))) == mixed
    for bad in ([1, 2, 3, 4, 0], [1, 2, 3, 4, 1.5], [1, 2, 3, 4, True], [1, 2, 3, 4, 5, 6]):
        with pytest.raises(CorrectionsError, match=r"pins\[0\]"):
            corrections_from_dict({"pins": [bad]})
    check_keys(mixed, 4)
    with pytest.raises(CorrectionsError, match="names key 3"):
        check_keys(mixed, 3)


def test_each_pair_takes_its_own_pins_and_key_one_the_locks():
    c = Corrections(pins=(Pin((0, 0), (1, 1)), Pin((2, 2), (3, 3), 2), Pin((4, 4), (5, 5), 3)),
                    together=(("a", "b"),), lock=(Lock(("a",)),))
    one, two, three = (c.for_key(k) for k in (1, 2, 3))
    assert one.pins == (Pin((0, 0), (1, 1)),) and one.lock == c.lock
    assert two.pins == (Pin((2, 2), (3, 3)),) and two.lock == () and two.together == c.together
    assert three.pins == (Pin((4, 4), (5, 5)),)
    assert c.for_key(4).pins == ()


@pytest.fixture(scope="module")
def keys3(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pins")
    poses = [{"arm_l": 35.0}, {"leg_r": -30.0}]
    paths = keykit.write_keys(folder, poses)
    drawings = [read_svg(p, SMALL) for p in paths]
    return folder, paths, drawings, [keykit.pose(a) for a in poses]


def test_the_solver_routes_pins_to_the_key_they_name(keys3, monkeypatch):
    _, _, (ref, *keys), _ = keys3
    seen = []
    real = keys_mod.iter_solve

    def spy(reference, key, config, cancel, corrections, progress):
        seen.append((keys.index(key) + 1, corrections))
        return real(reference, key, config, cancel, corrections, progress)

    monkeypatch.setattr(keys_mod, "iter_solve", spy)
    pins = Corrections(pins=(Pin((-55.0, -25.0), (-40.0, -60.0), 2),))
    keys_mod.solve_keys(ref, keys, SMALL, corrections=pins)
    assert [(k, c.pins) for k, c in seen] == [(1, ()), (2, (Pin((-55.0, -25.0), (-40.0, -60.0)),))]


def ref_xy(solved):
    return solved.pairwise[0].ref_samples.xy


def test_a_pin_on_key_two_moves_key_twos_part_and_leaves_key_one_alone(keys3):
    _, _, (ref, *keys), truth = keys3
    plain = keys_mod.solve_keys(ref, keys, SMALL)
    # pin the left hand (tip of arm_l) on key 2 where it would be turned 90° at the shoulder
    tip, shoulder = np.array([-55.0, -25.0]), np.array(keykit.JOINTS["arm_l"])
    wrong = shoulder + np.array([[0.0, -1.0], [1.0, 0.0]]) @ (tip - shoulder)
    at_key2 = apply(truth[1]["torso"], wrong)
    pins = Corrections(pins=tuple(Pin(tuple(tip + d), tuple(at_key2 + d), 2)
                                  for d in (np.zeros(2),)))
    pinned = keys_mod.solve_keys(ref, keys, SMALL, corrections=pins)
    a, b = plain.pairwise[0], pinned.pairwise[0]  # key 1's pair: identical
    assert np.array_equal(a.ref_labels, b.ref_labels) and np.allclose(a.handles, b.handles)
    assert b.unsatisfied == ()
    near = int(np.argmin(np.linalg.norm(ref_xy(plain) - tip, axis=1)))

    def miss(result):  # how far the pinned point lands from the pin on key 2
        return float(np.linalg.norm(apply(result.handles[int(result.ref_labels[near])], tip)
                                    - at_key2))

    # without the pin the hand stays where the truth has it (~56 away from the pin); with
    # it key 2's pair — and the combined rig's key 2 — turn the arm most of the way there
    # (what remains is reported, by name, as not satisfied)
    assert miss(plain.pairwise[1]) > 50.0 and miss(plain.results[1]) > 50.0
    assert miss(pinned.pairwise[1]) < 0.5 * miss(plain.pairwise[1])
    assert miss(pinned.results[1]) < 0.5 * miss(plain.results[1])
    two = pinned.pairwise[1]
    assert all(line.startswith("pin 1") for line in two.unsatisfied)


def test_cli_rig_with_a_pin_on_a_missing_key_is_one_line(keys3, tmp_path, capsys):
    folder, paths, _, _ = keys3
    corr = tmp_path / "c.json"
    corr.write_text(json.dumps({"version": 1, "pins": [[0, 0, 0, 0, 5]]}))
    code = cli.main(["rig", *map(str, paths), "--corrections", str(corr), "-o",
                     str(tmp_path / "x.rig.json"), "-q"])
    err = capsys.readouterr().err
    assert code != 0 and err.count("\n") == 1 and "names key 5" in err
    assert f"{corr}: pins[0]" in err  # the file named
    assert not (tmp_path / "x.rig.json").exists()


# --- toonrig rig --from reuses the solve when nothing it depends on changed ---------------------

def _no_solve(monkeypatch):
    from toonrig.core.solver import keys as keys_module

    calls: list[int] = []

    def boom(*args, **kwargs):
        calls.append(1)
        raise AssertionError("solved again")

    monkeypatch.setattr(keys_module, "iter_solve_keys", boom)
    return calls


def test_rig_from_reuses_the_solve_for_timing_names_and_parents(keys3, capsys, monkeypatch):
    from dataclasses import replace

    from toonrig.core.corrections import save_corrections
    from toonrig.core.keyposes import EMPTY_POSES
    from toonrig.core.pose import Pose
    from toonrig.core.rigfile import load_rig, save_rig

    folder, paths, _, _ = keys3
    first = folder / "from_a.rig.json"  # the rigs beside their drawings
    assert cli.main(["rig", *map(str, paths), "-o", str(first), "--iterations", "2",
                     "--samples-per-curve", "4", "-q"]) == 0
    base = load_rig(first)
    posed = EMPTY_POSES.with_pose(1.5, Pose(base.transforms_at(1.5)))
    save_rig(replace(base, posed_keys=posed), first)  # an animator's breakdown, kept
    calls = _no_solve(monkeypatch)
    # only the timing: the very solve, re-timed, the pose kept
    out = folder / "from_b.rig.json"
    assert cli.main(["rig", "--from", str(first), "--loop", "--easings", "ease-in", "-o",
                     str(out)]) == 0
    assert "reused" in capsys.readouterr().err
    again = load_rig(out)
    assert again.timing.loop and again.timing.easings == ("ease-in",) * 3
    np.testing.assert_array_equal(again.result.ref_labels, base.result.ref_labels)
    np.testing.assert_array_equal(again.weights, base.weights)
    assert again.posed_keys.times == (1.5,)
    # names and an added parent: applied at once, no solve
    tree = base.parents if base.parents is not None else np.full(base.n_handles, -1)
    ch = base.curve_handles()
    roots = [h for h in range(base.n_handles) if tree[h] == -1]
    child = next(h for h in range(base.n_handles) if h != roots[0])
    curve = lambda h: int(np.flatnonzero(ch == h)[0])  # noqa: E731
    corr = save_corrections(Corrections(parent=((curve(roots[0]), curve(child)),),
                                        names=((curve(child), "hips"),)), folder / "from_c.json")
    out2 = folder / "from_c.rig.json"
    assert cli.main(["rig", "--from", str(first), "--corrections", str(corr), "-o", str(out2),
                     "-q"]) == 0
    third = load_rig(out2)
    assert third.parents[roots[0]] == child and third.names[child] == "hips"
    np.testing.assert_array_equal(third.result.ref_labels, base.result.ref_labels)
    # a setting changed, a pin added, or --no-reuse: solved again
    assert calls == []
    for extra in (["--iterations", "3"], ["--no-reuse"]):
        assert cli.main(["rig", "--from", str(first), "-o", str(folder / "from_d.rig.json"),
                         "-q", *extra]) != 0
    pin = save_corrections(Corrections(pins=(Pin((0.0, 0.0), (0.0, 0.0), 2),)),
                           folder / "from_p.json")
    assert cli.main(["rig", "--from", str(first), "--corrections", str(pin), "-o",
                     str(folder / "from_e.rig.json"), "-q"]) != 0
    assert len(calls) == 3 and "solved again" in capsys.readouterr().err
