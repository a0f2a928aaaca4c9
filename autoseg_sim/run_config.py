"""The run configuration: every table of a run, parsed once into one frozen object.

A run is configured by TOML tables: the built-in defaults, then the scene
file's tables, then the ``--config`` file's (and, in Python, a mapping),
each overlaying the one before key by key.  ``RunConfig.from_layers`` checks
every layer where it comes from -- an unknown table or key is refused with
the nearest valid name, a key that moved is refused with its new place, a
wrong type, NaN or out-of-range value names the table, key, value and what
is allowed, all prefixed with the layer's name (the file) -- and builds one
frozen ``RunConfig`` that every step of the run receives.

Each quantity has one definition and one default: the target film and its
tolerance are ``[paint]`` (``FilmTarget``), the standoff is ``[spray]
standoff_m``.  ``TABLES`` lists every table and its config class;
``defaults_toml`` writes them all, with each key's default, unit and
meaning, as a TOML file that loads back unchanged.

Example
-------
>>> cfg = RunConfig.from_layers([("scene", {"paint": {"target_thickness_um": 20.0}}),
...                              ("my.toml", {"plan": {"spacing_m": 0.08}})])
>>> cfg.paint.target_thickness_um, cfg.plan.spacing_m, cfg.spray.standoff_m
(20.0, 0.08, 0.2)
>>> RunConfig.from_layers([("my.toml", {"plan": {"standoff_m": 0.25}})])
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: my.toml: [plan] standoff_m has moved to [spray] standoff_m (one standoff: the bell's reference standoff)
>>> RunConfig.from_layers([("my.toml", {"spary": {}})])
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: my.toml: unknown table [spary] (did you mean [spray]?)
"""
from __future__ import annotations

import dataclasses
import hashlib
import importlib
import typing
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

from .config import ConfigTable, allowed_text, check_field, config_fields, unknown_message
from .errors import InputError
from .geometry.units import UNITS

#: Every table of the run configuration, in the order of a run: name -> "module:Class".
TABLES: dict[str, str] = {
    "surface": "autoseg_sim.run_config:SurfaceOptions",
    "paint": "autoseg_sim.paint.film_target:FilmTarget",
    "paint_target": "autoseg_sim.paint.paint_target:PaintTargetConfig",
    "geometric": "autoseg_sim.segmentation.geometric:GeometricConfig",
    "topological": "autoseg_sim.segmentation.topological:TopologicalConfig",
    "plan": "autoseg_sim.planning.plan:PlanConfig",
    "path": "autoseg_sim.planning.path_config:PathConfig",
    "spray": "autoseg_sim.paint.spray_profiles:SprayConfig",
    "robot": "autoseg_sim.sim.config:RobotConfig",
    "score": "autoseg_sim.paint.score:ScoreConfig",
    "recording": "autoseg_sim.recording.config:RecordingConfig",
}

#: Keys that moved: (table, key) -> (new table, new key, why).
MOVED: dict[tuple[str, str], tuple[str, str, str]] = {
    ("plan", "standoff_m"): ("spray", "standoff_m", "one standoff: the bell's reference standoff"),
    ("score", "target_thickness_um"): ("paint", "target_thickness_um", "one target film"),
    ("score", "tolerance_fraction"): ("paint", "tolerance_fraction", "one tolerance"),
    ("recording", "tolerance_fraction"): ("paint", "tolerance_fraction", "one tolerance"),
}

#: Keys of a scene file's ``[surface]`` that choose the surface itself (not options of a run).
SURFACE_SOURCE_KEYS = ("generator", "mesh", "params")


@dataclass(frozen=True)
class SurfaceOptions(ConfigTable):
    """The ``[surface]`` options a ``--config`` file may override (the surface itself is chosen by
    SCENE_OR_MESH: a scene's generator or mesh file)."""

    section = "surface"

    resolution_m: float | None = field(default=None, metadata={
        "min": 1e-4, "max": 1.0, "unit": "m",
        "doc": "target edge length: of a generated surface, or the refinement target of a mesh file's repair",
        "computed": "the scene file's resolution_m (generators: their own default; meshes: 1/100 of the "
                    "bounding-box diagonal)"})
    units: str | None = field(default=None, metadata={
        "choices": tuple(UNITS), "doc": "unit of a mesh file's coordinates",
        "computed": "the scene file's units, else m"})
    cad_tolerance_m: float | None = field(default=None, metadata={
        "gt": 0.0, "max": 0.1, "unit": "m",
        "doc": "chord tolerance of a STEP file's tessellation (OpenCASCADE's linear deflection)",
        "computed": "the scene file's cad_tolerance_m, else 0.001"})


