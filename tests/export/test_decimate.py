import numpy as np

from autoseg_sim.export.decimate import keep_rows


def _max_deviation(P, rows):
    """Largest distance of any sample to the polyline through the kept rows (segment by segment)."""
    worst = 0.0
    for a, b in zip(rows[:-1], rows[1:]):
        seg = P[b] - P[a]
        X = P[a:b + 1] - P[a]
        t = np.clip(X @ seg / max(seg @ seg, 1e-30), 0, 1)
        worst = max(worst, float(np.linalg.norm(X - t[:, None] * seg, axis=1).max()))
    return worst


def test_an_arc_keeps_every_sample_within_the_tolerance_of_the_chords():
    th = np.linspace(0, np.pi / 2, 2001)
    R = 0.5
    P = np.c_[R * np.cos(th), R * np.sin(th), np.zeros_like(th)]
    axes = np.tile([0.0, 0.0, 1.0], (len(P), 1))
    rows = keep_rows(P, axes, np.ones(len(P), bool), tolerance_m=0.5e-3)
    assert _max_deviation(P, rows) <= 0.5e-3
    # chord sagitta R (1 - cos(a / 2)) <= tol gives the fewest chords an optimal cover needs
    n_min = int(np.ceil((np.pi / 2) / (2 * np.arccos(1 - 0.5e-3 / R))))
    assert n_min <= len(rows) - 1 <= 2 * n_min


def test_straight_noisy_line_keeps_only_what_must_stay():
    rng = np.random.default_rng(7)
    n = 500
    P = np.c_[np.linspace(0, 2, n), rng.normal(0, 0.1e-3, n), np.zeros(n)]
    spray = np.zeros(n, bool)
    spray[100:400] = True
    rows = keep_rows(P, np.tile([0.0, 0, 1], (n, 1)), spray)
    assert rows.tolist() == [0, 100, 400, n - 1]


def test_speed_flow_and_orientation_changes_are_kept():
    n = 101
    P = np.c_[np.linspace(0, 1, n), np.zeros(n), np.zeros(n)]
    speed = np.where(np.arange(n) < 60, 1.0, 0.5)
    flow = np.where(np.arange(n) < 30, 300.0, 250.0)
    ang = np.radians(np.where(np.arange(n) < 80, 0.0, 10.0 * (np.arange(n) - 80) / 20))
    axes = np.c_[np.sin(ang), np.zeros(n), np.cos(ang)]
    rows = keep_rows(P, axes, np.ones(n, bool), flow=flow, speed_m_s=speed)
    assert {30, 60, 80}.issubset(set(rows.tolist()))  # flow change, speed change, the bend of the tool axis
    # between the kept rows the tool axis stays within 0.5 deg of the interpolation
    for a, b in zip(rows[:-1], rows[1:]):
        for k in range(a + 1, b):
            t = (k - a) / (b - a)
            ax = (1 - t) * axes[a] + t * axes[b]
            ax /= np.linalg.norm(ax)
            assert np.degrees(np.arccos(np.clip(ax @ axes[k], -1, 1))) <= 0.5 + 1e-9
