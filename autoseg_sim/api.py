"""``autoseg_sim.run``: the whole job from Python, as ``autoseg-sim run`` does it.

Example
-------
>>> import autoseg_sim
>>> result = autoseg_sim.run("sphere_cap", robots=False, config={"surface": {"resolution_m": 0.1}})
>>> result.score["coverage_fraction"] > 0.9, result.files
(True, {})
>>> result.thickness_um.shape == (result.surface.n_vertices,), result.plan["planner"]
(True, 'hierarchical')
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np


@dataclass(frozen=True)
class RunResult:
    """What a run gives.

    score : dict, as ``score.json`` (film statistics in micrometres, coverage, transfer efficiency,
        cycle time, per cell, ``robot`` with the replay report when robots were used)
    plan : dict, as ``plan.json`` (parameters, cells, passes)
    segmentation : ``segmentation.result.Segmentation`` or None (raster planner)
    trajectory : the planned ``Trajectory``
    thickness_um : (n,) dry film per vertex of ``surface``, micrometres
    replay : the robot replay report (dict) or None without robots
    surface : the ``Surface`` the run painted
    files : output name -> path of every file written (empty with ``out=None``)
    """

    score: dict[str, Any]
    plan: dict[str, Any]
    segmentation: Any
    trajectory: Any
    thickness_um: np.ndarray
    replay: dict[str, Any] | None
    surface: Any
    files: dict[str, Path] = field(default_factory=dict)

    def show_recording(self, width: int | str = "auto", height: int | str = 600):
        """The run's recording as a notebook widget (``recording.notebook.show_recording``; needs
        ``out=DIR`` and the ``notebook`` extra)."""
        from .errors import InputError
        from .recording.notebook import show_recording

        if "recording.rrd" not in self.files:
            raise InputError("this run wrote no recording: run with out=DIR (and recording=True) to show one")
        return show_recording(self.files["recording.rrd"], width=width, height=height)


def _progress(progress):
    """A progress callback: the given one, a tqdm bar per step (``progress=True``, tqdm installed;
    in a notebook ``tqdm.auto`` draws widgets), or nothing."""
    if callable(progress):
        return progress
    if not progress:
        return lambda name, fraction: None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # no tqdm: the command line's bar on stderr
        from .progress import ProgressBar

        return ProgressBar()
    bars: dict[str, Any] = {}

    def update(name: str, fraction: float) -> None:
        bar = bars.get(name)
        if bar is None:
            bar = bars[name] = tqdm(total=100, desc=name, leave=True)
        bar.n = int(round(100 * min(max(fraction, 0.0), 1.0)))
        bar.refresh()
        if fraction >= 1.0:
            bar.close()

    return update


def _job(source, config, resolution, units):
    from .geometry.surface import Surface
    from .job import job_from_scene, load_job
    from .scenes.registry import Scene

    if isinstance(source, Surface):
        sc = Scene(name=source.name or "surface", description="a Surface given from Python", surface=source,
                   panel_labels=None, stage_config={}, resolution_m=None, source="python")
        return job_from_scene(sc, config)
    if isinstance(source, Scene):
        return job_from_scene(source, config)
    return load_job(os.fspath(source), resolution=resolution, units=units, config_path=config)


def run(source, out: str | os.PathLike | None = None, config: Mapping[str, Any] | str | os.PathLike | None = None,
        robots: bool = True, *, planner: str | None = None, resolution: float | None = None, units: str | None = None,
        progress: bool | Callable[[str, float], None] = False, recording: bool = True) -> RunResult:
    """Segment, plan, replay (with ``robots``) and score ``source``.

    Parameters
    ----------
    source : a built-in scene name, a scene file or mesh file path, a ``Surface`` or a ``Scene``
    out : output folder (every file ``autoseg-sim run`` writes, the recording with ``recording``),
        or None: nothing is written
    config : a mapping of run tables (``{"plan": {"spacing_m": 0.07}}``) or a TOML file, over the
        scene's own tables
    robots : replay on the booth's robots (False: the ideal planned trajectory)
    planner : "hierarchical" or "raster" (default: the configuration's)
    resolution, units : as the command line's ``--resolution`` and ``--units``
    progress : True for a progress bar (tqdm when installed), or a callback ``(step, fraction)``

    Raises ``InputError`` (one line) on bad input, as the command line does.

    Example
    -------
    >>> r = run("sphere_cap", robots=False, config={"surface": {"resolution_m": 0.1}, "plan": {"planner": "raster"}})
    >>> r.plan["planner"], r.segmentation is None, 0.0 < r.score["cv"] < 1.0
    ('raster', True, True)
    """
    from .job import MemoryRunDir, RunDir
    from .workflow import plan_step, simulate_step, surface_step

    bar = _progress(progress)
    job = _job(source, config, resolution, units)
    rd = MemoryRunDir() if out is None else RunDir.create(out)
    with rd.locked():
        surface_step(job, rd, progress=bar, picture=out is not None)
        planned = plan_step(job, rd, planner, progress=bar)
        score = simulate_step(job, rd, planner=planner, use_robot=robots, progress=bar,
                              recording=recording and out is not None, pictures=out is not None, planned=planned)
        if out is None:
            thickness = rd.arrays["thickness.npz"][1]
        else:
            with np.load(rd.file("thickness.npz")) as z:
                thickness = {k: z[k] for k in z.files}
        files = {} if out is None else {p.name: p for p in sorted(Path(rd.path).iterdir())
                                        if p.is_file() and not p.name.startswith(".")}
        score = rd.read_json("score.json")  # as written (floats as in the file)
    return RunResult(score=score, plan=dict(planned.doc), segmentation=planned.segmentation,
                     trajectory=planned.trajectory, thickness_um=np.asarray(thickness["thickness_um"]),
                     replay=dict(score.get("robot") or {}) if robots else None, surface=job.surface, files=files)
