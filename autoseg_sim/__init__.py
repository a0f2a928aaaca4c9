"""autoseg_sim: hierarchical segmentation of car-body surfaces into spray-painting trajectories.

The public API is re-exported here lazily (importing ``autoseg_sim`` is cheap;
each name loads its module on first use).
"""
from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "Surface": "autoseg_sim.geometry.surface",
    "load_surface": "autoseg_sim.geometry.load",
    "repair": "autoseg_sim.geometry.repair",
    "curvature": "autoseg_sim.geometry.curvature",
    "Curvature": "autoseg_sim.geometry.curvature",
    "scene": "autoseg_sim.scenes.registry",
    "Scene": "autoseg_sim.scenes.registry",
    "segment": "autoseg_sim.segmentation.pipeline",
    "Segmentation": "autoseg_sim.segmentation.result",
    "plan": "autoseg_sim.planning.plan",
    "Trajectory": "autoseg_sim.trajectory",
    "deposit": "autoseg_sim.paint.deposition",
    "score": "autoseg_sim.paint.score",
    "run": "autoseg_sim.api",
    "replay": "autoseg_sim.sim.replay",
    "RunResult": "autoseg_sim.api",
    "InputError": "autoseg_sim.errors",
    "StageError": "autoseg_sim.errors",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'autoseg_sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + __all__)
