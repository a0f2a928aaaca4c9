"""Cell ordering (nearest neighbour + 2-opt) against brute force, and waypoint timing."""
import itertools

import numpy as np
import pytest

from autoseg_sim.planning.linking import order_sequences, times_for


def _cost(entries, exits, order, revs):
    total = 0.0
    for (i, ri), (j, rj) in zip(zip(order[:-1], revs[:-1]), zip(order[1:], revs[1:])):
        a = entries[i] if ri else exits[i]
        b = exits[j] if rj else entries[j]
        total += np.linalg.norm(b - a)
    return total


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_order_close_to_brute_force(seed):
    rng = np.random.default_rng(seed)
    k = 6
    entries = rng.uniform(0, 5, (k, 3))
    exits = entries + rng.normal(scale=0.5, size=(k, 3))
    order, revs = order_sequences(entries, exits)
    assert sorted(order) == list(range(k))
    got = _cost(entries, exits, order, revs)
    best = min(_cost(entries, exits, list(p), list(r))
               for p in itertools.permutations(range(k)) for r in itertools.product([False, True], repeat=k))
    assert got <= 1.15 * best + 1e-12


def test_runs_on_a_line_are_painted_in_order():
    entries = np.array([[x, 0.0, 0.0] for x in (3.0, 0.0, 2.0, 1.0)])
    exits = entries + [0.5, 0.0, 0.0]
    order, revs = order_sequences(entries, exits)
    assert _cost(entries, exits, order, revs) == pytest.approx(1.5)


def test_times_constant_speed_and_rotation_limit():
    W = np.tile(np.eye(4), (4, 1, 1))
    W[:, 0, 3] = [0.0, 0.5, 1.5, 1.5]
    from scipy.spatial.transform import Rotation

    W[3, :3, :3] = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    t = times_for(W, np.array([1.0, 2.0, 1.0]))
    assert np.allclose(np.diff(t)[:2], [0.5, 0.5])
    assert np.diff(t)[2] == pytest.approx(0.5)  # a quarter turn at pi rad/s


# ------------------------------------------------------------------ dynamics of planned passes
from autoseg_sim.planning.linking import AirMover, CellLinker, LinkOptions  # noqa: E402
from autoseg_sim.planning.offset_passes import Pass, reference_tangents  # noqa: E402
from autoseg_sim.planning.trajectory_dynamics import bell_dynamics  # noqa: E402

V0, H = 0.8, 0.2          # nominal surface speed (m/s), standoff (m)
SIGMA_P, SIGMA_N, SIGMA_R = 0.02, 0.12, 0.05   # the [plan] smoothing defaults


def _linker(speed_smoothing_m=SIGMA_R, smoothing_m=SIGMA_P, axis_smoothing_m=SIGMA_N):
    o = LinkOptions(standoff_m=H, speed_m_s=V0, overshoot_m=0.1, turn_max_m=1.0, clearance_m=0.1,
                    smoothing_m=smoothing_m, axis_smoothing_m=axis_smoothing_m, speed_smoothing_m=speed_smoothing_m)
    return CellLinker(o, None, AirMover(None, 0.15, V0))


def _pass(P, N):
    L = float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum())
    return Pass(points=P, normals=N, level_m=0.0, closed=False, length_m=L, mean_geodesic_curvature_per_m=0.0,
                cell=0, reference_tangents=reference_tangents(P, N, False))


def _planned_dynamics(p, linker=None):
    wp = (linker or _linker()).pass_waypoints(p, 0)
    t = times_for(wp.W, wp.seg_speed, wp.seg_exact)
    return wp, t, bell_dynamics(t, wp.W[:, :3, 3], wp.W[:, :3, 2], wp.spray)


def _uneven_line(rng, length, step, jitter):
    s = np.arange(0.0, length + 1e-9, step)
    s[1:-1] += rng.uniform(-jitter, jitter, len(s) - 2) * step
    return s


def test_straight_pass_over_a_plate_has_no_acceleration(rng):
    # uneven point spacing (+-40 % of the 1.5 cm step) on a flat plate: the bell moves in a straight
    # line at exactly the surface speed, so no acceleration of any kind on the sprayed waypoints
    s = _uneven_line(rng, 1.2, 0.015, 0.4)
    P = np.c_[s, 0.3 * s, np.zeros_like(s)]
    N = np.tile([0.0, 0.0, 1.0], (len(s), 1))
    wp, t, d = _planned_dynamics(_pass(P, N))
    m = d.sprayed
    assert m.sum() == len(s) - 2
    assert np.abs(d.acceleration_m_s2[m]).max() < 1e-9
    assert np.abs(d.axis_rate_rad_s[d.sprayed_segments]).max() < 1e-9
    assert np.allclose(np.diff(wp.W[:, :3, 3], axis=0)[d.sprayed_segments] @ [0, 0, 1], 0.0)
    assert t[np.flatnonzero(wp.spray)[-1]] - t[np.flatnonzero(wp.spray)[0]] == pytest.approx(s[-1] * np.hypot(1, 0.3) / V0)