def table_class(name: str) -> type:
    """The config class of table ``name`` (``InputError`` with the nearest name when unknown)."""
    spec = TABLES.get(name)
    if spec is None:
        raise InputError(unknown_message("config", "table", name, TABLES, wrap=lambda s: f"[{s}]"))
    mod, cls = spec.split(":")
    return getattr(importlib.import_module(mod), cls)


def _strip(msg: str) -> str:
    return msg[len("config "):] if msg.startswith("config ") else msg


def check_tables(tables: Mapping[str, Any], where: str) -> dict[str, dict[str, Any]]:
    """The tables of one layer with every key checked and every value coerced (``InputError``
    prefixed with ``where`` on the first problem)."""
    if not isinstance(tables, Mapping):
        raise InputError(f"{where}: must be a mapping of tables")
    out: dict[str, dict[str, Any]] = {}
    for name, table in tables.items():
        if name not in TABLES:
            msg = unknown_message("", "table", name, TABLES, wrap=lambda s: f"[{s}]")
            raise InputError(f"{where}{msg}")
        if not isinstance(table, Mapping):
            raise InputError(f"{where}: '{name}' must be a table [{name}], got {table!r}")
        cls = table_class(name)
        hints = typing.get_type_hints(cls)
        fields = {f.name: f for f in config_fields(cls)}
        checked = {}
        for key, value in table.items():
            if (name, key) in MOVED:
                t2, k2, why = MOVED[(name, key)]
                raise InputError(f"{where}: [{name}] {key} has moved to [{t2}] {k2} ({why})")
            if name == "surface" and key in SURFACE_SOURCE_KEYS:
                raise InputError(f"{where}: [surface] {key}: the surface is chosen by SCENE_OR_MESH (a scene "
                                 "or a mesh file), not by a config file")
            if key not in fields:
                raise InputError(f"{where}: " + _strip(unknown_message(f"config [{name}]", "key", key, fields)))
            try:
                checked[key] = check_field(name, fields[key], hints[key], value)
            except InputError as exc:
                raise InputError(f"{where}: {_strip(str(exc))}") from None
        out[name] = checked
    return out


def _build(name: str, values: Mapping[str, Any]) -> ConfigTable:
    cls = table_class(name)
    try:
        return cls(**values)
    except InputError:
        raise
    except TypeError as exc:  # pragma: no cover - check_tables refuses unknown keys first
        raise InputError(f"config [{name}]: {exc}") from None


@dataclass(frozen=True)
class RunConfig:
    """Every table of a run (see ``TABLES``), each a frozen ``ConfigTable``.

    Build it with ``from_layers`` (or ``from_tables`` for one mapping); ``RunConfig()`` is the
    built-in defaults.  ``table(name)`` gives a table by name, ``to_tables`` the plain values,
    ``fingerprint(*names)`` a short hash of the named tables' values (defaults included, so an
    explicit default and an omitted key give the same fingerprint).
    """

    surface: Any = None
    paint: Any = None
    paint_target: Any = None
    geometric: Any = None
    topological: Any = None
    plan: Any = None
    path: Any = None
    spray: Any = None
    robot: Any = None
    score: Any = None
    recording: Any = None

    def __post_init__(self):
        for name in TABLES:
            v = getattr(self, name)
            cls = table_class(name)
            if v is None:
                object.__setattr__(self, name, cls())
            elif not isinstance(v, cls):
                raise InputError(f"config [{name}] must be a {cls.__name__}, got {type(v).__name__}")

    # ----------------------------------------------------------------- build
    @classmethod
    def from_layers(cls, layers: Sequence[tuple[str, Mapping[str, Any]]]) -> "RunConfig":
        """Overlay ``(where, tables)`` layers key by key (later ones win) into one configuration;
        each layer is checked first, its problems named with ``where``."""
        merged: dict[str, dict[str, Any]] = {}
        for where, tables in layers:
            for name, table in check_tables(tables or {}, where).items():
                merged.setdefault(name, {}).update(table)
        return cls(**{name: _build(name, values) for name, values in merged.items()})

    @classmethod
    def from_tables(cls, tables: Mapping[str, Any] | None, where: str = "config") -> "RunConfig":
        """From one mapping of tables (a parsed TOML document)."""
        return cls.from_layers([(where, tables or {})])

    def replace(self, tables: Mapping[str, Mapping[str, Any]], where: str = "config") -> "RunConfig":
        """A copy with the keys of ``tables`` overriding this configuration's values."""
        return RunConfig.from_layers([("defaults", self.to_tables(omit_none=True)), (where, tables)])

    # ----------------------------------------------------------------- read
    def table(self, name: str) -> ConfigTable:
        """The table ``name`` (``InputError`` when unknown)."""
        table_class(name)
        return getattr(self, name)

    def to_tables(self, names: Iterable[str] | None = None, *, omit_none: bool = False) -> dict[str, dict]:
        """Plain values of the named tables (default all), for reports and fingerprints."""
        out = {}
        for name in (names if names is not None else TABLES):
            d = dataclasses.asdict(self.table(name))
            out[name] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()
                         if not (omit_none and v is None)}
        return out

    def fingerprint(self, *names: str) -> str:
        """A short hash of the named tables' values."""
        from .atomic_io import dumps_json

        return hashlib.sha256(dumps_json(self.to_tables(names)).encode()).hexdigest()[:16]


