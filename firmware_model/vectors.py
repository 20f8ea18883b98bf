"""Raw input vectors that exercise every branch of the lookup: for tests and benchmarks.

:func:`input_vectors` returns int32 position codes (M, 3):

* every combination of the per-axis *special* codes: 0, X = 2**r_w - 1, each
  axis code W_k, every Voronoi boundary between neighbours (the last code
  still nearer the lower one, and the first nearer the upper one), so every
  cell corner and edge; just outside on each side (-1, X + 1) and the
  extremes of int32;
* the workspace faces: one coordinate at 0 or X, the others random;
* out of range on each side of each axis, near and far;
* uniform random codes over the range widened by 1/8 on each side, to fill
  up to ``total`` vectors.

Deterministic for a given table, ``total`` and ``seed``.
"""
from __future__ import annotations

import itertools

import numpy as np

I32_MIN, I32_MAX = -(1 << 31), (1 << 31) - 1


def axis_specials(table, a: int) -> list[int]:
    """Special codes of axis a (see the module docstring)."""
    X = (1 << table.fmt.r_w) - 1
    vals = {0, X, -1, X + 1, I32_MIN, I32_MAX, X // 2}
    if table.axes is not None:
        W = [int(v) for v in table.axes[a]]
        vals.update(W)
        for lo, hi in zip(W[:-1], W[1:]):
            m = (lo + hi) // 2          # 2m <= lo + hi: m is still nearer (or tied to) lo
            vals.update({m, m + 1})
    return sorted(v for v in vals if I32_MIN <= v <= I32_MAX)


def input_vectors(table, total: int = 100_000, seed: int = 0, max_grid: int = 60_000) -> np.ndarray:
    """At least min(total, ...) deterministic test inputs (M, 3) int64 within int32."""
    rng = np.random.default_rng(seed)
    X = (1 << table.fmt.r_w) - 1
    sp = [axis_specials(table, a) for a in range(3)]
    grid = np.array(list(itertools.product(*sp)), dtype=np.int64)
    if len(grid) > max_grid:
        grid = grid[rng.choice(len(grid), max_grid, replace=False)]
    parts = [grid]
    # faces: one coordinate pinned to 0 or X
    nf = 1000
    for a in range(3):
        for v in (0, X):
            f = rng.integers(0, X + 1, size=(nf, 3))
            f[:, a] = v
            parts.append(f)
    # out of range on each side of each axis, near and far
    for a in range(3):
        for lo, hi in ((I32_MIN, -1), (X + 1, I32_MAX)):
            if lo > hi:                              # r_w = 31: nothing above X in int32
                continue
            f = rng.integers(0, X + 1, size=(500, 3))
            near = rng.integers(1, 64, size=250)
            f[:250, a] = -near if hi < 0 else X + near
            f[250:, a] = rng.integers(lo, hi, size=250, endpoint=True)
            parts.append(f)
    n = sum(len(p) for p in parts)
    if n < total:
        pad = X // 8 + 1
        parts.append(rng.integers(-pad, X + pad + 1, size=(total - n, 3)))
    out = np.concatenate(parts).astype(np.int64)
    return np.clip(out, I32_MIN, I32_MAX)


def in_range_inputs(table, count: int, seed: int = 0) -> np.ndarray:
    """Uniform random codes inside the workspace (for timing the common path)."""
    X = (1 << table.fmt.r_w) - 1
    return np.random.default_rng(seed).integers(0, X + 1, size=(count, 3)).astype(np.int64)
