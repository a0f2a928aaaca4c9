import math

import numpy as np
import pytest
from paint_helpers import DOWN, centered_plate, pose, raster, static, straight_pass

import autoseg_sim
from autoseg_sim.errors import InputError
from autoseg_sim.geometry.primitives import cylinder, torus
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.deposition import (DepositionSolver, Exposures, deposit, exposure_steps, film_integral_m3,
                                          thickness_arrays)
from autoseg_sim.paint.spray_profiles import SprayConfig
from autoseg_sim.paint.uniform_spacing import uniform_spacing
from autoseg_sim.trajectory import Trajectory


def test_public_entry_point():
    assert autoseg_sim.deposit is deposit


def test_straight_pass_matches_the_gaussian_collapse():
    cfg = SprayConfig(profile="gaussian", gaussian_sigma_fraction=0.25)  # cut-off at 4 sigma
    p = cfg.make_profile()
    sigma, qmax, v = p.sigma_m, p.peak_rate_m_s, 0.8
    s = centered_plate(0.6, 0.4, 0.01)
    res = deposit(s, straight_pass([-0.5, 0, cfg.standoff_m], [0.5, 0, cfg.standoff_m], v), cfg)
    V = s.vertices
    mid = np.abs(V[:, 0]) < 0.1  # away from the ends of the pass
    x = V[:, 1]
    analytic = math.sqrt(2 * math.pi) * sigma * qmax / v * np.exp(-x ** 2 / (2 * sigma ** 2)) * 1e6
    near = mid & (np.abs(x) <= 2.5 * sigma)
    assert np.max(np.abs(res.thickness_um[near] / analytic[near] - 1)) < 0.01
    # and the exact collapse of the truncated profile everywhere across the pass
    exact = p.line_integral_m2_s(x) / v * 1e6
    assert np.max(np.abs(res.thickness_um[mid] - exact[mid])) < 1e-3 * exact.max()
    assert np.all(res.thickness_um[mid & (np.abs(x) > cfg.pattern_radius_m + 1e-9)] == 0)


@pytest.mark.parametrize("profile", ["ring", "gaussian"])
def test_parallel_passes_at_the_uniform_spacing_are_uniform(profile):
    cfg = SprayConfig(profile=profile)
    target = 45.0
    u = uniform_spacing(cfg, target)
    R = cfg.pattern_radius_m
    s = centered_plate(0.8, 0.8, 0.01, seed=4)
    k = int(math.ceil((0.4 + R) / u.spacing_m))
    ys = np.arange(-k, k + 1) * u.spacing_m
    traj = raster(ys, -0.4 - R, 0.4 + R, cfg.standoff_m, u.speed_m_s)
    res = deposit(s, traj, cfg)
    inner = np.all(np.abs(s.vertices[:, :2]) <= 0.4 - R - 0.02, axis=1)
    t = res.thickness_um[inner]
    assert t.std() / t.mean() < 0.01
    assert t.mean() == pytest.approx(target, rel=0.01)
    # the turns do not spray: nothing outside the pattern reach of the passes
    assert res.spray_time_s == pytest.approx(len(ys) * (0.8 + 2 * R) / u.speed_m_s, rel=1e-9)


def test_moving_the_bell_twice_as_far_quarters_the_peak_rate():
    cfg = SprayConfig(profile="gaussian")
    s = centered_plate(1.2, 1.2, 0.02, jitter=0.0)
    centre = int(np.argmin(np.linalg.norm(s.vertices, axis=1)))
    near = deposit(s, static([0, 0, cfg.standoff_m], 1.0), cfg).thickness_um[centre]
    far = deposit(s, static([0, 0, 2 * cfg.standoff_m], 1.0), cfg).thickness_um[centre]
    assert near == pytest.approx(cfg.make_profile().peak_rate_m_s * 1e6, rel=1e-12)
    assert far == pytest.approx(near / 4, rel=1e-9)


def _two_plates():
    front = centered_plate(0.5, 0.5, 0.02, z=0.0, seed=1)
    back = centered_plate(0.3, 0.3, 0.02, z=-0.05, seed=2)
    V = np.r_[front.vertices, back.vertices]
    F = np.r_[front.faces, back.faces + front.n_vertices]
    return Surface(V, F), front.n_vertices, front.n_faces


