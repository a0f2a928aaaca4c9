#!/usr/bin/env python3
"""Benchmark the film build: culled (cone index + occlusion) against the dense model.

On the ``focus`` scene at about 200k vertices (``--resolution`` is the
target edge length in metres) over a full trajectory, it measures

* the culled film build with occlusion over the whole trajectory:
  vertex-samples per second, where a vertex-sample is one (step, vertex)
  pair of the model (``n_vertices x n_steps``, what a dense evaluation
  computes), and the candidate pairs the cone index actually evaluated;
* the same model evaluated densely (every vertex at every step, plain
  numpy, occlusion rays for the vertices it paints) side by side on a
  shorter stretch of the same trajectory: both timings, the speed-up and
  the largest difference relative to the largest film (must be <= 1e-9).

The surface is ``autoseg_sim.scenes.registry.scene("focus", resolution=R)``
when the registry exists, else the ``focus`` generator module, else a torus
of car-like size (recorded in the JSON).  The trajectory is ``--trajectory``
when given, else one planned by ``autoseg_sim.planning.plan`` when it
exists (on a coarse mesh of the same body, ``--plan-resolution``, since
segmenting the fine mesh would dominate the run), else a back-and-forth
sweep generated here
(passes along the body over the top and both sides, following the surface
at the standoff by ray casting), labelled as such.

On the same stretch it times the PyBullet way of building a film
(``autoseg_sim.sim.raytest_film.RaytestFilm``: one ``rayTestBatch`` ray per
step and vertex the spray reaches, as the PyBullet spray-painting simulators
do) and records its seconds, rays cast, rays and vertex-samples per second,
the speed-up of the culled build over it and the largest film difference
relative to the largest film.  It is cast in chunks of steps; when it has
taken more than ``--pybullet-budget-s`` it stops, and the comparison is made
on the sub-stretch of the steps done (``pybullet.sub_stretch`` in the JSON),
the culled build timed again on exactly those steps.

It also times ``paint_target(surface, "visible")`` on the same surface.

Exit codes: 0 written, 2 bad arguments.

Usage: scripts/bench_deposition.py [--out bench_out/deposition.json] [--trajectory FILE]
                                   [--resolution R] [--plan-resolution R] [--sweep] [--stretch-steps N]
                                   [--pybullet-budget-s S] [--pybullet-threads T]
"""
from __future__ import annotations

import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _script_cli import int_at_least, parser_from_doc, positive_length, positive_number  # noqa: E402 (scripts/ is on sys.path)

from autoseg_sim.atomic_io import write_json  # noqa: E402
from autoseg_sim.geometry.surface import Surface  # noqa: E402
from autoseg_sim.paint.deposition import DepositionSolver, exposure_steps  # noqa: E402
from autoseg_sim.paint.raycast import RayCaster  # noqa: E402
from autoseg_sim.paint.spray_profiles import SprayConfig  # noqa: E402
from autoseg_sim.paint.uniform_spacing import uniform_spacing  # noqa: E402
from autoseg_sim.trajectory import Trajectory  # noqa: E402

DEFAULT_RESOLUTION = 0.0084  # edge length giving about 200k vertices on focus


def load_surface(resolution: float) -> tuple[Surface, str]:
    try:
        from autoseg_sim.scenes.registry import scene

        sc = scene("focus", resolution=resolution)
        surf = getattr(sc, "surface", sc)
        if isinstance(surf, Surface):
            return surf, f"autoseg_sim.scenes.registry.scene('focus', resolution={resolution})"
    except ImportError:
        pass
    try:
        from autoseg_sim.scenes.focus import focus

        V, F, _ = focus(edge_length=resolution)
        return Surface(V, F, name="focus"), f"autoseg_sim.scenes.focus.focus(edge_length={resolution})"
    except ImportError:
        pass
    from autoseg_sim.geometry.primitives import torus

    V, F = torus(1.6, 0.55, resolution * 1.6)
    return Surface(V, F, name="torus"), f"torus R=1.6 m, r=0.55 m, edge {resolution * 1.6:.4f} m (focus scene missing)"


def _frame(z_axis: np.ndarray, x_hint: np.ndarray) -> np.ndarray:
    z = z_axis / np.linalg.norm(z_axis)
    x = x_hint - (x_hint @ z) * z
    x /= np.linalg.norm(x)
    R = np.eye(3)
    R[:, 0], R[:, 1], R[:, 2] = x, np.cross(z, x), z
    return R


