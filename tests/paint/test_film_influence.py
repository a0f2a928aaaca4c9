import numpy as np

from autoseg_sim.geometry.primitives import plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.deposition import deposit
from autoseg_sim.paint.film_influence import FilmInfluence
from autoseg_sim.paint.spray_profiles import SprayConfig
from autoseg_sim.trajectory import Trajectory


def _pass(z, x0=-0.1, x1=0.7, y=0.3, n=41, t=1.0):
    T = np.tile(np.diag([1.0, -1.0, -1.0, 1.0]), (n, 1, 1))
    T[:, :3, 3] = np.c_[np.linspace(x0, x1, n), np.full(n, y), np.full(n, z)]
    return Trajectory.from_arrays(np.linspace(0, t, n), T, np.ones(n, bool))


def test_the_matrix_with_unit_weights_is_the_film_build():
    """On a plate with an occluding strip above it, the influence matrix of the film build's own
    sub-steps (one column) gives the film build's vertex film."""
    V, F = plane(0.6, 0.6, edge_length=0.02)
    Vs, Fs = plane(0.1, 0.6, edge_length=0.02)
    s = Surface(np.r_[V, Vs + [0.25, 0.0, 0.05]], np.r_[F, Fs + len(V)])
    cfg = SprayConfig()
    from autoseg_sim.paint.deposition import exposure_steps

    traj = _pass(cfg.standoff_m)
    ex = exposure_steps(traj, cfg)
    ref = deposit(s, traj, cfg).thickness_um * 1e-6
    inf = FilmInfluence(s, cfg, s.vertices, s.vertex_normals)
    A = inf.matrix(ex.bell_positions, ex.spray_axes, ex.dose_s, np.zeros((len(ex), 1), np.int64),
                   np.ones((len(ex), 1)), 1)
    film = A @ np.ones(1)
    np.testing.assert_allclose(film, ref, rtol=1e-9, atol=1e-15)
    assert (film[:len(V)] == 0).sum() > 0          # the strip shades part of the plate


def test_columns_are_linear_in_their_weights():
    s = Surface(*plane(0.6, 0.6, edge_length=0.03))
    cfg = SprayConfig()
    rng = np.random.default_rng(0)
    k = 30
    B = np.c_[rng.uniform(0, 0.6, k), rng.uniform(0, 0.6, k), np.full(k, 0.2)]
    X = np.tile([0, 0, -1.0], (k, 1))
    cols = rng.integers(0, 4, (k, 2))
    w = rng.uniform(0, 1, (k, 2))
    inf = FilmInfluence(s, cfg, s.vertices, s.vertex_normals, occlusion=False)
    A = inf.matrix(B, X, np.full(k, 0.01), cols, w, 4)
    x = rng.uniform(0.5, 1.5, 4)
    # the same film by scaling each pose's dose by its weighted coefficients
    dose = 0.01 * np.einsum("kj,kj->k", w, x[cols])
    one = inf.matrix(B, X, dose, np.zeros((k, 1), np.int64), np.ones((k, 1)), 1)
    np.testing.assert_allclose(A @ x, one @ np.ones(1), rtol=1e-10, atol=1e-16)
