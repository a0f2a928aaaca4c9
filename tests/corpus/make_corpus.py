"""Write the bad-input corpus files of ``tests/corpus/files/`` (run once; the files are committed).

    python tests/corpus/make_corpus.py

Every file is small and made here from first principles (no third-party data), so the corpus can be
regenerated and reviewed.  ``tests/test_bad_input_corpus.py`` runs each through the command line; the
cases that need the file system (a directory, a missing file, a symbolic-link loop, an ``--out`` that
is a file) are made by the test itself.
"""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent / "files"


def grid(n: int = 6, size: float = 1.0, z: float = 0.0, offset=(0.0, 0.0, 0.0)):
    """A flat n x n vertex sheet of side ``size`` (V (n*n, 3), F (2(n-1)^2, 3), counter-clockwise)."""
    u = np.linspace(0.0, size, n)
    X, Y = np.meshgrid(u, u, indexing="xy")
    V = np.c_[X.ravel(), Y.ravel(), np.full(n * n, z)] + np.asarray(offset)
    F = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            F += [(a, a + 1, a + n + 1), (a, a + n + 1, a + n)]
    return V, np.asarray(F, dtype=np.int64)


def box(size=(1.0, 0.6, 0.4)):
    """A closed box with 12 outward triangles."""
    import trimesh

    m = trimesh.creation.box(extents=size)
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


def obj_text(V, F, *, negative: bool = False) -> str:
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in V]
    for f in F:
        if negative:  # relative indices: -1 is the last vertex written so far (all written first)
            lines.append("f " + " ".join(str(int(i) - len(V)) for i in f))
        else:
            lines.append("f " + " ".join(str(int(i) + 1) for i in f))
    return "\n".join(lines) + "\n"


def binary_stl(V, F) -> bytes:
    tri = V[F]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    out = [b"autoseg_sim corpus".ljust(80, b" "), struct.pack("<I", len(F))]
    for k in range(len(F)):
        out.append(struct.pack("<12fH", *n[k], *tri[k].ravel(), 0))
    return b"".join(out)


def write_all(root: Path = HERE) -> list[Path]:
    root.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(16)
    V, F = grid()
    files: dict[str, bytes | str] = {}
    files["empty.obj"] = ""
    files["nan_coordinates.obj"] = obj_text(V, F).replace("v 0.2 0 0", "v 0.2 nan 0", 1)
    files["inf_coordinates.obj"] = obj_text(V, F).replace("v 0.2 0 0", "v 0.2 inf 0", 1)
    files["garbage.stl"] = rng.integers(0, 256, 3000, dtype=np.uint8).tobytes()
    files["garbage.ply"] = rng.integers(0, 256, 3000, dtype=np.uint8).tobytes()
    full = binary_stl(*box())
    files["truncated.stl"] = full[: 84 + 50 * 5 + 17]  # the header says 12 triangles; 5 and a bit follow
    files["point_cloud.ply"] = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                                "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n")
    files["only_lines.obj"] = "v 0 0 0\nv 1 0 0\nv 1 1 0\nl 1 2\nl 2 3\n"
    files["index_out_of_range.obj"] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"
    files["zero_area.obj"] = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\n"
    Vb, Fb = box((4600.0, 1800.0, 1450.0))
    files["car_in_millimetres.stl"] = binary_stl(Vb, Fb)
    files["huge_coordinates.obj"] = obj_text(V * 1e6, F)  # a 1e6 m sheet: no unit makes it a car
    V2, F2 = grid(offset=(3000.0, 0.0, 0.0))  # a second sheet 3 km away
    files["components_kilometres_apart.obj"] = obj_text(np.r_[V, V2], np.r_[F, F2 + len(V)])
    files["unsupported_format.xyz"] = "0 0 0\n1 0 0\n0 1 0\n"
    # The valid oddities: they load, and the repair says what it did.
    files["negative_indices.obj"] = obj_text(V, F, negative=True)
    quads = []
    n = 6
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i + 1
            quads.append(f"f {a} {a + 1} {a + n + 1} {a + n}")
    apex = "v 0.5 -0.3 0\n"  # an apex below the sheet: a heptagon on the sheet's first row, fanned from it
    lines = obj_text(V, F).split("\n")
    verts = [ln for ln in lines if ln.startswith("v ")]
    files["ngons.obj"] = "\n".join(verts) + "\n" + apex + "\n".join(quads) + \
        f"\nf {len(V) + 1} 6 5 4 3 2 1\n"
    Vs, Fs = box()
    Ff = Fs.copy()
    Ff[::2] = Ff[::2, ::-1]  # every other face turned inside out
    files["half_faces_flipped.obj"] = obj_text(Vs, Ff)
    files["two_stacked_copies.obj"] = obj_text(np.r_[Vs, Vs], np.r_[Fs, Fs + len(Vs)])
    # Self-intersecting: a sheet and a second sheet crossing it through its middle (accepted, see README).
    Vx, Fx = grid()
    Vy = Vx[:, [0, 2, 1]] + np.array([0.0, 0.5, -0.5])
    files["self_intersecting.obj"] = obj_text(np.r_[Vx, Vy], np.r_[Fx, Fx + len(Vx)])
    # Configurations (for `run sphere_cap --config FILE`).
    files["config_unknown_table.toml"] = "[spary]\nstandoff_m = 0.2\n"
    files["config_unknown_key.toml"] = "[spray]\nstandof_m = 0.2\n"
    files["config_wrong_type.toml"] = "[plan]\nspacing_m = \"wide\"\n"
    files["config_nan.toml"] = "[spray]\nstandoff_m = nan\n"
    files["config_negative_length.toml"] = "[plan]\nspacing_m = -0.05\n"
    files["config_out_of_range.toml"] = "[paint]\ntolerance_fraction = 3.0\n"
    files["config_moved_key.toml"] = "[plan]\nstandoff_m = 0.2\n"
    files["config_not_toml.toml"] = "[spray\nstandoff_m = = 0.2\n"
    written = []
    for name, data in sorted(files.items()):
        p = root / name
        p.write_bytes(data if isinstance(data, bytes) else data.encode())
        written.append(p)
    return written


if __name__ == "__main__":
    for p in write_all():
        print(p.relative_to(HERE.parent.parent.parent), p.stat().st_size)