def test_pass_around_a_cylinder_is_centripetal_at_the_faster_bell_speed():
    # a pass around a cylinder of radius R, the bell outside at R + standoff: the pattern centre moves
    # at V0, the bell at V0 (R + H) / R, on a circle of radius R + H: centripetal acceleration
    # V0^2 (R + H) / R^2, no tangential part; the spray axis turns at V0 / R without acceleration.
    # (The smoothed points lie on a circle of radius R exp(-sigma^2 / 2 R^2), 0.08 % smaller.)
    R = 0.5
    th = np.arange(0.0, 4.0, 0.015 / R)
    P = R * np.c_[np.cos(th), np.sin(th), np.zeros_like(th)]
    wp, t, d = _planned_dynamics(_pass(P, P / R))
    Re = R * np.exp(-0.5 * SIGMA_P ** 2 / R ** 2)
    bell = wp.W[:, :3, 3]
    # away from the ends (where the smoothing windows are cut) by 4 sigma of the axis smoothing
    arc = np.linalg.norm(bell[:, :2], axis=1)
    on = np.flatnonzero(wp.spray)
    s = R * np.unwrap(np.arctan2(bell[:, 1], bell[:, 0]))
    mid = np.zeros(len(bell), bool)
    mid[on] = (s[on] - s[on[0]] > 4 * SIGMA_N) & (s[on[-1]] - s[on] > 4 * SIGMA_N)
    mid &= d.sprayed
    assert mid.sum() > 20
    assert np.allclose(arc[mid], Re + H, rtol=1e-4)
    speed = np.linalg.norm(np.diff(bell, axis=0), axis=1) / np.diff(t)
    assert np.allclose(speed[mid[:-1] & mid[1:]], V0 * (Re + H) / Re, rtol=2e-3)
    assert np.allclose(d.normal_m_s2[mid], V0 ** 2 * (Re + H) / Re ** 2, rtol=3e-3)
    assert np.abs(d.tangential_m_s2[mid]).max() < 1e-2
    assert np.allclose(d.axis_rate_rad_s[mid[:-1] & mid[1:]], V0 / Re, rtol=3e-3)
    assert np.abs(d.axis_acceleration_rad_s2[mid]).max() < 0.05


@pytest.mark.parametrize("geometry_smoothing", [False, True])
def test_jitter_in_spacing_and_normals_makes_no_large_tangential_acceleration(rng, geometry_smoothing):
    """Uneven points and noisy normals (seeded: +-40 % of the 1.5 cm step, 0.5 degrees) on a plate.

    The bell's steps are ``|dP + H dN|``, so its per-segment speed ratio ``r_j`` scatters about its
    mean by up to ``delta = max |r_j - mean|``.  The speed ratio is a Gaussian-windowed average of
    the ``r_j`` (weights ``g (s - s_j) |dP_j|``, ``surface_speed``), whose derivative along the
    surface is at most ``delta`` times the integral of ``|g'|``, ``2 g(0) = sqrt(2 / pi) / sigma``.
    The bell speed is ``V0 r`` and the pattern centre moves at ``V0``, so ``dv/dt = V0^2 dr/ds`` and
    the tangential acceleration is bounded by ``V0^2 delta sqrt(2 / pi) / sigma`` (times 1.5 for the
    discrete windows).  Without the smoothing of points and normals (the bell path keeps all the
    jitter) the per-segment ratio exceeds that bound many times; with it the jitter left is small
    and the bound holds all the more."""
    s = _uneven_line(rng, 1.5, 0.015, 0.4)
    P = np.c_[s, np.zeros_like(s), np.zeros_like(s)]
    N = np.c_[rng.normal(0.0, np.radians(0.5), (len(s), 2)), np.ones(len(s))]
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    p = _pass(P, N)
    geo = {} if geometry_smoothing else {"smoothing_m": 0.0, "axis_smoothing_m": 0.0}
    wp, t, d = _planned_dynamics(p, _linker(**geo))
    m = d.sprayed
    raw_wp = _linker(0.0, **geo).pass_waypoints(p, 0)
    on = np.flatnonzero(raw_wp.spray)
    r = raw_wp.seg_speed[on[:-1]] / V0
    bound = 1.5 * V0 ** 2 * np.abs(r - r.mean()).max() * np.sqrt(2 / np.pi) / SIGMA_R
    assert np.abs(d.tangential_m_s2[m]).max() <= bound
    if not geometry_smoothing:
        _, _, d_raw = _planned_dynamics(p, _linker(0.0, **geo))
        assert np.abs(d_raw.tangential_m_s2[m]).max() > 3 * bound
    # and the pass still takes the time of its (smoothed) surface length at V0
    Ps = wp.W[on, :3, 3] + H * wp.W[on, :3, 2]  # the pass points: the bell less H along the normal (-z)
    assert t[on[-1]] - t[on[0]] == pytest.approx(np.linalg.norm(np.diff(Ps, axis=0), axis=1).sum() / V0, rel=1e-9)


