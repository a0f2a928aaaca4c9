"""Small synthetic inputs of a recording: a sphere with a 2-stage segmentation, passes, a short
trajectory, a film that grows linearly in time and a robot of two boxes on a rail."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.isocut import split_by_labels
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.film_target import FilmTarget
from autoseg_sim.recording import LinkShape, PassLines, Rail, RecordingConfig, RobotAnimation
from autoseg_sim.segmentation.result import Segmentation, StageResult
from autoseg_sim.trajectory import Trajectory


@dataclass
class Inputs:
    surface: Surface
    segmentation: Segmentation
    passes: list
    trajectory: Trajectory
    film_time_s: np.ndarray
    film_thickness_um: np.ndarray
    scalars: dict
    robots: list
    spray_cone: tuple
    film_target: FilmTarget
    config: RecordingConfig

    def kwargs(self) -> dict:
        return dict(surface=self.surface, segmentation=self.segmentation, passes=self.passes,
                    trajectory=self.trajectory, film_time_s=self.film_time_s,
                    film_thickness_um=self.film_thickness_um, scalars=self.scalars, robots=self.robots,
                    spray_cone=self.spray_cone, film_target=self.film_target, config=self.config)


def frame_looking_at_origin(p: np.ndarray) -> np.ndarray:
    """world_from_tool at p with the tool z axis pointing at the origin."""
    z = -p / np.linalg.norm(p)
    x = np.cross([0.0, 0.0, 1.0], z)
    if np.linalg.norm(x) < 1e-9:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, p
    return T


def make_inputs(seed: int = 3, film_frames: int = 30, keyframes: int = 6) -> Inputs:
    rng = np.random.default_rng(seed)
    s = Surface(*P.sphere(0.5, 0.12), name="sphere")
    c = s.face_centroids
    geo = (c[:, 0] > 0).astype(np.int64) * 2 + (c[:, 2] > 0)              # 4 cells sharing vertices
    st_geo = StageResult.from_labels("geometric", s, geo, np.arange(s.n_faces))
    topo = geo * 2 + (c[:, 1] > 0)                                          # 8 cells, cut surface
    V2, F2, _ = split_by_labels(s.vertices, s.faces, topo)
    cut = Surface(V2, F2, name="sphere")
    st_topo = StageResult.from_labels("topological", cut, topo, np.arange(s.n_faces), parent_labels=geo,
                                      cuts_surface=True)
    seg = Segmentation(s, (st_geo, st_topo))

    passes = []
    for cell in range(st_topo.n_cells):
        lines = [0.5 * np.c_[np.cos(a), np.sin(a), np.full(8, 0.1 * k)] for k, a in
                 enumerate([np.linspace(0, 1, 8) + cell, np.linspace(0, 1, 8) + cell + 0.3])]
        passes.append(PassLines(cell, tuple(lines), "pass", (False, cell == 0)))
        passes.append(PassLines(cell, (rng.normal(size=(5, 3)),), "start_curve"))

    n = 50
    a = np.linspace(0, 2 * np.pi, n)
    pos = 0.7 * np.c_[np.cos(a), np.sin(a), 0.2 * np.sin(3 * a)]
    T = np.array([frame_looking_at_origin(p) for p in pos])
    spray = np.zeros(n, bool)
    spray[5:20] = spray[28:45] = True
    traj = Trajectory(np.linspace(0.0, 4.9, n) + rng.uniform(0, 0.01, n).cumsum(), T, spray,
                      cell_id=np.where(spray, np.arange(n) // 25, -1))

    final = 20.0 + 10.0 * rng.uniform(-1, 1, s.n_vertices)
    ft = np.linspace(0.0, traj.time_s[-1], film_frames)
    film = (ft / ft[-1])[:, None] * final[None, :]

    t_ik = traj.time_s.copy()
    ik = rng.uniform(0, 2, n)
    ik[[3, 7]] = np.nan

    tr = np.linspace(0, 4.9, 40)
    W = np.tile(np.eye(4), (40, 2, 1, 1))
    W[:, 0, 0, 3] = np.linspace(-1, 1, 40)            # carriage runs along x
    W[:, 1, :3, 3] = W[:, 0, :3, 3] + [0.0, 0.0, 0.5]  # arm above it, turning about z
    ang = np.linspace(0, np.pi, 40)
    W[:, 1, 0, 0] = W[:, 1, 1, 1] = np.cos(ang)
    W[:, 1, 0, 1], W[:, 1, 1, 0] = -np.sin(ang), np.sin(ang)
    up = np.eye(4)
    up[2, 3] = 0.3
    robot = RobotAnimation(
        "left", ("carriage", "arm"), tr, W,
        {"carriage": [LinkShape.box([0.3, 0.3, 0.1], color=(0.5, 0.5, 0.5))],
         "arm": [LinkShape.box([0.1, 0.1, 0.3], up, color=(1.0, 0.5, 0.0, 1.0)),
                 LinkShape.cylinder(0.05, 0.2), LinkShape.capsule(0.04, 0.3), LinkShape.sphere(0.06)]},
        rail=Rail(np.eye(4), (LinkShape.box([3.0, 0.25, 0.05]),)),
    )
    return Inputs(s, seg, passes, traj, ft, film, {"ik/error_mm": (t_ik, ik)}, [robot], (0.12, 0.2),
                  FilmTarget(target_thickness_um=20.0),
                  RecordingConfig(film_keyframes=keyframes))


@pytest.fixture(scope="module")
def inputs() -> Inputs:
    return make_inputs()


@pytest.fixture(scope="module")
def recording(inputs, tmp_path_factory):
    """(path, summary) of the recording of ``inputs``, written once per module."""
    from autoseg_sim.recording import write_recording

    path = tmp_path_factory.mktemp("run") / "recording.rrd"
    summary = write_recording(path, **inputs.kwargs())
    return path, summary
