"""The numba kernels of :mod:`.kernels` (imported only when numba is wanted).

Module-level functions, so ``cache=True`` keeps the compiled code between runs (in
``__pycache__`` or numba's user cache folder): compiling takes seconds, loading ~0.1 s.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

#: Rows of the cost table filled together (a block of ``out`` that stays in cache).
ROWS = 64

njit = numba.njit(cache=True, nogil=True, error_model="numpy")



@njit
def pairwise32(buf: Any, lo: int, n: int) -> Any:  # pragma: no cover - compiled
    """numpy's pairwise sum of ``buf[lo : lo + n]`` (float32; ``n <= 128``): 8 partial
    sums unrolled by 8, combined as a tree, then the tail one by one."""
    if n < 8:
        res = np.float32(0.0)
        for k in range(n):
            res += buf[lo + k]
        return res
    r0, r1, r2, r3 = buf[lo], buf[lo + 1], buf[lo + 2], buf[lo + 3]
    r4, r5, r6, r7 = buf[lo + 4], buf[lo + 5], buf[lo + 6], buf[lo + 7]
    top = n - n % 8
    i = 8
    while i < top:
        r0 += buf[lo + i]
        r1 += buf[lo + i + 1]
        r2 += buf[lo + i + 2]
        r3 += buf[lo + i + 3]
        r4 += buf[lo + i + 4]
        r5 += buf[lo + i + 5]
        r6 += buf[lo + i + 6]
        r7 += buf[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += buf[lo + i]
        i += 1
    return res

@njit
def reduce32(buf: Any, n: int) -> Any:  # pragma: no cover - compiled
    """``buf[:n].sum()`` as numpy's add-reduce of a float32 row does it (pairwise)."""
    return pairwise32(buf, 0, n)

@njit
def costs(cos: Any, sin: Any, shift: Any, sign: Any, mirror: Any, points: Any,
          tangents: Any, desc: Any, mdesc: Any, use_desc: bool, ox: float, oy: float,
          cell: float, dist_grid: Any, index_grid: Any, fpoints: Any, ftangents: Any,
          context_sample: Any, fdesc: Any, cap: float, cap32: Any, tangent_weight: float,
          weight32: Any, ctx_cap32: Any, mirror_penalty: float, out: Any, col0: int) -> None:
    # pragma: no cover - compiled
    h, w = dist_grid.shape
    n = points.shape[0]
    n_ctx = fdesc.shape[0] // 2
    width = fdesc.shape[1]
    buf = np.empty(max(width, 1), np.float32)
    # Blocks of rows, label by label inside a block: the block's cache lines of ``out``
    # stay cached while its columns fill, and consecutive samples (along a curve) hit
    # nearby grid cells under one label.
    for i0 in range(0, n, ROWS):
        for lab in range(cos.shape[0]):
            c, s, sg = cos[lab], sin[lab], sign[lab]
            sx, sy = shift[lab, 0], shift[lab, 1]
            mir = mirror[lab]
            col = col0 + lab
            for i in range(i0, min(i0 + ROWS, n)):
                x, y = points[i, 0], sg * points[i, 1]
                px = c * x - s * y + sx
                py = s * x + c * y + sy
                fx = np.floor((px - ox) / cell)
                fy = np.floor((py - oy) / cell)
                value = cap
                if 0.0 <= fx < w and 0.0 <= fy < h:
                    ci, ri = int(fx), int(fy)
                    if dist_grid[ri, ci] < cap32:
                        tx, ty = tangents[i, 0], sg * tangents[i, 1]
                        ttx = c * tx - s * ty
                        tty = s * tx + c * ty
                        k = index_grid[ri, ci]
                        dx = px - fpoints[k, 0]
                        dy = py - fpoints[k, 1]
                        dist = np.sqrt(dx * dx + dy * dy)
                        signed = ttx * ftangents[k, 0] + tty * ftangents[k, 1]
                        value = dist + tangent_weight * (1.0 - abs(signed))
                        if use_desc and value < cap:
                            row = context_sample[k] + (n_ctx if signed < 0.0 else 0)
                            for d in range(width):
                                if mir:
                                    buf[d] = abs(fdesc[row, d] - mdesc[i, d])
                                else:
                                    buf[d] = abs(fdesc[row, d] - desc[i, d])
                            l1 = reduce32(buf, width)
                            if l1 > ctx_cap32:
                                l1 = ctx_cap32
                            value += np.float64(weight32 * l1)
                        value = min(value, cap)
                if mir:
                    value = min(value + mirror_penalty, cap)
                out[i, col] = value

@njit
def support(cos: Any, sin: Any, shift: Any, sign: Any, px: Any, py: Any, idx: Any,
            rowsel: Any, ox: float, oy: float, inv: float, gain: Any, out: Any) -> None:
    # pragma: no cover - compiled
    """``Σ_k gain[cell(T_l p_idx[rowsel[l], k])]`` per candidate ``l``, as float32."""
    hp, wp = gain.shape
    h, w = hp - 2, wp - 2
    k = idx.shape[1]
    buf = np.empty(max(k, 1), np.float32)
    for lab in range(cos.shape[0]):
        c, s, sg = cos[lab], sin[lab], sign[lab]
        sx, sy = shift[lab, 0] - ox, shift[lab, 1] - oy
        r = rowsel[lab]
        for j in range(k):
            q = idx[r, j]
            x, y = px[q], py[q] * sg
            cf = np.floor(((c * x - s * y) + sx) * inv)
            rf = np.floor(((s * x + c * y) + sy) * inv)
            cf = min(max(cf, -1.0), float(w))
            rf = min(max(rf, -1.0), float(h))
            buf[j] = gain[int(rf) + 1, int(cf) + 1]
        out[lab] = reduce32(buf, k)


@njit
def l1_table(a: Any, bt: Any, out: Any) -> None:  # pragma: no cover - compiled
    """``out[i, j] = np.abs(a[i] - bt[:, j]).sum()`` (float32, numpy's pairwise order).

    ``bt`` is the second table transposed, ``(D, B)``: each row of ``a`` is compared with all
    of ``b`` at once, the inner loops running along ``j`` (vectorised), each pair's eight
    partial sums and tail kept in :func:`pairwise32`'s order, so the table is bit for bit
    numpy's (tested) in about a third of the time of one pair at a time."""
    n_a, width = a.shape
    n_b = bt.shape[1]
    if width < 8:  # numpy adds fewer than 8 values one by one
        for i in range(n_a):
            for j in range(n_b):
                out[i, j] = np.float32(0.0)
            for d in range(width):
                v = a[i, d]
                for j in range(n_b):
                    out[i, j] += abs(v - bt[d, j])
        return
    top = width - width % 8
    acc = np.empty((8, n_b), np.float32)
    for i in range(n_a):
        for k in range(8):
            v = a[i, k]
            for j in range(n_b):
                acc[k, j] = abs(v - bt[k, j])
        d = 8
        while d < top:
            for k in range(8):
                v = a[i, d + k]
                for j in range(n_b):
                    acc[k, j] += abs(v - bt[d + k, j])
            d += 8
        for j in range(n_b):
            out[i, j] = (((acc[0, j] + acc[1, j]) + (acc[2, j] + acc[3, j]))
                         + ((acc[4, j] + acc[5, j]) + (acc[6, j] + acc[7, j])))
        while d < width:
            v = a[i, d]
            for j in range(n_b):
                out[i, j] += abs(v - bt[d, j])
            d += 1
