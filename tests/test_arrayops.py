"""Array kernels against numpy's own functions."""
import numpy as np

from autoseg_sim.arrayops import row_norms


def test_row_norms_equal_numpys_to_the_bit():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(100_000, 3)) * 10.0 ** rng.uniform(-8, 3, size=(100_000, 1))
    X[:10] = 0.0
    X[10:20, 1:] = 0.0
    assert np.array_equal(row_norms(X), np.linalg.norm(X, axis=1))
    assert np.array_equal(row_norms(X[::3]), np.linalg.norm(X[::3], axis=1))  # strided rows too