# --------------------------------------------------------------- reference
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)  # the shortest text that reads back as the same number (valid TOML)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _wrap(text: str, width: int = 96, prefix: str = "# ") -> list[str]:
    import textwrap

    return [prefix + ln for ln in textwrap.wrap(text, width - len(prefix))] or [prefix.rstrip()]


def field_reference(name: str) -> list[dict[str, Any]]:
    """Every key of table ``name``: key, default, unit, allowed values, meaning, how it is computed."""
    cls = table_class(name)
    hints = typing.get_type_hints(cls)
    out = []
    for f in config_fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        out.append({"key": f.name, "default": default, "unit": f.metadata.get("unit", ""),
                    "allowed": allowed_text(hints[f.name], f.metadata), "doc": f.metadata.get("doc", ""),
                    "computed": f.metadata.get("computed")})
    return out


def table_doc(name: str) -> str:
    """The first sentence of table ``name``'s class docstring, without markup."""
    doc = (table_class(name).__doc__ or "").strip().split("\n\n")[0]
    text = " ".join(doc.split()).replace("``", "")
    end = text.find(". ")
    return text[:end + 1] if end >= 0 else text


def defaults_toml(config: RunConfig | None = None) -> str:
    """Every table and key as TOML, each key preceded by its meaning, unit and allowed values.

    With ``config`` the values are that configuration's (else the defaults).  Keys whose value is
    computed at run time (``None``) are written commented out with how they are computed.  The
    text loads back (``RunConfig.from_tables(tomllib.loads(text))``) into the same configuration.
    """
    cfg = config if config is not None else RunConfig()
    lines = ["# autoseg-sim run configuration: every table and key with its value.",
             "# Give any subset of these tables in a --config file (or a scene file) to override them.", ""]
    for name in TABLES:
        lines += _wrap(table_doc(name))
        lines.append(f"[{name}]")
        values = dataclasses.asdict(cfg.table(name))
        for ref in field_reference(name):
            v = values[ref["key"]]
            lines += _wrap(f"{ref['doc']} ({ref['allowed']})" if ref["doc"] else f"({ref['allowed']})")
            if v is None:
                lines.append(f"# {ref['key']} = <computed: {ref['computed'] or 'at run time'}>")
            else:
                lines.append(f"{ref['key']} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)


def reference_markdown() -> str:
    """The reference of every table and key as Markdown (docs/configuration.md)."""
    out = ["# Configuration reference", "",
           "Generated by `autoseg-sim config --markdown` from the configuration classes; do not edit by hand.",
           "A scene file or a `--config FILE` may give any of these tables; `--config` overrides the scene "
           "key by key. `autoseg-sim config --defaults` prints them all as a TOML file.", ""]
    for name in TABLES:
        out += [f"## [{name}]", "", table_doc(name), "", "| key | default | allowed | meaning |",
                "|---|---|---|---|"]
        for ref in field_reference(name):
            d = ref["default"]
            dv = f"computed: {ref['computed']}" if d is None else f"`{_toml_value(d)}`"
            doc = ref["doc"].replace("|", "\\|")
            out.append(f"| `{ref['key']}` | {dv} | {ref['allowed']} | {doc} |")
        out.append("")
    moved = [f"- `[{t}] {k}` is now `[{t2}] {k2}` ({why})" for (t, k), (t2, k2, why) in MOVED.items()]
    if moved:
        out += ["## Keys that moved", "", *moved, ""]
    return "\n".join(out)
