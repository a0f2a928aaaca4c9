"""Dwell coefficients that bring a linear film closest to its target: a sparse QP with rate limits.

The film at sample points is ``A @ x`` (``paint.film_influence``) for dwell
coefficients ``x`` (1: as planned).  ``solve_dwell`` minimises

    sum_q w_q (A_q x / t_q - 1)^2  +  regularisation / n * |x - x0|^2

(``w`` normalised to sum 1, so the first term is the weighted mean squared
relative deviation of the film from its target ``t``) subject to box
bounds ``lower <= x <= upper`` (the speed range) and ``|x_i - x_j| <= limit``
for given pairs (the rate of change of the dwell along a pass, from the
robot's acceleration).  Box bounds alone (``scipy.optimize.lsq_linear``)
cannot express the pair limits, so this is a QP for OSQP (Stellato et al.,
"OSQP: an operator splitting solver for quadratic programs", Math. Prog.
Comp. 2020), sparse in both the Hessian ``A^T W A`` and the constraints.
The small regularisation keeps coefficients the film does not see (a pass
stretch that sprays past an edge into the air) at ``x0``.

Rows of ``A`` that are all zero (points no pose reaches) are left out of
the objective and reported.

Example
-------
>>> import numpy as np, scipy.sparse as sp
>>> A = sp.csr_matrix(np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]]))
>>> s = solve_dwell(A, np.array([1.2, 1.0, 0.8]), np.ones(3), np.full(2, 0.5), np.full(2, 2.0), np.ones(2),
...                 np.array([0]), np.array([1]), np.array([0.2]))
>>> round(float(s.x[0] - s.x[1]), 4), bool(s.objective_after < s.objective_before), s.status   # limit holds
(0.2, True, 'solved')
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import InputError


@dataclass(frozen=True)
class DwellSolution:
    """x (n,) the coefficients; objective_before / objective_after: the weighted mean squared relative
    deviation at ``x0`` and at ``x`` (without the regularisation); iterations, status: OSQP's;
    unreached_rows (r,) int64: rows of ``A`` with no entry; at_lower / at_upper: coefficients on a bound."""

    x: np.ndarray
    objective_before: float
    objective_after: float
    iterations: int
    status: str
    unreached_rows: np.ndarray
    at_lower: int
    at_upper: int


def relative_objective(A: sp.csr_matrix, target: np.ndarray, weights: np.ndarray, x: np.ndarray) -> float:
    """sum_q w_q (A_q x / t_q - 1)^2 with ``w`` normalised to sum 1."""
    w = np.asarray(weights, dtype=np.float64)
    r = (A @ x) / target - 1.0
    return float(np.dot(w, r * r) / max(w.sum(), 1e-300))


#: pair limits are raised to at least this (relative dwell change per knot).  OSQP treats a constraint
#: row whose bounds lie closer than its ``OSQP_RHO_TOL`` (1e-4, in the scaled problem) as an equality and
#: refactorises the KKT matrix whenever a bound update changes a row's type; the re-solves with tightened
#: pair limits did that (the shared TORCS car: 26 and 23 s for two solves of 150 and 75 iterations, 5.5
#: and 3.0 s with the floor; same objective to 5 digits).  2e-4 per knot is a tangential acceleration of
#: 0.006 m/s^2 at 1.5 m/s with 7.5 cm knots, nothing against the 2 m/s^2 limit.
MIN_PAIR_LIMIT = 2e-4

#: OSQP's absolute and relative tolerance.  1e-4 reaches the optimum's objective to 0.03 % where 1e-5
#: takes ten times the iterations: on the shared TORCS car (8,067 coefficients, 34,770 samples, a Hessian
#: of 3.9M entries, about 25 ms an iteration) the first solve took 3,100 iterations and 93 s at 1e-5 for
#: an objective of 0.021638, 275 iterations and 14 s at 1e-4 for 0.021645; the last-resort solve 1,975
#: iterations and 58 s against 150 and 3 s (0.022554 and 0.022557).  1e-3 stops at 0.021701 (0.3 % off).
EPS = 1e-4


def pair_matchings(pair_i: np.ndarray, pair_j: np.ndarray) -> list[np.ndarray]:
    """Split pairs (p,) into groups of which no two share a coefficient (a greedy edge colouring; the
    pairs along passes are chains, two groups).  Returns a list of (k,) int64 pair indices."""
    pi = np.asarray(pair_i, dtype=np.int64).reshape(-1)
    pj = np.asarray(pair_j, dtype=np.int64).reshape(-1)
    used: list[set] = []
    colour = np.empty(len(pi), np.int64)
    for k, (a, b) in enumerate(zip(pi.tolist(), pj.tolist())):
        c = next((c for c, u in enumerate(used) if a not in u and b not in u), len(used))
        if c == len(used):
            used.append(set())
        used[c].update((a, b))
        colour[k] = c
    return [np.flatnonzero(colour == c) for c in range(len(used))]


def hold_limits(x: np.ndarray, lower: np.ndarray, upper: np.ndarray, pair_i: np.ndarray, pair_j: np.ndarray,
                pair_limit: np.ndarray, *, groups: list[np.ndarray] | None = None, sweeps: int = 500,
                tol: float = 1e-12) -> np.ndarray:
    """A point near ``x`` (n,) inside the boxes and the pair limits exactly, by alternating projections.

    OSQP stops at its tolerance with constraints held to about that tolerance (at ``EPS`` the shared
    TORCS car's dwell pairs were up to 6e-4 over limits of 0.02-0.13); the speed-change limits are a
    robot's acceleration, so they are made to hold: each sweep projects onto the box and onto every
    group of ``pair_matchings`` in turn (a violating pair moves both ends towards each other by half
    its excess), until no pair is more than ``tol`` over (convex sets: the sweeps converge to a point of
    their intersection where it is not empty; after ``sweeps`` the last point is returned).  The moves
    are of the size of the violations, far below what changes the film.  Returns a new array.

    >>> import numpy as np
    >>> y = hold_limits(np.array([0.0, 1.0, 0.0]), np.zeros(3), np.ones(3), np.array([0, 1]), np.array([1, 2]),
    ...                 np.array([0.5, 0.5]))
    >>> bool(np.abs(np.diff(y)).max() <= 0.5 + 1e-12), [round(float(v), 3) for v in y]
    (True, [0.25, 0.625, 0.125])
    """
    lo = np.asarray(lower, dtype=np.float64)
    hi = np.asarray(upper, dtype=np.float64)
    pi = np.asarray(pair_i, dtype=np.int64).reshape(-1)
    pj = np.asarray(pair_j, dtype=np.int64).reshape(-1)
    lim = np.asarray(pair_limit, dtype=np.float64).reshape(-1)
    y = np.clip(np.asarray(x, dtype=np.float64), lo, hi)
    if len(pi) == 0:
        return y
    groups = pair_matchings(pi, pj) if groups is None else groups
    for _ in range(int(sweeps)):
        d = y[pi] - y[pj]
        if np.all(np.abs(d) <= lim + tol):
            break
        for g in groups:
            d = y[pi[g]] - y[pj[g]]
            shift = 0.5 * np.sign(d) * np.maximum(np.abs(d) - lim[g], 0.0)
            y[pi[g]] -= shift
            y[pj[g]] += shift
        np.clip(y, lo, hi, out=y)
    return y


class DwellQP:
    """The QP of the module doc set up once (the Hessian factorised once); ``solve(pair_limit)`` may be
    called again with other pair limits, warm-started from the last solution (OSQP updates the
    constraint bounds without refactorising, as long as no row changes between equality and
    inequality: pair limits are at least ``MIN_PAIR_LIMIT``).

    A : (q, n) sparse film per unit coefficient; target : (q,) > 0 in the same unit; weights : (q,) >= 0
    (areas); lower, upper, x0 : (n,); pair_i, pair_j : (p,) int64 coefficient pairs; regularisation,
    eps (OSQP's absolute and relative tolerance, default ``EPS``), max_iter : solver options.
    """

    def __init__(self, A, target, weights, lower, upper, x0, pair_i, pair_j, *, regularisation: float = 1e-3,
                 eps: float = EPS, max_iter: int = 20000):
        A = sp.csr_matrix(A, dtype=np.float64)
        q, n = A.shape
        t = np.asarray(target, dtype=np.float64).reshape(-1)
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
        self.lo = np.asarray(lower, dtype=np.float64).reshape(-1)
        self.hi = np.asarray(upper, dtype=np.float64).reshape(-1)
        self.x0 = np.asarray(x0, dtype=np.float64).reshape(-1)
        self.pi = np.asarray(pair_i, dtype=np.int64).reshape(-1)
        self.pj = np.asarray(pair_j, dtype=np.int64).reshape(-1)
        if t.shape != (q,) or w.shape != (q,) or np.any(t <= 0) or np.any(w < 0):
            raise InputError("solve_dwell: target must be (q,) > 0 and weights (q,) >= 0")
        if self.lo.shape != (n,) or self.hi.shape != (n,) or self.x0.shape != (n,) or np.any(self.lo > self.hi):
            raise InputError("solve_dwell: lower, upper and x0 must be (n,) with lower <= upper")
        if len(self.pi) != len(self.pj):
            raise InputError("solve_dwell: pair_i and pair_j must have one length")
        self.n = n
        reached = np.diff(A.indptr) > 0
        self.unreached = np.flatnonzero(~reached)
        self.A, self.t, self.w = A[reached], t[reached], w[reached]
        self.before = relative_objective(self.A, self.t, self.w, self.x0)
        self.eps, self.max_iter, self.regularisation = float(eps), int(max_iter), float(regularisation)
        self._solver = None
        self._matching = None

    def _groups(self) -> list[np.ndarray]:
        if self._matching is None:
            self._matching = pair_matchings(self.pi, self.pj)
        return self._matching

    def _setup(self, pair_limit: np.ndarray) -> None:
        import osqp

        n = self.n
        wn = self.w / max(self.w.sum(), 1e-300)
        An = sp.diags(1.0 / self.t) @ self.A
        reg = self.regularisation / n
        P = 2.0 * (An.T @ sp.diags(wn) @ An + reg * sp.identity(n))
        c = -2.0 * (An.T @ wn + reg * self.x0)
        k = len(self.pi)
        D = sp.csr_matrix((np.r_[np.ones(k), -np.ones(k)], (np.r_[np.arange(k), np.arange(k)], np.r_[self.pi, self.pj])),
                          shape=(k, n))
        C = sp.vstack([sp.identity(n), D]).tocsc()
        self._solver = osqp.OSQP()
        self._solver.setup(sp.triu(P, format="csc"), c, C, np.r_[self.lo, -pair_limit], np.r_[self.hi, pair_limit],
                           verbose=False, eps_abs=self.eps, eps_rel=self.eps, max_iter=self.max_iter,
                           polishing=False)
        self._solver.warm_start(x=np.clip(self.x0, self.lo, self.hi))

    def solve(self, pair_limit) -> DwellSolution:
        lim = np.asarray(pair_limit, dtype=np.float64).reshape(-1)
        if lim.shape != self.pi.shape or np.any(lim < 0):
            raise InputError("solve_dwell: pair_limit must be (p,) >= 0")
        lim = np.maximum(lim, MIN_PAIR_LIMIT)
        x0c = np.clip(self.x0, self.lo, self.hi)
        if self.n == 0 or len(self.t) == 0:
            return DwellSolution(x0c, self.before, self.before, 0, "nothing to optimise", self.unreached, 0, 0)
        if self._solver is None:
            self._setup(lim)
        else:
            self._solver.update(l=np.r_[self.lo, -lim], u=np.r_[self.hi, lim])
        res = self._solver.solve(raise_error=False)
        status = str(res.info.status)
        x = res.x if res.x is not None and np.all(np.isfinite(res.x)) else x0c
        x = hold_limits(x, self.lo, self.hi, self.pi, self.pj, lim, groups=self._groups())
        over = float(np.max(np.abs(x[self.pi] - x[self.pj]) - lim, initial=0.0))
        if over > 1e-9:  # the sweeps ran out (boxes and limits that do not meet): say so
            status += f" (pair limits exceeded by up to {over:.2g})"
        after = relative_objective(self.A, self.t, self.w, x)
        if after > self.before:  # an unconverged iterate is never worse than the plan it starts from
            x, after, status = x0c, relative_objective(self.A, self.t, self.w, x0c), status + " (kept x0)"
        tol = 1e-6 * np.maximum(1.0, np.abs(self.hi))
        return DwellSolution(x, self.before, after, int(res.info.iter), status, self.unreached,
                             int(np.sum(x <= self.lo + tol)), int(np.sum(x >= self.hi - tol)))


def solve_dwell(A, target, weights, lower, upper, x0, pair_i, pair_j, pair_limit, *,
                regularisation: float = 1e-3, eps: float = EPS, max_iter: int = 20000) -> DwellSolution:
    """Solve the QP of the module doc once (``DwellQP(...).solve(pair_limit)``).

    A : (q, n) sparse film per unit coefficient; target : (q,) > 0 in the same unit; weights : (q,) >= 0
    (areas); lower, upper, x0 : (n,); pair_i, pair_j : (p,) int64 coefficient pairs; pair_limit : (p,) >= 0.
    """
    return DwellQP(A, target, weights, lower, upper, x0, pair_i, pair_j, regularisation=regularisation,
                   eps=eps, max_iter=max_iter).solve(pair_limit)
