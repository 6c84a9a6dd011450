"""The reverse cut in a helper process (core/solver/helper.py, oneway.both_ways): the same
labellings as the serial solve, a cancel that stops it, and a fallback when it fails."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.corrections import Corrections, resolve_curve
from toonrig.core.solver import helper, solve
from toonrig.core.solver.graphcut import CutProblem, Labelling
from toonrig.core.solver.reuse import Reuse
from toonrig.core.svg import read_svg
from toonrig.resources import example_pairs

pytestmark = pytest.mark.skipif(helper.cores() < 2, reason="the helper needs 2 cores")

FIELDS = ("handles", "ref_labels", "def_labels", "correspondence", "parents", "pivots")
SMALL = Config(iterations=2, samples_per_curve=6, parallel_cuts=True)


def problem(sites: int = 400, labels: int = 60, seed: int = 0) -> CutProblem:
    """A random chain-and-skip neighbourhood with random data costs."""
    rng = np.random.default_rng(seed)
    data = rng.uniform(0.0, 10.0, (sites, labels))
    a = np.arange(sites - 1)
    edges = np.concatenate([np.stack([a, a + 1], 1), np.stack([a[:-5], a[:-5] + 6], 1)])
    return CutProblem(data, edges.astype(np.int64), np.full(len(edges), 2.0), 5.0, 4)


@pytest.fixture(scope="module")
def person():
    ref, de = example_pairs()["person"]
    return read_svg(ref, SMALL), read_svg(de, SMALL)


def same(a, b) -> None:
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert np.array_equal(x, y), name
    assert a.energies == b.energies


def test_the_helper_answers_a_cut_as_this_process_does():
    cut = problem()
    pending = helper.submit(cut)
    assert pending is not None
    got, want = pending.result(), cut.solve()
    assert np.array_equal(got.labels, want.labels) and got.energy == want.energy
    assert not got.cancelled


def test_a_solve_with_the_helper_is_the_serial_solve(person):
    serial = solve(*person, SMALL.replace(parallel_cuts=False))
    before = helper._HELPER.started
    both = solve(*person, SMALL.replace(parallel_min_entries=0))
    assert serial is not None and both is not None
    same(serial, both)
    # the helper did serve it: started now, or still running from an earlier test
    assert helper._HELPER.started >= max(before, 1)


def test_with_the_joint_gap_moves_the_helper_solve_is_still_the_serial_one(person,
                                                                            monkeypatch):
    # the moves run here on both directions' cuts, whichever process made the cut
    from toonrig.core.solver import oneway

    calls = {"serial": 0, "both": 0}
    mode = ["serial"]
    original = oneway.refine

    def counted(*args, **kwargs):
        calls[mode[0]] += 1
        return original(*args, **kwargs)

    monkeypatch.setattr(oneway, "refine", counted)
    gap = SMALL.replace(gap_weight=4.0)
    serial = solve(*person, gap.replace(parallel_cuts=False))
    mode[0] = "both"
    both = solve(*person, gap.replace(parallel_min_entries=0))
    assert serial is not None and both is not None
    same(serial, both)
    # every iteration's two one-way cuts were refined, in either process layout
    assert calls["serial"] == calls["both"] > 0
    assert calls["serial"] % 2 == 0


def test_a_cancelled_wait_stops_the_helper_and_the_next_cut_starts_a_new_one():
    big = problem(3000, 400, seed=1)
    pending = helper.submit(big)
    assert pending is not None
    stop = threading.Event()
    threading.Timer(0.05, stop.set).start()
    got = pending.result(stop)
    assert got.cancelled
    assert helper._HELPER._process is None  # stopped, not left cutting
    started = helper._HELPER.started
    cut = problem(seed=2)
    again = helper.submit(cut)
    assert again is not None
    assert np.array_equal(again.result().labels, cut.solve().labels)
    assert helper._HELPER.started == started + 1


def test_a_helper_that_dies_mid_cut_is_replaced_by_a_cut_here():
    cut = problem(2000, 300, seed=3)
    pending = helper.submit(cut)
    assert pending is not None
    process = helper._HELPER._process
    assert process is not None
    process.kill()
    got = pending.result()
    assert not got.cancelled
    assert np.array_equal(got.labels, cut.solve().labels)


def test_a_busy_helper_lets_the_caller_cut_itself():
    first = helper.submit(problem(seed=4))
    assert first is not None
    assert helper.submit(problem(seed=5)) is None  # one cut at a time
    first.result()
    second = helper.submit(problem(seed=5))
    assert second is not None
    second.result()


def test_small_cuts_and_the_setting_keep_the_cut_here():
    assert helper.wanted(10**9, Config())  # on by default
    config = Config(parallel_cuts=True)
    assert not helper.wanted(config.parallel_min_entries - 1, config)
    assert helper.wanted(config.parallel_min_entries, config)
    assert not helper.wanted(10**9, config.replace(parallel_cuts=False))


def test_re_solves_keep_and_reuse_the_helpers_cuts():
    """As tests/test_reuse.py's label-only corrections, with every reverse cut in the helper:
    the first iteration's cuts (the helper's reverse one among them) come from the first solve."""
    ref, de = (read_svg(p) for p in example_pairs()["arm"])
    config = Config(iterations=2, samples_per_curve=5, resolve_iterations=0,
                    parallel_cuts=True, parallel_min_entries=0)
    box = Reuse()
    assert solve(ref, de, config, reuse=box) is not None
    upper = int(resolve_curve("upper-arm-outline:0", ref)[0])
    lower = int(resolve_curve("lower-arm-outline:0", ref)[0])
    corrections = Corrections(together=((upper, lower),), parent=((lower, upper),))
    fast = solve(ref, de, config, corrections=corrections, reuse=box)
    assert fast is not None
    same(fast, solve(ref, de, config.replace(parallel_cuts=False), corrections=corrections))
    assert box.stats["cuts"] >= 3


def test_big_tables_travel_by_a_private_file_that_the_helper_deletes(tmp_path, monkeypatch):
    monkeypatch.setattr(helper, "SHARED_FOLDER", str(tmp_path))
    monkeypatch.setattr(helper, "SHARED_MIN_BYTES", 1)
    cut = problem(sites=300, labels=40, seed=3)
    message = helper.pack(cut)
    assert isinstance(message, helper.SharedCut)
    (path,) = tmp_path.iterdir()
    assert (path.stat().st_mode & 0o077) == 0  # private to this user
    assert message.problem.data.size == 0  # the pipe carries no table
    back = helper.unpack(message)
    assert not path.exists()
    np.testing.assert_array_equal(back.data, cut.data)
    assert back.digest == cut.digest
    # small tables through the pipe as they are; big ones without a shared folder not at all
    monkeypatch.setattr(helper, "SHARED_MIN_BYTES", cut.data.nbytes + 1)
    assert helper.pack(cut) is cut
    monkeypatch.setattr(helper, "SHARED_MIN_BYTES", 1)
    monkeypatch.setattr(helper, "SHARED_FOLDER", str(tmp_path / "missing"))
    assert helper.pack(cut) is None


def test_a_shared_table_gives_the_helper_the_same_cut(tmp_path, monkeypatch):
    monkeypatch.setattr(helper, "SHARED_FOLDER", str(tmp_path))
    monkeypatch.setattr(helper, "SHARED_MIN_BYTES", 1)
    cut = problem(seed=4)
    want = cut.solve()

    def no_fallback(self, cancel=None):
        raise AssertionError("the helper failed and the cut ran here")

    monkeypatch.setattr(CutProblem, "solve", no_fallback)  # in this process only
    pending = helper.submit(cut)
    assert pending is not None
    got = pending.result()
    assert np.array_equal(got.labels, want.labels) and got.energy == want.energy
    assert not list(tmp_path.iterdir())  # read and deleted


def test_a_stopped_helper_leaves_no_table_behind(tmp_path, monkeypatch):
    monkeypatch.setattr(helper, "SHARED_FOLDER", str(tmp_path))
    monkeypatch.setattr(helper, "SHARED_MIN_BYTES", 1)
    pending = helper.submit(problem(sites=3000, labels=300, seed=5))
    assert pending is not None
    stop = threading.Event()
    stop.set()
    assert pending.result(stop).cancelled
    assert not list(tmp_path.iterdir())


def test_a_big_solve_starts_the_helper_before_its_first_cut(monkeypatch):
    started = []
    monkeypatch.setattr(helper._HELPER, "prestart", lambda: started.append(1))
    helper.prestart(10, Config())
    assert not started  # a small solve: no helper
    helper.prestart(Config().parallel_min_entries, Config())
    assert started
    started.clear()
    helper.prestart(10**9, Config(parallel_cuts=False))
    assert not started


def test_later_cuts_go_to_the_helper_when_the_last_forward_cut_was_slow():
    config = Config(parallel_cuts=True, parallel_min_seconds=0.25)
    # first cut: by entries
    assert not helper.wanted(config.parallel_min_entries - 1, config)
    # later: the last forward cut's seconds, scaled to this cut's entries
    assert helper.wanted(10, config, (0.3, 10))
    assert not helper.wanted(10, config, (0.2, 10))
    assert helper.wanted(40, config, (0.1, 10))  # 4x the entries of a 0.1 s cut
    assert not helper.wanted(10**9, config.replace(parallel_cuts=False), (9.0, 10))


def test_a_solve_times_its_forward_cuts_for_the_next_decision(person, monkeypatch):
    seen = []
    real = helper.wanted

    def spy(entries, config, last=None):
        seen.append(last)
        return real(entries, config, last)

    monkeypatch.setattr(helper, "wanted", spy)
    solve(*person, SMALL)
    # the helper's early start and the first iteration decide by entries
    assert seen[:2] == [None, None]
    assert all(s is not None and s[0] > 0.0 and s[1] > 0 for s in seen[2:])
    assert len(seen) == 1 + SMALL.iterations + SMALL.fine_iterations


def test_a_shared_table_is_in_memory_once_for_both_processes(tmp_path, monkeypatch):
    monkeypatch.setattr(helper, "SHARED_FOLDER", str(tmp_path))
    monkeypatch.setattr(helper, "SHARED_MIN_BYTES", 1)
    cut = problem(seed=6)
    pending = helper.submit(cut)
    assert pending is not None
    mine = pending.problem
    assert isinstance(mine.data, np.memmap)  # this process maps the file the helper reads
    np.testing.assert_array_equal(mine.data, cut.data)
    assert mine.digest == cut.digest
    got = pending.result()
    assert np.array_equal(got.labels, cut.solve().labels)
    assert not list(tmp_path.iterdir())


def test_a_solve_through_shared_tables_is_the_serial_solve(person, tmp_path, monkeypatch):
    monkeypatch.setattr(helper, "SHARED_FOLDER", str(tmp_path))
    monkeypatch.setattr(helper, "SHARED_MIN_BYTES", 1)
    answers = []
    real_wait = helper._HELPER.wait

    def recorded(cancel):
        answer = real_wait(cancel)
        answers.append(answer)
        return answer

    monkeypatch.setattr(helper._HELPER, "wait", recorded)
    serial = solve(*person, SMALL.replace(parallel_cuts=False))
    both = solve(*person, SMALL.replace(parallel_min_entries=0, parallel_min_seconds=0.0))
    same(serial, both)
    assert answers and all(isinstance(a, Labelling) for a in answers)  # the helper cut them
    assert not list(tmp_path.iterdir())


def test_a_big_table_without_shared_memory_is_cut_here(monkeypatch):
    monkeypatch.setattr(helper, "SHARED_MIN_BYTES", 1)
    monkeypatch.setattr(helper, "SHARED_FOLDER", "/nonexistent-toonrig")
    cut = problem(seed=7)
    assert helper.pack(cut) is None
    assert helper.submit(cut) is None  # not pushed through the pipe
    assert helper.submit(problem(seed=8)) is None  # still refused; the helper is not busy:
    assert helper._HELPER._busy.acquire(blocking=False)
    helper._HELPER._busy.release()
    assert not helper.wanted(10**9, Config())  # and no helper at all without the folder


def test_closing_a_solve_mid_iteration_frees_the_helper(person, tmp_path, monkeypatch):
    from toonrig.core.solver import iter_solve

    monkeypatch.setattr(helper, "SHARED_FOLDER", str(tmp_path))
    monkeypatch.setattr(helper, "SHARED_MIN_BYTES", 1)
    run = iter_solve(*person, SMALL.replace(parallel_min_entries=0))
    for snap in run:
        if snap.stage == "forward":  # the reverse cut is in the helper now
            break
    run.close()
    assert helper._HELPER._busy.acquire(blocking=False), "the helper stayed busy"
    helper._HELPER._busy.release()
    assert not list(tmp_path.iterdir())


def test_closing_the_helper_deletes_a_table_it_never_read(tmp_path, monkeypatch):
    monkeypatch.setattr(helper, "SHARED_FOLDER", str(tmp_path))
    monkeypatch.setattr(helper, "SHARED_MIN_BYTES", 1)
    pending = helper.submit(problem(sites=3000, labels=300, seed=9))
    assert pending is not None
    helper._HELPER.close()
    assert not list(tmp_path.iterdir())
    assert pending.result().labels.size == 3000  # the cut then runs here


class Interrupt(BaseException):
    """Stands in for Ctrl-C (a KeyboardInterrupt would stop pytest itself)."""


class InterruptingCancel:
    """A cancel whose check raises, as Ctrl-C or a progress callback's error does mid-wait."""

    def is_set(self) -> bool:
        raise Interrupt


