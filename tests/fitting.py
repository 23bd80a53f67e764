"""Fits shared by the convergence-order tests."""

from __future__ import annotations

import numpy as np


def bias_exponent(h, values, errors, reference, reference_error):
    """Exponent p of |bias| = c h^p, with its standard error, from values at steps ``h`` and one
    reference value (h -> 0) that every bias shares.

    Generalised least squares on y = log|value - reference| against log h: the covariance of the
    biases is diag(errors^2) + reference_error^2 (the common reference correlates them), carried
    to the logarithms to first order (cov / (b_i b_j)). Returns ``(p, p_err, c)``.
    """
    h = np.asarray(h, dtype=float)
    b = np.abs(np.asarray(values, dtype=float) - reference)
    e = np.asarray(errors, dtype=float)
    cov = (np.diag(e ** 2) + reference_error ** 2) / np.outer(b, b)
    X = np.column_stack([np.ones_like(h), np.log(h)])
    W = np.linalg.inv(cov)
    beta_cov = np.linalg.inv(X.T @ W @ X)
    beta = beta_cov @ X.T @ W @ np.log(b)
    return float(beta[1]), float(np.sqrt(beta_cov[1, 1])), float(np.exp(beta[0]))

