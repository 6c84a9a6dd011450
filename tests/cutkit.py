"""Test helpers: multi-label problems shaped like the solver's graph cuts.

Imported by the graph-cut tests via ``sys.path`` (pytest runs with ``--import-mode=importlib``).
"""

from __future__ import annotations

import numpy as np


def chains(seed: int, sites: int, labels: int, label_cost: float = 8.0, joints: bool = True):
    """Strokes of 12 sites (chains), each fitting one of a few labels well (a part's
    transform), capped gamma costs elsewhere (eq. 4.3's shape); ``joints``: a few random
    edges join strokes.

    Returns
    -------
    data : (sites, labels) float64
    edges : (E, 2) int64
    weights : (E,) float64
    label_cost : float
    """
    rng = np.random.default_rng(seed)
    data = np.minimum(rng.gamma(2.0, 3.0, (sites, labels)) + 2.0, 10.0)
    true = rng.integers(0, max(2, labels // 8), sites // 12 + 1)
    rows = np.arange(sites)
    data[rows, true[rows // 12]] = rng.gamma(1.0, 1.0, sites)
    chain = np.arange(sites - 1)
    edges = np.stack([chain, chain + 1], 1)[chain % 12 != 11]
    if joints:
        pairs = rng.integers(0, sites, (sites // 20, 2))
        edges = np.concatenate([edges, pairs[pairs[:, 0] != pairs[:, 1]]])
    weights = rng.uniform(2.0, 12.0, len(edges))
    return data, edges.astype(np.int64), weights, label_cost
