"""Film build: integrate the spray over a timed trajectory into per-vertex dry film thickness.

``deposit(surface, trajectory, spray)`` samples every spraying segment of
the trajectory (both end waypoints ``spray_on``) at the midpoints of equal
sub-steps, so short that the bell moves at most ``max_step_fraction``
(default a tenth) of the pattern radius per step -- counting its
translation plus, for a rotation by angle ``psi``, the sweep ``standoff x psi``
of the pattern centre.  Poses between waypoints come from
``Trajectory.interpolate`` (lerp and slerp).  At each step the rate of
``spray_model.film_rate_m_s`` times the step duration is added to every
vertex that the bell can reach: only the vertices of the clusters that
``ConeIndex`` keeps are evaluated, and of those only the ones with a
positive rate are tested for occlusion (segment bell -> vertex against the
whole surface, Open3D).  Steps are processed in vectorised batches.
``dense=True`` evaluates the same model on every vertex at every step
(plain numpy, for checking and benchmarking); both give the same film.  The
culled path computes the per-pair terms and builds the occlusion rays in
compiled loops (``spray_model.pair_rate_terms``, ``RayCaster.pairs_blocked``),
the dense one with ``film_rate_m_s`` on gathered arrays.

Transfer efficiency is measured separately from the film: at every step,
rays leave the bell through points of the reference plane spread according
to the flux profile (stratified: equal-flux rings, evenly spread angles
with a random rotation per step), each carrying the same share of the
flux; the efficiency is the share of rays whose first hit is on the front
side of a face of the paint target, averaged over the steps by duration.
Mass balance then reads: film integral = sprayed volume x solids fraction
x transfer efficiency.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> from autoseg_sim.paint.spray_profiles import SprayConfig
>>> from autoseg_sim.trajectory import Trajectory
>>> V, F = plane(0.6, 0.6, 0.02)
>>> surf = Surface(V - [0.3, 0.3, 0.0], F)
>>> T = np.tile(np.diag([1.0, -1.0, -1.0, 1.0]), (2, 1, 1))   # spray axis -z
>>> T[:, :3, 3] = [[-0.5, 0.0, 0.2], [0.5, 0.0, 0.2]]
>>> res = deposit(surf, Trajectory.from_arrays([0.0, 1.0], T, [True, True]), SprayConfig())
>>> res.n_steps >= 1.0 / (0.1 * 0.15), bool(res.thickness_um.max() > 0)
(True, True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np

from ..errors import InputError
from ..geometry.surface import Surface
from ..trajectory import Trajectory
from .raycast import RayCaster
from .spray_model import REACH_M, ConeIndex, film_rate_m_s, pair_rate_terms
from .spray_profiles import SprayConfig


# ------------------------------------------------------------------ sub-steps
@dataclass(frozen=True)
class Exposures:
    """Sub-steps of the spraying part of a trajectory (midpoint rule in time).

    time_s : (k,) sample times, s
    dt_s : (k,) duration each sample stands for, s
    bell_positions : (k, 3) bell cup positions, m
    spray_axes : (k, 3) unit spray axes (tool z)
    tool_x : (k, 3) unit tool x axes (to orient the rays of the transfer efficiency)
    segment : (k,) trajectory segment of each sample
    flow : (k,) paint flow of each sample relative to the nominal flow rate (the trajectory's
        ``segment_flow_scale``; default 1)
    """

    time_s: np.ndarray
    dt_s: np.ndarray
    bell_positions: np.ndarray
    spray_axes: np.ndarray
    tool_x: np.ndarray
    segment: np.ndarray
    flow: np.ndarray | None = None

    def __post_init__(self):
        if self.flow is None:
            object.__setattr__(self, "flow", np.ones(len(self.time_s)))

    @property
    def dose_s(self) -> np.ndarray:
        """(k,) duration times relative flow: the time at nominal flow each sample stands for, s."""
        return self.dt_s * self.flow

    def __len__(self) -> int:
        return len(self.time_s)

    @classmethod
    def from_poses(cls, world_from_tool, dt_s) -> "Exposures":
        """Exposures from explicit poses ``(k, 4, 4)`` and durations ``(k,)`` (for a bell held still)."""
        T = np.asarray(world_from_tool, dtype=np.float64).reshape(-1, 4, 4)
        dt = np.asarray(dt_s, dtype=np.float64).reshape(-1)
        if len(dt) != len(T):
            raise InputError("need one duration per pose")
        if np.any(~np.isfinite(dt)) or np.any(dt < 0):
            raise InputError("exposure durations must be finite and >= 0")
        return cls(np.cumsum(dt) - 0.5 * dt, dt, np.ascontiguousarray(T[:, :3, 3]),
                   np.ascontiguousarray(T[:, :3, 2]), np.ascontiguousarray(T[:, :3, 0]),
                   -np.ones(len(dt), np.int64))

    def slice(self, a: int, b: int) -> "Exposures":
        return Exposures(self.time_s[a:b], self.dt_s[a:b], self.bell_positions[a:b], self.spray_axes[a:b],
                         self.tool_x[a:b], self.segment[a:b], self.flow[a:b])


def exposure_steps(trajectory: Trajectory, spray: SprayConfig, max_step_fraction: float = 0.1) -> Exposures:
    """Sub-step the spraying segments so the bell moves at most ``max_step_fraction`` pattern radii per step.

    Each spraying segment ``i`` (both ends ``spray_on``) of duration ``dt`` is
    cut into ``n_i = ceil((L_i + standoff x psi_i) / (f R))`` equal steps
    (``L_i`` its length, ``psi_i`` its rotation angle, ``R`` the pattern
    radius), sampled at their midpoints.
    """
    if not (0 < max_step_fraction <= 1):
        raise InputError(f"max_step_fraction must be in (0, 1], got {max_step_fraction!r}")
    seg = np.flatnonzero(trajectory.segment_spray) if len(trajectory) > 1 else np.zeros(0, np.int64)
    if len(seg) == 0:
        z = np.zeros((0, 3))
        return Exposures(np.zeros(0), np.zeros(0), z, z.copy(), z.copy(), np.zeros(0, np.int64))
    T = trajectory.world_from_tool
    L = trajectory.segment_lengths_m[seg]
    Ra, Rb = T[seg, :3, :3], T[seg + 1, :3, :3]
    cos_psi = np.clip((np.einsum("kji,kji->k", Ra, Rb) - 1.0) / 2.0, -1.0, 1.0)
    sweep = L + spray.standoff_m * np.arccos(cos_psi)
    n = np.maximum(1, np.ceil(sweep / (max_step_fraction * spray.pattern_radius_m) - 1e-9)).astype(np.int64)
    t0 = trajectory.time_s[seg]
    dseg = trajectory.time_s[seg + 1] - t0
    rep = np.repeat(np.arange(len(seg)), n)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    dt = (dseg / n)[rep]
    times = t0[rep] + (k + 0.5) * dt
    pos = np.empty((len(times), 3))
    axz = np.empty((len(times), 3))
    axx = np.empty((len(times), 3))
    chunk = 50_000
    for a in range(0, len(times), chunk):
        P = trajectory.interpolate(times[a:a + chunk])
        pos[a:a + chunk] = P[:, :3, 3]
        axz[a:a + chunk] = P[:, :3, 2]
        axx[a:a + chunk] = P[:, :3, 0]
    flow = trajectory.segment_flow_scale[seg][rep]
    return Exposures(times, dt, pos, axz, axx, seg[rep].astype(np.int64), np.ascontiguousarray(flow))


# ------------------------------------------------------------------ results
@dataclass(frozen=True)
class DepositionResult:
    """What ``deposit`` returns.

    thickness_um : (n,) dry film thickness per vertex, um
    sprayed_volume_m3 : wet paint sprayed (flow rate x spray time, each step at its relative flow), m^3
    solids_volume_m3 : dry film volume sprayed (sprayed x solids fraction), m^3
    deposited_volume_m3 : integral of the film over the paint target (linear interpolant), m^3
    transfer_efficiency : share of the sprayed flux landing on the front of paint-target faces (rays)
    film_transfer_efficiency : ``deposited / solids`` (from the film; agrees with the rays to
        discretisation error when nothing is occluded wrongly)
    backside_fraction : share of the flux whose first hit is on the back of a face
    spray_time_s : time with the spray on, s
    n_steps : number of sub-steps
    vertex_samples : (step, vertex) pairs at which the rate was evaluated
    occlusion_rays : bell -> vertex segments tested for occlusion
    te_rays : rays cast for the transfer efficiency
    occlusion, dense : how it was computed
    keyframe_time_s : (K,) times of the film snapshots (empty unless asked for), s
    keyframe_thickness_um : (K, n) float32 film built up to each keyframe time, um; the last
        keyframe at the end of the trajectory equals ``thickness_um``
    """

    thickness_um: np.ndarray
    sprayed_volume_m3: float
    solids_volume_m3: float
    deposited_volume_m3: float
    transfer_efficiency: float
    film_transfer_efficiency: float
    backside_fraction: float
    spray_time_s: float
    n_steps: int
    vertex_samples: int
    occlusion_rays: int
    te_rays: int
    occlusion: bool
    dense: bool
    spray: dict[str, Any] = field(default_factory=dict)
    keyframe_time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    keyframe_thickness_um: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), np.float32))

    def to_dict(self) -> dict[str, Any]:
        """Summary without the per-vertex array (for JSON reports)."""
        t = self.thickness_um
        return {
            "sprayed_volume_m3": self.sprayed_volume_m3,
            "solids_volume_m3": self.solids_volume_m3,
            "deposited_volume_m3": self.deposited_volume_m3,
            "transfer_efficiency": self.transfer_efficiency,
            "film_transfer_efficiency": self.film_transfer_efficiency,
            "backside_fraction": self.backside_fraction,
            "spray_time_s": self.spray_time_s,
            "n_steps": self.n_steps,
            "vertex_samples": self.vertex_samples,
            "occlusion_rays": self.occlusion_rays,
            "te_rays": self.te_rays,
            "occlusion": self.occlusion,
            "dense": self.dense,
            "max_thickness_um": float(t.max()) if len(t) else 0.0,
            "spray": dict(self.spray),
        }


def film_integral_m3(surface: Surface, thickness_m: np.ndarray, face_mask: np.ndarray | None = None) -> float:
    """Integral of the piecewise-linear film over the faces (all, or those in ``face_mask``), m^3.

    ``thickness_m`` : (n,) per-vertex thickness in metres.
    """
    face_t = np.asarray(thickness_m, dtype=np.float64)[surface.faces].mean(axis=1)
    w = surface.face_areas if face_mask is None else surface.face_areas * face_mask
    return float(np.dot(w, face_t))


def thickness_arrays(surface: Surface, result: DepositionResult, *, face_mask: np.ndarray | None = None,
                     cell_labels: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The arrays of ``thickness.npz``.

    thickness_um (n,) per vertex; face_thickness_um (m,) mean of each face's
    vertices (the mean of the linear film over the face); paint_target (m,)
    bool; vertex_area_m2 (n,) barycentric vertex areas; vertices (n, 3) m and
    faces (m, 3) of the surface, so the film can be read without the scene;
    cell_labels (m,) when given.
    """
    t = np.asarray(result.thickness_um, dtype=np.float64)
    if t.shape != (surface.n_vertices,):
        raise InputError(f"thickness has {t.shape[0]} values for {surface.n_vertices} vertices")
    mask = np.ones(surface.n_faces, bool) if face_mask is None else _face_mask(surface, face_mask)
    va = np.zeros(surface.n_vertices)
    for i in range(3):
        np.add.at(va, surface.faces[:, i], surface.face_areas / 3.0)
    out = {
        "thickness_um": t,
        "face_thickness_um": t[surface.faces].mean(axis=1),
        "paint_target": mask,
        "vertex_area_m2": va,
        "vertices": np.asarray(surface.vertices, dtype=np.float64),
        "faces": np.asarray(surface.faces, dtype=np.int64),
    }
    if cell_labels is not None:
        lab = np.asarray(cell_labels, dtype=np.int64)
        if lab.shape != (surface.n_faces,):
            raise InputError(f"cell_labels must have one entry per face ({surface.n_faces})")
        out["cell_labels"] = lab
    return out


