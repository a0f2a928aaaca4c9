"""A sweep file: which bodies, planners and configuration values to run, and the cases they make.

The file is TOML::

    [sweep]
    bodies = ["sphere_cap", "cuboid_corner"]   # built-in scenes, scene files or mesh files
    planners = ["hierarchical", "raster"]      # default ["hierarchical"]
    robots = false                             # replay with the robots (default false)
    outputs = "all"                            # or "scores": no recording, no pictures

    [fixed]                                    # set for every case (optional)
    "surface.resolution_m" = 0.06

    [vary]                                     # each key with a list of values; the cases are the product
    "plan.spacing_m" = [0.06, 0.08]

    [zip]                                      # keys that change together: lists of equal length
    "spray.standoff_m" = [0.18, 0.22]
    "spray.flow_rate_cc_min" = [300, 360]

A key is ``table.key`` of the run configuration (``autoseg-sim config --defaults`` lists them); every
value is checked as a ``--config`` file's would be.  Relative paths of bodies resolve from the
sweep file's folder.  The cases are the product of bodies, planners, every ``[vary]`` list and the
rows of ``[zip]``; each case's id is a short hash of its body (as written), planner and values, so
adding a value to a list keeps the ids of the cases that were there.

Example
-------
>>> spec = parse_spec({"sweep": {"bodies": ["sphere_cap"], "planners": ["hierarchical", "raster"]},
...                    "vary": {"plan.spacing_m": [0.06, 0.08]}}, base_dir=".")
>>> [(c.planner, c.values["plan.spacing_m"]) for c in spec.cases]
[('hierarchical', 0.06), ('hierarchical', 0.08), ('raster', 0.06), ('raster', 0.08)]
>>> len({c.id for c in spec.cases}), spec.varied
(4, ('plan.spacing_m',))
"""
from __future__ import annotations

import hashlib
import itertools
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..errors import InputError

PLANNERS = ("hierarchical", "raster")
OUTPUTS = ("all", "scores")
SPEC_TABLES = ("sweep", "fixed", "vary", "zip")
SWEEP_KEYS = ("bodies", "planners", "robots", "outputs")


@dataclass(frozen=True)
class Case:
    """One run of a sweep: a body, a planner, robots or not, and the configuration values set."""

    body: str                      # as written in the sweep file (names the case)
    source: str                    # what ``load_job`` reads: a scene name or an absolute path
    planner: str
    robots: bool
    values: Mapping[str, Any]      # "table.key" -> value, the varied ones
    fixed: Mapping[str, Any] = field(default_factory=dict)

    @property
    def id(self) -> str:
        """A short hash of body, planner and varied values (stable when other values are added)."""
        doc = {"body": self.body, "planner": self.planner, "values": dict(sorted(self.values.items()))}
        return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:10]

    def config_tables(self) -> dict[str, dict[str, Any]]:
        """The ``--config`` tables of this case: the fixed values overlaid by the varied ones."""
        tables: dict[str, dict[str, Any]] = {}
        for dotted, value in {**self.fixed, **self.values}.items():
            table, key = dotted.split(".", 1)
            tables.setdefault(table, {})[key] = value
        return tables


@dataclass(frozen=True)
class SweepSpec:
    """The parsed sweep file."""

    bodies: tuple[str, ...]
    planners: tuple[str, ...]
    robots: bool
    outputs: str
    fixed: Mapping[str, Any]
    vary: Mapping[str, tuple]
    zipped: Mapping[str, tuple]
    base_dir: Path
    cases: tuple[Case, ...]

    @property
    def varied(self) -> tuple[str, ...]:
        """The keys that change between cases, in the file's order (``[vary]`` then ``[zip]``)."""
        return tuple(self.vary) + tuple(self.zipped)


def read_spec(path: str | os.PathLike) -> SweepSpec:
    """Read and check a sweep file (``InputError`` naming the file, table and key on any problem)."""
    from ..config import read_toml

    p = Path(path)
    if p.is_dir():
        raise InputError(f"sweep file {p} is a folder, not a TOML file")
    try:
        data = read_toml(p)
    except InputError as exc:
        raise InputError(str(exc).replace("config file", "sweep file", 1)) from None
    return parse_spec(data, base_dir=p.resolve().parent, where=f"sweep file {p}")


def _check_key(dotted: str, value: Any, where: str, table_name: str) -> Any:
    """The checked value of ``table.key`` (as a ``--config`` file's value would be checked)."""
    from ..config import nearest
    from ..run_config import TABLES, check_tables

    if not isinstance(dotted, str) or dotted.count(".") != 1:
        raise InputError(f"{where}: [{table_name}] {dotted!r}: a key is 'table.key', e.g. 'plan.spacing_m'")
    table, key = dotted.split(".")
    if table not in TABLES:
        near = nearest(table, sorted(TABLES))
        hint = f"did you mean '{near}.{key}'?" if near else f"tables: {', '.join(sorted(TABLES))}"
        raise InputError(f"{where}: [{table_name}] {dotted!r}: unknown table '{table}' ({hint})")
    checked = check_tables({table: {key: value}}, f"{where}: [{table_name}] {dotted!r}")
    return checked[table][key]


