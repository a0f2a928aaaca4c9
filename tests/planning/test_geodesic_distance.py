"""Signed geodesic distance from a curve (fast marching) against exact distances."""
import numpy as np
import potpourri3d as pp3d
import pytest

from autoseg_sim.errors import StageError
from autoseg_sim.geometry.primitives import hemisphere, plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.planning.geodesic_distance import (EDGE, VERTEX, CurveDistanceSolver, SurfaceCurve,
                                                    concatenate_curves, locate_polyline)


def _trace(s: Surface, face: int, direction):
    tr = pp3d.GeodesicTracer(np.ascontiguousarray(s.vertices), np.ascontiguousarray(s.faces))
    bary = np.array([0.3, 0.3, 0.4])
    fwd = locate_polyline(s, face, tr.trace_geodesic_from_face(face, bary, 10 * np.asarray(direction)))
    bwd = locate_polyline(s, face, tr.trace_geodesic_from_face(face, bary, -10 * np.asarray(direction)))
    return concatenate_curves([bwd.reversed(), fwd])


def test_traced_line_on_a_moved_plane_gives_exact_signed_distance(rigid_motion):
    V, F = plane(1.0, 0.6, edge_length=0.04)
    T = rigid_motion(11)
    s = Surface(V, F).transformed(T)
    # a line through the interior at 30 degrees to the x axis (plane frame)
    d_local = np.array([np.cos(0.5236), np.sin(0.5236), 0.0])
    f = int(np.argmin(np.linalg.norm(Surface(V, F).face_centroids - [0.5, 0.3, 0], axis=1)))
    curve = _trace(s, f, T[:3, :3] @ d_local)
    assert curve.kind[0] != 2 and curve.kind[-1] != 2  # both ends on the boundary
    p0 = np.linalg.inv(T) @ np.r_[curve.points[len(curve) // 2], 1.0]
    n_local = np.cross([0, 0, 1.0], d_local)  # left of the direction, seen from +z
    exact = (V - p0[:3]) @ n_local
    d = CurveDistanceSolver(s).signed_distance(curve)
    # fast marching is exact for a straight front in a plane up to the front's first-order updates
    # first-order fast marching: about 1 % of the edge length on average (4 cm edges here)
    assert np.abs(d - exact).mean() < 1e-3
    assert np.abs(d - exact).max() < 0.015
    assert np.all(np.sign(d[np.abs(exact) > 0.01]) == np.sign(exact[np.abs(exact) > 0.01]))


def test_vertex_curve_distance_is_exact_on_a_grid():
    s = Surface(*plane(1.0, 0.5, edge_length=0.05))
    on = np.flatnonzero(np.isclose(s.vertices[:, 1], 0.25))
    on = on[np.argsort(s.vertices[on, 0])]  # runs along +x: left is +y
    d = CurveDistanceSolver(s).signed_distance(SurfaceCurve.from_vertices(s.vertices, on))
    assert np.allclose(d, s.vertices[:, 1] - 0.25, atol=1e-12)


def test_great_semicircle_on_a_hemisphere():
    R = 1.0
    s = Surface(*hemisphere(R, 0.025))
    f = int(s.vertex_faces[0].indices[0])  # a face at the pole
    curve = _trace(s, f, [0.0, 1.0, 0.0])
    # the traced geodesic is the great circle in the plane x = 0 (through the pole)
    assert np.abs(curve.points[:, 0]).max() < 0.01
    assert curve.length_m == pytest.approx(np.pi * R, rel=2e-3)
    d = CurveDistanceSolver(s).signed_distance(curve)
    # exact: distance to the great circle through the curve (plane through the centre, normal m)
    m = np.linalg.svd(curve.points)[2][2]
    m = m if m[0] < 0 else -m  # left of +y seen from outside is -x
    exact = R * np.arcsin(np.clip(s.vertices @ m / R, -1, 1))
    assert np.abs(d - exact).mean() < 2e-3 * R
    assert np.abs(d - exact).max() < 0.02 * R


def test_end_extension_straightens_offsets_beyond_an_oblique_end():
    # a straight curve ending on an oblique edge of a cut of the plane: with the virtual extension
    # the distance is the distance to the whole line, without it circles around the curve's end
    V, F = plane(1.0, 1.0, edge_length=0.025)
    C = V[F].mean(axis=1)
    s = Surface(V, F).submesh(C[:, 1] < 0.8 - 0.5 * C[:, 0]).surface
    on = np.flatnonzero(np.isclose(s.vertices[:, 1], 0.5))
    on = on[np.argsort(s.vertices[on, 0])]  # y = 0.5 from x = 0 to the oblique edge at x = 0.6
    assert np.isclose(s.vertices[on[-1], 0], 0.6)
    curve = SurfaceCurve.from_vertices(s.vertices, on)
    solver = CurveDistanceSolver(s)
    exact = s.vertices[:, 1] - 0.5
    beyond = s.vertices[:, 0] > 0.7
    ext = solver.signed_distance(curve, extend_ends=True)
    plain = solver.signed_distance(curve)
    assert np.abs(ext - exact).max() < 2e-3
    assert np.abs(plain - exact)[beyond].max() > 0.02


def test_locate_rejects_points_off_the_walk():
    s = Surface(*plane(1.0, 1.0, edge_length=0.25))
    with pytest.raises(StageError):
        locate_polyline(s, 0, np.array([[0.05, 0.05, 0.0], [0.9, 0.9, 0.0]]))
    c = locate_polyline(s, 0, np.array([[0.1, 0.05, 0.0], [0.25 * 2 / 3, 0.25 / 3, 0.0]]))
    assert c.kind.tolist()[0] in (VERTEX, EDGE, 2)


# ------------------------------------------------------------------ refine_distance
def _edge_graph_distance(V, F, sources):
    """Dijkstra along mesh edges from ``sources`` (an over-estimate of the geodesic distance)."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    w = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
    G = sp.coo_matrix((w, (E[:, 0], E[:, 1])), shape=(len(V), len(V))).tocsr()
    return dijkstra(G, directed=False, indices=sources, min_only=True)


def _fixed_point_by_sweeps(V, F, d, fixed, tol=1e-12):
    """Reference: plain Jacobi sweeps of the same corner update until nothing is lowered."""
    from autoseg_sim.planning.geodesic_distance import _corner_update

    upd = _corner_update.py_func
    d = d.copy()
    corners = []
    for f in F:
        for i in range(3):
            c, a, b = f[i], f[(i + 1) % 3], f[(i + 2) % 3]
            if fixed[c]:
                continue
            e = V[b] - V[a]
            L = np.linalg.norm(e)
            w = V[c] - V[a]
            cx = w @ e / L
            cy = np.linalg.norm(w - cx * e / L)
            corners.append((c, a, b, L, cx, cy, np.linalg.norm(w), np.linalg.norm(V[c] - V[b]), cy > 1e-12 * L))
    for _ in range(10_000):
        new = d.copy()
        for c, a, b, L, cx, cy, lac, lbc, good in corners:
            new[c] = min(new[c], upd(d, a, b, L, cx, cy, lac, lbc, good))
        if np.all(new >= d - tol):
            return d
        d = np.minimum(d, new)
    raise AssertionError("sweeps did not converge")


def test_refine_reaches_the_fixed_point_of_the_sweeps_on_a_jittered_hemisphere():
    from autoseg_sim.planning.geodesic_distance import refine_distance

    V, F = hemisphere(0.3, edge_length=0.06, jitter=0.3, seed=3)
    fixed = np.abs(V[:, 2]) < 1e-9  # the equator (the boundary)
    rough = _edge_graph_distance(V, F, np.flatnonzero(fixed))
    d, pops = refine_distance(V, F, rough, fixed)
    ref = _fixed_point_by_sweeps(V, F, rough, fixed)
    assert pops >= len(V)
    assert np.abs(d - ref).max() < 1e-8
    assert np.all(d <= rough + 1e-15) and np.array_equal(d[fixed], rough[fixed])
    # and it is the better geodesic distance: r (pi / 2 - polar angle)
    exact = 0.3 * (np.pi / 2 - np.arccos(np.clip(V[:, 2] / 0.3, -1, 1)))
    err_graph = np.abs(rough - exact).mean()
    err_refined = np.abs(d - exact).mean()
    assert err_refined < 0.5 * err_graph


def test_refine_makes_a_straight_front_exact_on_a_jittered_moved_plane(rigid_motion):
    from autoseg_sim.planning.geodesic_distance import refine_distance

    V0, F = plane(0.8, 0.5, edge_length=0.03, jitter=0.25, seed=5)
    T = rigid_motion(4)
    V = V0 @ T[:3, :3].T + T[:3, 3]
    fixed = V0[:, 0] <= V0[:, 0].min() + 1e-12
    exact = V0[:, 0] - V0[:, 0].min()
    rough = _edge_graph_distance(V, F, np.flatnonzero(fixed))
    assert np.abs(rough - exact).max() > 0.01  # the edge graph zig-zags
    before = rough.copy()
    d, _ = refine_distance(V, F, rough, fixed)
    assert np.array_equal(rough, before)  # input untouched
    assert np.abs(d - exact).max() < 2e-3
    assert np.median(np.abs(d - exact)) < 1e-6


def test_refine_keeps_unreached_vertices_infinite_and_rejects_bad_shapes():
    from autoseg_sim.errors import InputError
    from autoseg_sim.planning.geodesic_distance import refine_distance

    V, F = plane(0.2, 0.2, edge_length=0.05)
    V2 = np.vstack([V, V + [1.0, 0, 0]])
    F2 = np.vstack([F, F + len(V)])  # a second, unreached component
    fixed = np.zeros(len(V2), bool)
    fixed[0] = True
    rough = np.full(len(V2), np.inf)
    rough[0] = 0.0
    d, _ = refine_distance(V2, F2, rough, fixed)
    assert np.all(np.isfinite(d[:len(V)])) and np.all(np.isinf(d[len(V):]))
    assert np.abs(d[:len(V)] - np.linalg.norm(V - V[0], axis=1)).max() < 0.02
    with pytest.raises(InputError, match="refine_distance"):
        refine_distance(V, F, rough, fixed)


def test_a_solver_queried_in_turn_gives_the_distances_of_fresh_ones():
    # the path stage asks one solver per piece for the distance from the start curve, then from
    # the boundary (and again along other directions): no query may leave state behind
    s = Surface(*hemisphere(0.5, 0.05))
    f = int(np.argmin(np.linalg.norm(s.face_centroids - [0.0, 0.0, 0.5], axis=1)))
    curve = _trace(s, f, [1.0, 0.0, 0.0])
    other = _trace(s, f, [0.0, 1.0, 0.0])
    solver = CurveDistanceSolver(s)
    b1 = solver.boundary_distance()
    d = solver.signed_distance(curve, extend_ends=True)
    e = solver.signed_distance(other, extend_ends=True)
    b2 = solver.boundary_distance()
    assert np.array_equal(d, CurveDistanceSolver(s).signed_distance(curve, extend_ends=True))
    assert np.array_equal(e, CurveDistanceSolver(s).signed_distance(other, extend_ends=True))
    assert np.array_equal(b1, CurveDistanceSolver(s).boundary_distance()) and np.array_equal(b1, b2)
    # and the distance is the one along the sphere from the great circle of the traced geodesic
    m = np.linalg.svd(curve.points)[2][2]  # normal of its plane (through the centre)
    exact = 0.5 * np.arcsin(np.clip(np.abs(s.vertices @ m) / 0.5, 0, 1))
    assert np.abs(np.abs(d) - exact).mean() < 0.005 and np.abs(np.abs(d) - exact).max() < 0.04


def test_a_single_edge_point_curve_is_marched_from_its_edge():
    # a one-point curve goes to fast marching as is (the solver's edge table, built on first use)
    V, F = plane(1.0, 1.0, edge_length=0.05)
    s = Surface(V, F)
    a, b = (int(v) for v in s.edges[len(s.edges) // 2])
    p = 0.7 * V[a] + 0.3 * V[b]
    curve = SurfaceCurve(p[None], np.array([EDGE], np.int8), np.array([[a, b, -1]]), np.array([[0.3, 0, 0]]))
    d = CurveDistanceSolver(s, refine=False).unsigned_distance(curve)
    r = np.linalg.norm(V - p, axis=1)
    assert d[np.argmin(r)] < 0.03 and np.abs(d - r).max() < 0.1 * r.max()
