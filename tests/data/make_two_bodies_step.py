"""Make ``tests/data/two_bodies.step`` (run once; the file is committed).

    python -m venv /tmp/gmv && /tmp/gmv/bin/pip install gmsh==4.15.2
    /tmp/gmv/bin/python tests/data/make_two_bodies_step.py

Two CAD bodies in millimetres, through gmsh's OpenCASCADE kernel: a 400 x 200 x 100 mm box with its
corner at the origin, and a cylinder of radius 50 mm and length 300 mm along x, centred at
(200, 100, 250) mm (above the box, not touching it).  The test reads it with trimesh + cascadio and
checks the size in metres, the two part labels and the areas against these dimensions.
"""
from pathlib import Path

import gmsh

OUT = Path(__file__).resolve().parent / "two_bodies.step"

gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.add("two_bodies")
gmsh.model.occ.addBox(0, 0, 0, 400, 200, 100)
gmsh.model.occ.addCylinder(50, 100, 250, 300, 0, 0, 50)
gmsh.model.occ.synchronize()
gmsh.option.setString("Geometry.OCCTargetUnit", "MM")
gmsh.write(str(OUT))
gmsh.finalize()
print(OUT, OUT.stat().st_size)