def test_an_interrupted_wait_stops_the_helper_and_waits_once():
    big = problem(3000, 400, seed=10)
    pending = helper.submit(big)
    assert pending is not None
    with pytest.raises(Interrupt):
        pending.result(InterruptingCancel())
    assert helper._HELPER._process is None  # stopped: its answer cannot reach the next cut
    # a second wait (a solve's clean-up after the error) neither waits nor frees twice
    assert pending.result().cancelled
    cut = problem(seed=11)
    again = helper.submit(cut)
    assert again is not None  # the helper is free again, exactly once
    assert helper.submit(problem(seed=12)) is None  # ... and busy with this cut
    got = again.result()
    assert np.array_equal(got.labels, cut.solve().labels)  # its own answer, not the old one


def test_an_interrupt_while_a_table_is_written_frees_the_helper(tmp_path, monkeypatch):
    monkeypatch.setattr(helper, "SHARED_FOLDER", str(tmp_path))

    def interrupted(_problem):
        raise Interrupt

    monkeypatch.setattr(helper, "pack", interrupted)
    with pytest.raises(Interrupt):
        helper.submit(problem(seed=13))
    monkeypatch.undo()
    again = helper.submit(problem(seed=14))
    assert again is not None  # not left busy for the rest of the process
    again.result()