# ------------------------------------------------------------------ the order of a cell's passes
from autoseg_sim.planning.linking import link_time_s, order_passes, shorter_pass_order  # noqa: E402


def _order_time(entries, exits, order, t):
    return sum(float(t(np.linalg.norm((exits[i] if not ri else entries[i]) - (entries[j] if not rj else exits[j]))))
               for (i, ri), (j, rj) in zip(order[:-1], order[1:]))


def _t(d):
    return link_time_s(d, 0.35, 0.8, 0.15, 0.8)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shorter_pass_order_is_a_permutation_never_slower_and_near_brute_force(seed):
    rng = np.random.default_rng(seed)
    k = 6
    E = rng.uniform(0, 1.5, (k, 3))
    X = E + rng.normal(scale=0.4, size=(k, 3))
    start = [(i, False) for i in range(k)]
    got = shorter_pass_order(E, X, start, _t)
    assert sorted(i for i, _ in got) == list(range(k))
    best = min(_order_time(E, X, list(zip(p, r)), _t)
               for p in itertools.permutations(range(k)) for r in itertools.product([False, True], repeat=k))
    assert _order_time(E, X, got, _t) <= _order_time(E, X, start, _t) + 1e-12
    assert _order_time(E, X, got, _t) <= 1.25 * best + 1e-9


def test_back_and_forth_is_kept_and_interleaved_groups_are_painted_one_after_the_other():
    # 8 parallel 1 m passes 7.5 cm apart, painted back and forth: nothing to gain, the order stays
    y = 0.075 * np.arange(8)
    E = np.c_[np.zeros(8), y, np.zeros(8)]
    X = E + [1.0, 0, 0]
    level = [(i, i % 2 == 1) for i in range(8)]
    assert shorter_pass_order(E, X, level, _t) == level
    # fill passes of two gaps 2 m apart whose levels interleave (as fill passes of different families
    # do): the level order jumps between the gaps 7 times; the shorter order once, within each gap
    # back and forth (7 links: 6 of one spacing and one jump)
    E2 = np.c_[np.where(np.arange(8) % 2 == 0, 0.0, 3.0), y, np.zeros(8)]
    X2 = E2 + [0.3, 0, 0]
    jumps = lambda o: sum(abs(E2[i, 0] - E2[j, 0]) > 1 for (i, _), (j, _) in zip(o[:-1], o[1:]))  # noqa: E731
    assert jumps(level) == 7
    got = shorter_pass_order(E2, X2, level, _t)
    assert jumps(got) == 1
    assert _order_time(E2, X2, got, _t) == pytest.approx((6 * 0.075 + (np.hypot(2.7, 0.075) + 0.3)) / 0.8, rel=0.2)
    with pytest.raises(Exception):
        shorter_pass_order(E, X, level[:-1], _t)


