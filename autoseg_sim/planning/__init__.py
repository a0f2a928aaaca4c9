"""Coverage passes and tool trajectories (paper, section V), plus a raster baseline.

Modules, in the order the planner uses them:

- ``isolines``: chained, oriented iso-lines of a vertex field (``IsolineExtractor``)
- ``start_curve``: Gaussian curvature per face (angle defects), the curvature-halving level,
  the geodesic start curve (``start_curve``)
- ``geodesic_distance``: signed geodesic distance from a curve (fast marching + eikonal
  refinement, ``CurveDistanceSolver``)
- ``geodesic_curvature``: average geodesic curvature of a polyline on a surface
- ``offset_passes``: passes as level sets (``Pass``, ``PassExtractor``, ``centred_levels``,
  band coverage)
- ``path_stage``: the ``path`` segmentation stage (``PathDecomposer``)
- ``path_config``: the ``[path]`` table (free edges, seams) and its spray-model defaults
- ``cell_boundaries``: the cell borders sampled and classified (free edge, seam, open)
- ``closest_points``: closest points on the body with interpolated normals
- ``pass_modifiers``: between the planner and the linking: free-edge extension, area speeds
- ``tool_poses``: ``world_from_tool`` frames at the standoff
- ``linking``: overshoot, turns, air moves, cell order, timing
- ``raster``: the plane-slicer baseline
- ``plan``: ``plan()``, ``PlanConfig``, ``PlanResult``
"""
