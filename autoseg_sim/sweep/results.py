"""The table of a sweep (``results.csv``, ``results.parquet``) and its pictures (``pareto.png``,
``<key>.png`` per varied key).

Columns: ``case``, ``body``, ``planner``, ``robots``, the varied keys as named in the sweep file, the
score fields (sorted), ``seconds.*``, ``worker``, ``skipped`` (the case was finished by an earlier
run of the sweep and not run again) and ``error`` (empty when the case succeeded).  A field a case
does not have is empty in the CSV and null in the Parquet file.

Example
-------
>>> pareto_front([1.0, 2.0, 3.0, 1.5], [3.0, 1.0, 0.5, 3.5])
[0, 1, 2]
"""
from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

LEADING = ("case", "body", "planner", "robots")
TRAILING = ("worker", "skipped", "error")


def columns(rows: Sequence[Mapping[str, Any]], varied: Sequence[str]) -> list[str]:
    """The column order of the table."""
    seen = set().union(*[set(r) for r in rows]) if rows else set()
    lead = [c for c in (*LEADING, *varied)]
    rest = sorted(seen - set(lead) - set(TRAILING), key=lambda c: (c.startswith("seconds."), c))
    return lead + rest + list(TRAILING)


def _column_values(rows, name):
    vals = [r.get(name) for r in rows]
    nums = [v for v in vals if v is not None and not isinstance(v, bool)]
    if nums and all(isinstance(v, (int, float)) for v in nums) and any(isinstance(v, float) for v in nums):
        vals = [float(v) if v is not None and not isinstance(v, bool) else v for v in vals]
    return vals


def write_tables(rows: Sequence[Mapping[str, Any]], varied: Sequence[str], out: str | os.PathLike) -> tuple[Path, Path]:
    """Write ``results.csv`` and ``results.parquet`` in ``out`` (atomically); returns their paths."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..atomic_io import atomic_path, write_text

    out = Path(out)
    cols = columns(rows, varied)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(c) is None else (repr(r[c]) if isinstance(r[c], float) else r[c]) for c in cols])
    write_text(out / "results.csv", buf.getvalue())
    table = pa.table({c: pa.array(_column_values(rows, c)) for c in cols})
    with atomic_path(out / "results.parquet") as tmp:
        pq.write_table(table, tmp)
    return out / "results.csv", out / "results.parquet"


def pareto_front(x: Sequence[float], y: Sequence[float]) -> list[int]:
    """Indices of the points no other point beats in both ``x`` and ``y`` (both minimised), by ``x``."""
    pts = sorted((float(a), float(b), i) for i, (a, b) in enumerate(zip(x, y)) if math.isfinite(a) and math.isfinite(b))
    front, best = [], math.inf
    for a, b, i in pts:
        if b < best:
            front.append(i)
            best = b
    return front


def _ok(rows):
    return [r for r in rows if not r.get("error") and r.get("cv") is not None and r.get("cycle_time_s") is not None]


def write_pictures(rows: Sequence[Mapping[str, Any]], varied: Sequence[str], out: str | os.PathLike) -> list[Path]:
    """``pareto.png`` (cv against cycle time, transfer efficiency as colour, one marker and one Pareto
    front per body, both minimised) and one
    picture per varied key against cv, in-spec fraction and transfer efficiency."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..atomic_io import atomic_path

    out = Path(out)
    ok = _ok(rows)
    written = []
    fig, ax = plt.subplots(figsize=(7, 5))
    if ok:
        te_all = [r.get("transfer_efficiency", math.nan) for r in ok]
        lo, hi = min(te_all), max(te_all)
        markers = "osD^vP*X"
        for k, body in enumerate(sorted({r["body"] for r in ok})):
            rs = [r for r in ok if r["body"] == body]
            x = [r["cycle_time_s"] for r in rs]
            y = [r["cv"] for r in rs]
            te = [r.get("transfer_efficiency", math.nan) for r in rs]
            sc = ax.scatter(x, y, c=te, cmap="viridis", vmin=lo, vmax=hi if hi > lo else lo + 1e-6, s=45,
                            marker=markers[k % len(markers)], edgecolors="k", linewidths=0.4, label=body)
            front = pareto_front(x, y)  # per body: the cases of one body compete with each other
            ax.plot([x[i] for i in front], [y[i] for i in front], "r-", lw=1.0)
            ax.scatter([x[i] for i in front], [y[i] for i in front], facecolors="none", edgecolors="r", s=120,
                       marker=markers[k % len(markers)])
        fig.colorbar(sc, ax=ax, label="transfer efficiency")
        ax.plot([], [], "r-", label="Pareto front (per body)")
        ax.legend(loc="best", fontsize=8)
    else:
        ax.text(0.5, 0.5, "no successful case", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("cycle time (s)")
    ax.set_ylabel("film cv")
    ax.set_title(f"{len(ok)} of {len(rows)} cases")
    with atomic_path(out / "pareto.png") as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    written.append(out / "pareto.png")
    for key in varied:
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
        groups: dict[tuple, list] = {}
        for r in ok:
            groups.setdefault((r["body"], r["planner"]), []).append(r)
        for metric, ax in zip(("cv", "in_spec_fraction", "transfer_efficiency"), axes):
            for (body, planner), rs in sorted(groups.items()):
                pts = sorted((r[key], r.get(metric, math.nan)) for r in rs if isinstance(r.get(key), (int, float)))
                if pts:
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=f"{body} / {planner}")
            ax.set_xlabel(key)
            ax.set_ylabel(metric)
        if groups:
            axes[0].legend(fontsize=7, loc="best")
        fig.tight_layout()
        path = out / f"{key}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
