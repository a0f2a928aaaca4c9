"""Every export format written from a synthetic program and read back."""
import csv
import json
import math
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from autoseg_sim.export.decimate import decimate_program
from autoseg_sim.export.postprocessor import ExportContext, get_postprocessor
from autoseg_sim.export.program import RobotProgram

JOINTS = ("rail_x", "joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")


@pytest.fixture
def program():
    """Two passes along x at 1 m/s and 0.8 m/s with a turn between them, the tool tilting slowly;
    the spray on over the passes (flow 300 then 240 cc/min), off in the turn."""
    rng = np.random.default_rng(3)
    t, P, spray, flow, cell, pid = [], [], [], [], [], []
    time = 0.0
    for k, (y, v, f) in enumerate(((0.0, 1.0, 300.0), (0.1, 0.8, 240.0))):
        xs = np.linspace(0, 1.2, 121) if k == 0 else np.linspace(1.2, 0, 121)
        for i, x in enumerate(xs):
            if i or k:
                time += 0.01 / v
            t.append(time)
            P.append([x, y, 0.8 + 0.05 * math.sin(3 * x)])
            spray.append(0.1 <= x <= 1.1)
            flow.append(f if 0.1 <= x <= 1.1 else 0.0)
            cell.append(0)
            pid.append(k)
        if k == 0:
            for j in range(1, 10):  # the turn
                time += 0.05
                t.append(time)
                P.append([1.2 + 0.05 * math.sin(math.pi * j / 10), 0.01 * j, 0.8 + 0.05 * math.sin(3.6)])
                spray.append(False)
                flow.append(0.0)
                cell.append(0)
                pid.append(-1)
    n = len(t)
    T = np.tile(np.eye(4), (n, 1, 1))
    tilt = np.linspace(0, 0.3, n)
    T[:, :3, :3] = Rotation.from_euler("ZYX", np.c_[np.linspace(0, 0.5, n), tilt, np.full(n, math.pi)]).as_matrix()
    T[:, :3, 3] = P
    q = np.c_[np.linspace(-0.5, 0.7, n), rng.uniform(-2, 2, (n, 6))]
    return RobotProgram("left", JOINTS, np.array(t), q, T, np.array(spray), np.array(flow), np.array(cell),
                        np.array(pid), np.eye(4))


def write(fmt, program, tmp_path):
    pp = get_postprocessor(fmt)
    prog = decimate_program(program) if pp.decimated else program
    path = tmp_path / f"left{pp.suffix}"
    pp.write(prog, path, ExportContext(source="test"))
    return prog, path.read_text()


def test_joints_csv(program, tmp_path):
    _, text = write("joints-csv", program, tmp_path)
    rows = list(csv.DictReader(text.splitlines()))
    assert list(rows[0]) == ["time_s", "rail_x_m", *(f"joint_{i}_deg" for i in range(1, 7)), "tcp_speed_mm_s",
                             "spray_on", "flow_cc_min", "cell", "pass"]
    assert len(rows) == len(program)
    q = np.array([[float(r["rail_x_m"])] + [math.radians(float(r[f"joint_{i}_deg"])) for i in range(1, 7)] for r in rows])
    assert np.abs(q - program.q).max() < 1e-6
    speeds = np.array([float(r["tcp_speed_mm_s"]) for r in rows])
    d = np.linalg.norm(np.diff(program.positions_m, axis=0), axis=1) / np.diff(program.time_s) * 1000
    assert np.abs(speeds[:-1] - d).max() < 1e-3 and speeds[-1] == 0
    assert 1000 <= np.median(speeds[10:100]) < 1011 and 800 <= np.median(speeds[140:230]) < 809  # 1 and 0.8 m/s in x
    assert [int(r["spray_on"]) for r in rows] == program.spray_on.astype(int).tolist()
    assert float(rows[-1]["time_s"]) == pytest.approx(program.time_s[-1], abs=1e-6)


