"""Synthetic correlated noise for the steadiness and replication tests."""

import numpy as np


def ar1(rng, n, sigma, rho):
    """Stationary AR(1) noise of standard deviation sigma and lag-1 correlation rho."""
    e = rng.normal(0.0, sigma * np.sqrt(1.0 - rho * rho), n)
    out = np.empty(n)
    out[0] = rng.normal(0.0, sigma)
    for i in range(1, n):
        out[i] = rho * out[i - 1] + e[i]
    return out
