"""Speeds along every pass chosen against the film (``[plan] pass_speed = "film"``).

The film is linear in the time the bell spends on each stretch of
trajectory, occlusion included.  The dwell (1 / speed) along each pass is a
uniform quadratic B-spline of its arc length with knots ``knot_m`` apart
(three coefficients act at any point); a coefficient of 1 keeps the speed
the earlier modifiers gave (the nominal speed times the pass's area speed
factor).  The film at samples of the paint target about ``sample_m`` apart
(``geometry.surface_samples``: their number does not grow with the mesh
resolution) is a sparse linear map of all coefficients
(``paint.film_influence``), and ``dwell_qp.solve_dwell`` finds the
coefficients that bring it closest to the target film in the area-weighted
least-squares sense, with

* the bell's speed inside ``[min_speed_m_s, max_speed_m_s]`` (the 0.6-1.5
  m/s TCP speeds of robot bells, Duerr and ABB bell data sheets), on every
  pass, taking the surface-to-bell speed ratio of the pass into account;
  past either end of that range the flow changes instead (``min_flow_fraction``
  .. ``max_flow_fraction`` of the nominal flow, counting the flow the pass
  already has): a pass crowded at a seam or a fill pass lays less than its
  top speed would, and the outermost passes along a free edge, whose flows
  the free-edge treatment set from the 1D optimum, get flow back where the
  film at the edge needs more than their slowest speed gives (on
  ``extruded_hole`` the passes along the panel's long edges: the film in the
  2 cm next to them was 35-37 um against 40 with both passes at 0.6 m/s);
* the change of the dwell between neighbouring coefficients limited so that
  the tangential acceleration of the bell stays under ``max_acceleration_m_s2``:
  for dwell ``c(s)`` relative to the nominal speed ``v`` the bell speed is
  ``v / c`` and its tangential acceleration ``v^2 |c'| / c^3``; with uniform
  knots ``|c'| <= max |c_{j+1} - c_j| / knot_m``, so each neighbour pair gets
  ``|c_{j+1} - c_j| <= a knot_m min(c)^3 / v^2``, with ``min(c)`` taken at the
  solution (re-solved until every pair holds, at most ``rounds`` times; the passes with a pair
  still over then get, on every pair, the limit that holds for any dwell down to the pass's
  fastest, ``a knot_m v rho^2 / max_speed^3``, and one more solve).

A box-bounded least squares (``scipy.optimize.lsq_linear``) cannot hold the
pair limits; a smoothing penalty only discourages what a robot cannot
follow, so this is a QP (OSQP).  The samples are the paint target's
(``PassContext.target_faces``); every face of the body occludes.  Passes'
stretches past free edges are optimised too (the film at an edge is theirs);
overshoots and turns do not spray and are not part of it.

The record (plan.json ``modifiers.film_speeds``) gives the objective (area-
weighted mean squared relative deviation of the film model at the samples,
and its root, before and after), the solver's iterations and status, the
speed range used, the coefficients on a speed bound, the largest
tangential acceleration, and where the target cannot be reached: the area
of samples no pass reaches (``unreached_area_m2``), and per cell (of the
nearest pass) the area the model leaves under ``1 - tolerance`` of the
target even with every pass at its slowest speed, unreached samples
included (``unreachable``: a slot the bell cannot see), and the area still
under it after the optimisation (``under_target``).

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> from autoseg_sim.paint.spray_profiles import SprayConfig
>>> from autoseg_sim.planning.offset_passes import PassExtractor
>>> from autoseg_sim.planning.pass_modifiers import PassContext
>>> s = Surface(*plane(0.8, 0.6, edge_length=0.02))
>>> ps = [p.with_cell(0) for p in PassExtractor(s, 0.015).passes(s.vertices[:, 1], np.arange(0.0, 0.61, 0.075))]
>>> fs = FilmSpeeds(target_m=40e-6, tolerance=0.1, speed_m_s=0.745, min_speed_m_s=0.6, max_speed_m_s=1.5,
...                 knot_m=0.075, max_acceleration_m_s2=2.0, sample_m=0.02, standoff_m=0.2)
>>> ctx = PassContext(s, s, np.zeros(s.n_faces, np.int64), {}, SprayConfig())
>>> out = fs.modify(ps, ctx)
>>> r = ctx.report["film_speeds"]
>>> r["rms_after"] < r["rms_before"], all(0.6 - 1e-6 <= 0.745 * v <= 1.5 + 1e-6 for p in out for v in p.speed_scale)
(True, True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Mapping, Sequence

import numpy as np

from ..offset_passes import Pass
from ..surface_speed import surface_speed_ratio
from ..tool_poses import pass_tool_frames


def dwell_basis(s: np.ndarray, length_m: float, knot_m: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Uniform quadratic B-spline basis of a dwell over arc length ``[0, length_m]``.

    s : (k,) arc lengths in [0, length_m], metres.  Returns (columns (k, 3) int64, weights (k, 3),
    number of coefficients ``n = ceil(length_m / knot_m) + 2``); coefficient ``j`` is centred at
    ``(j - 0.5) knot_m``, and the derivative of the spline is bounded by the largest difference of
    neighbouring coefficients over ``knot_m``.

    >>> c, w, n = dwell_basis(np.array([0.0, 0.05, 0.1]), 0.1, 0.1)
    >>> n, c.tolist(), [round(float(v), 3) for v in w.sum(axis=1)]
    (3, [[0, 1, 2], [0, 1, 2], [0, 1, 2]], [1.0, 1.0, 1.0])
    """
    h = float(knot_m)
    n = max(int(math.ceil(float(length_m) / h - 1e-9)), 1) + 2
    u = np.clip(np.asarray(s, dtype=np.float64) / h, 0.0, n - 2 - 1e-12)
    j = np.minimum(np.floor(u).astype(np.int64), n - 3)
    f = u - j
    cols = j[:, None] + np.arange(3)[None, :]
    w = np.stack([0.5 * (1 - f) ** 2, 0.5 * (-2 * f * f + 2 * f + 1), 0.5 * f * f], axis=1)
    return cols, w, n


