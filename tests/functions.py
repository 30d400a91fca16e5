"""Test functions for the optimisers (batch form: (n, d) -> (n,))."""

import numpy as np

BOX_8D = (np.full(8, -5.0), np.full(8, 5.0))


def sphere(X):
    return np.sum(X**2, axis=1)


def rosenbrock(X):
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2, axis=1)


def flat(X):
    return np.zeros(X.shape[0])
