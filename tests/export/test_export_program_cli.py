"""``autoseg-sim export-program`` on a real run with the robots: FK of the exported joints puts the
TCP on the replayed trajectory, and the refusals are one line."""
import json
from types import SimpleNamespace

import numpy as np
import pytest

from autoseg_sim.cli import main


@pytest.fixture(scope="module")
def robot_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    assert main(["run", "sphere_cap", "--resolution", "0.08", "--out", str(out), "--quiet"]) == 0
    return out


def test_fk_of_the_exported_joints_is_the_replayed_tcp(robot_run, tmp_path, capsys):
    from autoseg_sim.export.program import load_programs
    from autoseg_sim.job import load_job
    from autoseg_sim.sim.link_frames import robot_link_frames

    assert main(["export-program", str(robot_run), "--format", "joint-trajectory", "--out", str(tmp_path), "--force"]) == 0
    programs, _ = load_programs(robot_run, force=True)
    job = load_job("sphere_cap", resolution=0.08)
    tracks = []
    for prog in programs:
        doc = json.loads((tmp_path / f"{prog.name}.json").read_text())
        assert doc["joint_names"][0] == "rail_x" and len(doc["points"]) == len(prog)
        tracks.append(SimpleNamespace(name=prog.name, q=np.array([p["positions"] for p in doc["points"]])))
    frames = robot_link_frames(job.config.robot, job.surface.bounds, tracks, max_frames=10**9)
    for prog, fr in zip(programs, frames):
        tcp = fr.world_from_link[:, fr.link_names.index("tcp")]
        err = np.linalg.norm(tcp[:, :3, 3] - prog.positions_m, axis=1)
        assert err.max() < 0.5e-3, (prog.name, err.max())
        axis_err = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", tcp[:, :3, 2], prog.world_from_tool[:, :3, 2]), -1, 1)))
        assert axis_err.max() < 0.5
        assert np.allclose(fr.world_from_rail, prog.world_from_rail)


def test_every_format_writes_one_file_per_robot_or_the_one_asked(robot_run, tmp_path, capsys):
    for fmt, suffix in (("joints-csv", ".csv"), ("tcp-csv", ".csv"), ("rapid", ".mod"), ("krl", ".src")):
        assert main(["export-program", str(robot_run), "--format", fmt, "--out", str(tmp_path / fmt), "--force"]) == 0
        assert sorted(p.name for p in (tmp_path / fmt).iterdir()) == [f"left{suffix}", f"right{suffix}"]
    one = tmp_path / "right.mod"
    assert main(["export-program", str(robot_run), "--format", "rapid", "--robot", "right", "--out", str(one),
                 "--force"]) == 0
    assert one.read_text() == (tmp_path / "rapid" / "right.mod").read_text()


def test_refusals(robot_run, tmp_path, capsys):
    ideal = tmp_path / "ideal"
    assert main(["run", "sphere_cap", "--resolution", "0.1", "--no-robot", "--out", str(ideal), "--quiet"]) == 0
    capsys.readouterr()
    cases = [
        ([str(ideal), "--format", "rapid", "--out", str(tmp_path / "x")], "a run without robots"),
        ([str(tmp_path / "nowhere"), "--format", "rapid", "--out", str(tmp_path / "x")], "run folder not found"),
        ([str(robot_run), "--format", "rapid", "--robot", "middle", "--out", str(tmp_path / "m.mod"), "--force"],
         "no robot 'middle'"),
        ([str(robot_run), "--format", "rapid", "--out", str(robot_run / "score.json"), "--force"], "is not a folder"),
        ([str(robot_run), "--format", "rapid", "--out", str(tmp_path), "--tolerance-mm", "0", "--force"], "--tolerance-mm"),
    ]
    # a run whose sprayed waypoints were not all reached: refused without --force, exported with it
    missed = tmp_path / "missed"
    missed.mkdir()
    (missed / "score.json").write_text("{}")
    with np.load(robot_run / "program.npz") as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"]))
    arrays["meta"] = np.array(json.dumps({**meta, "unreachable_spraying": 3}))
    np.savez(missed / "program.npz", **arrays)
    cases.append(([str(missed), "--format", "krl", "--out", str(tmp_path / "k")],
                  "3 sprayed waypoints were not reached by any robot"))
    for argv, words in cases:
        assert main(["export-program", *argv]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert words in err and "\n" not in err, err
    assert not (tmp_path / "x").exists() and not (tmp_path / "k").exists()
    assert main(["export-program", str(missed), "--format", "krl", "--out", str(tmp_path / "k"), "--force"]) == 0
    assert sorted(p.name for p in (tmp_path / "k").iterdir()) == ["left.src", "right.src"]
