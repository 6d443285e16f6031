"""Arrays of n 3-vectors (points, directions, normals, colours), stored column by column.

numpy runs an elementwise operation as an inner loop over the array's
fastest axis. For an (n, 3) array in row order that axis holds 3 numbers, so
broadcasting it against one 3-vector or against n scalars calls the loop once
per row. Stored column by column (Fortran order: the transpose of a (3, n)
array) the loop runs down whole columns; on this project's machines such
operations, and gathers of rows by np.take along the columns, are 3 to 6
times faster at the sizes the renderer uses (a few thousand rays).

dot() writes out the three products and two sums, so its result is the same
in every layout (einsum's rounding depends on the layout it meets).
"""

import numpy as np


def empty(n, dtype=np.float64):
    """An uninitialised (n, 3) array stored column by column."""
    return np.empty((3, n), dtype=dtype).T


def rows(vectors, index):
    """vectors[index] for an (m, 3) array and an integer index array, stored column by column."""
    return np.take(vectors.T, index, axis=1).T


def put_rows(vectors, index, values):
    """vectors[index] = values, one column at a time (as add_to_rows, for the same reason)."""
    for column in range(3):
        vectors[:, column][index] = values[:, column]


def add_to_rows(vectors, index, values):
    """vectors[index] += values for unique indices, one column at a time (twice as fast as one
    fancy-indexed update of the (n, 3) array)."""
    for column in range(3):
        target = vectors[:, column]
        target[index] += values[:, column]


def dot(a, b):
    """Dot products over the last axis (length 3) of two broadcasting arrays."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def norm(a):
    return np.sqrt(dot(a, a))


def largest(a):
    """The largest of the 3 components of each vector (a.max(axis=1), column by column)."""
    return np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2])