def sweep_trajectory(surface: Surface, spray: SprayConfig, speed: float, spacing: float,
                     sample_m: float = 0.02) -> Trajectory:
    """Back-and-forth passes along x over the top (axis -z) and both sides (axis -+y).

    Each pass samples the line every ``sample_m``, finds the surface under it
    by ray casting and puts the bell at the standoff along the ray; samples
    whose ray misses the body are air (spray off).
    """
    caster = RayCaster(surface)
    lo, hi = surface.bounds
    margin = spray.pattern_radius_m
    xs = np.arange(lo[0] - margin, hi[0] + margin + 1e-9, sample_m)
    lines = []  # (origins (k,3), direction (3,), x hint)
    for y in np.arange(lo[1] + 0.5 * spacing, hi[1], spacing):
        lines.append((np.c_[xs, np.full_like(xs, y), np.full_like(xs, hi[2] + 1.0)], np.array([0, 0, -1.0])))
    for side in (-1.0, 1.0):
        for z in np.arange(lo[2] + 0.5 * spacing, hi[2] - 0.2, spacing):
            y0 = (hi[1] + 1.0) if side > 0 else (lo[1] - 1.0)
            lines.append((np.c_[xs, np.full_like(xs, y0), np.full_like(xs, z)], np.array([0, -side, 0.0])))
    times, poses, on, cells, passes = [], [], [], [], []
    t = 0.0
    last = None
    for k, (orig, d) in enumerate(lines):
        if k % 2:
            orig = orig[::-1]
        th, _ = caster.first_hit(orig, np.broadcast_to(d, orig.shape))
        hit = np.isfinite(th)
        if not hit.any():
            continue
        reach = np.where(hit, th, np.median(th[hit]))  # air samples: at the pass's typical distance
        bell = orig + d * (reach[:, None] - spray.standoff_m)
        R = _frame(d, np.array([1.0, 0, 0]) if abs(d[0]) < 0.9 else np.array([0, 1.0, 0]))
        for j in range(len(bell)):
            if last is not None:
                t += max(np.linalg.norm(bell[j] - last), 1e-4) / speed
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, bell[j]
            times.append(t)
            poses.append(T)
            on.append(bool(hit[j]))
            cells.append(0)
            passes.append(k)
            last = bell[j]
        # air move to the next pass: one off waypoint
        t += 0.5
        T = poses[-1].copy()
        times.append(t)
        poses.append(T)
        on.append(False)
        cells.append(-1)
        passes.append(-1)
    return Trajectory.from_arrays(times, poses, on, cells, passes)


def get_trajectory(args, surface: Surface, spray: SprayConfig) -> tuple[Trajectory, str]:
    if args.trajectory:
        return Trajectory.load(args.trajectory), f"file {args.trajectory}"
    note = "autoseg_sim.planning.plan not available"
    plan = None
    if args.sweep:
        note = "--sweep given"
    else:
        try:
            from autoseg_sim.planning.plan import plan
        except ImportError:
            pass
    if plan is not None:
        # segmenting the fine mesh would dominate the run: plan on a coarse mesh of the same body
        coarse, src = load_surface(args.plan_resolution)
        try:
            traj = plan(coarse, spray_config=spray).trajectory
            return traj, f"planned by autoseg_sim.planning.plan on {src} ({coarse.n_vertices} vertices)"
        except Exception as exc:  # the planner is another module's; fall back to the sweep
            note = f"autoseg_sim.planning.plan failed: {type(exc).__name__}: {exc}"[:300]
    u = uniform_spacing(spray, 45.0)
    traj = sweep_trajectory(surface, spray, u.speed_m_s, u.spacing_m)
    return traj, (f"generated back-and-forth sweep (bench script; top and sides, spacing {u.spacing_m:.4f} m, "
                  f"speed {u.speed_m_s:.3f} m/s); {note}")


def _g(x) -> str:
    return "n/a" if x is None else f"{x:.3g}"


