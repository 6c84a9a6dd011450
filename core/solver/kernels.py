"""Compiled inner loops of the data costs (eq. 4.3) and the candidates' support scores.

The data costs of a pool of ``L`` candidates on ``N`` points are ``N · L`` table look-ups,
each a few dozen flops; in numpy every step of them is a temporary array of ``N · L``
elements (issue 16 measured 670 ns per entry on the Kenney pair, 45 % of the solve). The
kernels here do one entry at a time, in the *same floating-point operations in the same
order* as the numpy code they replace (:func:`toonrig.core.solver.candidates.cost_matrix`),
so the costs are bit-identical (a test compares them) and no labelling changes.

numba is imported only when a table is big enough to repay its import and cached compile
(:data:`MIN_ENTRIES`); without numba (``import numba`` fails) the numpy code runs.
Trigonometry is done by numpy before the kernel (numpy's ``cos`` may differ from libm's in
the last bit), and float32 sums follow numpy's pairwise summation.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np

#: Work (table entries) from which a kernel is worth loading numba for: importing it and
#: loading its cached kernels costs about 0.8 s of CPU once per process, which numpy's data
#: costs (~0.6 us an entry) repay from about 1.5 M entries, the shape-context table
#: (~0.3 us) from 3 M, the support scores (~0.05 us) from 20 M. Once loaded, every kernel
#: is used (numpy only where no problem of the process is that big, such as 26 curves).
MIN_ENTRIES = 1_500_000
#: ... for the shape-context L1 table and the support scores.
MIN_TABLE_ENTRIES = 3_000_000
MIN_SUPPORT_ENTRIES = 20_000_000

#: Table entries from which the data costs (:func:`~.candidates.cost_matrix`) are split
#: between two threads (the kernels release Python's lock): below it, handing a block to
#: the other thread costs more than it saves.
THREAD_ENTRIES = 1_000_000

_KERNELS: dict[str, Callable[..., Any]] | None = None
_FAILED = False
_OTHER: Any = None  # the data costs' second thread (a ThreadPoolExecutor), made once


def cores() -> int:
    """CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def other_thread() -> Any:
    """The second thread of the data costs (:func:`~.candidates.cost_matrix`), made once."""
    global _OTHER
    if _OTHER is None:
        from concurrent.futures import ThreadPoolExecutor

        _OTHER = ThreadPoolExecutor(max_workers=1, thread_name_prefix="toonrig-costs")
    return _OTHER


def available() -> bool:
    """Whether the compiled kernels can be used (numba imports; ``TOONRIG_NO_NUMBA`` unset)."""
    return _load() is not None


def wanted(entries: int, threshold: int) -> bool:
    """Whether to use a kernel for ``entries`` of work: numba is loaded already, or the work
    reaches ``threshold`` (and numba imports)."""
    if _KERNELS is not None:
        return True
    return entries >= threshold and available()


def _load() -> dict[str, Callable[..., Any]] | None:
    global _KERNELS, _FAILED
    if _KERNELS is not None or _FAILED:
        return _KERNELS
    if os.environ.get("TOONRIG_NO_NUMBA"):
        _FAILED = True
        return None
    try:
        from . import kernels_jit
    except Exception:  # pragma: no cover - numba missing or unable to cache (a frozen bundle:
        _FAILED = True  # "no locator available"): the numpy code runs
        return None
    _KERNELS = {"costs": kernels_jit.costs, "support": kernels_jit.support,
                "l1_table": kernels_jit.l1_table}
    return _KERNELS


