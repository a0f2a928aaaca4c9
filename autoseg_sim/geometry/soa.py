"""Small vector algebra on "structure of arrays" vectors: a vector field is a tuple ``(x, y, z)`` of
contiguous 1-D float64 arrays, several times faster to combine than the strided columns of a
``(k, 3)`` array.  Low-level helpers of ``vertex_measures`` and ``curvature``; no other import.

>>> import numpy as np
>>> a = soa(np.array([[1.0, 0, 0], [0, 2.0, 0]]))
>>> aos(cross(a, take(a, [1, 0]))).tolist()
[[0.0, 0.0, 2.0], [0.0, 0.0, -2.0]]
"""
from __future__ import annotations

import numpy as np

def soa(A: np.ndarray):
    return tuple(np.ascontiguousarray(A[:, i], dtype=np.float64) for i in range(3))


def aos(X) -> np.ndarray:
    return np.stack(X, axis=1)


def take(X, idx):
    return (X[0][idx], X[1][idx], X[2][idx])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def unit(a):
    ln = np.sqrt(dot(a, a))
    inv = np.divide(1.0, ln, out=np.zeros_like(ln), where=ln > 0)
    return scale(a, inv), ln
