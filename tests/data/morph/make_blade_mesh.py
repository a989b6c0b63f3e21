#!/usr/bin/python3
"""The Kiock turbine blade (../shared/validation/kiock_turbine_cascade_profile.csv, chord
0.1 m, stagger 33.3 deg) in a box, meshed by Gmsh (python3-gmsh) with a quad boundary layer on
the blade and triangles elsewhere, extruded in span between two endwalls with layers graded
towards both: hexahedra in the blade's layers, prisms elsewhere, and the endwall layers
crossing the blade's at the junctions. Writes MSH 2.2 for OpenFOAM's gmshToFoam.
usage: make_blade_mesh.py PROFILE.csv OUT.msh"""
import csv
import math
import sys

import gmsh

profile, out = sys.argv[1], sys.argv[2]
ss, ps = [], []
with open(profile) as f:
    for row in csv.reader(line for line in f if not line.startswith("#")):
        if row[0] == "surface":
            continue
        (ss if row[0] == "SS" else ps).append((float(row[1]), float(row[2])))
chord, stagger = 0.1, math.radians(-33.3)


def place(p):
    x, y = p[0] * chord, p[1] * chord
    return (x * math.cos(stagger) - y * math.sin(stagger), x * math.sin(stagger) + y * math.cos(stagger))


gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.add("kiock")
g = gmsh.model.geo
near = 0.004
ssTags = [g.addPoint(*place(p), 0, near) for p in ss]
psTags = [ssTags[0]] + [g.addPoint(*place(p), 0, near) for p in ps[1:-1]] + [ssTags[-1]]
suction = g.addSpline(ssTags)
pressure = g.addSpline(list(reversed(psTags)))
xs = [place(p)[0] for p in ss + ps]
ys = [place(p)[1] for p in ss + ps]
pad = 0.03
x0, x1, y0, y1 = min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad
far = 0.012
c = [g.addPoint(x0, y0, 0, far), g.addPoint(x1, y0, 0, far), g.addPoint(x1, y1, 0, far), g.addPoint(x0, y1, 0, far)]
lines = [g.addLine(c[i], c[(i + 1) % 4]) for i in range(4)]
outer = g.addCurveLoop(lines)
blade = g.addCurveLoop([suction, pressure])
surface = g.addPlaneSurface([outer, blade])
g.synchronize()

layer = gmsh.model.mesh.field.add("BoundaryLayer")
gmsh.model.mesh.field.setNumbers(layer, "CurvesList", [suction, pressure])
gmsh.model.mesh.field.setNumbers(layer, "FanPointsList", [ssTags[-1]])
gmsh.model.mesh.field.setNumber(layer, "Size", 0.0004)
gmsh.model.mesh.field.setNumber(layer, "Ratio", 1.4)
gmsh.model.mesh.field.setNumber(layer, "Thickness", 0.003)
gmsh.model.mesh.field.setNumber(layer, "Quads", 1)
gmsh.model.mesh.field.setAsBoundaryLayer(layer)

# Span 0.03 m in 8 layers graded towards both endwalls.
sizes = [1, 1.6, 2.6, 4.0, 4.0, 2.6, 1.6, 1]
total = sum(sizes)
heights, acc = [], 0.0
for s in sizes:
    acc += s / total
    heights.append(acc)
span = 0.03
extruded = g.extrude([(2, surface)], 0, 0, span, numElements=[1] * len(sizes), heights=heights, recombine=True)
g.synchronize()
top = extruded[0][1]
volume = extruded[1][1]
sides = [t for d, t in extruded[2:] if d == 2]
# extrude() returns the lateral surfaces in the order of the surface's curves: the four box
# lines (ymin, xmax, ymax, xmin), then the blade (suction, pressure).
gmsh.model.addPhysicalGroup(3, [volume], 1)
gmsh.model.setPhysicalName(3, 1, "fluid")
groups = {"hub": [surface], "tip": [top], "sides": [sides[0], sides[2]], "outlet": [sides[1]], "inlet": [sides[3]], "blade": sides[4:6]}
for i, (name, tags) in enumerate(groups.items()):
    gmsh.model.addPhysicalGroup(2, tags, 10 + i)
    gmsh.model.setPhysicalName(2, 10 + i, name)
gmsh.option.setNumber("Mesh.MshFileVersion", 2.2)
gmsh.model.mesh.generate(3)
gmsh.write(out)
gmsh.finalize()
