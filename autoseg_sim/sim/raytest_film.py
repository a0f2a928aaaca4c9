"""Reference film build the PyBullet way: one ``rayTestBatch`` ray per (step, vertex) pair.

This is a benchmark and cross-check implementation, **not** the project's film
build (that is ``autoseg_sim.paint.deposition``).  It builds the film the way
the PyBullet spray-painting simulators do: the body is a concave triangle mesh
in a PyBullet DIRECT client, and at every exposure step a ray is cast from the
bell to every sample point (here: every vertex) that the spray reaches; a
vertex is painted at that step when the first thing the ray hits is the vertex
itself.  It adds the same spray-model rate as ``deposit`` does
(``paint.spray_model.film_rate_m_s`` with the configuration's profile) times
the step's dose (``Exposures.dose_s``), so its film equals ``deposit``'s up to
the differences of the two occlusion tests (rays grazing an occluder's edge).

Which vertices get a ray: at each step the rate is evaluated densely on every
vertex (numpy) and a ray is cast to each vertex with a positive rate -- in
front of the bell, inside the spray cone (plane radius within the profile's
cut-off), facing the bell and within ``max_distance_m`` of it (``spray_model.REACH_M``, as
``deposit``).  That is the fewest rays this method can cast
(the pairs ``deposit`` tests for occlusion); a simulator that casts to every
point of the cone, facing or not, casts more.

"The first hit is the vertex itself": the ray runs from the bell ``c`` to
``x + tol (x - c)/|x - c|`` (a little past the vertex ``x``), and the vertex
is painted when the ray hits nothing or its first hit lies at least
``|x - c| - tol`` along it.  With ``tol`` equal to ``deposit``'s
``occlusion_gap_m`` (1e-4 m) this is the same criterion as its segment test
(bell to ``tol`` before the vertex, Open3D ``test_occlusions``).

Why it is slow: every (step, vertex) pair is a separate ray through PyBullet's
Bullet raycast, fed and read back as Python lists, with no culling of the
vertices the spray cannot reach other than the dense numpy test.  Measured on
the 2-core machine this project is benchmarked on: PyBullet's ``rayTestBatch``
0.11M rays/s against Open3D's (Embree) 1.8M occlusion segments/s at 1M triangles
(``autoseg_sim/paint/raycast.py``); ``scripts/bench_deposition.py`` measures
both ways of building the film on the same stretch of a trajectory.  There, on
``focus`` at 207k vertices, 409k triangles (120 steps of a planned trajectory,
372 321 rays; 2 cores shared with other jobs, load average ~6): 2.5 s, of which
2.0 s in ``rayTestBatch`` and its list conversions (0.19M rays/s; with
``numThreads=1`` 0.14M rays/s, 3.3 s), against 0.16 s for ``deposit``'s culled
build of the same steps: 15 times faster (21 against one Bullet thread).  Under
heavier load (~9) it was 8.8 s against 0.47 s (19 times).

Where the two films differ: rays that graze the surface.  In that run 4 of
the 372 321 pairs were judged differently, all with the ray within 0.3 deg of
the vertex's tangent plane: Open3D's occlusion query reports the segment
blocked (its closest hit, on a neighbouring face, lies 0.01-0.13 mm before the
vertex) and Bullet misses or hits the vertex itself (painted);
their rate is nearly 0 (it scales with that cosine), so the largest film
difference was 4.8e-7 of the largest film.

``rayTestBatch`` refuses more than ``pybullet.MAX_RAY_INTERSECTION_BATCH_SIZE``
rays per call (16384 in PyBullet 3.2) and, given exactly that many, silently
returns results for the first 16383 only (measured with PyBullet 3.2, API
202010061); the rays are cast in batches of ``MAX_BATCH`` = 16383.  Meshes
above ``collisions.MAX_IN_MEMORY_VERTICES`` vertices go through an OBJ file
(``collisions.add_mesh_body``).

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> from autoseg_sim.paint.deposition import Exposures
>>> from autoseg_sim.paint.spray_profiles import SprayConfig
>>> V, F = plane(0.4, 0.4, 0.02)
>>> surf = Surface(V - [0.2, 0.2, 0.0], F)
>>> T = np.diag([1.0, -1.0, -1.0, 1.0]); T[:3, 3] = [0.0, 0.0, 0.2]   # 0.2 m above, spraying down
>>> film = raytest_film_um(surf, Exposures.from_poses(T[None], [1.0]), SprayConfig())
>>> centre = int(np.argmin(np.linalg.norm(surf.vertices, axis=1)))
>>> bool(film[centre] > 0), int(np.count_nonzero(film)) < surf.n_vertices   # the corners are outside the cone
(True, True)
"""
from __future__ import annotations

