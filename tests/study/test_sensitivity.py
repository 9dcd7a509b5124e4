"""Sensitivity measures against closed forms: regression coefficients of a linear response,
Sobol indices of a polynomial with an interaction, and the study's choice between them."""

from __future__ import annotations

import numpy as np
from scipy.stats import qmc

from cornerlab.study import SOBOL_MIN_SAMPLES, Parameter, regression_ranking, sobol_indices


def test_src_of_a_linear_response_is_exact() -> None:
    # y = 3 x1 - 2 x2 on a full-factorial grid (x3 has no effect): SRC_i = b_i sd(x_i) / sd(y),
    # a least-squares fit of an exactly linear response, so to rounding.
    axis = np.linspace(0.0, 1.0, 5)
    x = np.array(np.meshgrid(axis, 2.0 * axis, axis, indexing="ij")).reshape(3, -1).T
    y = 3.0 * x[:, 0] - 2.0 * x[:, 1]
    found = regression_ranking(x, y)
    assert found is not None
    sd = x.std(axis=0)
    expected = np.array([3.0 * sd[0], -2.0 * sd[1], 0.0]) / y.std()
    np.testing.assert_allclose(found["src"], expected, atol=1e-12)
    assert abs(found["r2"] - 1.0) < 1e-12
    assert found["samples"] == 125


def test_src_needs_more_samples_than_coefficients_and_a_varying_output() -> None:
    x = np.arange(6.0).reshape(3, 2)
    assert regression_ranking(x, np.array([1.0, 2.0, 4.0])) is None  # n <= k + 1
    x = np.random.default_rng(0).random((10, 2))
    assert regression_ranking(x, np.full(10, 3.0)) is None


def test_sobol_indices_of_a_polynomial_with_an_interaction() -> None:
    # y = x1 + x2^2 + x1 x2 with x uniform on [-1, 1]^3: the three terms are uncorrelated, with
    # variances 1/3, 4/45 and 1/9 (total 24/45), so S1 = (15, 4, 0)/24 and
    # ST = (15 + 5, 4 + 5, 0)/24.
    n = 500
    x = qmc.scale(qmc.LatinHypercube(d=3, rng=np.random.default_rng(1)).random(n), -1.0, 1.0)
    y = x[:, 0] + x[:, 1] ** 2 + x[:, 0] * x[:, 1]
    found = sobol_indices(x, y, np.full(3, -1.0), np.full(3, 1.0), seed=1)
    assert found is not None
    # HDMR estimates from 500 samples: the indices are within 0.06 of the exact ones, while
    # they differ from each other by far more. SALib's bootstrap 95 % half-widths here are
    # 0.035-0.075 over 20 bootstrap seeds (0.058 for x1 with seed 1: the study seeds SALib's
    # global draws, so this is deterministic); 0.08 bounds them, and they cover the error.
    np.testing.assert_allclose(found["S1"], [15 / 24, 4 / 24, 0.0], atol=0.06)
    np.testing.assert_allclose(found["ST"], [20 / 24, 9 / 24, 0.0], atol=0.06)
    assert np.all(found["S1_conf"] < 0.08)
    assert np.all(np.abs(found["S1"] - [15 / 24, 4 / 24, 0.0]) < found["S1_conf"])
    # The regression ranking misses the quadratic term (its SRC is near 0): why sampled
    # designs of enough samples get Sobol indices as well.
    reg = regression_ranking(x, y)
    assert reg is not None and abs(reg["src"][1]) < 0.1 and reg["r2"] < 0.7


def test_sobol_indices_need_enough_samples_and_two_varying_parameters() -> None:
    rng = np.random.default_rng(2)
    x = rng.random((SOBOL_MIN_SAMPLES - 1, 2))
    assert sobol_indices(x, x[:, 0], np.zeros(2), np.ones(2), 0) is None
    x = rng.random((SOBOL_MIN_SAMPLES, 2))
    assert sobol_indices(x, x[:, 0] + x[:, 1], np.zeros(2), np.ones(2), 0) is not None
    assert sobol_indices(x[:, :1], x[:, 0], np.zeros(1), np.ones(1), 0) is None
    # A discrete parameter with one value does not vary: it gets no share, the others keep
    # theirs.
    x3 = np.column_stack([x, np.full(len(x), 5.0)])
    found = sobol_indices(x3, x[:, 0] + x[:, 1], np.array([0, 0, 5.0]), np.array([1, 1, 5.0]), 0)
    assert found is not None and found["ST"][2] == 0.0 and found["ST"][0] > 0.3


def test_unit_points_map_to_ranges_and_discrete_shares() -> None:
    continuous = Parameter("a", "setup", "a", 300.0, 1500.0, None, None, 900.0)
    discrete = Parameter("b", "setup", "b", 1.0, 4.0, (1.0, 2.0, 4.0), None, 2.0)
    u = np.array([0.0, 0.3, 0.5, 0.999])
    np.testing.assert_allclose(continuous.from_unit(u), [300.0, 660.0, 900.0, 1498.8])
    # Each of the three values takes a third of [0, 1).
    assert discrete.from_unit(u).tolist() == [1.0, 1.0, 2.0, 4.0]


def test_sobol_confidence_depends_on_the_seed_only() -> None:
    # SALib draws its bootstrap from the global np.random: whatever ran before in the process
    # must not change a study's reported confidence intervals.
    x = qmc.scale(qmc.LatinHypercube(d=2, rng=np.random.default_rng(2)).random(300), -1.0, 1.0)
    y = x[:, 0] + 0.5 * x[:, 1] ** 2
    answers = []
    for prior in (0, 5):
        np.random.seed(prior)  # noqa: NPY002 (the legacy state SALib draws from)
        found = sobol_indices(x, y, np.full(2, -1.0), np.full(2, 1.0), seed=3)
        assert found is not None
        answers.append(found["S1_conf"])
    np.testing.assert_array_equal(answers[0], answers[1])