def test_a_plate_behind_another_gets_no_paint():
    cfg = SprayConfig()
    s, nv, nf = _two_plates()
    traj = straight_pass([-0.3, 0, cfg.standoff_m], [0.3, 0, cfg.standoff_m], 1.0)
    res = deposit(s, traj, cfg)
    assert res.thickness_um[:nv].max() > 1.0
    assert np.all(res.thickness_um[nv:] == 0)
    # without occlusion the back plate would be painted: the test can fail
    bare = deposit(s, traj, cfg, occlusion=False)
    assert bare.thickness_um[nv:].max() > 1.0
    assert np.array_equal(bare.thickness_um[:nv], res.thickness_um[:nv])


def test_a_surface_facing_away_gets_none():
    cfg = SprayConfig()
    s = centered_plate(0.5, 0.5, 0.02, flip=True)
    res = deposit(s, straight_pass([-0.3, 0, cfg.standoff_m], [0.3, 0, cfg.standoff_m], 1.0), cfg)
    assert np.all(res.thickness_um == 0)
    assert res.transfer_efficiency == 0 and res.backside_fraction > 0.5


def test_mass_balance_static_bell_over_a_small_plate():
    cfg = SprayConfig()
    p = cfg.make_profile()
    half = 0.06  # plate smaller than the pattern (radius 0.15)
    s = centered_plate(2 * half, 2 * half, 0.004)
    solver = DepositionSolver(s, cfg, te_rays=(64, 128))
    res = solver.deposit(static([0, 0, cfg.standoff_m], 2.0))
    # analytic share of the flux on the square (the plate is the reference plane)
    g, w = np.polynomial.legendre.leggauss(400)
    X, Y = np.meshgrid(g * half, g * half)
    W = np.outer(w, w) * half * half
    share = float(np.sum(W * p.rate_m_s(np.hypot(X, Y)))) / cfg.flux_m3_s
    assert 0.2 < share < 0.6
    assert res.transfer_efficiency == pytest.approx(share, rel=5e-3)
    assert res.sprayed_volume_m3 == pytest.approx(cfg.flow_rate_m3_s * 2.0)
    assert res.deposited_volume_m3 == pytest.approx(res.sprayed_volume_m3 * cfg.solids_fraction
                                                    * res.transfer_efficiency, rel=0.01)


