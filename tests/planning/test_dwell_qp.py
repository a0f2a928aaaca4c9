import numpy as np
import pytest
import scipy.sparse as sp

from autoseg_sim.errors import InputError
from autoseg_sim.planning.dwell_qp import relative_objective, solve_dwell


def test_an_unconstrained_exact_fit_is_found():
    rng = np.random.default_rng(1)
    A = sp.random(200, 20, density=0.3, random_state=2, format="csr") + sp.identity(200, format="csr")[:, :20]
    x_true = rng.uniform(0.7, 1.3, 20)
    t = A @ x_true
    ok = t > 0
    s = solve_dwell(A[ok], t[ok], np.ones(ok.sum()), np.full(20, 0.1), np.full(20, 10.0), np.ones(20),
                    np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), regularisation=0.0)
    np.testing.assert_allclose(s.x, x_true, atol=1e-3)
    assert s.objective_after < 1e-8 < s.objective_before


def test_bounds_and_pair_limits_hold():
    rng = np.random.default_rng(4)
    n = 30
    A = sp.identity(n, format="csr")
    t = rng.uniform(0.2, 3.0, n)                 # wants x = t: far outside the bounds and the rate limit
    pi, pj = np.arange(n - 1), np.arange(1, n)
    s = solve_dwell(A, t, np.ones(n), np.full(n, 0.5), np.full(n, 1.5), np.ones(n), pi, pj, np.full(n - 1, 0.1))
    assert s.x.min() >= 0.5 and s.x.max() <= 1.5
    assert np.abs(np.diff(s.x)).max() <= 0.1 + 1e-12   # held exactly (hold_limits), not to the solver tolerance
    assert s.objective_after < s.objective_before == pytest.approx(relative_objective(A, t, np.ones(n), np.ones(n)))


def test_rows_no_column_reaches_are_reported_not_fitted():
    A = sp.csr_matrix(np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 2.0]]))
    s = solve_dwell(A, np.ones(3), np.ones(3), np.zeros(2) + 0.1, np.full(2, 5.0), np.ones(2),
                    np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), regularisation=0.0)
    assert s.unreached_rows.tolist() == [1]
    np.testing.assert_allclose(s.x, [1.0, 0.5], atol=1e-4)


def test_bad_shapes_are_refused():
    with pytest.raises(InputError):
        solve_dwell(sp.identity(2), np.ones(2), np.ones(2), np.full(2, 2.0), np.ones(2), np.ones(2),
                    np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))


def test_pair_limits_under_the_floor_are_raised_to_it():
    # a limit far under OSQP's equality tolerance is solved as MIN_PAIR_LIMIT (an inequality), so
    # re-solving with other limits never switches a row between equality and inequality
    import scipy.sparse as sp

    from autoseg_sim.planning.dwell_qp import MIN_PAIR_LIMIT, DwellQP

    A = sp.csr_matrix(np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]]))
    qp = DwellQP(A, np.array([1.2, 1.0, 0.8]), np.ones(3), np.full(2, 0.5), np.full(2, 2.0), np.ones(2),
                 np.array([0]), np.array([1]), eps=1e-9)
    s = qp.solve(np.array([1e-7]))
    assert abs(s.x[0] - s.x[1]) <= MIN_PAIR_LIMIT * (1 + 1e-3) + 1e-7
    assert abs(s.x[0] - s.x[1]) > 0.5 * MIN_PAIR_LIMIT  # the objective pulls them apart up to the floor
    s2 = qp.solve(np.array([0.2]))
    assert s2.x[0] - s2.x[1] == pytest.approx(0.2, abs=1e-5)


def test_hold_limits_makes_a_near_solution_feasible_and_moves_it_little():
    from autoseg_sim.planning.dwell_qp import hold_limits, pair_matchings

    rng = np.random.default_rng(7)
    n = 200
    pi, pj = np.arange(n - 1), np.arange(1, n)
    lim = rng.uniform(0.02, 0.1, n - 1)
    x = np.cumsum(np.r_[1.0, np.sign(rng.normal(size=n - 1)) * lim]) * 0.5 + 0.5   # every pair at its limit
    noisy = x + rng.normal(0.0, 1e-4, n)                                            # a solver's 1e-4
    before = noisy.copy()
    y = hold_limits(noisy, np.full(n, -10.0), np.full(n, 10.0), pi, pj, lim)
    np.testing.assert_array_equal(noisy, before)                                    # input untouched
    assert np.all(np.abs(y[pi] - y[pj]) <= lim + 1e-12)
    assert np.abs(y - noisy).max() < 1e-3
    assert [len(g) for g in pair_matchings(pi, pj)] == [100, 99]                      # a chain: two groups
    # an odd cycle (a closed pass of three coefficients) needs three groups, none sharing a coefficient
    a, b = np.array([0, 1, 2]), np.array([1, 2, 0])
    groups = pair_matchings(a, b)
    assert sorted(len(g) for g in groups) == [1, 1, 1]


def test_pair_limits_that_the_boxes_do_not_allow_are_reported():
    # x0 must lie in [0, 0.1] and x1 in [0.9, 1]: no point keeps |x0 - x1| <= 0.2
    A = sp.identity(2, format="csr")
    s = solve_dwell(A, np.array([0.05, 0.95]), np.ones(2), np.array([0.0, 0.9]), np.array([0.1, 1.0]),
                    np.array([0.05, 0.95]), np.array([0]), np.array([1]), np.array([0.2]))
    assert "pair limits exceeded by up to 0.6" in s.status, s.status          # the boxes held, 0.8 apart
    assert s.x[0] <= 0.1 + 1e-9 and s.x[1] >= 0.9 - 1e-9
