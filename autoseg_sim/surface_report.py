"""The surface report: sizes, topology, repairs, curvature statistics and the Gauss-Bonnet check.

``surface_report`` gathers plain data (a dict for ``surface_report.json``);
``format_surface_report`` turns it into the text ``autoseg-sim inspect``
prints.  Nothing here writes files.

Example
-------
>>> from autoseg_sim.geometry import primitives as P
>>> from autoseg_sim.geometry.surface import Surface
>>> r = surface_report(Surface(*P.hemisphere(0.5, 0.05)))
>>> r["topology"]["euler_characteristic"], r["topology"]["boundary_loops"]
(1, 1)
>>> abs(r["gauss_bonnet"]["residual"]) < 1e-9
True
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .geometry.surface import Surface


def _loop_length(surface: Surface, loop: np.ndarray) -> float:
    P = surface.vertices[loop]
    return float(np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1).sum())


def surface_report(surface: Surface, *, scene: Any = None, curvature: Any = None,
                   paint_target: Any = None) -> dict[str, Any]:
    """Plain-data report of a surface (and of the scene it came from, if given).

    Parameters
    ----------
    surface : the (repaired) surface
    scene : optional ``Scene``; adds its name, source, resolution, repairs and panel areas
    curvature : optional ``Curvature`` (default: ``surface.curvature``)
    paint_target : optional ``PaintTarget``; adds which part of the surface is to be painted
    """
    curv = surface.curvature if curvature is None else curvature
    loops = surface.boundary_loops
    comps = surface.face_components
    comp_areas = np.bincount(comps, weights=surface.face_areas)
    chi = surface.euler_characteristic
    gb_sum = float(np.sum(curv.angle_defect) + np.sum(curv.boundary_turning))
    report: dict[str, Any] = {
        "surface": {
            "name": surface.name,
            "vertices": surface.n_vertices,
            "faces": surface.n_faces,
            "area_m2": surface.area,
            "bounds_m": surface.bounds,
            "extents_m": surface.extents,
            "mean_edge_length_m": surface.mean_edge_length,
            "min_corner_angle_deg": float(np.degrees(surface.corner_angles.min())),
        },
        "topology": {
            "components": surface.n_components,
            "component_areas_m2": comp_areas,
            "boundary_loops": len(loops),
            "boundary_loop_lengths_m": sorted((_loop_length(surface, lp) for lp in loops), reverse=True),
            "euler_characteristic": chi,
            "edge_manifold": surface.is_edge_manifold,
            "closed": len(loops) == 0,
        },
        "curvature": curv.summary(),
        "gauss_bonnet": {
            "integral_angle_defect": float(np.sum(curv.angle_defect)),
            "boundary_turning": float(np.sum(curv.boundary_turning)),
            "two_pi_chi": 2 * math.pi * chi,
            "residual": gb_sum - 2 * math.pi * chi,
        },
    }
    if scene is not None:
        report["scene"] = {
            "name": scene.name,
            "description": scene.description,
            "source": scene.source,
            "resolution_m": scene.resolution_m,
        }
        report["repairs"] = scene.repair_report
        if scene.panel_labels is not None:
            names, inv = np.unique(np.asarray(scene.panel_labels), return_inverse=True)
            areas = np.bincount(inv.reshape(-1), weights=surface.face_areas, minlength=len(names))
            report["panels"] = {str(n): float(a) for n, a in zip(names, areas)}
    if paint_target is not None:
        report["paint_target"] = paint_target_report(paint_target, surface, scene)
    return report


def paint_target_report(paint_target: Any, surface: Surface, scene: Any = None) -> dict[str, Any]:
    """The ``PaintTarget``'s report, with ``no_room_panels`` (the area in m^2 without room for the
    bell, by the scene's panel label, largest first) when the scene has panel labels."""
    out = dict(paint_target.report)
    labels = getattr(scene, "panel_labels", None) if scene is not None else None
    if labels is not None and len(labels) == surface.n_faces and out.get("bell_room_m", 0) > 0:
        out["no_room_panels"] = paint_target.no_room_by_panel(labels, surface.face_areas)
    return out


def _fmt(x: float, unit: str = "") -> str:
    return f"{x:.4g}{(' ' + unit) if unit else ''}"


def format_surface_report(r: Mapping[str, Any]) -> str:
    """Human-readable text of a ``surface_report`` dict."""
    s, t, c, g = r["surface"], r["topology"], r["curvature"], r["gauss_bonnet"]
    lines = []
    if "scene" in r:
        sc = r["scene"]
        lines.append(f"scene        {sc['name']}  ({sc['source']}; resolution {sc['resolution_m']} m)")
    ext = " x ".join(f"{e:.3f}" for e in s["extents_m"])
    lines += [
        f"surface      {s['vertices']} vertices, {s['faces']} faces, area {_fmt(s['area_m2'], 'm^2')}, "
        f"extents {ext} m",
        f"sampling     mean edge {_fmt(s['mean_edge_length_m'] * 1000, 'mm')}, "
        f"smallest angle {s['min_corner_angle_deg']:.1f} deg",
        f"topology     {t['components']} component(s), {t['boundary_loops']} boundary loop(s), "
        f"Euler characteristic {t['euler_characteristic']}, "
        f"{'edge-manifold' if t['edge_manifold'] else 'NOT edge-manifold'}",
        f"curvature    RMS median {_fmt(c['rms']['median'], '1/m')}, p95 {_fmt(c['rms']['p95'], '1/m')}, "
        f"max {_fmt(c['rms']['max'], '1/m')}; integral of K {_fmt(c['integral_gaussian'])}",
        f"Gauss-Bonnet angle defect {g['integral_angle_defect']:.6f} + boundary {g['boundary_turning']:.6f} "
        f"= 2 pi chi {g['two_pi_chi']:.6f} (residual {g['residual']:.1e})",
    ]
    rep = r.get("repairs")
    if rep:
        fixes = {k: v for k, v in rep.items() if isinstance(v, (int, float)) and not isinstance(v, bool)
                 and v and k not in ("vertices_before", "vertices_after", "faces_before", "faces_after",
                                     "area_before_m2", "area_after_m2")}
        lines.append("repairs      " + (", ".join(f"{k} {v:g}" for k, v in sorted(fixes.items())) or "none"))
    if "panels" in r:
        lines.append("panels       " + ", ".join(f"{k} {v:.2f} m^2" for k, v in r["panels"].items()))
    if "paint_target" in r:
        pt = r["paint_target"]
        lines.append(f"paint target {pt['mode']}: {pt['target_faces']} of {pt['faces']} faces, "
                     f"{pt['painted_area_fraction'] * 100:.1f}% of the area")
        if pt.get("no_room_faces"):
            parts = pt.get("no_room_panels") or {}
            named = "; " + ", ".join(f"{k} {v:.2f}" for k, v in list(parts.items())[:6]) if parts else ""
            lines.append(f"no room      {pt['no_room_area_m2']:.2f} m^2 seen but without room for the bell "
                         f"({pt['bell_room_m']:g} m), not planned{named}")
    return "\n".join(lines)
