"""``segment()``: run the segmentation stages in order (geometric, topological, path).

Stages are found through a small registry of names -> (module, config
class, stage class), resolved lazily: a stage whose module is not there (not
built yet, or an optional part) is simply not available, and asking for it
is an ``InputError`` naming the stages that are.  A stage class is built
from its config object, ``StageClass(config)``, and has ``segment(surface,
segmentation) -> StageResult``, where ``segmentation`` holds the stages run
before it.

Configs come from the TOML tables named after the stages
(``SegmentConfig.from_tables``); tables of other names (a project file may
hold ``[plan]``, ``[robot]``, ...) are left alone.  A stage that raises
anything but an ``InputError`` or ``StageError`` is reported as
``StageError(stage, message, cell)`` (``cell`` taken from the exception's
``cell`` attribute when it has one), in the manner of noether.

Example
-------
>>> from autoseg_sim.geometry import primitives as P
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*P.sphere(1.0, 0.1))
>>> seen = []
>>> seg = segment(s, {"geometric": {"merge_tolerance": 0.2}}, stages=["geometric"],
...               progress=lambda name, f: seen.append((name, f)))
>>> seg.stage_names, seg.final.n_cells, seen
(('geometric',), 1, [('geometric', 0.0), ('geometric', 1.0)])
>>> segment(s, stages=["nonsense"])
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: unknown stage 'nonsense' (available: geometric...)
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping

from ..config import from_mapping, to_mapping
from ..errors import InputError, StageError
from .result import STAGE_ORDER, Segmentation

__all__ = ["StageSpec", "SegmentConfig", "segment", "register_stage", "available_stages", "known_stages",
           "resolve_stage", "DEFAULT_STAGES"]

#: Stages run when none are named: every available one of these, in this order.
DEFAULT_STAGES = ("geometric", "topological")


@dataclass(frozen=True)
class StageSpec:
    """Where a stage lives: ``module`` holds ``config_class`` and ``stage_class`` (names)."""

    name: str
    module: str
    config_class: str
    stage_class: str


_REGISTRY: dict[str, StageSpec] = {
    "geometric": StageSpec("geometric", "autoseg_sim.segmentation.geometric", "GeometricConfig", "GeometricStage"),
    "topological": StageSpec("topological", "autoseg_sim.segmentation.topological", "TopologicalConfig",
                             "TopologicalStage"),
}


def register_stage(name: str, module: str, config_class: str, stage_class: str, *, replace: bool = False) -> None:
    """Add a stage to the registry (e.g. the planner's ``path`` stage).

    Stages run in the order of ``result.STAGE_ORDER``; names not listed
    there run after those, in registration order.
    """
    if not name or not isinstance(name, str):
        raise InputError(f"stage name must be a non-empty string (got {name!r})")
    if name in _REGISTRY and not replace and _REGISTRY[name] != StageSpec(name, module, config_class, stage_class):
        raise InputError(f"stage '{name}' is already registered")
    _REGISTRY[name] = StageSpec(name, module, config_class, stage_class)


def _order_key(name: str) -> tuple[int, int]:
    if name in STAGE_ORDER:
        return (STAGE_ORDER.index(name), 0)
    return (len(STAGE_ORDER), list(_REGISTRY).index(name) if name in _REGISTRY else 0)


def known_stages() -> tuple[str, ...]:
    """Every registered stage name, in pipeline order (available or not)."""
    return tuple(sorted(_REGISTRY, key=_order_key))


def _load(name: str):
    spec = _REGISTRY[name]
    try:
        mod = importlib.import_module(spec.module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (spec.module == exc.name or spec.module.startswith(exc.name + ".")):
            return None  # the stage's module does not exist (yet)
        raise
    try:
        return getattr(mod, spec.config_class), getattr(mod, spec.stage_class)
    except AttributeError:
        return None


def available_stages() -> tuple[str, ...]:
    """The registered stages whose module and classes can be imported, in pipeline order."""
    return tuple(n for n in known_stages() if _load(n) is not None)


def resolve_stage(name: str):
    """``(config_class, stage_class)`` of a stage; ``InputError`` when it is unknown or not available."""
    got = _load(name) if name in _REGISTRY else None
    if got is None:
        raise InputError(f"unknown stage '{name}' (available: {', '.join(available_stages()) or 'none'})")
    return got


@dataclass(frozen=True)
class SegmentConfig:
    """The configuration of every stage.

    ``stages`` maps a stage name to its config object, or to the raw table of
    a stage that is not available here (checked if that stage is run).
    Stages without an entry use their default config.
    """

    stages: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def from_tables(cls, tables: Mapping[str, Any] | None) -> "SegmentConfig":
        """Read the ``[geometric]``, ``[topological]``, ... tables of a parsed TOML document.

        Each table of a registered stage is checked now (unknown keys and bad
        values are ``InputError``) when the stage is available; other tables
        are ignored.

        Example
        -------
        >>> c = SegmentConfig.from_tables({"geometric": {"smoothing_steps": 3}, "plan": {"x": 1}})
        >>> c.stage_config("geometric").smoothing_steps
        3
        """
        if tables is None:
            return cls({})
        if not isinstance(tables, Mapping):
            raise InputError(f"segmentation config must be a mapping of tables, got {type(tables).__name__}")
        out: dict[str, Any] = {}
        for name, table in tables.items():
            if name not in _REGISTRY:
                continue
            if not isinstance(table, Mapping):
                raise InputError(f"config [{name}] must be a table, got {type(table).__name__}")
            got = _load(name)
            out[name] = from_mapping(got[0], table, section=name) if got is not None else dict(table)
        return cls(out)

    def stage_config(self, name: str):
        """The config object of stage ``name`` (its default when none was given)."""
        config_cls, _ = resolve_stage(name)
        value = self.stages.get(name)
        if value is None:
            return config_cls()
        if isinstance(value, config_cls):
            return value
        if isinstance(value, Mapping):
            return from_mapping(config_cls, value, section=name)
        raise InputError(f"config for stage '{name}' must be a {config_cls.__name__} or a table, "
                         f"got {type(value).__name__}")

    def to_mapping(self) -> dict[str, Any]:
        """Plain-dict form (for reports)."""
        out = {}
        for name, value in self.stages.items():
            out[name] = dict(value) if isinstance(value, Mapping) else to_mapping(value)
        return out


def _stage_list(stages) -> tuple[str, ...]:
    if stages is None:
        avail = set(available_stages())
        names = tuple(n for n in DEFAULT_STAGES if n in avail)
        if not names:
            raise InputError("no segmentation stage is available")
        return names
    if isinstance(stages, str):
        names = tuple(s.strip() for s in stages.split(",") if s.strip())
    else:
        names = tuple(stages)
    if not names:
        raise InputError("no stages given")
    for n in names:
        if not isinstance(n, str):
            raise InputError(f"stage names must be strings (got {n!r})")
        resolve_stage(n)
    if len(set(names)) != len(names):
        raise InputError(f"stages repeat: {', '.join(names)}")
    ordered = tuple(sorted(names, key=_order_key))
    if ordered != names:
        raise InputError(f"stages must be given in pipeline order ({', '.join(ordered)}), got {', '.join(names)}")
    return names


def segment(surface, config: SegmentConfig | Mapping[str, Any] | None = None, *,
            stages: Iterable[str] | str | None = None,
            progress: Callable[[str, float], None] | None = None, spray=None) -> Segmentation:
    """Segment a surface by running the stages in order.

    Parameters
    ----------
    surface : Surface (metres)
    config : SegmentConfig, or a mapping of stage tables (as read from TOML), or None for defaults
    stages : stage names in pipeline order (a list or a comma-separated
        string); default: every available stage of ``DEFAULT_STAGES``
    progress : callable ``(stage_name, fraction)``, called with 0.0 before and
        1.0 after each stage (for a progress bar; the algorithms never print)
    spray : the ``[spray]`` configuration (``paint.spray_profiles.SprayConfig``) that the stages'
        computed defaults derive from (pattern footprint, pass spacing; ``spray_scales``); None:
        the spray defaults.  Handed to every stage class with ``uses_spray = True``.

    Returns
    -------
    Segmentation with one ``StageResult`` per stage; its ``parameters`` hold
    the stages run and every stage's config.

    Raises
    ------
    InputError
        Not a Surface, an unknown or unavailable stage, a bad config value.
    StageError
        A stage failed unexpectedly.

    Example
    -------
    >>> from autoseg_sim.scenes.registry import scene
    >>> seg = segment(scene("sphere_cap", resolution=0.1).surface)
    >>> seg.stage_names, len(seg.final.cells) >= 1
    (('geometric', 'topological'), True)
    """
    from ..geometry.surface import Surface

    if not isinstance(surface, Surface):
        raise InputError(f"segment needs a Surface, got {type(surface).__name__}")
    if config is None:
        config = SegmentConfig()
    elif not isinstance(config, SegmentConfig):
        config = SegmentConfig.from_tables(config)
    names = _stage_list(stages)
    stage_objs = []
    for name in names:
        _, stage_cls = resolve_stage(name)
        cfg = config.stage_config(name)
        stage = stage_cls(cfg, spray=spray) if getattr(stage_cls, "uses_spray", False) else stage_cls(cfg)
        stage_objs.append((name, cfg, stage))
    params = {"stages": list(names), "config": {n: to_mapping(c) for n, c, _ in stage_objs}}
    if any(getattr(st, "uses_spray", False) for _, _, st in stage_objs):
        from .spray_scales import spray_scales

        params["spray_scales"] = spray_scales(spray).to_dict()
    seg = Segmentation(surface, (), params)
    for name, _, stage in stage_objs:
        if progress is not None:
            progress(name, 0.0)
        try:
            result = stage.segment(surface, seg)
        except (InputError, StageError):
            raise
        except Exception as exc:  # noqa: BLE001 - re-raised with the stage named
            msg = " ".join(str(exc).split()) or "(no message)"
            raise StageError(name, f"{type(exc).__name__}: {msg}", getattr(exc, "cell", None)) from exc
        if getattr(result, "name", None) != name:
            raise StageError(name, f"stage returned {type(result).__name__} named {getattr(result, 'name', None)!r}")
        seg = seg.with_stage(result)
        if progress is not None:
            progress(name, 1.0)
    return Segmentation(surface, seg.stages, params)
