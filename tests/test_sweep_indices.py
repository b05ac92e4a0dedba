"""Global indices through SALib: the Sobol path on the Ishigami function, Morris screening."""

from __future__ import annotations

import numpy as np
from SALib.sample import morris as morris_sample
from SALib.sample import sobol as sobol_sample

from lunge_ocp.sweep.indices import indices_rows, morris_indices, sobol_indices

A, B = 7.0, 0.1
PROBLEM = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3}


def ishigami(X):
    return np.sin(X[:, 0]) + A * np.sin(X[:, 1]) ** 2 + B * X[:, 2] ** 4 * np.sin(X[:, 0])


def _exact():
    var = A**2 / 8 + B * np.pi**4 / 5 + B**2 * np.pi**8 / 18 + 0.5
    v1 = 0.5 * (1 + B * np.pi**4 / 5) ** 2
    v2 = A**2 / 8
    v13 = B**2 * np.pi**8 * (1 / 18 - 1 / 50)
    s1 = np.array([v1, v2, 0.0]) / var
    st = np.array([v1 + v13, v2, v13]) / var
    return s1, st


def test_sobol_recovers_ishigami_within_confidence_intervals():
    X = sobol_sample.sample(PROBLEM, 4096, calc_second_order=False, seed=7)
    table = sobol_indices(PROBLEM, ishigami(X), num_resamples=500, seed=7)
    s1, st = _exact()
    for i, name in enumerate(PROBLEM["names"]):
        r = table[name]
        assert abs(r["S1"] - s1[i]) <= r["S1_conf"], (name, r, s1[i])
        assert abs(r["ST"] - st[i]) <= r["ST_conf"], (name, r, st[i])
    assert len(indices_rows({"y": table})) == 3


def test_morris_ranks_ishigami_inputs():
    X = morris_sample.sample(PROBLEM, 200, num_levels=4, seed=3)
    table = morris_indices(PROBLEM, X, ishigami(X), num_levels=4, num_resamples=200, seed=3)
    mu = {k: v["mu_star"] for k, v in table.items()}
    assert mu["x1"] > mu["x3"] > 0 and mu["x2"] > mu["x3"]
    assert all(v["sigma"] > 0 for v in table.values())  # all act non-linearly
