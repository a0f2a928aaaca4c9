"""Independent level-set check shared by the segmentation tests (not a test module)."""
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


def level_set_curves(V, F, h, t):
    """Lengths of the connected components of the level set h = t (t not a vertex value), longest
    first: an independent check that walks the iso-line segments face by face."""
    fv = h[F]
    below = fv < t
    crossed = below.any(axis=1) & ~below.all(axis=1)
    Fc, bc = F[crossed], below[crossed]
    if len(Fc) == 0:
        return np.zeros(0)
    n = len(V)
    keys, pts = [], []
    for i in range(3):
        a, b = Fc[:, i], Fc[:, (i + 1) % 3]
        cut = bc[:, i] != bc[:, (i + 1) % 3]
        keys.append(np.where(cut, np.minimum(a, b) * n + np.maximum(a, b), -1))
        w = (t - h[a]) / np.where(h[b] != h[a], h[b] - h[a], 1.0)
        pts.append(V[a] + w[:, None] * (V[b] - V[a]))
    keys = np.stack(keys, axis=1)
    pts = np.stack(pts, axis=1)
    order = np.argsort(keys, axis=1)[:, 1:]  # the two crossed edges of each face
    k2 = np.take_along_axis(keys, order, axis=1)
    p2 = np.take_along_axis(pts, order[:, :, None], axis=1)
    seg_len = np.linalg.norm(p2[:, 0] - p2[:, 1], axis=1)
    uk, inv = np.unique(k2.ravel(), return_inverse=True)
    inv = inv.reshape(-1, 2)
    G = sp.csr_matrix((np.ones(len(inv)), (inv[:, 0], inv[:, 1])), shape=(len(uk), len(uk)))
    nc, lab = connected_components(G, directed=False)
    return np.sort(np.bincount(lab[inv[:, 0]], weights=seg_len, minlength=nc))[::-1]
