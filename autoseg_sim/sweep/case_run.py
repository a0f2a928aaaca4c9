"""One case of a sweep: an ordinary run into ``DIR/cases/<case id>/`` and its row of the results.

``run_case`` is what a Dask worker executes.  It never raises for a bad case: an ``InputError``
(or any other failure) becomes the row's one-line ``error``, so one case never stops the others.
The case folder holds the usual outputs of ``autoseg-sim run`` plus ``case.json``: the case, the
fingerprint of its inputs and code (``case_fingerprint``) and its row.  A case whose ``case.json``
records the same fingerprint and no error is finished, and a rerun of the sweep skips it
(``finished_row``).

A row (``row_from_score``): ``case``, ``body``, ``planner``, ``robots``, one column per varied key
(``plan.spacing_m``), every numeric field of ``score.json`` under its name, nested ones joined with
dots (``cv``, ``robot.collisions``, ``deposition.sprayed_volume_m3``; lists such as ``per_cell``
are left out), ``seconds.<step>`` per step, ``seconds.total``, ``worker`` and ``error``.

Example
-------
>>> row_from_score({"cv": 0.1, "robot": {"collisions": 3, "used": True}, "per_cell": [{"cv": 1}],
...                 "planner": "raster"})
{'cv': 0.1, 'robot.collisions': 3, 'robot.used': True}
"""
from __future__ import annotations

import hashlib
import json
import os
import socket
import time
from pathlib import Path
from typing import Any, Mapping

from .spec import Case

#: The record of a case in its folder.
CASE_FILE = "case.json"


def row_from_score(score: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """The numeric and boolean fields of a score, nested ones under dotted names (lists dropped)."""
    out: dict[str, Any] = {}
    for key in sorted(score):
        value = score[key]
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(row_from_score(value, prefix=f"{name}."))
        elif isinstance(value, bool) or (isinstance(value, (int, float)) and value is not None):
            out[name] = value
    return out


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _input_files(source: str) -> list[Path]:
    """The files a body's surface is made from: the mesh file, or a scene file and the mesh it names."""
    import tomllib

    from ..data import scenes_dir

    p = Path(source)
    if p.suffix == "":
        p = scenes_dir() / f"{source}.toml"
    files = [p] if p.is_file() else []
    if p.suffix.lower() == ".toml" and p.is_file():
        try:
            mesh = tomllib.loads(p.read_text()).get("surface", {}).get("mesh")
        except (tomllib.TOMLDecodeError, UnicodeDecodeError, AttributeError):
            mesh = None
        if isinstance(mesh, str) and (p.parent / mesh).is_file():
            files.append(p.parent / mesh)
    return files


def case_fingerprint(case: Case, outputs: str) -> str:
    """A hash of everything a case's results depend on: body files, planner, robots, every value set,
    what is written, and the code (``job.code_fingerprint``)."""
    from ..job import code_fingerprint

    doc = {
        "body": case.body, "planner": case.planner, "robots": case.robots, "outputs": outputs,
        "config": case.config_tables(), "code": code_fingerprint(),
        "files": {str(f): _file_digest(f) for f in _input_files(case.source)},
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:16]


def case_dir(out: str | os.PathLike, case: Case) -> Path:
    return Path(out) / "cases" / case.id


def finished_row(out: str | os.PathLike, case: Case, outputs: str) -> dict[str, Any] | None:
    """The stored row of a case finished with the same fingerprint, else None."""
    f = case_dir(out, case) / CASE_FILE
    try:
        doc = json.loads(f.read_text())
    except (OSError, ValueError):
        return None
    if doc.get("fingerprint") != case_fingerprint(case, outputs) or doc.get("row", {}).get("error"):
        return None
    return doc["row"]


def base_row(case: Case) -> dict[str, Any]:
    return {"case": case.id, "body": case.body, "planner": case.planner, "robots": case.robots, **case.values}


def worker_name() -> str:
    """The Dask worker's name when run on one, else ``host:pid``."""
    try:
        from distributed import get_worker

        return str(get_worker().name)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def run_case(case: Case, out: str | os.PathLike, outputs: str = "all") -> dict[str, Any]:
    """Run ``case`` into ``out/cases/<id>/`` and return its row (``error`` empty on success)."""
    from ..errors import InputError
    from ..job import RunDir, load_job
    from ..progress import ProgressBar
    from ..workflow import simulate_step, surface_step

    t0 = time.perf_counter()
    row = base_row(case)
    bar = ProgressBar(enabled=False)
    fp = case_fingerprint(case, outputs)
    try:
        job = load_job(case.source, config_path=case.config_tables())
        rd = RunDir.create(case_dir(out, case))
        with rd.locked():
            pictures = outputs == "all"
            surface_step(job, rd, progress=bar, picture=pictures)
            score = simulate_step(job, rd, planner=case.planner, use_robot=case.robots, progress=bar,
                                  recording=pictures, pictures=pictures)
            row.update(row_from_score(json.loads(rd.file("score.json").read_text())))
            row["error"] = ""
            del score
    except InputError as exc:
        row["error"] = str(exc).splitlines()[0] if str(exc) else "bad input"
    except Exception as exc:  # a case must not stop the sweep: its error is its row
        first = (str(exc).splitlines() or [""])[0]
        row["error"] = f"internal error: {type(exc).__name__}: {first}"[:500]
    row.update({f"seconds.{k}": round(v, 3) for k, v in bar.durations_s.items()})
    row["seconds.total"] = round(time.perf_counter() - t0, 3)
    row["worker"] = worker_name()
    if not row["error"]:
        from ..atomic_io import write_json

        write_json(case_dir(out, case) / CASE_FILE, {"case": base_row(case), "fixed": dict(case.fixed),
                                                      "fingerprint": fp, "row": row})
    return row
