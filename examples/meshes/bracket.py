"""Writes bracket.msh: an L-shaped bracket with a bolt hole, meshed by netgen (NGSolve's
mesher), as a gmsh 4.1 ASCII file of triangles. Its boundary is the domain of
examples/study-trace-gmsh.toml (`[domain] gmsh = "meshes/bracket.msh"`); the triangles
themselves are not used there.

Run with the peers' virtualenv: bench/peers/.venv/bin/python examples/meshes/bracket.py
"""

from pathlib import Path

from netgen.occ import Circle, MoveTo, OCCGeometry

# The L: [0, 2] x [0, 1] and [0, 1] x [1, 2]; the bolt hole of radius 0.25 at (0.5, 0.5).
bracket = MoveTo(0, 0).Line(2, 0).Line(0, 1).Line(-1, 0).Line(0, 1).Line(-1, 0).Close().Face()
hole = Circle((0.5, 0.5), 0.25).Face()
hole.edges.maxh = 0.02
shape = bracket - hole
mesh = OCCGeometry(shape, dim=2).GenerateMesh(maxh=0.25)

points = [p.p for p in mesh.Points()]
triangles = [[v.nr for v in el.vertices] for el in mesh.Elements2D()]
lines = [
    "$MeshFormat", "4.1 0 8", "$EndMeshFormat",
    "$Entities", "0 0 1 0", "1 0 0 0 2 2 0 0 0", "$EndEntities",
    "$Nodes", f"1 {len(points)} 1 {len(points)}", f"2 1 0 {len(points)}",
]
lines += [str(k + 1) for k in range(len(points))]
lines += [f"{x:.17g} {y:.17g} 0" for x, y, _ in points]
lines += ["$EndNodes", "$Elements", f"1 {len(triangles)} 1 {len(triangles)}",
          f"2 1 2 {len(triangles)}"]
lines += [f"{k + 1} {a} {b} {c}" for k, (a, b, c) in enumerate(triangles)]
lines += ["$EndElements"]
out = Path(__file__).with_name("bracket.msh")
out.write_text("\n".join(lines) + "\n")
print(f"{out}: {len(points)} nodes, {len(triangles)} triangles")