def test_mass_balance_on_a_tilted_plate_and_a_cylinder():
    cfg = SprayConfig()
    # tilted plate at another distance than the standoff: the projection Jacobian matters
    plate = centered_plate(0.25, 0.25, 0.005)
    c, s_ = math.cos(0.5), math.sin(0.5)
    tilt = np.array([[1, 0, 0, 0], [0, c, -s_, 0], [0, s_, c, -0.07], [0, 0, 0, 1.0]])
    plate = plate.transformed(tilt)
    res = deposit(plate, straight_pass([-0.25, 0, cfg.standoff_m], [0.25, 0, cfg.standoff_m], 1.0), cfg,
                  te_rays=(32, 128))
    assert 0.2 < res.transfer_efficiency < 0.8
    assert res.deposited_volume_m3 == pytest.approx(
        res.sprayed_volume_m3 * cfg.solids_fraction * res.transfer_efficiency, rel=0.01)
    # a cylinder panel (radius 0.25, a quarter turn) with its axis along x and its middle facing +z
    V, F = cylinder(0.25, 0.5, 0.006, angle=math.pi / 2)
    q = -math.pi / 4
    Rz = np.array([[math.cos(q), -math.sin(q), 0, 0], [math.sin(q), math.cos(q), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    swap = np.array([[0, 0, 1, -0.25], [0, -1, 0, 0], [1, 0, 0, -0.25], [0, 0, 0, 1.0]])
    cyl = Surface(V, F).transformed(swap @ Rz)
    assert cyl.vertex_normals[np.argmax(cyl.vertices[:, 2]), 2] > 0.99
    top = cyl.vertices[:, 2].max()
    res = deposit(cyl, straight_pass([-0.3, 0, top + cfg.standoff_m], [0.3, 0, top + cfg.standoff_m], 0.8), cfg,
                  te_rays=(32, 128))
    assert 0.3 < res.transfer_efficiency < 0.95
    assert res.deposited_volume_m3 == pytest.approx(
        res.sprayed_volume_m3 * cfg.solids_fraction * res.transfer_efficiency, rel=0.01)


def test_culled_evaluation_equals_dense_evaluation():
    cfg = SprayConfig()
    V, F = torus(0.4, 0.15, 0.025, jitter=0.2, seed=3)
    s = Surface(V, F)
    # a pass diagonally across the torus, tilted
    a = np.array([-0.7, -0.3, 0.3])
    b = np.array([0.7, 0.4, 0.3])
    tilt = math.radians(25)
    rot = DOWN @ np.array([[1, 0, 0, 0], [0, math.cos(tilt), -math.sin(tilt), 0],
                           [0, math.sin(tilt), math.cos(tilt), 0], [0, 0, 0, 1.0]])
    across = Trajectory.from_arrays([0.0, 1.0, 2.0], [pose(a, rot), pose(0.5 * (a + b), DOWN), pose(b, rot)],
                                    [True, True, True])
    # a pass beside the torus spraying towards its centre (-x): the near tube hides the inner wall
    # of the far side, which faces the bell
    side = np.array([[0, 0, -1.0, 0], [0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]])
    beside = Trajectory.from_arrays([0.0, 1.0], [pose([0.8, -0.2, 0.05], side), pose([0.8, 0.2, 0.05], side)],
                                    [True, True])
    solver = DepositionSolver(s, cfg, cluster_size_m=0.04, max_pairs=20_000)
    bare_solver = DepositionSolver(s, cfg, occlusion=False, cluster_size_m=0.04, max_pairs=20_000)
    for traj in (across, beside):
        culled = solver.deposit(traj)
        dense = solver.deposit(traj, dense=True)
        assert culled.thickness_um.max() > 1
        scale = dense.thickness_um.max()
        assert np.max(np.abs(culled.thickness_um - dense.thickness_um)) <= 1e-9 * scale
        assert culled.vertex_samples < 0.5 * dense.vertex_samples
        assert culled.occlusion_rays == dense.occlusion_rays
    # beside the torus, occlusion hides vertices that face the bell, all of them behind the inner
    # equator of the near tube (x = R - r = 0.25)
    bare = bare_solver.deposit(beside)
    hidden = bare.thickness_um > culled.thickness_um + 1e-3 * scale
    assert np.count_nonzero(hidden) > 20
    assert np.all(s.vertices[hidden, 0] < 0.25)


def test_sub_steps_follow_a_tenth_of_the_pattern_radius():
    cfg = SprayConfig(pattern_radius_m=0.1)
    traj = straight_pass([0, 0, 0.2], [1.0, 0, 0.2], 0.5)
    ex = exposure_steps(traj, cfg)
    assert len(ex) == 100
    step = np.diff(ex.bell_positions[:, 0])
    assert np.allclose(step, 0.01) and ex.bell_positions[0, 0] == pytest.approx(0.005)
    assert ex.dt_s.sum() == pytest.approx(2.0)
    assert len(exposure_steps(traj, cfg, max_step_fraction=0.05)) == 200
    # a rotation in place is sub-stepped by the sweep of the pattern centre
    R = np.array([[1, 0, 0], [0, math.cos(0.5), -math.sin(0.5)], [0, math.sin(0.5), math.cos(0.5)]])
    T2 = np.eye(4)
    T2[:3, :3] = R @ DOWN[:3, :3]
    T1 = np.eye(4)
    T1[:3, :3] = DOWN[:3, :3]
    turn = Trajectory.from_arrays([0, 1], [T1, T2], [True, True])
    assert len(exposure_steps(turn, cfg)) == math.ceil(cfg.standoff_m * 0.5 / 0.01)


def test_spray_off_segments_deposit_nothing():
    cfg = SprayConfig()
    s = centered_plate(0.5, 0.5, 0.02)
    P = [pose([-0.3, 0, 0.2]), pose([0.0, 0, 0.2]), pose([0.3, 0, 0.2])]
    off = Trajectory.from_arrays([0, 1, 2], P, [True, False, True])
    res = deposit(s, off, cfg)
    assert res.n_steps == 0 and np.all(res.thickness_um == 0) and res.sprayed_volume_m3 == 0
    half = deposit(s, Trajectory.from_arrays([0, 1, 2], P, [True, True, False]), cfg)
    assert half.spray_time_s == pytest.approx(1.0)
    assert half.thickness_um[s.vertices[:, 0] > 0.16].max() == 0


def test_face_mask_and_thickness_arrays():
    cfg = SprayConfig()
    s, nv, nf = _two_plates()
    mask = np.zeros(s.n_faces, bool)
    mask[:nf // 2] = True
    traj = straight_pass([-0.3, 0, 0.2], [0.3, 0, 0.2], 1.0)
    full = deposit(s, traj, cfg)
    part = deposit(s, traj, cfg, face_mask=mask)
    assert np.array_equal(full.thickness_um, part.thickness_um)
    assert part.deposited_volume_m3 < full.deposited_volume_m3
    assert part.transfer_efficiency < full.transfer_efficiency
    assert part.deposited_volume_m3 == pytest.approx(film_integral_m3(s, part.thickness_um * 1e-6, mask))
    arr = thickness_arrays(s, part, face_mask=mask, cell_labels=np.zeros(s.n_faces, np.int64))
    assert arr["thickness_um"].shape == (s.n_vertices,)
    assert arr["face_thickness_um"].shape == (s.n_faces,)
    assert arr["paint_target"].dtype == bool and arr["paint_target"].sum() == mask.sum()
    assert arr["vertex_area_m2"].sum() == pytest.approx(s.area)
    d = part.to_dict()
    assert "thickness_um" not in d and d["transfer_efficiency"] == part.transfer_efficiency


def test_bad_input():
    cfg = SprayConfig()
    s = centered_plate(0.2, 0.2, 0.05)
    traj = static([0, 0, 0.2], 1.0)
    with pytest.raises(InputError, match="face_mask"):
        deposit(s, traj, cfg, face_mask=np.ones(3, bool))
    with pytest.raises(InputError, match="SprayConfig"):
        deposit(s, traj, {"profile": "ring"})
    with pytest.raises(InputError, match="Trajectory"):
        DepositionSolver(s, cfg).deposit("trajectory.npz")
    with pytest.raises(InputError, match="max_step_fraction"):
        deposit(s, traj, cfg, max_step_fraction=0)
    with pytest.raises(InputError, match="durations"):
        Exposures.from_poses(np.eye(4)[None], [-1.0])


def test_film_keyframes_are_running_sums_ending_at_the_final_film():
    import numpy as np

    from autoseg_sim.geometry import primitives as P
    from autoseg_sim.geometry.surface import Surface
    from autoseg_sim.paint.deposition import DepositionSolver
    from autoseg_sim.paint.spray_profiles import SprayConfig
    from autoseg_sim.trajectory import Trajectory

    s = Surface(*P.plane(1.0, 0.6, 0.02))
    n = 21
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = np.diag([1.0, -1.0, -1.0])  # spray axis -z, facing the plane
    T[:, 0, 3] = np.linspace(0.0, 1.0, n)
    T[:, 1, 3] = 0.3
    T[:, 2, 3] = 0.2
    traj = Trajectory(np.linspace(0.0, 1.0, n), T, np.ones(n, bool))
    solver = DepositionSolver(s, SprayConfig(), occlusion=False)
    res = solver.deposit(traj, keyframe_time_s=[0.25, 0.5, 1.0])
    kf = res.keyframe_thickness_um
    assert kf.shape == (3, s.n_vertices)
    assert np.all(np.diff(kf, axis=0) >= -1e-6)  # the film only grows
    np.testing.assert_allclose(kf[-1], res.thickness_um, rtol=1e-6, atol=1e-6)
    # the first quarter of a pass along x paints the first quarter of the plate most
    x = s.vertices[:, 0]
    assert kf[0][x < 0.2].sum() > kf[0][x > 0.6].sum()
    plain = solver.deposit(traj)
    np.testing.assert_allclose(plain.thickness_um, res.thickness_um, rtol=1e-12)


def test_flow_scale_scales_the_film_and_the_sprayed_volume():
    # a pass run at half the speed with half the flow (a brush change) lays the same film
    cfg = SprayConfig()
    s = centered_plate(0.6, 0.4, 0.02)
    z = cfg.standoff_m
    fast = deposit(s, straight_pass([-0.5, 0, z], [0.5, 0, z], 1.0), cfg)
    slow = straight_pass([-0.5, 0, z], [0.5, 0, z], 0.5)
    slow_half = Trajectory.from_arrays(slow.time_s, slow.world_from_tool, slow.spray_on, flow_scale=[0.5, 0.5])
    res = deposit(s, slow_half, cfg)
    assert np.allclose(res.thickness_um, fast.thickness_um, rtol=1e-9, atol=1e-12)
    assert res.spray_time_s == pytest.approx(2 * fast.spray_time_s)
    assert res.sprayed_volume_m3 == pytest.approx(fast.sprayed_volume_m3, rel=1e-12)
    assert res.transfer_efficiency == pytest.approx(fast.transfer_efficiency, abs=0.02)
    # mass balance holds with the scaled flow
    assert res.deposited_volume_m3 == pytest.approx(res.solids_volume_m3 * res.film_transfer_efficiency, rel=1e-9)
