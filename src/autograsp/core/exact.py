"""Small products written out term by term, so the labels are the same bits on every CPU.

numpy hands ``@``, ``np.dot`` and the norm of a 1-D vector to BLAS, and OpenBLAS picks its kernel by the CPU
it runs on: a SkylakeX kernel and the Haswell kernel (which AMD Zen gets) round the same 2-D dot product
differently in the last bit. That was enough to change ``data/grasps.parquet``, and everything after it, between
two machines of the same project (``OPENBLAS_CORETYPE=SkylakeX`` against the default on an AMD EPYC: different
bytes). A product written as ``a0 * b0 + a1 * b1`` is one IEEE multiply and add per term in numpy's own loops,
the same on every CPU. The label path (spine, proposals, propagation, motion, augment) uses these instead of
BLAS; the network, which runs on torch's own kernels, does not promise bits across machines.

Points are (..., 2) arrays of (x, y); affines are 2x3 (x' = M[0, 0] x + M[0, 1] y + M[0, 2], ...).
"""

from __future__ import annotations

import math

import numpy as np


def dot2(a, d) -> np.ndarray:
    """``a @ d`` for (..., 2) points ``a`` and a (2,) direction ``d``, term by term (float64).

    >>> dot2(np.array([[1.0, 2.0], [3.0, -1.0]]), np.array([0.5, 0.25]))
    array([1.  , 1.25])
    """
    a = np.asarray(a, np.float64)
    d = np.asarray(d, np.float64)
    return a[..., 0] * d[0] + a[..., 1] * d[1]


def norm2(v) -> float:
    """Length of a (2,) vector, ``sqrt(x * x + y * y)`` (no BLAS; correctly rounded square root).

    >>> norm2(np.array([3.0, 4.0]))
    5.0
    """
    x, y = float(v[0]), float(v[1])
    return math.sqrt(x * x + y * y)


def affine_points(xy, M) -> np.ndarray:
    """(N, 2) points through the 2x3 affine ``M`` (``[x, y, 1] @ M.T``), term by term, (N, 2) float64.

    >>> affine_points(np.array([[1.0, 2.0]]), np.array([[0.0, -1.0, 10.0], [1.0, 0.0, 20.0]]))
    array([[ 8., 21.]])
    """
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    M = np.asarray(M, np.float64)
    x, y = xy[:, 0], xy[:, 1]
    return np.stack([M[0, 0] * x + M[0, 1] * y + M[0, 2], M[1, 0] * x + M[1, 1] * y + M[1, 2]], axis=1)


def linear_points(xy, A) -> np.ndarray:
    """(N, 2) points through the 2x2 matrix ``A`` (``xy @ A.T``), term by term, (N, 2) float64."""
    return affine_points(xy, np.hstack([np.asarray(A, np.float64)[:2, :2], np.zeros((2, 1))]))


def mat2_vec(A, v) -> np.ndarray:
    """``A @ v`` for a 2x2 (or the 2x2 part of a 2x3) ``A`` and a (2,) ``v``, term by term."""
    A = np.asarray(A, np.float64)
    v = np.asarray(v, np.float64)
    return np.array([A[0, 0] * v[0] + A[0, 1] * v[1], A[1, 0] * v[0] + A[1, 1] * v[1]])


def compose_affine(a, b) -> np.ndarray:
    """The 2x3 affine of ``a`` after ``b`` (x -> a(b(x))), term by term.

    >>> compose_affine(np.array([[1.0, 0, 5], [0, 1, 0]]), np.array([[0.0, -1, 0], [1, 0, 2]]))
    array([[ 0., -1.,  5.],
           [ 1.,  0.,  2.]])
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    out = np.empty((2, 3))
    for i in range(2):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + (a[i, 2] if j == 2 else 0.0)
    return out