def _face_mask(surface: Surface, face_mask) -> np.ndarray:
    m = np.asarray(face_mask)
    if m.dtype != bool or m.shape != (surface.n_faces,):
        raise InputError(f"face_mask must be a bool array with one entry per face ({surface.n_faces})")
    return m


# ------------------------------------------------------------------ solver
@numba.njit(cache=True)
def _scatter_add(out, index, weight):
    """``out[index[k]] += weight[k]`` for every k, in order (in place)."""
    for k in range(len(index)):
        out[index[k]] += weight[k]


class DepositionSolver:
    """Film build of one spray configuration on one surface (set-up reused across trajectories).

    Parameters
    ----------
    surface : the body; every face occludes, whatever the paint target
    spray : the ``[spray]`` configuration
    occlusion : test bell -> vertex segments against the surface (default True)
    occlusion_gap_m : length before the vertex not tested, so a vertex is not hidden by its
        own faces (default 1e-4 m: above Open3D's float32 rounding, far below sheet gaps)
    cluster_size_m : voxel size of the cone index (default pattern radius / 5)
    max_pairs : (step, vertex) pairs evaluated per vectorised batch (memory bound)
    te_rays : (rings, angles) of the transfer-efficiency rays per step (default (8, 32): 256 rays;
        on a 40-step pass over a curved panel the estimate is within about 0.5 %, (32, 128) within
        0.1 %; the error falls further over long trajectories, the rotation being random per step)
    seed : seed of the per-step rotation of those rays
    max_distance_m : vertices farther from the bell get no film from it (default
        ``spray_model.REACH_M``, 1 m: its docstring gives what that leaves out); the transfer
        efficiency's rays are not limited
    """

    def __init__(self, surface: Surface, spray: SprayConfig, *, occlusion: bool = True,
                 occlusion_gap_m: float = 1e-4, cluster_size_m: float | None = None,
                 max_pairs: int = 1_000_000, te_rays: tuple[int, int] = (8, 32), seed: int = 0,
                 max_distance_m: float = REACH_M):
        if not isinstance(surface, Surface):
            raise InputError("deposit needs a Surface")
        if not isinstance(spray, SprayConfig):
            raise InputError("deposit needs a SprayConfig for the spray")
        if not (occlusion_gap_m >= 0 and math.isfinite(occlusion_gap_m)):
            raise InputError("occlusion_gap_m must be >= 0")
        nr, na = (int(v) for v in te_rays)
        if nr < 1 or na < 1:
            raise InputError("te_rays must be two positive integers")
        self.surface = surface
        self.spray = spray
        self.profile = spray.make_profile()
        self.occlusion = bool(occlusion)
        self.occlusion_gap_m = float(occlusion_gap_m)
        if not max_distance_m > 0:
            raise InputError("max_distance_m must be > 0")
        self.max_distance_m = float(max_distance_m)
        self.max_pairs = max(int(max_pairs), 1000)
        self.te_rays = (nr, na)
        self.seed = int(seed)
        self.half_angle = spray.cone_half_angle_rad
        self.V = np.asarray(surface.vertices)
        self.N = np.asarray(surface.vertex_normals)
        self.index = ConeIndex(self.V, self.N, cluster_size_m or spray.pattern_radius_m / 5.0)
        self.caster = RayCaster(surface)

    # ------------------------------------------------------------- film
    def _accumulate(self, ex: Exposures, si: np.ndarray, vi: np.ndarray, out: np.ndarray) -> tuple[int, int]:
        """Add the film of pairs (step si of ``ex``, vertex vi) into ``out`` (metres); compiled pair terms,
        rays built from indices, in-place scatter."""
        k, r, g = pair_rate_terms(ex.bell_positions, ex.spray_axes, self.V, self.N, si, vi, self.spray.standoff_m,
                                  self.max_distance_m)
        rate = self.profile.rate_m_s(r) * g
        pos = rate > 0
        k, rate = k[pos], rate[pos]
        s, v = si[k], vi[k]
        rays = 0
        if self.occlusion and len(k):
            blocked = self.caster.pairs_blocked(ex.bell_positions, self.V, s, v, self.occlusion_gap_m)
            rays = len(k)
            clear = ~blocked
            s, v, rate = s[clear], v[clear], rate[clear]
        _scatter_add(out, v, rate * ex.dose_s[s])
        return len(si), rays

    def _accumulate_numpy(self, ex: Exposures, si: np.ndarray, vi: np.ndarray, out: np.ndarray) -> tuple[int, int]:
        """The same as ``_accumulate`` in plain numpy (``film_rate_m_s`` on gathered arrays): the dense
        reference."""
        c = ex.bell_positions[si]
        rate = film_rate_m_s(c, ex.spray_axes[si], self.V[vi], self.N[vi], self.profile, self.spray.standoff_m)
        u = self.V[vi] - c
        near = np.einsum("ij,ij->i", u, u) <= self.max_distance_m ** 2
        pos = np.flatnonzero((rate > 0) & near)
        rays = 0
        if self.occlusion and len(pos):
            blocked = self.caster.segment_blocked(c[pos], self.V[vi[pos]], self.occlusion_gap_m)
            rays = len(pos)
            pos = pos[~blocked]
        out += np.bincount(vi[pos], weights=rate[pos] * ex.dose_s[si[pos]], minlength=len(out))
        return len(si), rays

    def film_m(self, ex: Exposures, *, dense: bool = False) -> tuple[np.ndarray, int, int]:
        """Dry film per vertex (metres) from exposures; also (vertex samples, occlusion rays)."""
        n = self.surface.n_vertices
        out = np.zeros(n)
        samples = rays = 0
        if len(ex) == 0:
            return out, 0, 0
        if dense:
            per = max(1, self.max_pairs // n)
            allv = np.arange(n, dtype=np.int64)
            for a in range(0, len(ex), per):
                b = min(a + per, len(ex))
                si = np.repeat(np.arange(a, b, dtype=np.int64), n)
                vi = np.tile(allv, b - a)
                s, r = self._accumulate_numpy(ex, si, vi, out)
                samples += s
                rays += r
            return out, samples, rays
        block = 256
        for a in range(0, len(ex), block):
            b = min(a + block, len(ex))
            step, leaf = self.index.leaf_hits(ex.bell_positions[a:b], ex.spray_axes[a:b], self.half_angle,
                                              self.max_distance_m)
            if len(step) == 0:
                continue
            # batches of whole steps with at most max_pairs candidate pairs each
            per_step = np.bincount(step, weights=self.index.counts[leaf], minlength=b - a)
            csum = np.cumsum(per_step)
            first = np.searchsorted(step, np.arange(b - a + 1))
            s0 = 0
            while s0 < b - a:
                base = csum[s0 - 1] if s0 else 0.0
                s1 = max(int(np.searchsorted(csum, base + self.max_pairs, side="right")), s0 + 1)
                s1 = min(s1, b - a)
                lo, hi = first[s0], first[s1]
                if hi > lo:
                    si, vi = self.index.leaf_points(step[lo:hi] + a, leaf[lo:hi])
                    n_s, n_r = self._accumulate(ex, si, vi, out)
                    samples += n_s
                    rays += n_r
                s0 = s1
        return out, samples, rays

    # ------------------------------------------------------ transfer efficiency
    def transfer_efficiency(self, ex: Exposures, face_mask: np.ndarray | None = None) -> tuple[float, float, int]:
        """(transfer efficiency, back-side fraction, rays cast) of the exposures, by ray casting.

        Rays leave each bell pose through the reference plane at radii
        splitting the flux into ``rings`` equal parts and ``angles`` even
        angles (rotated at random per step); each ray carries an equal share.
        """
        if len(ex) == 0 or ex.dose_s.sum() <= 0:
            return 0.0, 0.0, 0
        nr, na = self.te_rays
        radii = self.profile.radius_quantile((np.arange(nr) + 0.5) / nr)
        golden = (math.sqrt(5.0) - 1.0) / 2.0
        ring_shift = (np.arange(nr) * golden) % 1.0
        rng = np.random.default_rng(self.seed)
        normals = self.surface.face_normals
        target = None if face_mask is None else _face_mask(self.surface, face_mask)
        s0 = self.spray.standoff_m
        landed = np.zeros(len(ex))
        back = np.zeros(len(ex))
        rays = 0
        per = max(1, 400_000 // (nr * na))
        for a in range(0, len(ex), per):
            b = min(a + per, len(ex))
            k = b - a
            off = rng.random(k)
            ang = 2 * math.pi * ((np.arange(na)[None, None, :] + ring_shift[None, :, None] + off[:, None, None]) / na)
            z = ex.spray_axes[a:b]
            x = ex.tool_x[a:b]
            x = x - np.einsum("ki,ki->k", x, z)[:, None] * z
            x /= np.linalg.norm(x, axis=1, keepdims=True)
            y = np.cross(z, x)
            rc, rs = radii[None, :, None] * np.cos(ang), radii[None, :, None] * np.sin(ang)
            d = (s0 * z[:, None, None, :] + rc[..., None] * x[:, None, None, :] + rs[..., None] * y[:, None, None, :])
            d = d.reshape(k, nr * na, 3)
            o = np.repeat(ex.bell_positions[a:b], nr * na, axis=0)
            _, face = self.caster.first_hit(o, d.reshape(-1, 3))
            rays += len(face)
            hit = face >= 0
            front = np.zeros(len(face), bool)
            fh = face[hit]
            facing = np.einsum("ij,ij->i", d.reshape(-1, 3)[hit], normals[fh]) < 0
            front[np.flatnonzero(hit)[facing]] = True
            backs = hit & ~front
            if target is not None:
                front &= np.where(hit, target[np.maximum(face, 0)], False)
            landed[a:b] = front.reshape(k, -1).mean(axis=1)
            back[a:b] = backs.reshape(k, -1).mean(axis=1)
        w = ex.dose_s / ex.dose_s.sum()  # each step's share of the paint sprayed
        return float(np.dot(w, landed)), float(np.dot(w, back)), rays

    # ------------------------------------------------------------- all
    def film_keyframes_m(self, ex: Exposures, keyframe_time_s, *, dense: bool = False
                         ) -> tuple[np.ndarray, np.ndarray, int, int]:
        """Film built up to each of the (sorted) keyframe times, and the film of all exposures.

        Returns ``(keyframes (K, n) metres, final film (n,) metres, vertex samples, rays)``;
        each exposure is evaluated once, the snapshots are running sums.
        """
        kt = np.asarray(keyframe_time_s, dtype=np.float64).reshape(-1)
        if np.any(np.diff(kt) < 0):
            raise InputError("keyframe times must be sorted")
        bounds = np.r_[np.searchsorted(ex.time_s, kt, side="right"), len(ex)]
        film = np.zeros(self.surface.n_vertices)
        frames = np.zeros((len(kt), self.surface.n_vertices))
        samples = rays = 0
        a = 0
        for k, b in enumerate(bounds):
            if b > a:
                f, s_, r_ = self.film_m(ex.slice(a, b), dense=dense)
                film += f
                samples += s_
                rays += r_
                a = b
            if k < len(kt):
                frames[k] = film
        return frames, film, samples, rays

    def deposit_exposures(self, ex: Exposures, *, face_mask: np.ndarray | None = None,
                          dense: bool = False, keyframe_time_s=None) -> DepositionResult:
        """Film, volumes and transfer efficiency of given exposures (and film snapshots at
        ``keyframe_time_s`` if given)."""
        mask = None if face_mask is None else _face_mask(self.surface, face_mask)
        kt = np.zeros(0) if keyframe_time_s is None else np.asarray(keyframe_time_s, dtype=np.float64).reshape(-1)
        frames, film, samples, rays = self.film_keyframes_m(ex, kt, dense=dense)
        te, back, te_rays = self.transfer_efficiency(ex, mask)
        spray_time = float(ex.dt_s.sum())
        sprayed = self.spray.flow_rate_m3_s * float(ex.dose_s.sum())
        solids = sprayed * self.spray.solids_fraction
        deposited = film_integral_m3(self.surface, film, mask)
        return DepositionResult(
            thickness_um=film * 1e6,
            sprayed_volume_m3=sprayed,
            solids_volume_m3=solids,
            deposited_volume_m3=deposited,
            transfer_efficiency=te,
            film_transfer_efficiency=deposited / solids if solids > 0 else 0.0,
            backside_fraction=back,
            spray_time_s=spray_time,
            n_steps=len(ex),
            vertex_samples=samples,
            occlusion_rays=rays,
            te_rays=te_rays,
            occlusion=self.occlusion,
            dense=dense,
            spray=self.profile.describe(),
            keyframe_time_s=kt,
            keyframe_thickness_um=(frames * 1e6).astype(np.float32),
        )

    def deposit(self, trajectory: Trajectory, *, face_mask: np.ndarray | None = None, dense: bool = False,
                max_step_fraction: float = 0.1, keyframe_time_s=None) -> DepositionResult:
        """Film of a timed trajectory (spraying segments only), with optional film snapshots."""
        if not isinstance(trajectory, Trajectory):
            raise InputError("deposit needs a Trajectory")
        ex = exposure_steps(trajectory, self.spray, max_step_fraction)
        return self.deposit_exposures(ex, face_mask=face_mask, dense=dense, keyframe_time_s=keyframe_time_s)


def deposit(surface: Surface, trajectory: Trajectory, spray: SprayConfig | None = None, *, occlusion: bool = True,
            face_mask: np.ndarray | None = None, dense: bool = False, max_step_fraction: float = 0.1,
            te_rays: tuple[int, int] = (8, 32), seed: int = 0) -> DepositionResult:
    """Integrate the spray of ``trajectory`` over ``surface`` into per-vertex dry film.

    Parameters
    ----------
    surface : the body (every face occludes)
    trajectory : timed bell poses; segments spray when both ends have ``spray_on``
    spray : the ``[spray]`` configuration (default ``SprayConfig()``)
    occlusion : hide vertices the body shadows from the bell (default True)
    face_mask : (m,) bool paint target; the deposited volume and the transfer efficiency
        count only those faces (the film is computed on every vertex)
    dense : evaluate every vertex at every step instead of the culled set (same result)
    max_step_fraction : bell travel per sub-step in pattern radii (default 0.1)
    te_rays : (rings, angles) of transfer-efficiency rays per step
    seed : seed of the transfer-efficiency ray rotation

    Returns
    -------
    DepositionResult

    Example
    -------
    >>> from autoseg_sim.geometry import primitives as P
    >>> from autoseg_sim.geometry.surface import Surface
    >>> from autoseg_sim.planning.plan import plan
    >>> plate = Surface(*P.plane(1.0, 1.0, 0.05))
    >>> film = deposit(plate, plan(plate, config={"planner": "raster"}).trajectory)
    >>> 20 < float(np.median(film.thickness_um)) < 60  # near the 40 um target in the middle
    True
    """
    solver = DepositionSolver(surface, spray or SprayConfig(), occlusion=occlusion, te_rays=te_rays, seed=seed)
    return solver.deposit(trajectory, face_mask=face_mask, dense=dense, max_step_fraction=max_step_fraction)
