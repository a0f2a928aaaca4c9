"""Pass modifiers: one-method stages between the planner that lays passes and the linking.

A planner (the path stage, the raster slicer) only lays passes.  What a pass
does where its cell ends, how two cells' films meet, and how fast each
stretch is painted are decided after it, by a chain of modifiers in the
manner of ROS-Industrial noether's ``ToolPathModifier``: each takes the
list of passes and a ``PassContext`` and returns a new list (it never
changes the passes it is given).  One module per modifier:

``free_edges.FreeEdgeExtension``   paint past the free edges of the body
``area_speeds.AreaSpeeds``         each pass faster by its area share (``[plan] pass_speed = "area"``),
                                   shared across the seams between cells (``[path] seams``)

``modifier_chain(parameters)`` builds the chain the resolved ``[plan]`` and
``[path]`` parameters (``plan.resolve_parameters``) ask for; ``apply_modifiers`` runs it and collects what each
modifier reports (``PassContext.report``, into plan.json's ``modifiers``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping, Protocol, Sequence

import numpy as np

from ...geometry.surface import Surface
from ..offset_passes import Pass


class PassModifier(Protocol):
    """One step of the chain: ``modify(passes, context) -> passes`` (a new list)."""

    name: str

    def modify(self, passes: Sequence[Pass], context: "PassContext") -> list[Pass]:
        ...


@dataclass
class PassContext:
    """What the modifiers may look at.

    surface : the input surface (the body; every face occludes)
    cover_surface, cover_labels : the surface the cells are faces of and the cell of each of its
        faces (the path stage's cut surface, or the input with its components for the raster)
    parameters : the resolved ``[plan]`` parameters (``plan.resolve_parameters``)
    spray : the ``SprayConfig`` the plan is made for
    target_faces : (m,) bool over the faces of ``surface``: the paint target (None: every face)
    report : each modifier's record, by modifier name (filled by the modifiers)
    """

    surface: Surface
    cover_surface: Surface
    cover_labels: np.ndarray
    parameters: Mapping[str, Any]
    spray: Any = None
    target_faces: np.ndarray | None = None
    report: dict[str, Any] = field(default_factory=dict)

    def boundaries(self, passes: Sequence[Pass]):
        """The cell borders of the cells that have passes (``cell_boundaries``), computed once."""
        if getattr(self, "_boundaries", None) is None:
            from ..cell_boundaries import cell_boundaries

            painted = sorted({p.cell for p in passes})
            body = None if self.cover_surface is self.surface else self.surface
            step = 0.5 * float(self.parameters["sample_step_m"])
            self._boundaries = cell_boundaries(self.cover_surface, self.cover_labels, body=body,
                                               painted_cells=painted, step_m=step)
        return self._boundaries

    @cached_property
    def closest(self):
        """Closest points on the body (``ClosestPoints``), built on first use."""
        from ..closest_points import ClosestPoints

        return ClosestPoints(self.surface)


def modifier_chain(parameters: Mapping[str, Any]) -> list[PassModifier]:
    """The modifiers the resolved parameters ask for, in order: free edges (``free_edges``), speeds
    (``pass_speed = "area"``, across seams with ``seams``)."""
    chain: list[PassModifier] = []
    if parameters.get("free_edges"):
        from .free_edges import FreeEdgeExtension

        chain.append(FreeEdgeExtension.from_parameters(parameters))
    if parameters.get("pass_speed") == "area":
        from .area_speeds import AreaSpeeds

        chain.append(AreaSpeeds.from_parameters(parameters))
    return chain


def apply_modifiers(chain: Sequence[PassModifier], passes: Sequence[Pass], context: PassContext) -> list[Pass]:
    """Run the chain in order; returns the final passes (the modifiers' records are in
    ``context.report``)."""
    out = list(passes)
    for m in chain:
        out = list(m.modify(out, context))
    return out