def pybullet_film(surface: Surface, spray: SprayConfig, part, culled_film_m, culled_time_s: float, culled_rays: int,
                  solver: DepositionSolver, solver_setup_s: float, budget_s: float, threads: int,
                  chunk: int = 10) -> dict:
    """Time the PyBullet way (``RaytestFilm``) on the exposures ``part``, in chunks of ``chunk`` steps,
    stopping after ``budget_s``; compare it with the culled build on the steps done.  The speed-up
    compares the film builds; ``speedup_with_setup`` adds each one's set-up (PyBullet client and body,
    ``DepositionSolver``)."""
    from autoseg_sim.sim.collisions import MAX_IN_MEMORY_VERTICES
    from autoseg_sim.sim.raytest_film import RaytestFilm

    t0 = time.perf_counter()
    rt = RaytestFilm(surface, spray, tolerance_m=solver.occlusion_gap_m, num_threads=threads)
    t_setup = time.perf_counter() - t0
    try:
        film = np.zeros(surface.n_vertices)
        done = 0
        t0 = time.perf_counter()
        while done < len(part):
            b = min(done + chunk, len(part))
            film += rt.film_m(part.slice(done, b))
            done = b
            if time.perf_counter() - t0 > budget_s:
                break
        t_pb = time.perf_counter() - t0
        rays, ray_s = rt.rays_cast, rt.ray_seconds
    finally:
        rt.close()
    sub = done < len(part)
    if sub:  # the culled build again, on exactly the steps done
        t0 = time.perf_counter()
        culled_film_m, _, culled_rays = solver.film_m(part.slice(0, done))
        culled_time_s = time.perf_counter() - t0
    scale = float(np.abs(culled_film_m).max())
    diff = np.abs(film - culled_film_m)
    n = surface.n_vertices
    return {
        "method": ("autoseg_sim.sim.raytest_film.RaytestFilm: per step the rate on every vertex (numpy), "
                   "one rayTestBatch ray bell -> vertex for each vertex with a positive rate"),
        "steps": done,
        "sub_stretch": sub,
        "budget_s": budget_s,
        "num_threads": threads,
        "body_via_obj_file": n > MAX_IN_MEMORY_VERTICES,
        "setup_s": t_setup,
        "time_s": t_pb,
        "ray_time_s": ray_s,
        "rays": rays,
        "rays_per_s": rays / ray_s if ray_s > 0 else None,
        "vertex_samples": n * done,
        "vertex_samples_per_s": n * done / t_pb if t_pb > 0 else None,
        "culled_time_s": culled_time_s,
        "culled_occlusion_rays": culled_rays,
        "culled_vertex_samples_per_s": n * done / culled_time_s if culled_time_s > 0 else None,
        "speedup_culled_over_pybullet": t_pb / culled_time_s if culled_time_s > 0 else None,
        "speedup_with_setup": (t_setup + t_pb) / (solver_setup_s + culled_time_s),
        "max_abs_diff_relative": float(diff.max() / scale) if scale > 0 else 0.0,
        "vertices_differing_1e-9": int(np.count_nonzero(diff > 1e-9 * scale)),
        "painted_vertices": int(np.count_nonzero(film)),
        "painted_vertices_culled": int(np.count_nonzero(culled_film_m)),
    }


