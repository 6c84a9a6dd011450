"""Corrections (issue 13): the model, its JSON, the solver's constraints, the rig file, the CLI."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from toonrig.core import cli
from toonrig.core.config import Config
from toonrig.core.corrections import (
    Corrections,
    CorrectionsError,
    Lock,
    Pin,
    corrections_from_dict,
    curve_name,
    load_corrections,
    resolve_curve,
    save_corrections,
)
from toonrig.core.geometry import apply, rigid
from toonrig.core.rig import build_rig
from toonrig.core.rigfile import load_rig, save_rig
from toonrig.core.solver import solve
from toonrig.core.svg import read_svg
from toonrig.resources import example_pairs

FAST = Config(iterations=2, samples_per_curve=5)
UPPER, LOWER = "upper-arm-outline", "lower-arm-outline"


@pytest.fixture(scope="module")
def arm():
    ref, de = example_pairs()["arm"]
    return read_svg(ref), read_svg(de)


@pytest.fixture(scope="module")
def plain(arm):
    return solve(*arm, FAST)


def held_pin(ref) -> tuple[Lock, Pin]:
    """A lock of the upper arm where it is, and a pin that moves it: the lock wins."""
    p = ref.curves[int(resolve_curve(f"{UPPER}:0", ref)[0]), 0]
    lock = Lock((UPPER,), ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)))
    return lock, Pin((float(p[0]), float(p[1])), (float(p[0]) + 50.0, float(p[1])))


def curve_labels(result, n_curves: int) -> list[int]:
    return [int(np.bincount(result.ref_labels[result.ref_samples.curve == c]).argmax())
            for c in range(n_curves)]


# --- the model and its JSON -----------------------------------------------------------------
FULL = Corrections(
    pins=(Pin((1.0, 2.0), (3.5, -4.0)),),
    together=((f"{UPPER}:0", 3),), apart=((f"{UPPER}:0", f"{UPPER}:1"),),
    lock=(Lock((UPPER,), ((1.0, 0.0, 2.0), (0.0, 1.0, 3.0))), Lock(("#2",))),
    parent=((LOWER, UPPER),), names=((f"{LOWER}:1", "forearm"),))


def test_round_trip_through_the_stand_alone_file(tmp_path) -> None:
    path = save_corrections(FULL, tmp_path / "c.json")
    data = json.loads(path.read_text())
    assert data["version"] == 1 and data["pins"] == [[1.0, 2.0, 3.5, -4.0]]
    assert data["parent"] == {LOWER: UPPER} and data["names"] == {f"{LOWER}:1": "forearm"}
    assert load_corrections(path) == FULL
    assert corrections_from_dict({}) == Corrections() and Corrections().is_empty
    assert FULL.count == 7


def test_edits_return_new_objects() -> None:
    c = Corrections().with_pin(Pin((0.0, 0.0), (1.0, 1.0)))
    c2 = c.with_pin(Pin((5.0, 5.0), (6.0, 6.0)), index=0).with_pin(Pin((2.0, 2.0), (2.0, 2.0)))
    assert len(c.pins) == 1 and c2.pins[0].ref == (5.0, 5.0) and len(c2.pins) == 2
    assert c2.without_pin(0).pins == (Pin((2.0, 2.0), (2.0, 2.0)),)
    named = c.with_name("a", "x").with_name("a", "y")
    assert named.names == (("a", "y"),) and named.with_name("a", "").names == ()
    assert c.with_parent("a", "b").with_parent("a", "c").parent == (("a", "c"),)


@pytest.mark.parametrize("data, words", [
    ([], "not a JSON object"),
    ({"version": 2}, "newer toonrig"),
    ({"version": "1"}, "bad version"),
    ({"pins": [[1, 2, 3]]}, "pins[0] is not [xr, yr, xd, yd]"),
    ({"pins": [[1, 2, 3, float("nan")]]}, "pins[0] is not a finite number"),
    ({"pins": [[1, 2, 3, True]]}, "not a finite number"),
    ({"pins": [[0, 0, 0, 0]] * 10_001}, "at most 10000"),
    ({"together": [["a"], "b"]}, "together[1] is not a list"),
    ({"apart": [["a"]]}, "apart[0] needs at least 2 curves"),
    ({"together": [[None]]}, "together[0][0] is not a curve"),
    ({"together": [[-1]]}, "negative curve index"),
    ({"names": {"a": 3}}, "names['a'] is not a one-line name"),
    ({"names": {"a": "x\ny"}}, "one-line name"),
    ({"names": {"a": "x\x1b[31m"}}, "one-line name"),  # a terminal escape
    ({"names": {"a": "x\x00"}}, "one-line name"),
    ({"parent": ["a"]}, "parent is not an object"),
    ({"lock": [{"curves": ["a"], "matrix": [[2, 0, 0], [0, 2, 0]]}]}, "not a rigid motion"),
    ({"lock": [{"curves": []}]}, "lock[0].curves is empty"),
    ({"pins": [[1e300, 1e300, -1e300, 1e300]]}, "within ±1e+15"),  # k-d trees overflow
    ({"pins": [[10 ** 400, 0, 0, 0]]}, "within ±1e+15"),
    ({"lock": [{"curves": ["a"], "matrix": [[1, 0, 1e300], [0, 1, 1e300]]}]}, "within ±1e+15"),
])
def test_malformed_corrections_are_one_line_errors(data, words) -> None:
    with pytest.raises(CorrectionsError) as info:
        corrections_from_dict(data)
    assert words in str(info.value) and "\n" not in str(info.value)


def test_a_bad_file_names_itself(tmp_path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(CorrectionsError, match="bad.json: not a JSON corrections file"):
        load_corrections(bad)
    with pytest.raises(CorrectionsError, match="missing.json: no such corrections file"):
        load_corrections(tmp_path / "missing.json")


def test_curves_by_id_segment_id_and_index(arm) -> None:
    ref = arm[0]
    first = int(resolve_curve(f"{UPPER}:0", ref)[0])
    assert ref.elements[ref.curve_element[first]].id == UPPER and ref.curve_segment[first] == 0
    assert resolve_curve(UPPER, ref).tolist() == np.flatnonzero(
        ref.curve_element == ref.curve_element[first]).tolist()
    assert resolve_curve(2, ref).tolist() == [2] == resolve_curve("#2", ref).tolist()
    assert resolve_curve(curve_name(ref, 3), ref).tolist() == [3]
    for bad, words in ((9, "has no curve 9"), (f"{UPPER}:7", "has no segment 7"),
                       ("nose", "no element with id 'nose'")):
        with pytest.raises(CorrectionsError, match=words):
            resolve_curve(bad, ref)


# --- the solver takes them as constraints ----------------------------------------------------
def test_apart_splits_curves_the_solver_put_in_one_handle(arm, plain) -> None:
    ref = arm[0]
    a, b = (int(resolve_curve(f"{UPPER}:{k}", ref)[0]) for k in (0, 1))
    assert curve_labels(plain, ref.n_curves)[a] == curve_labels(plain, ref.n_curves)[b]
    res = solve(*arm, FAST, corrections=Corrections(apart=((f"{UPPER}:0", f"{UPPER}:1"),)))
    labels = curve_labels(res, ref.n_curves)
    assert labels[a] != labels[b] and res.unsatisfied == ()


def test_together_merges_two_parts(arm, plain) -> None:
    ref = arm[0]
    labels = curve_labels(plain, ref.n_curves)
    up, low = resolve_curve(UPPER, ref), resolve_curve(LOWER, ref)
    assert labels[up[0]] != labels[low[0]]
    res = solve(*arm, FAST, corrections=Corrections(together=((UPPER, LOWER),)))
    assert res.n_handles == 1 and res.unsatisfied == ()


def test_lock_keeps_the_given_transform_exactly(arm) -> None:
    matrix = rigid(0.3, np.array([5.0, -2.0]), pivot=np.array([40.0, 40.0]))
    lock = Lock((UPPER,), (tuple(matrix[0]), tuple(matrix[1])))  # type: ignore[arg-type]
    res = solve(*arm, FAST, corrections=Corrections(lock=(lock,)))
    ref = arm[0]
    h = curve_labels(res, ref.n_curves)[int(resolve_curve(UPPER, ref)[0])]
    np.testing.assert_allclose(res.handles[h], matrix, atol=1e-9)
    assert res.unsatisfied == ()
    missing = solve(*arm, FAST, corrections=Corrections(lock=(Lock((UPPER,)),)))
    assert any("lock 1" in u and "no transform" in u for u in missing.unsatisfied)


def test_parent_overrides_the_handle_tree(arm, plain) -> None:
    ref = arm[0]
    labels = curve_labels(plain, ref.n_curves)
    up, low = labels[resolve_curve(UPPER, ref)[0]], labels[resolve_curve(LOWER, ref)[0]]
    assert plain.parents is not None
    child = low if plain.parents[low] == up else up  # the solver's child ...
    other = up if child == low else low
    # ... made the parent: the tree turns round
    name = UPPER if other == up else LOWER
    child_name = LOWER if name == UPPER else UPPER
    res = solve(*arm, FAST, corrections=Corrections(parent=((name, child_name),)))
    labels = curve_labels(res, ref.n_curves)
    new_child = labels[resolve_curve(name, ref)[0]]
    new_parent = labels[resolve_curve(child_name, ref)[0]]
    assert res.parents is not None and res.parents[new_child] == new_parent
    assert res.parents[new_parent] == -1 and res.unsatisfied == ()


def test_a_cycle_of_parent_corrections_is_reported_not_a_crash(arm) -> None:
    res = solve(*arm, FAST, corrections=Corrections(parent=((f"{UPPER}:0", f"{LOWER}:0"),
                                                            (f"{LOWER}:0", f"{UPPER}:0"))))
    assert res.parents is not None and (res.parents < 0).any()  # still a tree
    assert any("not kept in the handle tree" in u for u in res.unsatisfied)


def test_a_corrections_file_with_a_huge_integer_is_not_json(tmp_path) -> None:
    bad = tmp_path / "digits.json"
    bad.write_text('{"pins": [[' + "9" * 5000 + ', 0, 0, 0]]}')
    with pytest.raises(CorrectionsError, match="digits.json: not a JSON corrections file"):
        load_corrections(bad)


def test_contradictions_are_reported_by_name(arm) -> None:
    lock, pin = held_pin(arm[0])
    c = Corrections(together=((f"{UPPER}:0", f"{UPPER}:1"),),
                    apart=((f"{UPPER}:0", f"{UPPER}:1"),), pins=(pin,), lock=(lock,))
    res = solve(*arm, FAST, corrections=c)
    text = " | ".join(res.unsatisfied)
    assert ("together 1" in text) != ("apart 1" in text)  # one of the two had to give way
    assert f"pin 1 ({pin.ref[0]:.4g}, {pin.ref[1]:.4g} -> " in text
    # the pin asks for 50 units; how far it gives way to the lock, and whether the lock holds
    # when ``apart`` splits its curves, is a near tie between contradictory wishes (the lock
    # won outright with the dependencies of 2026-12-15, gave way with those of 2026-12-24):
    # either way each one left unmet is named, with by how much
    lands = re.search(r"pin 1 \([^)]*\): the solved part lands ([0-9.]+) away", text)
    assert lands is not None and 0.0 < float(lands.group(1)) <= 50.0 + 1e-6
    assert float(lands.group(1)) > 49.0 or "lock 1 (" in text


def test_three_pins_from_the_truth_fix_a_wrong_part() -> None:
    """A ground-truth case the solver gets wrong (one part matched elsewhere): three pins on
    that part at its true positions bring all of its samples within 2 % of the truth."""
    from toonrig.core.geometry import diagonal
    from toonrig.core.testing.groundtruth import make_case, skeleton_from_groups

    ref = read_svg(example_pairs()["simple"][0])
    case = make_case(ref, seed=1, max_angle_deg=90, n_moving=3,
                     skeleton=skeleton_from_groups(ref))
    tol = 0.02 * diagonal(ref.curves)

    def within(res) -> np.ndarray:
        s = res.ref_samples
        h = res.handles[res.ref_labels]
        moved = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]
        return np.linalg.norm(moved - case.true_positions(s.xy, s.curve), axis=1) < tol

    before = solve(case.reference, case.deformed, FAST)
    part = case.true_parts(before.ref_samples.curve)
    ok = within(before)
    wrong = [k for k in np.unique(part) if ok[part == k].mean() < 0.5]
    assert len(wrong) == 1  # the case is a real failure of the solver
    idx = np.flatnonzero(part == wrong[0])
    xy = before.ref_samples.xy[idx]
    rigid_ok = np.linalg.norm(apply(case.part_transforms[wrong[0]], xy)
                              - case.true_positions(xy, before.ref_samples.curve[idx]),
                              axis=1) < 1e-9 * tol
    xy = xy[rigid_ok]
    picks = [0, int(np.argmax(np.linalg.norm(xy - xy[0], axis=1)))]
    picks.append(int(np.argmax(np.linalg.norm(xy[:, None] - xy[picks][None], axis=2).min(1))))
    true = apply(case.part_transforms[wrong[0]], xy[picks])
    pins = tuple(Pin(tuple(a), tuple(b)) for a, b in zip(xy[picks], true, strict=True))  # type: ignore[arg-type]
    after = solve(case.reference, case.deformed, FAST, corrections=Corrections(pins=pins))
    ok2 = within(after)
    assert after.unsatisfied == ()
    assert ok2[part == wrong[0]].mean() == 1.0
    assert ok2.mean() >= ok.mean() + 0.9 * (part == wrong[0]).mean()  # nothing else broke


# --- the rig file and the command line --------------------------------------------------------
def test_the_rig_file_keeps_corrections_names_and_reports(arm, plain, tmp_path) -> None:
    ref = arm[0]
    lock, pin = held_pin(ref)
    c = Corrections(names=((f"{LOWER}:0", "forearm"),), pins=(pin,), lock=(lock,))
    res = solve(*arm, FAST, corrections=c)
    rig = build_rig(*arm, res, FAST, c)
    h = curve_labels(res, ref.n_curves)[int(resolve_curve(LOWER, ref)[0])]
    assert rig.names[h] == "forearm" and rig.handle_label(h) == "forearm"
    assert rig.handle_label(1 - h) == f"handle {2 - h}"
    path = save_rig(rig, tmp_path / "r.rig.json")
    data = json.loads(path.read_text())
    assert data["handles"][h]["name"] == "forearm" and "name" not in data["handles"][1 - h]
    back = load_rig(path, allow_outside=True)
    assert back.corrections == c and back.names == rig.names
    assert back.result.unsatisfied == res.unsatisfied and len(res.unsatisfied) == 1


def test_rig_file_with_bad_corrections_is_refused(arm, plain, tmp_path) -> None:
    from toonrig.core.errors import RigFileError

    path = save_rig(build_rig(*arm, plain, FAST), tmp_path / "r.rig.json")
    data = json.loads(path.read_text())
    data["corrections"] = {"pins": [[1, 2]]}
    path.write_text(json.dumps(data))
    with pytest.raises(RigFileError, match=r"corrections: pins\[0\] is not"):
        load_rig(path, allow_outside=True)


def test_cli_corrections_and_from(tmp_path, capsys) -> None:
    ref, de = example_pairs()["arm"]
    lock, pin = held_pin(read_svg(ref))
    corr = save_corrections(Corrections(names=((UPPER, "upper arm"),), pins=(pin,),
                                        lock=(lock,)), tmp_path / "c.json")
    out = tmp_path / "a.rig.json"
    opts = ["--iterations", "2", "--samples-per-curve", "5"]
    code = cli.main(["rig", str(ref), str(de), "--corrections", str(corr), "-o", str(out),
                     "-q", *opts])
    err = capsys.readouterr().err
    assert code == 0 and "correction not satisfied: pin 1" in err  # shown even with -q
    first = load_rig(out, allow_outside=True)
    assert first.corrections == load_corrections(corr) and "upper arm" in first.names
    again = tmp_path / "b.rig.json"
    assert cli.main(["rig", "--from", str(out), "-o", str(again), "-q",
                     "--allow-outside"]) == 0
    second = load_rig(again, allow_outside=True)
    assert second.corrections == first.corrections and second.config == first.config
    np.testing.assert_array_equal(second.result.ref_labels, first.result.ref_labels)
    # --corrections replaces the rig's; locks without a matrix take the rig's transforms
    lock = save_corrections(Corrections(lock=(Lock((UPPER,)),)), tmp_path / "l.json")
    third = tmp_path / "c.rig.json"
    assert cli.main(["rig", "--from", str(out), "--corrections", str(lock), "-o", str(third),
                     "-q", "--allow-outside"]) == 0
    rig3 = load_rig(third, allow_outside=True)
    assert rig3.corrections.lock[0].matrix is not None and rig3.result.unsatisfied == ()
    r0 = read_svg(ref)
    c = int(resolve_curve(UPPER, r0)[0])
    np.testing.assert_allclose(rig3.result.handles[rig3.curve_handles()[c]],
                               first.result.handles[first.curve_handles()[c]], atol=1e-9)


@pytest.mark.parametrize("make, words", [
    (lambda p: p.write_text("[1, 2"), "not a JSON corrections file"),
    (lambda p: p.write_text('{"together": [["nose"]]}'), "no element with id 'nose'"),
    (lambda p: p.write_text('{"pins": "x"}'), "pins is not a list"),
])
def test_cli_bad_corrections_are_one_line(tmp_path, capsys, make, words) -> None:
    ref, de = example_pairs()["arm"]
    bad = tmp_path / "c.json"
    make(bad)
    code = cli.main(["rig", str(ref), str(de), "--corrections", str(bad), "-o",
                     str(tmp_path / "o.rig.json")])
    err = capsys.readouterr().err
    assert code == 1 and words in err and err.count("\n") == 1
    assert err.startswith("toonrig: error: ") and not (tmp_path / "o.rig.json").exists()


def test_cli_rig_needs_files_or_from(tmp_path, capsys) -> None:
    ref, _ = example_pairs()["arm"]
    assert cli.main(["rig", "-o", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err  # the usage names the key files and --from (issue 14: N keys)
    assert "REF.svg KEY.svg" in err and "--from RIG" in err
    assert cli.main(["rig", str(ref), str(ref), "--from", "x.rig.json", "-o", "o.json"]) == 2
    assert "not both" in capsys.readouterr().err


def test_corrections_that_constrain_nothing_change_nothing(arm, plain) -> None:
    res = solve(*arm, FAST, corrections=Corrections(names=((UPPER, "upper arm"),)))
    np.testing.assert_array_equal(res.ref_labels, plain.ref_labels)
    np.testing.assert_array_equal(res.handles, plain.handles)
    assert res.unsatisfied == ()
