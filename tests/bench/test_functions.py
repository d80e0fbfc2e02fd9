"""The benchmark functions of Table 2 at their known optima, and the continuous colonies."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from bench.functions import (
    FUNCTIONS,
    ColonyParams,
    bounded_weights,
    colony,
    kowalik,
    rank_weights,
    schwefel_226,
    sphere,
)


def test_sphere_is_zero_at_the_origin_and_sums_squares():
    assert sphere(np.zeros(30)) == 0.0
    assert sphere(np.array([1.0, -2.0, 3.0])) == 14.0
    assert np.allclose(sphere(np.array([[1.0, 1.0], [2.0, 0.0]])), [2.0, 4.0])


def test_schwefel_minimum_is_minus_418_9829_per_dimension_at_420_9687():
    x = np.full(30, 420.9687)
    assert schwefel_226(x) == pytest.approx(-418.9829 * 30, abs=1e-3)
    assert schwefel_226(x) == pytest.approx(-12569.4866, abs=1e-4)
    # a local minimum in every coordinate: a step either way is worse
    for dx in (-0.01, 0.01):
        assert schwefel_226(x + dx) > schwefel_226(x)
    # one term by hand: -x sin(sqrt(|x|)) at x = -1 is sin(1)
    assert schwefel_226(np.array([-1.0])) == pytest.approx(np.sin(1.0), abs=1e-15)


def test_kowalik_minimum_3_0748599e_4():
    x = np.array(FUNCTIONS["F3"].minimiser)
    assert kowalik(x) == pytest.approx(3.0748599e-4, abs=1e-10)
    # polished from there, the minimum itself to all printed digits
    r = minimize(kowalik, x, method="Nelder-Mead",
                 options={"xatol": 1e-10, "fatol": 1e-16, "maxiter": 20000})
    assert r.fun == pytest.approx(3.0748599e-4, abs=5e-12)
    assert np.allclose(r.x, [0.192833, 0.190836, 0.123117, 0.135766], atol=2e-5)
    # by hand: x1 = 0 leaves sum a_i^2; x = (1, 0, 0, 0) makes the model b^2 / b^2 = 1
    a = np.array([0.1957, 0.1947, 0.1735, 0.1600, 0.0844, 0.0627, 0.0456, 0.0342, 0.0323,
                  0.0235, 0.0246])
    assert kowalik(np.array([0.0, 1.0, 1.0, 1.0])) == pytest.approx(float(np.sum(a * a)))
    assert kowalik(np.array([1.0, 0.0, 0.0, 0.0])) == pytest.approx(float(np.sum((a - 1) ** 2)))
    # and b = 1 / [0.25, 0.5, ...]: at x = (1, 1, 0, 0) the model is (b^2 + b) / b^2 = 1 + 1/b
    inv_b = np.array([0.25, 0.5, 1, 2, 4, 6, 8, 10, 12, 14, 16])
    assert kowalik(np.array([1.0, 1.0, 0.0, 0.0])) == pytest.approx(
        float(np.sum((a - 1 - inv_b) ** 2)))


def test_function_table_matches_table_2():
    f1, f2, f3 = FUNCTIONS["F1"], FUNCTIONS["F2"], FUNCTIONS["F3"]
    assert (f1.dim, f1.lo, f1.hi, f1.minimum) == (30, -100, 100, 0)
    assert (f2.dim, f2.lo, f2.hi) == (30, -500, 500)
    assert (f3.dim, f3.lo, f3.hi) == (4, -5, 5)
    for fn in FUNCTIONS.values():
        assert fn.f(np.array(fn.minimiser)) == pytest.approx(fn.minimum, abs=1e-3)


def test_rank_weights_and_their_bounds():
    w = rank_weights(50, 0.1)
    assert w[0] == 1.0 and np.all(np.diff(w) < 0)
    assert w[5] == pytest.approx(np.exp(-25 / (2 * 25)))  # (l-1)^2 / (2 q^2 k^2), q k = 5
    b = bounded_weights(w, 0.01)
    assert b.min() == 0.01 and b.max() == 1.0
    assert np.array_equal(b[:5], w[:5])


@pytest.mark.parametrize("kind", ["aco", "mmas", "aco-apf", "aco-apf-no7"])
def test_colonies_repeat_with_a_seed_and_never_lose_their_best(kind):
    p = ColonyParams(ants=10, iterations=30)
    best, hist = colony(FUNCTIONS["F1"], kind, 3, p)
    again, _ = colony(FUNCTIONS["F1"], kind, 3, p)
    assert best == again
    assert len(hist) == 30 and np.all(np.diff(hist) <= 0) and hist[-1] == best
    assert 0 <= best < sphere(np.full(30, 100.0))