def test_cell_sequence_paints_interleaved_fill_passes_with_fewer_air_moves():
    """Passes over two strips of a plate 2 m apart, levels interleaved: the level order (the default)
    needs an air move for every pass, the shortest order one; the sprayed waypoints are the same."""
    s = np.linspace(0.0, 0.3, 21)
    passes = []
    for k in range(8):
        x0 = 0.0 if k % 2 == 0 else 2.0
        P = np.c_[x0 + s, np.full_like(s, 0.075 * k), np.zeros_like(s)]
        N = np.tile([0.0, 0.0, 1.0], (len(s), 1))
        p = _pass(P, N)
        from dataclasses import replace

        passes.append(replace(p, level_m=0.075 * k))
    assert [i for i, _ in order_passes(passes)] == list(range(8))
    lk = _linker()
    lk.o = LinkOptions(standoff_m=H, speed_m_s=V0, overshoot_m=0.1, turn_max_m=0.35, clearance_m=0.1)
    lk.cell_sequence(passes, list(range(8)), 0)
    assert lk.air.count == 7 and lk.turns == 0          # the level order, pass by pass across the gap
    lk = _linker()
    lk.o = LinkOptions(standoff_m=H, speed_m_s=V0, overshoot_m=0.1, turn_max_m=0.35, clearance_m=0.1,
                       pass_order="shortest")
    wp = lk.cell_sequence(passes, list(range(8)), 0)
    assert lk.air.count == 1 and lk.turns == 6
    level = CellLinker(lk.o, None, AirMover(None, 0.15, V0))._sequence(passes, list(range(8)), 0,
                                                                        order_passes(passes), {})
    t_new = times_for(wp.W, wp.seg_speed, wp.seg_exact)[-1]
    t_level = times_for(level.W, level.seg_speed, level.seg_exact)[-1]
    assert t_new < 0.6 * t_level
    # the same sprayed poses, passes only reordered
    key = lambda w: np.sort(np.round(w.W[w.spray][:, :3, 3], 9).view([("", float)] * 3).ravel())  # noqa: E731
    assert np.array_equal(key(wp), key(level))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_only_the_movable_runs_move(seed):
    # 6 regular runs back and forth and 3 movable runs at random places: the regular runs keep their
    # order and direction, every movable run goes either way round to wherever it adds least, and the
    # order is never slower than the start
    rng = np.random.default_rng(seed)
    y = 0.075 * np.arange(6)
    E = np.c_[np.zeros(6), y, np.zeros(6)]
    X = E + [1.0, 0, 0]
    Ef = rng.uniform(0.0, 1.0, (3, 3)) * [1.0, 0.4, 0.0]
    Xf = Ef + rng.normal(scale=0.05, size=(3, 3)) * [1.0, 1.0, 0.0]
    E, X = np.r_[E, Ef], np.r_[X, Xf]
    start = [(i, i % 2 == 1) for i in range(3)] + [(6, False)] + [(i, i % 2 == 1) for i in range(3, 6)] + [
        (7, False), (8, False)]
    movable = np.r_[np.zeros(6, bool), np.ones(3, bool)]
    got = shorter_pass_order(E, X, start, _t, movable=movable)
    assert sorted(i for i, _ in got) == list(range(9))
    assert [(i, r) for i, r in got if i < 6] == [(i, i % 2 == 1) for i in range(6)]
    assert _order_time(E, X, got, _t) <= _order_time(E, X, start, _t) + 1e-12
    # no single movable run can be put anywhere better (either way round)
    for m in range(6, 9):
        rest = [x for x in got if x[0] != m]
        here = _order_time(E, X, got, _t)
        for slot in range(len(rest) + 1):
            for r in (False, True):
                alt = rest[:slot] + [(m, r)] + rest[slot:]
                assert _order_time(E, X, alt, _t) >= here - 1e-6


def test_fill_passes_are_painted_where_they_cost_least():
    """Four 1 m passes back and forth and, between them by level, short fill passes in the middle of the
    cell (further than a turn from any pass end): by level each fill pass costs an air move in and one
    out (pass_order = "strict_level"); the default level order keeps the regular passes as they were and
    paints the fill passes one after the other: fewer air moves, a shorter sequence, the same sprayed
    poses."""
    from dataclasses import replace

    s = np.linspace(0.0, 1.0, 41)
    N1 = np.tile([0.0, 0.0, 1.0], (len(s), 1))
    passes = [replace(_pass(np.c_[s, np.full_like(s, 0.075 * k), np.zeros_like(s)], N1), level_m=0.075 * k)
              for k in range(4)]
    f = np.linspace(0.0, 0.1, 5)
    Nf = np.tile([0.0, 0.0, 1.0], (len(f), 1))
    for k in range(3):   # one between each pair of regular passes by level
        P = np.c_[0.45 + f, np.full_like(f, 0.075 * k + 0.0375), np.zeros_like(f)]
        passes.append(replace(_pass(P, Nf), level_m=0.075 * k + 0.0375, fill=True))

    def run(order):
        lk = _linker()
        lk.o = LinkOptions(standoff_m=H, speed_m_s=V0, overshoot_m=0.1, turn_max_m=0.35, clearance_m=0.1,
                           pass_order=order)
        wp = lk.cell_sequence(passes, list(range(len(passes))), 0)
        return lk, wp, times_for(wp.W, wp.seg_speed, wp.seg_exact)[-1]

    strict, wp_s, t_s = run("strict_level")
    level, wp_l, t_l = run("level")
    assert strict.air.count == 6 and level.air.count <= 2
    assert t_l < 0.9 * t_s
    # the regular passes in their order, each the same way round
    regular = lambda wp: [int(p) for p in dict.fromkeys(wp.pass_[wp.spray]) if p < 4]  # noqa: E731
    assert regular(wp_l) == regular(wp_s) == [0, 1, 2, 3]
    key = lambda w: np.sort(np.round(w.W[w.spray][:, :3, 3], 9).view([("", float)] * 3).ravel())  # noqa: E731
    assert np.array_equal(key(wp_l), key(wp_s))
