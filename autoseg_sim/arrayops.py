"""Small array kernels shared across the package.

numpy 2.4's plain ``np.unique(x)`` takes a hash-based path that needs seconds
on millions of distinct int64 values (1.1 s at 1M here), while sorting takes
a few milliseconds; ``sorted_unique`` is the sorting version.
"""
from __future__ import annotations

import numpy as np


def sorted_unique(x: np.ndarray) -> np.ndarray:
    """``np.unique(x)`` of the flattened array, by sorting.

    Example
    -------
    >>> sorted_unique(np.array([3, 1, 3, 2])).tolist()
    [1, 2, 3]
    """
    a = np.sort(np.asarray(x).ravel())
    if a.size == 0:
        return a
    keep = np.ones(a.size, dtype=bool)
    keep[1:] = a[1:] != a[:-1]
    return a[keep]


def lex_less(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) bool: row ``a[i]`` sorts before row ``b[i]`` lexicographically (``a``, ``b``: (n, d)).

    Example
    -------
    >>> lex_less(np.array([[0, 2], [1, 0], [1, 1]]), np.array([[0, 3], [0, 5], [1, 1]])).tolist()
    [True, False, False]
    """
    out = np.zeros(len(a), dtype=bool)
    decided = np.zeros(len(a), dtype=bool)
    for k in range(a.shape[1]):
        lt = (a[:, k] < b[:, k]) & ~decided
        gt = (a[:, k] > b[:, k]) & ~decided
        out |= lt
        decided |= lt | gt
    return out


def row_norms(X: np.ndarray) -> np.ndarray:
    """(k,) Euclidean norms of the rows of ``X`` (k, 3): ``np.linalg.norm(X, axis=1)`` to the bit
    (the same three squares summed in the same order) from three column products (3M rows on
    the 2-core development machine: 0.19 s for numpy's, 0.02 s).

    Example
    -------
    >>> row_norms(np.array([[3.0, 4.0, 0.0], [0.0, 0.0, -2.0]])).tolist()
    [5.0, 2.0]
    """
    X = np.asarray(X, dtype=np.float64)
    x, y, z = X[:, 0], X[:, 1], X[:, 2]
    return np.sqrt(x * x + y * y + z * z)