def main(argv=None) -> int:
    ap = parser_from_doc("bench_deposition.py", __doc__)
    ap.add_argument("--out", default="bench_out/deposition.json", help="JSON file to write")
    ap.add_argument("--trajectory", default=None, help="trajectory.npz to integrate (default: plan or sweep)")
    ap.add_argument("--resolution", type=positive_length, default=DEFAULT_RESOLUTION,
                    help=f"focus target edge length in metres (default {DEFAULT_RESOLUTION}: ~200k vertices)")
    ap.add_argument("--plan-resolution", type=positive_length, default=0.03,
                    help="edge length of the coarse focus mesh the planner runs on (default 0.03)")
    ap.add_argument("--sweep", action="store_true", help="use the generated sweep even when the planner exists")
    ap.add_argument("--stretch-steps", type=int_at_least(1), default=120,
                    help="sub-steps of the stretch evaluated culled, dense and the PyBullet way (default 120)")
    ap.add_argument("--pybullet-budget-s", type=positive_number, default=60.0, metavar="S",
                    help="stop the PyBullet way after this many seconds and compare on the steps done (default 60)")
    ap.add_argument("--pybullet-threads", type=int_at_least(0), default=0, metavar="T",
                    help="rayTestBatch numThreads (default 0: Bullet decides; 1 = one core)")
    args = ap.parse_args(argv)

    spray = SprayConfig()
    t0 = time.perf_counter()
    surface, surface_source = load_surface(args.resolution)
    t_surface = time.perf_counter() - t0
    traj, traj_source = get_trajectory(args, surface, spray)

    t0 = time.perf_counter()
    solver = DepositionSolver(surface, spray)
    t_setup = time.perf_counter() - t0
    ex = exposure_steps(traj, spray)
    n = surface.n_vertices

    # full trajectory, culled, with occlusion
    t0 = time.perf_counter()
    film, samples, rays = solver.film_m(ex)
    t_full = time.perf_counter() - t0
    t0 = time.perf_counter()
    te, back, te_rays = solver.transfer_efficiency(ex)
    t_te = time.perf_counter() - t0

    # a stretch in the middle of the spraying, culled and dense
    k = min(args.stretch_steps, len(ex))
    a = max(0, len(ex) // 2 - k // 2)
    part = ex.slice(a, a + k)
    t0 = time.perf_counter()
    film_c, samp_c, rays_c = solver.film_m(part)
    t_c = time.perf_counter() - t0
    t0 = time.perf_counter()
    film_d, samp_d, rays_d = solver.film_m(part, dense=True)
    t_d = time.perf_counter() - t0
    scale = float(np.abs(film_d).max())
    rel = float(np.abs(film_c - film_d).max() / scale) if scale > 0 else 0.0

    pyb = pybullet_film(surface, spray, part, film_c, t_c, rays_c, solver, t_setup, args.pybullet_budget_s,
                        args.pybullet_threads)

    from autoseg_sim.paint.paint_target import paint_target

    t0 = time.perf_counter()
    target = paint_target(surface, "visible")
    t_target = time.perf_counter() - t0

    report = {
        "paint_target": {**target.report, "time_s": t_target},
        "machine": {"python": platform.python_version(), "cpus": __import__("os").cpu_count(),
                    "platform": platform.platform()},
        "surface": {"source": surface_source, "vertices": n, "faces": surface.n_faces, "area_m2": surface.area,
                    "build_s": t_surface},
        "trajectory": {"source": traj_source, "waypoints": len(traj), "spray_time_s": traj.spray_time_s,
                       "sprayed_length_m": traj.sprayed_length_m, "duration_s": traj.duration_s},
        "spray": {"profile": spray.profile, "pattern_radius_m": spray.pattern_radius_m,
                  "standoff_m": spray.standoff_m, "flow_rate_cm3_min": spray.flow_rate_cm3_min},
        "setup_s": t_setup,
        "clusters": solver.index.n_clusters,
        "full": {
            "steps": len(ex),
            "time_s": t_full,
            "vertex_samples": n * len(ex),
            "vertex_samples_per_s": n * len(ex) / t_full if t_full > 0 else None,
            "candidate_pairs": samples,
            "candidate_pairs_per_step": samples / max(len(ex), 1),
            "occlusion_rays": rays,
            "time_per_step_ms": 1e3 * t_full / max(len(ex), 1),
            "max_thickness_um": float(film.max() * 1e6),
            "painted_vertices": int(np.count_nonzero(film)),
            "transfer_efficiency": te,
            "backside_fraction": back,
            "te_rays": te_rays,
            "te_time_s": t_te,
        },
        "stretch": {
            "steps": k,
            "first_step": a,
            "culled_time_s": t_c,
            "dense_time_s": t_d,
            "culled_vertex_samples_per_s": n * k / t_c if t_c > 0 else None,
            "dense_vertex_samples_per_s": n * k / t_d if t_d > 0 else None,
            "speedup": t_d / t_c if t_c > 0 else None,
            "culled_candidate_pairs": samp_c,
            "dense_pairs": samp_d,
            "occlusion_rays_culled": rays_c,
            "occlusion_rays_dense": rays_d,
            "max_abs_diff_relative": rel,
            "equal_to_1e-9": bool(rel <= 1e-9),
            "speedup_at_least_20": bool(t_c > 0 and t_d / t_c >= 20),
        },
        "pybullet": pyb,
    }
    write_json(args.out, report)
    s = report["stretch"]
    f = report["full"]
    print(f"{surface_source}: {n} vertices; trajectory: {traj_source.split(';')[0]}")
    print(f"full: {len(ex)} steps in {t_full:.2f} s = {f['vertex_samples_per_s']:.3g} vertex-samples/s "
          f"(occlusion on, {f['candidate_pairs_per_step']:.0f} candidates/step), TE {te:.3f}")
    print(f"stretch of {k} steps: culled {t_c:.3f} s, dense {t_d:.3f} s, speed-up {s['speedup']:.1f}x, "
          f"max diff {rel:.2e} relative")
    print(f"PyBullet way on {pyb['steps']} of those steps{' (sub-stretch)' if pyb['sub_stretch'] else ''}: "
          f"{pyb['time_s']:.2f} s, {pyb['rays']} rays at {_g(pyb['rays_per_s'])} rays/s, "
          f"{_g(pyb['vertex_samples_per_s'])} vertex-samples/s; culled {pyb['culled_time_s']:.3f} s, "
          f"speed-up {_g(pyb['speedup_culled_over_pybullet'])}x, max diff {pyb['max_abs_diff_relative']:.2e} relative")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