def cost_block(cos: np.ndarray, sin: np.ndarray, shift: np.ndarray, sign: np.ndarray,
               mirror: np.ndarray, points: np.ndarray, tangents: np.ndarray,
               desc: np.ndarray | None, mdesc: np.ndarray | None, field: Any, cap: float,
               tangent_weight: float, descriptor_weight: float, mirror_penalty: float,
               out: np.ndarray, col0: int, descriptor_cap: float = np.inf) -> None:
    """Fill ``out[:, col0 : col0 + L]`` with the data costs of ``L`` candidates (compiled).

    Parameters
    ----------
    cos, sin, sign : (L,) float64
        ``cos``/``sin`` of the angles (numpy's) and ``-1`` where mirrored.
    shift : (L, 2) float64
    mirror : (L,) bool
    points, tangents : (N, 2) float64
    desc, mdesc : (N, D) float32 or None
        The points' shape contexts and their mirror images (``None``: no context term).
    field : NearestField
    out : (N, >= col0 + L) float64
    descriptor_cap : float
        Most a context's L1 counts (``Config.context_cap``; ``inf``: no cap).
    """
    kernels = _load()
    assert kernels is not None
    use_desc = desc is not None and descriptor_weight > 0.0
    if desc is None:
        desc = np.zeros((points.shape[0], 1), np.float32)
    if mdesc is None:
        mdesc = desc
    kernels["costs"](
        np.ascontiguousarray(cos), np.ascontiguousarray(sin), np.ascontiguousarray(shift),
        np.ascontiguousarray(sign), np.ascontiguousarray(mirror), np.ascontiguousarray(points),
        np.ascontiguousarray(tangents), np.ascontiguousarray(desc),
        np.ascontiguousarray(mdesc), use_desc, float(field.origin[0]), float(field.origin[1]),
        float(field.cell), field.distance, field.index, field.points, field.tangents,
        field.context_sample, field.descriptors, float(cap), np.float32(cap),
        float(tangent_weight), np.float32(descriptor_weight), np.float32(descriptor_cap),
        float(mirror_penalty), out, int(col0))


def support_block(cos: np.ndarray, sin: np.ndarray, shift: np.ndarray, sign: np.ndarray,
                  points: np.ndarray, idx: np.ndarray, rowsel: np.ndarray, origin: np.ndarray,
                  cell: float, gain: np.ndarray) -> np.ndarray:
    """``(L,)`` support sums of ``L`` candidates, candidate ``l`` over the points
    ``points[idx[rowsel[l]]]`` (compiled; as ``candidates._support_rows``, bit for bit).

    Parameters
    ----------
    points : (n, 2) float64
    idx : (R, k) int64, with ``k <= 128``
    rowsel : (L,) int64
    gain : (h + 2, w + 2) float32
        ``candidates.gain_grid``.
    """
    kernels = _load()
    assert kernels is not None
    out = np.empty(cos.shape[0])
    kernels["support"](np.ascontiguousarray(cos), np.ascontiguousarray(sin),
                       np.ascontiguousarray(shift), np.ascontiguousarray(sign),
                       np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]),
                       np.ascontiguousarray(idx, dtype=np.int64),
                       np.ascontiguousarray(rowsel, dtype=np.int64), float(origin[0]),
                       float(origin[1]), 1.0 / float(cell), np.ascontiguousarray(gain), out)
    return out


def l1_table(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(A, B)`` float32 table of ``np.abs(a[i] - b[j]).sum()`` for rows of float32 ``a``
    ``(A, D)`` and ``b`` ``(B, D)`` (compiled; bit for bit numpy's, ``D <= 128``)."""
    return l1_table_t(a, np.ascontiguousarray(b.T, dtype=np.float32))


def l1_table_t(a: np.ndarray, b_t: np.ndarray) -> np.ndarray:
    """:func:`l1_table` against ``b`` given transposed, ``b_t`` ``(D, B)`` float32 (a caller
    that scores many blocks of ``a`` against one ``b`` transposes it once)."""
    kernels = _load()
    assert kernels is not None
    out = np.empty((a.shape[0], b_t.shape[1]), np.float32)
    kernels["l1_table"](np.ascontiguousarray(a, dtype=np.float32),
                        np.ascontiguousarray(b_t, dtype=np.float32), out)
    return out