@dataclass(frozen=True)
class PassExposures:
    """The spraying of one pass at its planned speeds: bell poses at sub-step midpoints with their
    arc length ``s`` (m, along the surface points), dose (s, at nominal flow) and bell-to-surface speed
    ratio; ``point_s`` (k,) the arc length of each pass point and ``point_ratio`` (k,) the ratio there
    (the mean of its segments'); ``speed_m_s`` the pass's planned surface speed; ``flow`` the relative
    flow the pass already has at each pose (``Pass.flow``)."""

    bell_positions: np.ndarray
    spray_axes: np.ndarray
    dose_s: np.ndarray
    s: np.ndarray
    point_s: np.ndarray
    length_m: float
    ratio: np.ndarray
    speed_m_s: float
    point_ratio: np.ndarray
    flow: np.ndarray


def pass_exposures(p: Pass, speed_m_s: float, standoff_m: float, smoothing_m: float, speed_reference: str,
                   max_step_m: float, axis_smoothing_m: float | None = None,
                   speed_smoothing_m: float = 0.0) -> PassExposures:
    """The poses of ``p`` as the linking paints them (``tool_poses.pass_tool_frames``, speeds as
    ``linking.CellLinker._pass_speeds`` with ``surface_speed.surface_speed_ratio``) sub-sampled at most
    ``max_step_m`` apart."""
    P, N, W = pass_tool_frames(p.points, p.normals, p.reference_tangents, p.closed, standoff_m, smoothing_m,
                               axis_smoothing_m)
    flow = p.segment_flow()
    if p.closed:
        P, W = np.concatenate([P, P[:1]]), np.concatenate([W, W[:1]])
        f = np.asarray(p.flow, dtype=np.float64) if p.flow is not None else np.ones(len(p.points))
        flow = np.r_[flow, 0.5 * (f[-1] + f[0])] if p.flow is not None else np.ones(len(P) - 1)
    ls = np.linalg.norm(np.diff(P, axis=0), axis=1)
    B = W[:, :3, 3]
    Z = W[:, :3, 2]
    lb = np.linalg.norm(np.diff(B, axis=0), axis=1)
    v = float(speed_m_s)
    ratio = np.ones(len(ls))
    if speed_reference != "tool" and len(ls):
        ratio = surface_speed_ratio(P, B, speed_smoothing_m)
    v_bell = v * ratio
    dt = np.divide(lb, v_bell, out=np.zeros_like(lb), where=v_bell > 0)
    sub = np.maximum(np.ceil(lb / max_step_m).astype(np.int64), 1)
    seg = np.repeat(np.arange(len(lb)), sub)
    first = np.repeat(np.cumsum(sub) - sub, sub)
    frac = (np.arange(len(seg)) - first + 0.5) / sub[seg]
    pos = B[seg] + frac[:, None] * (B[seg + 1] - B[seg])
    ax = Z[seg] + frac[:, None] * (Z[seg + 1] - Z[seg])
    ax /= np.maximum(np.linalg.norm(ax, axis=1), 1e-12)[:, None]
    point_s = np.r_[0.0, np.cumsum(ls)]
    s = point_s[seg] + frac * ls[seg]
    pr = np.r_[ratio[:1], ratio] if len(ratio) else np.ones(1)
    point_ratio = 0.5 * (pr[:-1] + pr[1:]) if len(ratio) else pr
    point_ratio = np.r_[point_ratio, ratio[-1:]] if len(ratio) else point_ratio
    return PassExposures(pos, ax, dt[seg] / sub[seg] * flow[seg], s, point_s, float(point_s[-1]),
                         ratio[seg], v, point_ratio[:len(point_s)], flow[seg])