def test_joint_trajectory_json(program, tmp_path):
    _, text = write("joint-trajectory", program, tmp_path)
    doc = json.loads(text)
    assert doc["joint_names"] == list(JOINTS)
    pts = doc["points"]
    t = np.array([p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in pts])
    assert np.abs(t - (program.time_s - program.time_s[0])).max() < 1e-9
    assert all(0 <= p["time_from_start"]["nanosec"] < 1_000_000_000 for p in pts)
    q = np.array([p["positions"] for p in pts])
    v = np.array([p["velocities"] for p in pts])
    assert np.abs(q - program.q).max() < 1e-9
    i = 50  # a central difference
    expect = (program.q[i + 1] - program.q[i - 1]) / (program.time_s[i + 1] - program.time_s[i - 1])
    assert np.allclose(v[i], expect) and not v[0].any() and not v[-1].any()


def test_tcp_csv(program, tmp_path):
    _, text = write("tcp-csv", program, tmp_path)
    rows = list(csv.DictReader(text.splitlines()))
    P = np.array([[float(r[k]) for k in ("x_mm", "y_mm", "z_mm")] for r in rows]) / 1000
    assert np.abs(P - program.positions_m).max() < 1e-6
    Q = np.array([[float(r[k]) for k in ("qw", "qx", "qy", "qz")] for r in rows])
    R = Rotation.from_quat(Q[:, [1, 2, 3, 0]]).as_matrix()
    assert np.abs(R - program.world_from_tool[:, :3, :3]).max() < 1e-6
    events = [(i, r["brush"]) for i, r in enumerate(rows) if r["brush"]]
    assert [i for i, _ in events] == program.spray_switches().tolist()
    assert [e for _, e in events] == ["on", "off", "on", "off"]


def parse_rapid(text):
    targets = {}
    for m in re.finditer(r"CONST robtarget p(\d+) := \[\[([^\]]*)\],\[([^\]]*)\],\[([^\]]*)\],\[([^\]]*)\]\];", text):
        targets[int(m.group(1))] = (np.array(m.group(2).split(","), float), np.array(m.group(3).split(","), float),
                                    [int(x) for x in m.group(4).split(",")], float(m.group(5).split(",")[0]))
    speeds = {m.group(1): float(m.group(2)) for m in re.finditer(r"CONST speeddata (\w+) := \[([\d.]+),", text)}
    moves, brush_after = [], {}
    for line in text.split("PROC main()")[1].splitlines():
        m = re.match(r"\s*(PaintL|MoveL) p(\d+), (\w+)(?:\\T:=([\d.]+))?, (z\d+)", line)
        if m:
            moves.append((m.group(1), int(m.group(2)), m.group(3), m.group(4)))
        b = re.match(r"\s*SetBrush (\d+);", line)
        if b and moves:
            brush_after[moves[-1][1]] = int(b.group(1))
    return targets, speeds, moves, brush_after


