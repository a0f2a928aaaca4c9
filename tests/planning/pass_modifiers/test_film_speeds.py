"""Film speeds (``[plan] pass_speed = "film"``): the QP lowers the objective, holds the speed range and
the acceleration limit, leaves a uniform film alone, keeps the mass balance, and reports what no pass reaches."""
import numpy as np
import pytest

from autoseg_sim.geometry.primitives import plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.deposition import deposit
from autoseg_sim.paint.spray_profiles import SprayConfig
from autoseg_sim.planning.offset_passes import PassExtractor
from autoseg_sim.planning.pass_modifiers import PassContext
from autoseg_sim.planning.pass_modifiers.film_speeds import FilmSpeeds, dwell_basis
from autoseg_sim.planning.plan import PlanConfig, plan


def _speeds_and_accelerations(traj):
    """Bell speed of every sprayed segment and the tangential acceleration between consecutive sprayed
    segments of the same pass (from the timed trajectory)."""
    P = traj.world_from_tool[:, :3, 3]
    L = np.linalg.norm(np.diff(P, axis=0), axis=1)
    dt = np.diff(traj.time_s)
    on = traj.segment_spray & (dt > 0) & (L > 1e-9)
    v = np.where(on, L / np.where(dt > 0, dt, 1.0), 0.0)
    same = on[:-1] & on[1:] & (traj.pass_id[1:-1] == traj.pass_id[:-2]) & (traj.pass_id[1:-1] == traj.pass_id[2:])
    ds = 0.5 * (L[:-1] + L[1:])
    a = np.abs(v[1:] ** 2 - v[:-1] ** 2) / (2 * np.maximum(ds, 1e-12))
    return v[on], a[same]


@pytest.fixture(scope="module")
def plate_plans():
    """A 1.2 x 0.8 m plate, raster passes, once with the area speeds and once with the film speeds."""
    s = Surface(*plane(1.2, 0.8, edge_length=0.02))
    out = {}
    for mode in ("area", "film"):
        out[mode] = plan(s, None, PlanConfig(planner="raster", pass_speed=mode))
    return s, out


def test_the_optimisation_lowers_the_objective_and_the_film_deviation(plate_plans):
    s, plans = plate_plans
    r = plans["film"].modifiers["film_speeds"]
    assert r["optimised"] and r["status"].startswith("solved")
    assert r["objective_after"] < 0.5 * r["objective_before"]
    assert r["model_in_spec_after"] > r["model_in_spec_before"]
    films = {m: deposit(s, p.trajectory, occlusion=False).thickness_um[s.faces].mean(axis=1) for m, p in plans.items()}
    w = s.face_areas

    def dev(t):
        return float(np.sqrt(np.sum(w * (t / 40.0 - 1) ** 2) / w.sum()))

    assert dev(films["film"]) < 0.7 * dev(films["area"])


def test_the_speeds_stay_in_the_range_and_under_the_acceleration_limit(plate_plans):
    _, plans = plate_plans
    traj = plans["film"].trajectory
    v, a = _speeds_and_accelerations(traj)
    cfg = PlanConfig()
    assert v.min() >= cfg.min_speed_m_s * (1 - 1e-6) and v.max() <= cfg.max_speed_m_s * (1 + 1e-6)
    assert np.ptp(v) > 0.05          # the speeds really vary along the passes
    r = plans["film"].modifiers["film_speeds"]
    assert r["max_tangential_acceleration_m_s2"] <= cfg.max_tcp_acceleration_m_s2 * 1.001
    # the trajectory's own accelerations along passes (the plate is flat: no speed ratio of the path)
    assert np.percentile(a, 99.5) <= cfg.max_tcp_acceleration_m_s2 * 1.05, np.percentile(a, [50, 99, 100])


def test_no_pass_sprays_above_the_nominal_flow():
    """The free edges lower the flows of the passes along the long edges of a plate and the film speeds
    give some flow back (film_max_flow_fraction = 1): nowhere above the nominal flow, also at the points
    where a pass's own flow changes (the raise is capped per coefficient from its poses' mean flows)."""
    from autoseg_sim.planning.path_stage import single_cell_segmentation

    V, F = plane(0.9, 0.6, edge_length=0.02)
    s = Surface(V, F)
    r = plan(s, single_cell_segmentation(s, height=V[:, 1]), PlanConfig())
    assert r.modifiers["film_speeds"]["flow_raised_length_m"] > 0
    flows = np.concatenate([p.flow for p in r.passes if p.flow is not None])
    assert flows.min() < 0.95 and flows.max() <= 1.0 + 1e-12
    assert r.trajectory.flow_scale.max() <= 1.0 + 1e-12


