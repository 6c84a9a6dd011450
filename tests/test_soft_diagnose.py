"""benchmarks/soft_diagnose.py's probes of the data term: the shape contexts at the exact
truth, and the true motions added to the candidate pool (docs/solver.md, "The data term
under articulation")."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from toonrig.core.config import DEFAULT_CONFIG
from toonrig.core.solver import stages
from toonrig.core.solver.state import prepare
from toonrig.core.testing import drawings
from toonrig.core.testing.soft import make_soft_case

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
soft_diagnose = pytest.importorskip("soft_diagnose")


def _case(turn: float):
    return make_soft_case(drawings.limb(), seed=1, angle_range_deg=(turn, turn))


def test_contexts_at_the_truth_are_near_zero_for_a_rigid_motion_and_not_when_bent():
    rigid, bent = _case(0.0), _case(30.0)
    at_rigid = soft_diagnose.truth_contexts(
        rigid, prepare(rigid.reference, rigid.deformed, DEFAULT_CONFIG), DEFAULT_CONFIG)
    at_bent = soft_diagnose.truth_contexts(
        bent, prepare(bent.reference, bent.deformed, DEFAULT_CONFIG), DEFAULT_CONFIG)
    assert at_rigid < 0.12
    assert at_bent > 2.0 * at_rigid


def test_the_oracle_pool_holds_every_true_motion_and_is_undone():
    case = _case(30.0)
    setup = prepare(case.reference, case.deformed, DEFAULT_CONFIG)
    rng = np.random.default_rng(0)
    plain = stages.initial_pool(setup, DEFAULT_CONFIG, rng, None)
    original = stages.initial_pool
    with soft_diagnose.oracle_pool(case):
        pool = stages.initial_pool(setup, DEFAULT_CONFIG, np.random.default_rng(0), None)
    assert stages.initial_pool is original
    assert len(pool) == len(plain) + case.n_parts
    truth = soft_diagnose.true_motions(case, setup).matrices()
    np.testing.assert_allclose(pool.matrices()[-case.n_parts:], truth, atol=1e-9)
    # each true motion, in solver units, puts the root part's reference samples on the
    # deformed key's (the skinned control points stay on them away from the joints)
    s = setup.ref_samples
    root = int(np.flatnonzero(case.skeleton.parent < 0)[0])
    core = (case.parts_of(s.xy) == root) & (case.weights(s.xy).max(1) > 0.999)
    moved = setup.p[core] @ truth[root, :, :2].T + truth[root, :, 2]
    true1 = setup.norm.to_units(case.points_at(s.curve[core], s.t[core], 1.0))
    assert np.median(np.linalg.norm(moved - true1, axis=1)) < 1.0


def test_the_energy_probe_prices_the_truth_higher_when_the_limb_bends():
    # --energy: the first forward cut beside the true parts' own labelling. Bending the
    # limb raises what its true motions cost per sample (the shape contexts change under
    # articulation, docs/solver.md "Session 17"); on this limb, as on every soft case
    # measured, the cut finds an energy at most the truth's, whose labels it also had.
    rigid = soft_diagnose.first_cut_energy(_case(0.0), DEFAULT_CONFIG)
    bent = soft_diagnose.first_cut_energy(_case(30.0), DEFAULT_CONFIG)
    for row in (rigid, bent):
        assert row["labels"] > row["parts"]  # the initial pool and the true motions
        assert 0.0 < row["cut"] <= row["truth"] + 1e-6
        assert row["cut labels"] >= 1
    assert bent["data truth"] > rigid["data truth"]