def test_rapid_targets_brushes_and_time(program, tmp_path):
    prog, text = write("rapid", program, tmp_path)
    assert text.startswith("MODULE autoseg_left") and text.rstrip().endswith("ENDMODULE")
    assert text.count("PROC main()") == 1 and "ENDPROC" in text
    targets, speeds, moves, brush_after = parse_rapid(text)
    assert len(targets) == len(prog) < len(program) / 2  # decimated
    for k, (pos, quat, conf, rail) in targets.items():
        assert np.abs(pos / 1000 - prog.positions_m[k]).max() < 1e-4  # 0.1 mm
        R = Rotation.from_quat(quat[[1, 2, 3, 0]]).as_matrix()
        assert np.abs(R - prog.world_from_tool[k, :3, :3]).max() < 1e-6
        assert abs(rail / 1000 - prog.q[k, 0]) < 1e-6 and len(conf) == 4
    switches = prog.spray_switches().tolist()
    assert sorted(k for k, b in brush_after.items()) == sorted(switches + [
        k for k in range(1, len(prog)) if prog.spray_on[k] and prog.spray_on[k - 1] and prog.flow_cm3_min[k] != prog.flow_cm3_min[k - 1]])
    assert {brush_after[s] for s in switches if not prog.spray_on[s]} == {0}
    assert len({brush_after[s] for s in switches if prog.spray_on[s]}) == 2  # 300 and 240 cc/min
    assert all((kind == "PaintL") == bool(prog.spray_on[k - 1]) for kind, k, _, _ in moves)
    total = 0.0
    for _, k, speed, t in moves:
        L = np.linalg.norm(prog.positions_m[k] - prog.positions_m[k - 1]) * 1000
        total += float(t) if t else L / speeds[speed]
    assert total == pytest.approx(program.duration_s, rel=0.01)
    # every original sample lies within 0.5 mm of the programmed path
    P = program.positions_m
    rows = [int(np.argmin(np.abs(program.time_s - t))) for t in prog.time_s]
    for a, b in zip(rows[:-1], rows[1:]):
        seg = P[b] - P[a]
        X = P[a:b + 1] - P[a]
        tt = np.clip(X @ seg / max(seg @ seg, 1e-30), 0, 1)
        assert np.linalg.norm(X - tt[:, None] * seg, axis=1).max() <= 0.5e-3 + 1e-9


def parse_krl(text):
    moves, vel, trig, pending = [], None, {}, []
    for line in text.splitlines():
        m = re.match(r"\$VEL\.CP = ([\d.]+)", line)
        if m:
            vel = float(m.group(1))
        t = re.match(r"TRIGGER WHEN DISTANCE=1 DELAY=0 DO \$OUT\[1\]=(TRUE|FALSE)", line)
        if t:
            pending.append(t.group(1) == "TRUE")
        m = re.match(r"LIN \{E6POS: X ([-\d.]+), Y ([-\d.]+), Z ([-\d.]+), A ([-\d.]+), B ([-\d.]+), C ([-\d.]+), E1 ([-\d.]+)\} C_DIS", line)
        if m:
            vals = [float(x) for x in m.groups()]
            moves.append((np.array(vals[:3]), np.array(vals[3:6]), vals[6], vel))
            if pending:
                trig[len(moves)] = pending[-1]
                pending = []
    return moves, trig


def test_krl_positions_triggers_and_time(program, tmp_path):
    prog, text = write("krl", program, tmp_path)
    assert text.startswith("&ACCESS RVP\nDEF autoseg_left()") and text.rstrip().endswith("END")
    assert re.search(r"^PTP \{E6AXIS: A1 [-\d.]+, A2 .*E1 [-\d.]+\}$", text, re.M)
    moves, trig = parse_krl(text)
    assert len(moves) == len(prog) - 1
    for k, (xyz, abc, e1, _) in enumerate(moves, start=1):
        assert np.abs(xyz / 1000 - prog.positions_m[k]).max() < 1e-4
        R = Rotation.from_euler("ZYX", abc, degrees=True).as_matrix()
        assert np.abs(R - prog.world_from_tool[k, :3, :3]).max() < 1e-5
        assert abs(e1 / 1000 - prog.q[k, 0]) < 1e-6
    assert trig == {int(s): bool(prog.spray_on[s]) for s in prog.spray_switches()}
    total = sum(np.linalg.norm(prog.positions_m[k] - prog.positions_m[k - 1]) / v
                for k, (_, _, _, v) in enumerate(moves, start=1))
    assert total == pytest.approx(program.duration_s, rel=0.01)


def test_unknown_format_is_a_one_line_error():
    from autoseg_sim.errors import InputError

    with pytest.raises(InputError, match="unknown export format 'fanuc' \\(known: joint-trajectory, joints-csv, krl, rapid, tcp-csv\\)"):
        get_postprocessor("fanuc")