def test_a_uniform_film_is_left_unchanged():
    """Parallel passes at the uniform spacing over a 2.4 x 2.4 m plane, paint target the middle 1.2 x 1.2 m:
    the film there is already uniform, so the speeds stay put and the film moves by under 1 %."""
    s = Surface(*plane(2.4, 2.4, edge_length=0.03))
    C = s.face_centroids
    mid = (np.abs(C[:, 0] - 1.2) < 0.6) & (np.abs(C[:, 1] - 1.2) < 0.6)
    spacing = 0.0755470251762
    levels = np.arange(spacing / 2, 2.4, spacing)
    ps = [p.with_cell(0) for p in PassExtractor(s, 0.015).passes(s.vertices[:, 1], levels)]
    fs = FilmSpeeds(target_m=40e-6, tolerance=0.1, speed_m_s=0.745, min_speed_m_s=0.6, max_speed_m_s=1.5,
                    knot_m=spacing, max_acceleration_m_s2=2.0, sample_m=0.015, standoff_m=0.2)
    ctx = PassContext(s, s, np.zeros(s.n_faces, np.int64), {}, SprayConfig(), target_faces=mid)
    out = fs.modify(ps, ctx)
    scale = np.concatenate([p.speed_scale for p in out])
    on = np.concatenate([(np.abs(p.points[:, 0] - 1.2) < 0.4) & (np.abs(p.points[:, 1] - 1.2) < 0.4) for p in out])
    # the speeds only flatten the ripple of the spray pattern's own overlap (a few tenths of a per cent)
    assert np.abs(scale[on] - 1).max() < 0.02
    # the whole plane planned: its edges are free edges both plans paint past; 60 cm inside them the
    # film of the area speeds is already uniform and the film speeds leave it so
    r0 = plan(s, None, PlanConfig(planner="raster", pass_speed="area", spacing_m=spacing))
    r1 = plan(s, None, PlanConfig(planner="raster", pass_speed="film", spacing_m=spacing))
    t0 = deposit(s, r0.trajectory, occlusion=False).thickness_um[s.faces].mean(axis=1)
    t1 = deposit(s, r1.trajectory, occlusion=False).thickness_um[s.faces].mean(axis=1)
    inner = (np.abs(C[:, 0] - 1.2) < 0.6) & (np.abs(C[:, 1] - 1.2) < 0.6)
    assert np.abs(t0[inner] / 40.0 - 1).max() < 0.02           # uniform before
    assert np.abs(t1[inner] / t0[inner] - 1).max() < 0.01


def test_the_mass_balance_holds_with_film_speeds_and_flows(plate_plans):
    s, plans = plate_plans
    traj = plans["film"].trajectory
    assert np.ptp(traj.flow_scale[traj.spray_on]) > 0 or np.ptp(np.diff(traj.time_s)) > 0
    res = deposit(s, traj, SprayConfig(), te_rays=(32, 128))
    assert res.deposited_volume_m3 == pytest.approx(
        res.sprayed_volume_m3 * SprayConfig().solids_fraction * res.transfer_efficiency, rel=0.01)


def test_a_region_no_pass_can_reach_is_reported_and_the_plan_succeeds():
    """A 1.0 x 0.6 m floor with an opaque roof 3 cm above its middle third (the roof is not paint target):
    the floor under the roof cannot be painted; the record names the area, the rest is optimised."""
    V, F = plane(1.0, 0.6, edge_length=0.02)
    Vr, Fr = plane(0.34, 0.6, edge_length=0.02)
    roof_z = 0.03
    Vr = Vr + [0.33, 0.0, roof_z]
    s = Surface(np.r_[V, Vr], np.r_[F, Fr + len(V)])
    floor = np.r_[np.ones(len(F), bool), np.zeros(len(Fr), bool)]
    r = plan(s, None, PlanConfig(planner="raster"), target_faces=floor)
    rec = r.modifiers["film_speeds"]
    hidden = 0.34 * 0.6
    assert 0.5 * hidden < rec["unreachable_area_m2"] < 1.3 * hidden, rec["unreachable_area_m2"]
    assert rec["unreachable"] and rec["unreachable"][0]["area_m2"] > 0
    assert rec["rms_after"] < rec["rms_before"]