def test_a_helper_that_cannot_start_is_given_up_after_two_tries(monkeypatch):
    own = helper.Helper()
    monkeypatch.setattr(helper.sys, "executable", "/bin/false")  # exits at once
    for _ in range(helper.MAX_START_FAILURES):
        assert own.usable
        pending = own.submit(problem(seed=15))
        assert pending is not None
        assert not pending.result().cancelled  # cut here instead
    assert not own.usable  # no new interpreter for every later big cut
    own.close()


def test_a_module_in_the_working_folder_does_not_break_the_helper(tmp_path, monkeypatch):
    (tmp_path / "numpy.py").write_text("raise ImportError('not numpy')\n")
    monkeypatch.chdir(tmp_path)
    own = helper.Helper()
    cut = problem(seed=16)
    pending = own.submit(cut)
    assert pending is not None
    answer = own.wait(None)
    assert isinstance(answer, Labelling), answer  # the helper answered, it did not fail
    assert np.array_equal(answer.labels, cut.solve().labels)
    own.close()


def test_a_message_that_cannot_be_sent_is_cut_here_not_waited_for(monkeypatch):
    from multiprocessing.connection import Connection

    real = Connection.send

    def failing(self, obj):
        if obj is None:  # the helper's stop message still goes
            return real(self, obj)
        raise MemoryError("no memory to pickle the table")

    monkeypatch.setattr(Connection, "send", failing)
    own = helper.Helper()
    cut = problem(seed=17)
    pending = own.submit(cut)
    assert pending is not None
    got: list = []
    waiter = threading.Thread(target=lambda: got.append(pending.result()), daemon=True)
    waiter.start()
    waiter.join(timeout=60)
    assert got, "the wait never ended"
    assert np.array_equal(got[0].labels, cut.solve().labels)
    own.close()


def test_an_orphaned_helper_stops_cutting(monkeypatch):
    gone = helper._ParentGone()
    assert not gone.is_set()
    monkeypatch.setattr(helper.os, "getppid", lambda: -1)  # the parent died: adopted
    assert gone.is_set()
    got = problem(seed=18).solve(gone)
    assert got.cancelled
