#!/usr/bin/env python3
"""Compare the hierarchical planner with the raster baseline on every paper scene and the shared meshes.

Runs the whole pipeline (segmentation for the hierarchical planner, plan,
robots unless ``--no-robot``, film, score; no recording or pictures) with
each planner on every built-in scene (at ``--resolution`` or each scene
file's) and on every ``*.obj`` in the shared mesh folder
(``AUTOSEG_SHARED_MESHES`` or ``../shared/data/meshes``; skipped with a note
when absent; loaded in metres, the loader's default, and refined as the
loader does), and writes a markdown file: one table per target (cells,
passes, turns, cycle time, path length, cv, in-spec fraction, coverage,
transfer efficiency, worst pass geodesic curvature, plus diagnostics: mean
and 5-95 % film, the film in score.json's ``bands``: within 5 cm of a free
edge, within 5 cm of a seam between cells, and the interior, robot reach) and a summary of the two planners
on cv and transfer efficiency.  A planner that fails on a target is
reported in its table with the error, and the others still run.

The worst pass geodesic curvature is given over the passes at least one
pass spacing long (``min_pass_length_m``: the planner's rule, shorter ones
never trigger a split) and over all passes (score.json's
``worst_pass_geodesic_curvature_per_m``).  The raster planner does not
split for curvature, so its passes may exceed the limit.

The markdown holds no timings or absolute paths (the same runs give the
same file); wall times are printed on stderr.  Each run's outputs stay in
``--runs DIR/<target>/<planner>`` (score.json, plan.json, ...).

Exit codes: 0 written (even if some runs failed; they are in the file), 2 bad arguments.

Usage: scripts/compare_planners.py [--out docs/comparison.md] [--resolution R] [--no-robot]
                                   [--scenes NAME ...] [--no-meshes] [--runs out/compare]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

PLANNERS = ("hierarchical", "raster")
SHARED_MESHES = Path(os.environ.get("AUTOSEG_SHARED_MESHES", REPO.parent / "shared" / "data" / "meshes"))


from _script_cli import parser_from_doc, positive_length  # noqa: E402 (scripts/ is on sys.path)


def build_parser() -> argparse.ArgumentParser:
    ap = parser_from_doc("compare_planners.py", __doc__)
    ap.add_argument("--out", default=str(REPO / "docs" / "comparison.md"), metavar="FILE",
                    help="markdown file to write (default docs/comparison.md)")
    ap.add_argument("--resolution", type=positive_length, default=None, metavar="R",
                    help="target edge length in metres for the built-in scenes (default: each scene file's); "
                         "the shared meshes are used as loaded")
    ap.add_argument("--no-robot", action="store_true", help="score the ideal planned trajectories, no robots")
    ap.add_argument("--scenes", nargs="+", default=None, metavar="NAME",
                    help="only these targets (built-in scene names and/or shared mesh file stems)")
    ap.add_argument("--no-meshes", action="store_true", help="skip the shared meshes")
    ap.add_argument("--runs", default=str(REPO / "out" / "compare"), metavar="DIR",
                    help="folder for the runs' outputs, DIR/<target>/<planner> (default out/compare)")
    return ap


@dataclass(frozen=True)
class Target:
    name: str
    source: str
    kind: str  # "scene" or "mesh"
    resolution_m: float | None


@dataclass
class Outcome:
    score: dict | None = None
    plan: dict | None = None
    error: str | None = None
    seconds: float = 0.0


def targets(args) -> list[Target]:
    from autoseg_sim.scenes.registry import list_scenes

    out = [Target(n, n, "scene", args.resolution) for n, _ in list_scenes()]
    if not args.no_meshes and SHARED_MESHES.is_dir():
        out += [Target(p.stem, str(p), "mesh", None) for p in sorted(SHARED_MESHES.glob("*.obj"))]
    return out


def run_one(t: Target, planner: str, use_robot: bool, runs: Path) -> Outcome:
    from autoseg_sim.job import RunDir, load_job
    from autoseg_sim.workflow import simulate_step

    t0 = time.perf_counter()
    try:
        job = load_job(t.source, resolution=t.resolution_m)
        rd = RunDir.create(runs / t.name / planner)
        simulate_step(job, rd, planner=planner, use_robot=use_robot, recording=False, pictures=False)
        score = json.loads(rd.file("score.json").read_text())
        plan = json.loads(rd.file("plan.json").read_text())
        return Outcome(score, plan, None, time.perf_counter() - t0)
    except Exception as exc:  # noqa: BLE001 - a failing run is reported in the table
        msg = " ".join(str(exc).split())
        return Outcome(None, None, f"{type(exc).__name__}: {msg}", time.perf_counter() - t0)


# ------------------------------------------------------------------ markdown
def _f(x: Any, fmt: str) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, float) and not math.isfinite(x):
        return "n/a"
    return format(x, fmt)


def _pct(x: Any) -> str:
    return "n/a" if x is None else f"{100 * x:.1f} %"


def _curv(o: Outcome) -> dict:
    from autoseg_sim.regression import pass_curvature_check

    p = o.plan["parameters"]
    return pass_curvature_check(o.plan.get("passes", []), p["geodesic_curvature_limit_per_m"], p["min_pass_length_m"])


#: (label, function of an Outcome -> text, which is better: "low", "high" or None)
def _rows():
    def s(key):
        return lambda o: o.score.get(key)

    def band(part, key):
        return lambda o: ((o.score.get("bands") or {}).get(part) or {}).get(key)

    def robot(key):
        return lambda o: (o.score.get("robot") or {}).get(key)

    return [
        ("cells", s("cells"), "d", None),
        ("passes", s("passes"), "d", None),
        ("turns", s("turns"), "d", None),
        ("cycle time (s)", s("cycle_time_s"), ".1f", "low"),
        ("path length (m)", s("path_length_m"), ".1f", "low"),
        ("cv", s("cv"), ".3f", "low"),
        ("in-spec fraction", s("in_spec_fraction"), "pct", "high"),
        ("coverage (>= 50 % of target)", s("coverage_fraction"), "pct", "high"),
        ("transfer efficiency", s("transfer_efficiency"), ".3f", "high"),
        ("worst pass geodesic curvature, passes >= 1 spacing (1/m)", lambda o: _curv(o)["worst_checked_per_m"],
         ".3f", "low"),
        ("passes >= 1 spacing over the limit", lambda o: len(_curv(o)["over_limit"]), "d", "low"),
        ("worst pass geodesic curvature, all passes (1/m)", s("worst_pass_geodesic_curvature_per_m"), ".3f", None),
        ("*diagnostics:* mean film (um)", s("mean_um"), ".1f", None),
        ("5 % / 95 % film (um)", lambda o: (o.score.get("p05_um"), o.score.get("p95_um")), "pair", None),
        ("free-edge band (< 5 cm): area share", band("free_edge", "area_fraction"), "pct", None),
        ("free-edge band: cv / in spec", lambda o: (band("free_edge", "cv")(o), band("free_edge", "in_spec_fraction")(o)),
         "cvpct", None),
        ("seam band (< 5 cm, not free edge): area share", band("seam", "area_fraction"), "pct", None),
        ("seam band: cv / in spec", lambda o: (band("seam", "cv")(o), band("seam", "in_spec_fraction")(o)), "cvpct", None),
        ("interior: cv / in spec", lambda o: (band("interior", "cv")(o), band("interior", "in_spec_fraction")(o)),
         "cvpct", None),
        ("robots: waypoints reached", robot("reachable_fraction"), "pct", "high"),
        ("robots: colliding samples", robot("collisions"), "d", "low"),
    ]


def _fmt(v: Any, fmt: str) -> str:
    if fmt == "pct":
        return _pct(v)
    if fmt == "pair":
        return f"{_f(v[0], '.1f')} / {_f(v[1], '.1f')}"
    if fmt == "cvpct":
        return f"{_f(v[0], '.3f')} / {_pct(v[1])}"
    return _f(v, fmt)


def _better(a: Any, b: Any, sense: str | None, fmt: str = "") -> str:
    """Which planner is better on a value (lower or higher is better); "=" when equal as shown."""
    if sense is None or a is None or b is None or isinstance(a, tuple):
        return ""
    if a == b or (fmt and _fmt(a, fmt) == _fmt(b, fmt)):
        return "="
    return "hierarchical" if (a < b) == (sense == "low") else "raster"


def target_table(t: Target, res: dict[str, Outcome], use_robot: bool) -> list[str]:
    ok = {p: o for p, o in res.items() if o.error is None}
    any_ok = next(iter(ok.values()), None)
    lines = [f"### {t.name}", ""]
    if any_ok is not None:
        sc = any_ok.score["scene"]
        lim = any_ok.plan["parameters"]["geodesic_curvature_limit_per_m"]
        spacing = any_ok.plan["parameters"]["spacing_m"]
        where = (f"built-in scene, resolution {sc.get('resolution_m')} m" if t.kind == "scene"
                 else f"shared mesh `{Path(t.source).name}`, metres")
        lines += [f"{where}; {sc['faces']} faces; target film {any_ok.score['target']['thickness_um']} um; "
                  f"geodesic-curvature limit {lim} 1/m; pass spacing {spacing * 1000:.1f} mm; "
                  f"{'robots' if use_robot else 'ideal trajectory (no robots)'}.", ""]
    for p, o in res.items():
        if o.error is not None:
            lines += [f"**{p} failed:** `{o.error}`", ""]
    if not ok:
        return lines
    cols = [p for p in PLANNERS if p in ok]
    both = len(cols) == 2
    lines.append("| | " + " | ".join(cols) + (" | better |" if both else " |"))
    lines.append("|---|" + "---:|" * len(cols) + ("---|" if both else ""))
    for label, fn, fmt, sense in _rows():
        vals = {p: fn(ok[p]) for p in cols}
        if label.startswith("robots") and not use_robot:
            continue
        row = f"| {label} | " + " | ".join(_fmt(vals[p], fmt) for p in cols)
        if both:
            row += f" | {_better(vals['hierarchical'], vals['raster'], sense, fmt)} |"
        else:
            row += " |"
        lines.append(row)
    lines.append("")
    return lines


def summary_table(results: list[tuple[Target, dict[str, Outcome]]]) -> list[str]:
    lines = ["## Summary", "",
             "| target | cv hier. | cv raster | TE hier. | TE raster | in spec hier. | in spec raster | "
             "cycle hier. (s) | cycle raster (s) | lower cv | higher TE |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|"]
    for t, res in results:
        h, r = res.get("hierarchical"), res.get("raster")

        def g(o, k):
            return None if o is None or o.error is not None else o.score.get(k)

        cells = [t.name, _f(g(h, "cv"), ".3f"), _f(g(r, "cv"), ".3f"), _f(g(h, "transfer_efficiency"), ".3f"),
                 _f(g(r, "transfer_efficiency"), ".3f"), _pct(g(h, "in_spec_fraction")), _pct(g(r, "in_spec_fraction")),
                 _f(g(h, "cycle_time_s"), ".0f"), _f(g(r, "cycle_time_s"), ".0f")]
        for k, sense in (("cv", "low"), ("transfer_efficiency", "high")):
            a, b = g(h, k), g(r, k)
            if h is not None and h.error is not None:
                cells.append("hierarchical failed")
            elif r is not None and r.error is not None:
                cells.append("raster failed")
            else:
                cells.append(_better(a, b, sense, ".3f") or "n/a")
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def markdown(results, use_robot: bool, args) -> str:
    cmd = "scripts/compare_planners.py" + ("" if args.resolution is None else f" --resolution {args.resolution}") + (
        " --no-robot" if use_robot is False else "") + (" --no-meshes" if args.no_meshes else "") + (
        f" --scenes {' '.join(args.scenes)}" if args.scenes else "")
    head = [
        "# Hierarchical planner versus raster baseline", "",
        f"Generated by `{cmd}` (do not edit by hand; rerun it). Both planners share the spray model, "
        "pass spacing and speed, tool poses, linking, " + ("robots, " if use_robot else "") +
        "film and score; the hierarchical planner segments the surface and lays passes as geodesic offsets "
        "within each cell, the raster slices the whole surface with parallel planes. "
        "cv = area-weighted std / mean of the dry film over the paint target; in spec = area share within "
        "the tolerance of the target; TE = transfer efficiency (paint on the part / paint sprayed). "
        "Cycle time " + ("is the longer robot's time." if use_robot else "is the planned trajectory's duration."),
        "",
    ]
    if not SHARED_MESHES.is_dir() and not args.no_meshes:
        head += [f"Shared meshes not found ({SHARED_MESHES.name} folder absent): only the built-in scenes.", ""]
    body = summary_table(results) + ["## Per target", ""]
    for t, res in results:
        body += target_table(t, res, use_robot)
    return "\n".join(head + body).rstrip() + "\n"


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from autoseg_sim.atomic_io import write_text
    from autoseg_sim.errors import InputError

    try:
        ts = targets(args)
    except InputError as exc:
        print(f"compare_planners.py: error: {exc}", file=sys.stderr)
        return 2
    if args.scenes:
        known = {t.name: t for t in ts}
        bad = [s for s in args.scenes if s not in known]
        if bad:
            print(f"compare_planners.py: error: unknown target {bad[0]!r} (known: {', '.join(known)})",
                  file=sys.stderr)
            return 2
        ts = [known[s] for s in dict.fromkeys(args.scenes)]
    out, runs = Path(args.out), Path(args.runs)
    for flag, p in (("--out", out), ("--runs", runs)):
        if flag == "--out" and p.is_dir():
            print(f"compare_planners.py: error: --out {p} is a folder, give a file", file=sys.stderr)
            return 2
        if flag == "--runs" and p.exists() and not p.is_dir():
            print(f"compare_planners.py: error: --runs {p} exists and is not a folder", file=sys.stderr)
            return 2
    if not SHARED_MESHES.is_dir() and not args.no_meshes:
        print(f"note: shared meshes not found at {SHARED_MESHES}; comparing the built-in scenes only", file=sys.stderr)
    use_robot = not args.no_robot
    results = []
    for t in ts:
        res = {}
        for planner in PLANNERS:
            o = run_one(t, planner, use_robot, runs)
            res[planner] = o
            if o.error:
                print(f"{t.name:<24} {planner:<12} FAILED after {o.seconds:.0f} s: {o.error}", file=sys.stderr,
                      flush=True)
            else:
                s = o.score
                print(f"{t.name:<24} {planner:<12} {o.seconds:6.0f} s  cv {_f(s.get('cv'), '.3f')}  "
                      f"in spec {_pct(s.get('in_spec_fraction'))}  TE {_f(s.get('transfer_efficiency'), '.3f')}",
                      file=sys.stderr, flush=True)
        results.append((t, res))
    write_text(out, markdown(results, use_robot, args))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