import math
import time

import numpy as np
import pybullet as p

from ..errors import InputError
from ..geometry.surface import Surface
from ..paint.deposition import Exposures
from ..paint.spray_model import REACH_M, film_rate_m_s
from ..paint.spray_profiles import SprayConfig
from .collisions import add_mesh_body

#: Rays per ``rayTestBatch`` call: one below PyBullet's limit (at the limit the last result is dropped).
MAX_BATCH = int(p.MAX_RAY_INTERSECTION_BATCH_SIZE) - 1


class RaytestFilm:
    """The body in a PyBullet DIRECT client, for films built with one ``rayTestBatch`` ray per pair.

    Parameters
    ----------
    surface : the body (every face occludes)
    spray : the ``[spray]`` configuration (profile, standoff)
    tolerance_m : a first hit within this distance before the vertex counts as the vertex
        itself (default 1e-4 m, ``deposit``'s ``occlusion_gap_m``)
    num_threads : ``rayTestBatch``'s ``numThreads`` (default 0: Bullet decides, all cores, as
        Open3D uses all cores in ``deposit``; 1 for one core)
    via_file : load the body through an OBJ file (True), from memory (False) or by size (None)
    max_distance_m : vertices farther from the bell get no film (default ``spray_model.REACH_M``, as
        ``deposit``)

    Counters (cumulative over calls): ``rays_cast``, ``ray_seconds`` (time inside
    ``rayTestBatch`` including the list conversions), ``vertex_samples`` (step x vertex pairs
    evaluated densely).  Use as a context manager or call ``close()``.
    """

    def __init__(self, surface: Surface, spray: SprayConfig, *, tolerance_m: float = 1e-4, num_threads: int = 0,
                 via_file: bool | None = None, max_distance_m: float = REACH_M):
        if not isinstance(surface, Surface):
            raise InputError("raytest_film needs a Surface")
        if not isinstance(spray, SprayConfig):
            raise InputError("raytest_film needs a SprayConfig for the spray")
        if not (math.isfinite(tolerance_m) and tolerance_m >= 0):
            raise InputError(f"tolerance_m must be >= 0, got {tolerance_m!r}")
        self.surface = surface
        self.spray = spray
        self.profile = spray.make_profile()
        self.tolerance_m = float(tolerance_m)
        if not max_distance_m > 0:
            raise InputError(f"max_distance_m must be > 0, got {max_distance_m!r}")
        self.max_distance_m = float(max_distance_m)
        self.num_threads = int(num_threads)
        self.V = np.asarray(surface.vertices, dtype=np.float64)
        self.N = np.asarray(surface.vertex_normals, dtype=np.float64)
        self.rays_cast = 0
        self.ray_seconds = 0.0
        self.vertex_samples = 0
        self.client = p.connect(p.DIRECT)
        if self.client < 0:
            raise RuntimeError("cannot start a PyBullet DIRECT client")
        try:
            self.body = add_mesh_body(self.client, self.V, surface.faces, via_file=via_file)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if getattr(self, "client", -1) >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:  # already disconnected
                pass
            self.client = -1

    def __enter__(self) -> "RaytestFilm":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def painted(self, starts: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(k,) bool: is the first hit of the ray ``starts[i]`` -> ``points[i]`` the point itself?

        starts, points : (k, 3) float, metres.  One ray per row, cast in batches of ``MAX_BATCH``.
        """
        starts = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        d = points - starts
        length = np.linalg.norm(d, axis=1)
        reach = length + self.tolerance_m
        ends = starts + d * (reach / np.maximum(length, 1e-300))[:, None]
        out = np.empty(len(starts), dtype=bool)
        t0 = time.perf_counter()
        for a in range(0, len(starts), MAX_BATCH):
            b = min(a + MAX_BATCH, len(starts))
            hits = p.rayTestBatch(starts[a:b].tolist(), ends[a:b].tolist(), numThreads=self.num_threads,
                                  physicsClientId=self.client)
            if len(hits) != b - a:
                raise RuntimeError(f"rayTestBatch returned {len(hits)} results for {b - a} rays")
            obj = np.fromiter((h[0] for h in hits), dtype=np.int64, count=b - a)
            frac = np.fromiter((h[2] for h in hits), dtype=np.float64, count=b - a)
            out[a:b] = (obj < 0) | (frac * reach[a:b] >= length[a:b] - self.tolerance_m)
        self.ray_seconds += time.perf_counter() - t0
        self.rays_cast += len(starts)
        return out

    def film_m(self, ex: Exposures) -> np.ndarray:
        """(n,) dry film per vertex in metres of the exposures ``ex``.

        For each step: the spray-model rate on every vertex (dense numpy), one ray to each vertex
        with a positive rate within ``max_distance_m`` of the bell, rate x dose added to the painted ones.
        """
        V, N = self.V, self.N
        n = len(V)
        out = np.zeros(n)
        s0 = self.spray.standoff_m
        dose = ex.dose_s
        pend_s, pend_v, pend_w, pending = [], [], [], 0

        def flush():
            nonlocal pend_s, pend_v, pend_w, pending
            if pending:
                s, v, w = np.concatenate(pend_s), np.concatenate(pend_v), np.concatenate(pend_w)
                ok = self.painted(ex.bell_positions[s], V[v])
                out[:] += np.bincount(v[ok], weights=w[ok], minlength=n)
            pend_s, pend_v, pend_w, pending = [], [], [], 0

        for k in range(len(ex)):
            rate = film_rate_m_s(ex.bell_positions[k], ex.spray_axes[k], V, N, self.profile, s0)
            self.vertex_samples += n
            d = V - ex.bell_positions[k]
            v = np.flatnonzero((rate > 0) & (np.einsum("ij,ij->i", d, d) <= self.max_distance_m ** 2))
            if len(v) == 0:
                continue
            pend_s.append(np.full(len(v), k, np.int64))
            pend_v.append(v)
            pend_w.append(rate[v] * dose[k])
            pending += len(v)
            if pending >= MAX_BATCH:
                flush()
        flush()
        return out

    def film_um(self, ex: Exposures) -> np.ndarray:
        """(n,) dry film per vertex in micrometres of the exposures ``ex``."""
        return self.film_m(ex) * 1e6


def raytest_film_um(surface: Surface, exposures: Exposures, spray: SprayConfig | None = None, *,
                    tolerance_m: float = 1e-4, num_threads: int = 0) -> np.ndarray:
    """Dry film per vertex (um) of ``exposures`` on ``surface``, one PyBullet ray per (step, vertex) pair.

    The reference way of ``RaytestFilm`` (see the module docstring: same physics as
    ``paint.deposition.deposit``, much slower); returns (n,) float64 micrometres.
    """
    if not isinstance(exposures, Exposures):
        raise InputError("raytest_film_um needs Exposures (paint.deposition.exposure_steps)")
    with RaytestFilm(surface, spray or SprayConfig(), tolerance_m=tolerance_m, num_threads=num_threads) as rt:
        return rt.film_um(exposures)