@dataclass(frozen=True)
class FilmSpeeds:
    """target_m : target film, m; tolerance : the in-spec fraction (under 1 - tolerance counts as under
    target); speed_m_s : nominal pass speed; min_speed_m_s, max_speed_m_s : bell speed range, m/s;
    min_flow_fraction : where the top speed does not thin the film enough, the flow falls, down to this
    fraction of the nominal flow counting the flow the pass already has (passes along free edges);
    max_flow_fraction : where even the slowest speed does not lay enough film, the flow rises, up to this
    fraction of the nominal flow counting the flow the pass already has; knot_m : dwell knot spacing along passes, m; max_acceleration_m_s2 : tangential acceleration limit of
    the bell; sample_m : sample spacing on the paint target, m; standoff_m, smoothing_m, speed_reference :
    (and axis_smoothing_m, speed_smoothing_m) as the linking paints the passes; regularisation : weight of |x - 1|^2 (module doc of ``dwell_qp``);
    rounds : at most this many solves to hold the acceleration limit."""

    target_m: float
    tolerance: float
    speed_m_s: float
    min_speed_m_s: float
    max_speed_m_s: float
    knot_m: float
    max_acceleration_m_s2: float
    sample_m: float
    standoff_m: float
    min_flow_fraction: float = 1.0
    max_flow_fraction: float = 1.0
    smoothing_m: float = 0.0
    axis_smoothing_m: float | None = None
    speed_smoothing_m: float = 0.0
    speed_reference: str = "surface"
    regularisation: float = 1e-3
    rounds: int = 6
    name: str = "film_speeds"

    @classmethod
    def from_parameters(cls, p: Mapping[str, Any]) -> "FilmSpeeds":
        return cls(target_m=float(p["target_thickness_um"]) * 1e-6, tolerance=float(p["tolerance_fraction"]),
                   speed_m_s=float(p["speed_m_s"]), min_speed_m_s=float(p["min_speed_m_s"]),
                   max_speed_m_s=float(p["max_speed_m_s"]), knot_m=float(p["speed_knot_m"]),
                   max_acceleration_m_s2=float(p["max_tcp_acceleration_m_s2"]),
                   sample_m=float(p["film_sample_m"]), standoff_m=float(p["standoff_m"]),
                   min_flow_fraction=float(p["film_min_flow_fraction"]),
                   max_flow_fraction=float(p.get("film_max_flow_fraction", 1.0)),
                   smoothing_m=float(p["path_smoothing_m"]), speed_reference=str(p["speed_reference"]),
                   axis_smoothing_m=p.get("axis_smoothing_m"), speed_smoothing_m=float(p.get("speed_smoothing_m", 0.0)))

    def modify(self, passes: Sequence[Pass], context) -> list[Pass]:
        from ...geometry.surface_samples import surface_samples
        from ...paint.film_influence import FilmInfluence
        from ..dwell_qp import DwellQP

        passes = list(passes)
        smp = surface_samples(context.surface, self.sample_m, context.target_faces)
        spray = context.spray
        max_step = 0.1 * float(spray.pattern_radius_m)
        ex, offset = [], []
        n = 0
        for p in passes:
            e = pass_exposures(p, self.speed_m_s * p.speed_factor, self.standoff_m, self.smoothing_m,
                               self.speed_reference, max_step, self.axis_smoothing_m,
                               self.speed_smoothing_m) if len(p.points) >= 2 else None
            ex.append(e)
            offset.append(n)
            if e is not None:
                n += dwell_basis(np.zeros(0), e.length_m, self.knot_m)[2]
        if n == 0 or len(smp) == 0:
            context.report[self.name] = {"optimised": False, "reason": "no passes or no paint target to sample"}
            return passes
        cols, wts, vnom = [], [], np.zeros(n)
        rho_lo, rho_hi, flow_lo, flow_hi = np.full(n, np.inf), np.zeros(n), np.ones(n), np.zeros(n)
        for p, e, o in zip(passes, ex, offset):
            if e is None:
                continue
            c, w, m = dwell_basis(e.s, e.length_m, self.knot_m)
            cols.append(c + o)
            wts.append(w)
            vnom[o:o + m] = e.speed_m_s
            r = np.repeat(e.ratio, 3)
            np.minimum.at(rho_lo, (c + o).ravel(), r)
            np.maximum.at(rho_hi, (c + o).ravel(), r)
            np.minimum.at(flow_lo, (c + o).ravel(), np.repeat(e.flow, 3))
            np.maximum.at(flow_hi, (c + o).ravel(), np.repeat(e.flow, 3))
        rho_hi[rho_hi == 0] = 1.0
        rho_lo[~np.isfinite(rho_lo)] = 1.0
        rho = rho_hi
        flow_hi[flow_hi == 0] = 1.0
        # the bell's speed v rho / x within [min, max] wherever coefficient x acts; below the top speed's
        # dwell the flow falls instead, down to min_flow_fraction, above the slowest speed's it rises, up to
        # max_flow_fraction (both of the nominal flow, counting the flow the pass already has)
        lo_speed = vnom * rho_hi / self.max_speed_m_s
        hi = vnom * rho_lo / self.min_speed_m_s * np.maximum(1.0, self.max_flow_fraction / np.maximum(flow_hi, 1e-9))
        lo = lo_speed * np.minimum(1.0, self.min_flow_fraction / np.maximum(flow_lo, 1e-9))
        bad = lo > hi
        lo[bad] = hi[bad] = 0.5 * (lo[bad] + hi[bad])
        lo_speed = np.minimum(lo_speed, hi)
        infl = FilmInfluence(context.surface, spray, smp.points, smp.normals)
        live = [e for e in ex if e is not None]
        A = infl.matrix(np.concatenate([e.bell_positions for e in live]), np.concatenate([e.spray_axes for e in live]),
                        np.concatenate([e.dose_s for e in live]), np.concatenate(cols), np.concatenate(wts), n)
        t = np.full(len(smp), self.target_m)
        pi, pj = self._pairs(ex, offset)
        x0 = np.clip(np.ones(n), lo, hi)
        # the planned dwell clipped into the boxes always satisfies the pair limits, so the QP is feasible
        # (where the speed range itself jumps between neighbours, the plan's speed jumps there anyway)
        floor = np.abs(x0[pi] - x0[pj])
        limit = np.maximum(self._pair_limits(pi, pj, np.maximum(x0, lo_speed), vnom, rho), floor)
        qp = DwellQP(A, t, smp.areas, lo, hi, x0, pi, pj, regularisation=self.regularisation)
        sol, profiles, rounds, iterations = self._solve(qp, limit, floor, pi, ex, offset, vnom, rho_lo)
        acc = np.concatenate([prof[2] for prof in profiles if prof is not None])
        allc, allw = np.concatenate(cols), np.concatenate(wts)
        vr = np.concatenate([e.speed_m_s * e.ratio for e in live])
        bell_speed = vr / np.clip(np.einsum("kj,kj->k", allw, sol.x[allc]), vr / self.max_speed_m_s,
                                  vr / self.min_speed_m_s)
        out = []
        raised = 0.0
        for p, e, prof in zip(passes, ex, profiles):
            if e is None:
                out.append(p)
                continue
            d, fl = prof[0], prof[1]
            up = fl > 1 + 1e-6
            raised += float(np.sum(np.diff(e.point_s) * (up[1:] | up[:-1])))
            if p.closed:
                d, fl = d[:-1], fl[:-1]
            base = np.ones(len(fl)) if p.flow is None else np.asarray(p.flow, dtype=np.float64)
            # the raise is capped per coefficient from the flows of its poses (segment means); at a point
            # where the pass's own flow changes the product can pass the cap: never spray above it
            flow = np.minimum(base * fl, np.maximum(self.max_flow_fraction, base))
            out.append(replace(p, speed_scale=1.0 / d, flow=None if np.all(flow == 1.0) else flow))
        context.report[self.name] = self._record(sol, A, t, smp, hi, out, acc, rounds, infl.pairs, n, bell_speed,
                                                 iterations)
        context.report[self.name]["flow_raised_length_m"] = raised
        return out

    def _solve(self, qp, limit, floor, pi, ex, offset, vnom, rho_lo):
        """Solve, tighten the pair limits where the realised dwell profile is over the acceleration
        limit, and solve again (module doc); returns (solution, per-pass profiles, solves, iterations)."""
        n = len(vnom)
        pair_at = -np.ones(n, np.int64)
        pair_at[pi] = np.arange(len(pi))
        last = max(int(self.rounds), 1)
        iterations = 0
        for rounds in range(1, last + 1):
            sol = qp.solve(limit)
            iterations += sol.iterations
            profiles = [None if e is None else self._profile(e, sol.x, o) for e, o in zip(ex, offset)]
            worst = np.zeros(len(pi))
            for prof in profiles:
                if prof is not None and len(prof[3]):
                    np.maximum.at(worst, pair_at[prof[3]], prof[2])
            over = worst > self.max_acceleration_m_s2 * (1 + 1e-3)
            if not over.any():
                return sol, profiles, rounds, iterations
            if rounds < last:
                limit = np.maximum(np.where(over, 0.8 * limit * self.max_acceleration_m_s2
                                            / np.maximum(worst, 1e-300), limit), floor)
        # last resort on the passes with a pair still over: on every pair of such a pass (limiting one
        # pair moves the change to its neighbours) the limit that holds for any dwell down to the pass's
        # fastest (v^2 rho |c'| / c^3 with c >= v rho / max_speed)
        safe = self.max_acceleration_m_s2 * self.knot_m * vnom[pi] * rho_lo[pi] ** 2 / self.max_speed_m_s ** 3
        owner = np.searchsorted(np.asarray(offset), pi, side="right") - 1
        hit = np.isin(owner, owner[over])
        sol = qp.solve(np.maximum(np.where(hit, np.minimum(limit, safe), limit), floor))
        profiles = [None if e is None else self._profile(e, sol.x, o) for e, o in zip(ex, offset)]
        return sol, profiles, rounds + 1, iterations + sol.iterations

    def _profile(self, e: PassExposures, x: np.ndarray, o: int):
        """At the points of one pass: dwell (relative to planned), flow factor, and per point segment the
        tangential acceleration of the bell the dwell alone makes (the pass's median speed ratio, so the
        path's own speed ratio changes are not counted) with the coefficient pairs acting there."""
        c, w, m = dwell_basis(e.point_s, e.length_m, self.knot_m)
        xs = np.einsum("kj,kj->k", w, x[o + c])
        vr = e.speed_m_s * e.point_ratio
        d = np.clip(xs, vr / self.max_speed_m_s, vr / self.min_speed_m_s)
        fl = xs / d
        rm = float(np.median(e.point_ratio))
        v = e.speed_m_s * rm / np.clip(xs, e.speed_m_s * rm / self.max_speed_m_s, e.speed_m_s * rm / self.min_speed_m_s)
        ds = np.diff(e.point_s) * rm
        a = np.divide(np.abs(np.diff(v * v)), 2.0 * ds, out=np.zeros(len(ds)), where=ds > 1e-12)
        mid = 0.5 * (e.point_s[:-1] + e.point_s[1:])
        cm = dwell_basis(mid, e.length_m, self.knot_m)[0]
        # the derivative at a segment comes from pairs (j, j + 1) and (j + 1, j + 2) of its basis
        first = np.r_[cm[:, 0], cm[:, 1]] + o
        return d, fl, np.r_[a, a], first

    def _pairs(self, ex, offset) -> tuple[np.ndarray, np.ndarray]:
        """Neighbouring coefficient pairs of every pass (and the wrap of a closed pass)."""
        pi, pj = [], []
        for e, o in zip(ex, offset):
            if e is None:
                continue
            m = dwell_basis(np.zeros(0), e.length_m, self.knot_m)[2]
            pi.append(np.arange(o, o + m - 1))
            pj.append(np.arange(o + 1, o + m))
        if not pi:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return np.concatenate(pi).astype(np.int64), np.concatenate(pj).astype(np.int64)

    def _pair_limits(self, pi, pj, x, vnom, rho) -> np.ndarray:
        """|x_i - x_j| bound that keeps v^2 |c'| / c^3 under the acceleration limit at the smaller of x_i, x_j."""
        c = np.minimum(x[pi], x[pj])
        return self.max_acceleration_m_s2 * self.knot_m * c ** 3 / np.maximum(vnom[pi] ** 2 * rho[pi], 1e-300)

    def _record(self, sol, A, t, smp, hi, out, acc, rounds, pairs, n, bell_speed, iterations) -> dict[str, Any]:
        from scipy.spatial import cKDTree

        film0 = A @ np.ones(n) / t
        film1 = A @ sol.x / t
        slowest = A @ hi / t
        floor = 1.0 - self.tolerance
        P = np.concatenate([p.points for p in out])
        cell = np.concatenate([np.full(len(p.points), p.cell, np.int64) for p in out])
        near = cell[cKDTree(P).query(smp.points)[1]]
        reached = np.ones(len(smp), bool)
        reached[sol.unreached_rows] = False

        def by_cell(mask):
            cells = np.unique(near[mask])
            rows = [{"cell": int(c), "area_m2": float(smp.areas[mask & (near == c)].sum()),
                     "min_fraction": float(film1[mask & (near == c)].min())} for c in cells]
            return sorted(rows, key=lambda r: -r["area_m2"])[:20]

        unreachable = ~reached | (slowest < floor)
        under = film1 < floor
        return {
            "optimised": True, "samples": int(len(smp)), "sample_m": self.sample_m, "coefficients": int(n),
            "knot_m": self.knot_m, "influence_pairs": int(pairs),
            "objective_before": sol.objective_before, "objective_after": sol.objective_after,
            "rms_before": math.sqrt(sol.objective_before), "rms_after": math.sqrt(sol.objective_after),
            "model_in_spec_before": float(smp.areas[reached & (np.abs(film0 - 1) <= self.tolerance)].sum()
                                          / max(smp.areas[reached].sum(), 1e-300)),
            "model_in_spec_after": float(smp.areas[reached & (np.abs(film1 - 1) <= self.tolerance)].sum()
                                         / max(smp.areas[reached].sum(), 1e-300)),
            "iterations": int(iterations), "status": sol.status, "solves": int(rounds),
            "speed_range_m_s": [self.min_speed_m_s, self.max_speed_m_s],
            "bell_speed_used_m_s": [float(bell_speed.min()), float(bell_speed.max())],
            "min_flow_fraction": self.min_flow_fraction, "max_flow_fraction": self.max_flow_fraction,
            "flow_used": [float(min((np.min(p.flow) for p in out if p.flow is not None), default=1.0)),
                          float(max((np.max(p.flow) for p in out if p.flow is not None), default=1.0))],
            "flow_lowered_length_m": float(sum(np.sum(np.linalg.norm(np.diff(p.points, axis=0), axis=1)
                                                      * (p.segment_flow() < 1 - 1e-6)) for p in out)),
            "at_slowest": sol.at_upper, "at_fastest": sol.at_lower,
            "max_tangential_acceleration_m_s2": float(acc.max()) if len(acc) else 0.0,
            "unreached_area_m2": float(smp.areas[~reached].sum()),
            "unreachable_area_m2": float(smp.areas[unreachable].sum()),
            "unreachable": by_cell(unreachable),
            "under_target_area_m2": float(smp.areas[under].sum()),
            "under_target": by_cell(under),
        }
