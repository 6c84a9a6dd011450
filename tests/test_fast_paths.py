"""Issue 16 (start-up and small drawings): the numpy fast paths give the same numbers as the
plain expressions they replace, bit for bit, and the command line starts without the heavy
libraries."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from toonrig.core import geometry as geo
from toonrig.core.config import Config
from toonrig.core.drawing import drawing_from_curves
from toonrig.core.solver import candidates as cand
from toonrig.core.solver import distance, stages
from toonrig.core.solver.state import prepare
from toonrig.core.testing.drawings import grid_strokes


def strokes(n_curves: int) -> np.ndarray:
    return grid_strokes(n_curves, seed=2)


@pytest.fixture(scope="module")
def problem():
    ref = strokes(20)
    dfm = ref.copy()
    left = ref[..., 0].mean(1) < 20.0
    dfm[left] = geo.apply(geo.rigid(0.5, np.array([3.0, -2.0])), ref[left])
    dfm[:3, :, 1] *= -1.0  # reflected strokes: mirrored candidates and contexts
    config = Config(mirror_filled_only=False)  # strokes: mirrored candidates only so
    setup = prepare(drawing_from_curves(ref), drawing_from_curves(dfm), config)
    return setup, config


def random_pool(n: int, seed: int = 0) -> cand.Candidates:
    """Rotations, shifts (some far off the grid) and mirrors of every kind."""
    rng = np.random.default_rng(seed)
    return cand.Candidates(rng.uniform(-np.pi, np.pi, n), rng.normal(0.0, 40.0, (n, 2)),
                           rng.integers(0, 50, n).astype(np.int64), rng.random(n) < 0.3)


def plain_support(field, pool, x, y, cap):
    """The support score as one expression (the code before issue 16's round 3)."""
    gain = cand.gain_grid(field, cap)
    y = y * pool.signs()[:, None]
    cos, sin = np.cos(pool.angle)[:, None], np.sin(pool.angle)[:, None]
    inv = 1.0 / field.cell
    h, w = field.distance.shape
    col = np.floor(((cos * x - sin * y) + (pool.shift[:, 0:1] - field.origin[0])) * inv)
    row = np.floor(((sin * x + cos * y) + (pool.shift[:, 1:2] - field.origin[1])) * inv)
    np.clip(col, -1, w, out=col)
    np.clip(row, -1, h, out=row)
    flat = (row.astype(np.intp) + 1) * (w + 2) + (col.astype(np.intp) + 1)
    return gain.ravel()[flat].sum(-1)


def test_support_blocks_equal_the_plain_expression(problem):
    setup, config = problem
    field, p = setup.def_field, setup.p
    pool = random_pool(3000)
    gain = cand.gain_grid(field, config.data_cost_cap)
    subset = cand.spread_choice(p.shape[0], 40)
    got = np.empty(len(pool))
    cand._support_blocks(pool, field, p, subset[None], None, gain, got, 0, len(pool))
    want = plain_support(field, pool, p[subset, 0][None], p[subset, 1][None],
                         config.data_cost_cap)
    assert (want > 0).any() and (want == 0).any()  # some on the curves, some off the grid
    np.testing.assert_array_equal(got, want)
    # per-candidate point sets (the local scores): rows chosen by each candidate's source
    knn = cand.support_sets(p, setup.ref_strokes, config.local_support)
    got = np.empty(len(pool))
    cand._support_blocks(pool, field, p, knn, pool.source, gain, got, 100, len(pool))
    pts = p[knn[pool.source[100:]]]
    want = plain_support(field, pool.take(np.arange(100, len(pool))), pts[..., 0],
                         pts[..., 1], config.data_cost_cap)
    np.testing.assert_array_equal(got[100:], want)


@pytest.mark.parametrize("direction", ["forward", "reverse"])
def test_dense_data_costs_equal_the_per_entry_costs(problem, monkeypatch, direction):
    setup, config = problem
    pool = stages.initial_pool(setup, config, np.random.default_rng(0), None)
    assert pool is not None and pool.mirror.any() and (~pool.mirror).any()
    if direction == "forward":
        args = (pool, setup.p, setup.v, setup.def_field, config, None, setup.p_desc)
    else:
        args = (pool.inverse(), setup.q, setup.u, setup.ref_field, config, None, setup.q_desc)
    monkeypatch.setattr(cand.kernels, "wanted", lambda entries, threshold: False)
    monkeypatch.setattr(cand, "_dense_wanted", lambda query, field, entries: True)
    dense = cand.cost_matrix(*args)
    monkeypatch.setattr(cand, "_dense_wanted", lambda query, field, entries: False)
    sparse = cand.cost_matrix(*args)
    assert dense is not None and sparse is not None
    cap = config.data_cost_cap
    assert (dense < cap).any() and (dense == cap).any()
    np.testing.assert_array_equal(dense, sparse)
    # and the public per-point function agrees with both, the mirrored ones included
    labels, pts, tangents, field = args[0], args[1], args[2], args[3]
    desc = args[6]
    tp, tt = cand.transform(labels, pts, tangents)
    mirrored = distance.mirror_contexts(desc, config)
    query = np.where(labels.mirror[:, None, None], mirrored[None], desc[None])
    want = distance.point_costs(field, tp, tt, cap, config.tangent_weight, query,
                                config.descriptor_weight)
    want[labels.mirror] = np.minimum(want[labels.mirror] + config.mirror_penalty, cap)
    np.testing.assert_array_equal(dense, want.T)


def test_context_table_is_memoised_per_query(problem):
    setup, _ = problem
    field = setup.def_field
    a = distance.context_table(setup.p_desc, field)
    assert distance.has_context_table(setup.p_desc, field)
    assert distance.context_table(setup.p_desc.copy(), field) is a  # by value, not identity
    assert not distance.has_context_table(setup.p_desc[:-1], field)
    want = np.abs(setup.p_desc[:, None, :] - field.descriptors[None, :, :]).sum(-1)
    np.testing.assert_array_equal(a, want)


def _modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport json, sys\n"
                          "print(json.dumps(sorted(sys.modules)))"],
                         capture_output=True, text=True, check=True, timeout=300)
    return set(json.loads(out.stdout.splitlines()[-1]))


def test_the_command_line_starts_without_the_heavy_libraries():
    loaded = _modules_after("import toonrig.core.cli")
    for heavy in ("numpy", "scipy", "pydantic", "numba", "cvxpy", "gco", "PySide6",
                  "importlib.metadata"):
        assert heavy not in loaded, heavy


def test_writing_a_rig_does_not_build_the_rig_schema():
    # the schema (pydantic) validates rig files that are read; saving one needs none of it
    loaded = _modules_after("import toonrig.core.rigfile")
    assert "pydantic" not in loaded and "toonrig.core.rigschema" not in loaded
    assert "toonrig.core.rigschema" in _modules_after(
        "import toonrig.core.rigfile as r\nfrom toonrig.core.rigschema import validate")