def test_the_dwell_basis_is_a_partition_of_unity_with_bounded_slope():
    rng = np.random.default_rng(3)
    s = np.sort(rng.uniform(0, 1.3, 200))
    c, w, n = dwell_basis(s, 1.3, 0.1)
    assert n == 15 and c.min() >= 0 and c.max() < n
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    x = rng.uniform(0.5, 1.5, n)
    f = np.einsum("kj,kj->k", w, x[c])
    slope = np.abs(np.diff(f) / np.maximum(np.diff(s), 1e-12))
    assert slope[np.diff(s) > 1e-6].max() <= np.abs(np.diff(x)).max() / 0.1 * (1 + 1e-6)


def test_the_linking_paints_each_segment_at_its_film_speed():
    """With the bell's speed as the reference, every sprayed segment runs at the nominal speed times the
    pass's area factor times its film speed scale (the harmonic mean of its ends)."""
    s = Surface(*plane(0.8, 0.5, edge_length=0.02))
    r = plan(s, None, PlanConfig(planner="raster", speed_reference="tool"))
    tr = r.trajectory
    v = tr.segment_lengths_m / np.diff(tr.time_s)
    v0 = r.parameters["speed_m_s"]
    checked = 0
    for k, p in enumerate(r.passes):
        idx = np.flatnonzero((tr.pass_id[:-1] == k) & (tr.pass_id[1:] == k) & tr.segment_spray)
        want = v0 * p.speed_factor * p.segment_speed_scale()
        assert len(idx) == len(want)
        np.testing.assert_allclose(v[idx], want, rtol=1e-9)
        checked += len(idx)
    assert checked > 100 and any(np.ptp(p.speed_scale) > 0.01 for p in r.passes)


@pytest.mark.parametrize("max_flow", [1.0, 0.7])
def test_the_flow_rises_back_where_the_slowest_speed_lays_too_little(max_flow):
    """Parallel passes whose flow was lowered to 0.7 (as the free-edge treatment does next to an edge):
    at the slowest speed, 0.6 m/s against the nominal 0.745, they lay 0.7 x 0.745 / 0.6 = 87 % of the
    target, out of spec.  With ``max_flow_fraction`` 1 the flow rises (never above the nominal) and the
    film reaches the target; with 0.7 it cannot rise and the film stays at 87 %."""
    from dataclasses import replace

    s = Surface(*plane(1.6, 1.6, edge_length=0.04))
    C = s.face_centroids
    mid = (np.abs(C[:, 0] - 0.8) < 0.3) & (np.abs(C[:, 1] - 0.8) < 0.3)
    spacing = 0.0755470251762
    levels = np.arange(spacing / 2, 1.6, spacing)
    ps = [replace(p.with_cell(0), flow=np.full(len(p.points), 0.7))
          for p in PassExtractor(s, 0.015).passes(s.vertices[:, 1], levels)]
    fs = FilmSpeeds(target_m=40e-6, tolerance=0.1, speed_m_s=0.745, min_speed_m_s=0.6, max_speed_m_s=1.5,
                    knot_m=spacing, max_acceleration_m_s2=2.0, sample_m=0.02, standoff_m=0.2,
                    max_flow_fraction=max_flow)
    ctx = PassContext(s, s, np.zeros(s.n_faces, np.int64), {}, SprayConfig(), target_faces=mid)
    out = fs.modify(ps, ctx)
    r = ctx.report["film_speeds"]
    flows = np.concatenate([p.flow for p in out])
    assert flows.max() <= max_flow + 1e-9
    speeds = np.concatenate([0.745 * p.speed_scale for p in out])
    assert speeds.min() >= 0.6 * (1 - 1e-6)
    if max_flow == 1.0:
        assert flows.max() > 0.8 and r["flow_raised_length_m"] > 0
        assert r["rms_after"] < 0.03 and r["model_in_spec_after"] > 0.99
    else:
        assert r["flow_raised_length_m"] == 0.0
        assert r["rms_after"] > 0.1 and r["model_in_spec_after"] < 0.01
