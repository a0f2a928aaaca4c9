"""``autoseg-sim run`` killed with SIGKILL at several points: every output that exists parses, the
folder is not left locked, and the rerun finishes with the score of an uninterrupted run."""
from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

ARGS = ["run", "sphere_cap", "--no-robot", "--resolution", "0.05", "--quiet"]


def command(out: Path) -> list[str]:
    return [sys.executable, "-m", "autoseg_sim", *ARGS, "--out", str(out)]


def check_outputs_parse(out: Path, temporaries_allowed: bool) -> None:
    """Every output in ``out`` is complete: JSON parses, npz arrays load, pictures and the recording
    have their format's signature.  A killed writer may leave its hidden temporary file (never under
    an output's name); a finished run leaves none."""
    for p in out.iterdir():
        if p.name == ".autoseg-sim.lock":
            continue
        if p.name.startswith("."):
            assert temporaries_allowed and ".tmp" in p.name, f"temporary file left behind: {p.name}"
            continue
        if p.suffix == ".json":
            json.loads(p.read_text())
        elif p.suffix == ".npz":
            with np.load(p) as z:
                for k in z.files:
                    z[k]
                assert "fingerprint" in z.files, p.name
        elif p.suffix == ".png":
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", p.name
        elif p.suffix == ".rrd":
            assert p.read_bytes()[:4] == b"RRF2", p.name
        else:
            raise AssertionError(f"unexpected output {p.name}")


def kill_when(out: Path, name: str | None, delay_s: float = 0.0, timeout_s: float = 240.0) -> bool:
    """Start a run into ``out`` and SIGKILL it as soon as ``name`` appears (or after ``delay_s``).
    True if it was killed before it finished."""
    proc = subprocess.Popen(command(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    try:
        while proc.poll() is None and time.monotonic() - t0 < timeout_s:
            if (name is not None and (out / name).exists()) or (name is None and time.monotonic() - t0 >= delay_s):
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                return True
            time.sleep(0.002)
        return False
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def score_of(out: Path) -> dict:
    return json.loads((out / "score.json").read_text())


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("whole")
    subprocess.run(command(out), check=True, timeout=600, capture_output=True)
    return score_of(out)


@pytest.mark.parametrize("point", ["after 1 s", "surface_report.json", "segmentation.npz", "plan.json",
                                   "thickness.npz", "score.json", "recording.rrd"])
def test_run_killed_then_rerun_gives_the_same_score(point, tmp_path, uninterrupted):
    out = tmp_path / "out"
    if point.startswith("after"):
        kill_when(out, None, delay_s=float(point.split()[1]))
    else:
        kill_when(out, point)
    if out.exists():
        check_outputs_parse(out, temporaries_allowed=True)
    p = subprocess.run(command(out), timeout=600, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr  # a killed run does not leave the folder locked
    check_outputs_parse(out, temporaries_allowed=False)
    assert score_of(out) == uninterrupted
    manifest = json.loads((out / "manifest.json").read_text())["files"]
    for name, entry in manifest.items():  # after the rerun every output is what the manifest says
        data = (out / name).read_bytes()
        assert entry["bytes"] == len(data) and entry["sha256"] == hashlib.sha256(data).hexdigest(), name
    assert set(manifest) == {p.name for p in out.iterdir()} - {".autoseg-sim.lock", "manifest.json"}