def _values(dotted: str, raw: Any, where: str, table_name: str) -> tuple:
    if not isinstance(raw, list) or not raw:
        raise InputError(f"{where}: [{table_name}] {dotted!r} must be a non-empty list of values, got {raw!r}")
    vals = tuple(_check_key(dotted, v, where, table_name) for v in raw)
    if len(set(map(repr, vals))) != len(vals):
        raise InputError(f"{where}: [{table_name}] {dotted!r} lists a value twice: {list(raw)!r}")
    return vals


def _resolve_body(body: Any, base_dir: Path, where: str) -> str:
    from ..scenes.scene_file import MESH_SUFFIXES

    if not isinstance(body, str) or not body.strip():
        raise InputError(f"{where}: [sweep] bodies must be scene names or file paths, got {body!r}")
    suffix = Path(body).suffix.lower()
    if suffix == ".toml" or suffix in MESH_SUFFIXES or os.sep in body:
        p = Path(body).expanduser()
        return str(p if p.is_absolute() else (base_dir / p).resolve())
    return body


def parse_spec(data: Mapping[str, Any], base_dir: str | os.PathLike, where: str = "sweep") -> SweepSpec:
    """A ``SweepSpec`` from the parsed TOML tables (see the module docstring for the form)."""
    from ..config import unknown_message

    base = Path(base_dir)
    for name in data:
        if name not in SPEC_TABLES:
            raise InputError(f"{where}{unknown_message('', 'table', name, SPEC_TABLES, wrap=lambda s: f'[{s}]')}")
    sw = data.get("sweep")
    if not isinstance(sw, Mapping):
        raise InputError(f"{where}: needs a [sweep] table with bodies = [...]")
    for key in sw:
        if key not in SWEEP_KEYS:
            raise InputError(f"{where}{unknown_message(' [sweep]', 'key', key, SWEEP_KEYS)}")
    bodies = sw.get("bodies")
    if not isinstance(bodies, list) or not bodies:
        raise InputError(f"{where}: [sweep] bodies must be a non-empty list, got {bodies!r}")
    if len(set(bodies)) != len(bodies):
        raise InputError(f"{where}: [sweep] bodies lists a body twice")
    planners = sw.get("planners", ["hierarchical"])
    if not isinstance(planners, list) or not planners or any(p not in PLANNERS for p in planners) \
            or len(set(planners)) != len(planners):
        raise InputError(f"{where}: [sweep] planners = {planners!r}: a list of distinct planners from "
                         f"{', '.join(PLANNERS)}")
    robots = sw.get("robots", False)
    if not isinstance(robots, bool):
        raise InputError(f"{where}: [sweep] robots = {robots!r}: wrong type; allowed: true or false")
    outputs = sw.get("outputs", "all")
    if outputs not in OUTPUTS:
        raise InputError(f"{where}: [sweep] outputs = {outputs!r}: not a valid choice; allowed: {', '.join(OUTPUTS)}")
    for name in ("fixed", "vary", "zip"):
        if name in data and not isinstance(data[name], Mapping):
            raise InputError(f"{where}: [{name}] must be a table")
    fixed = {k: _check_key(k, v, where, "fixed") for k, v in data.get("fixed", {}).items()}
    vary = {k: _values(k, v, where, "vary") for k, v in data.get("vary", {}).items()}
    zipped = {k: _values(k, v, where, "zip") for k, v in data.get("zip", {}).items()}
    if len({len(v) for v in zipped.values()}) > 1:
        lens = ", ".join(f"{k}: {len(v)}" for k, v in zipped.items())
        raise InputError(f"{where}: [zip] lists must have equal lengths ({lens})")
    twice = (set(vary) & set(zipped)) | ((set(vary) | set(zipped)) & set(fixed))
    if twice:
        raise InputError(f"{where}: {sorted(twice)[0]!r} is given in more than one of [fixed], [vary], [zip]")
    sources = [_resolve_body(b, base, where) for b in bodies]
    zip_rows = [dict(zip(zipped, row)) for row in zip(*zipped.values())] if zipped else [{}]
    cases = []
    for (body, source), planner in itertools.product(zip(bodies, sources), planners):
        for combo in itertools.product(*vary.values()):
            for zrow in zip_rows:
                values = {**dict(zip(vary, combo)), **zrow}
                cases.append(Case(body=body, source=source, planner=planner, robots=robots, values=values,
                                  fixed=dict(fixed)))
    ids = [c.id for c in cases]
    if len(set(ids)) != len(ids):  # only when two bodies are written the same way
        raise InputError(f"{where}: two cases have the same id; are two bodies the same?")
    return SweepSpec(bodies=tuple(bodies), planners=tuple(planners), robots=robots, outputs=outputs, fixed=fixed,
                     vary=vary, zipped=zipped, base_dir=base, cases=tuple(cases))
