#!/usr/bin/env python3
"""Builds the FlowSculpt demo blade: a linear turbine cascade blade with the Kiock profile and an
internal cooling cavity (coolant enters from the hub, leaves through a trailing-edge slot), as in
the paper's second test case, plus the study input: 15 pin-fin cylinders bridging the cavity.

The prisms (outer blade, cavity, slot) are written as closed STL surfaces and combined with
FlowSculpt itself (`flowsculpt sculpt`, surface tools with operation "remove"), so the
committed blade.stl is exactly what our level-set engine makes of them.

Usage: make_blade.py PROFILE_CSV FLOWSCULPT_EXE   (run from any folder; writes next to itself)
Only the Python standard library is used.
"""
import csv
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))

CHORD = 0.1          # m
SPAN = 0.15          # m, blade from hub z = 0 to tip z = SPAN
STAGGER_DEG = 33.3   # profile rotated by -stagger about z (Kiock cascade data)
PITCH = 0.71 * CHORD
WALL = 0.04 * CHORD  # wall thickness around the cavity
CAVITY_X = (0.10, 0.80)          # chordwise extent of the cavity (x/c)
CAVITY_Z = (-0.01 * SPAN, 0.85 * SPAN)  # open through the hub face: the coolant inlet
SLOT_X = (0.74, 1.05)            # trailing-edge slot from the cavity to beyond the TE (x/c)
SLOT_HALF = 0.012 * CHORD        # slot half width about the camber line
SLOT_Z = (0.08 * SPAN, 0.80 * SPAN)


def read_profile(path):
    ss, ps = [], []
    with open(path) as f:
        rows = csv.reader(line for line in f if not line.startswith('#'))
        next(rows)
        for surface, x, y in rows:
            (ss if surface == 'SS' else ps).append((float(x), float(y)))
    return ss, ps


def interp(curve, x):
    for (x0, y0), (x1, y1) in zip(curve, curve[1:]):
        if x0 <= x <= x1:
            t = (x - x0) / (x1 - x0) if x1 > x0 else 0.0
            return y0 + t * (y1 - y0)
    return curve[0][1] if x < curve[0][0] else curve[-1][1]


def to_cascade(x, y):
    """Blade frame (x/c along chord, y/c normal) -> cascade frame in metres."""
    a = math.radians(-STAGGER_DEG)
    X, Y = x * CHORD, y * CHORD
    return (X * math.cos(a) - Y * math.sin(a), X * math.sin(a) + Y * math.cos(a))


def signed_area(poly):
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(poly, poly[1:] + poly[:1]))


def ear_clip(poly):
    """Triangulates a simple counter-clockwise polygon; returns index triples."""
    idx = list(range(len(poly)))
    tris = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def inside(p, a, b, c):
        return cross(a, b, p) >= 0 and cross(b, c, p) >= 0 and cross(c, a, p) >= 0

    guard = 0
    while len(idx) > 3 and guard < 100000:
        guard += 1
        n = len(idx)
        for k in range(n):
            i, j, l = idx[(k - 1) % n], idx[k], idx[(k + 1) % n]
            a, b, c = poly[i], poly[j], poly[l]
            if cross(a, b, c) <= 1e-18:
                continue
            if any(inside(poly[m], a, b, c) for m in idx if m not in (i, j, l)):
                continue
            tris.append((i, j, l))
            del idx[k]
            break
        else:
            raise RuntimeError('ear clipping failed: polygon not simple')
    tris.append(tuple(idx))
    return tris


def prism(poly, z0, z1):
    """Closed, outward-oriented triangle surface of a polygon extruded from z0 to z1."""
    if signed_area(poly) < 0:
        poly = poly[::-1]
    n = len(poly)
    verts = [(x, y, z0) for x, y in poly] + [(x, y, z1) for x, y in poly]
    tris = []
    for a, b, c in ear_clip(poly):
        tris.append((a, c, b))              # bottom, facing -z
        tris.append((a + n, b + n, c + n))  # top, facing +z
    for i in range(n):
        j = (i + 1) % n
        tris.append((i, j, j + n))
        tris.append((i, j + n, i + n))
    return verts, tris


def write_stl(path, verts, tris):
    with open(path, 'wb') as f:
        f.write(b'FlowSculpt demo blade part'.ljust(80, b' '))
        f.write(struct.pack('<I', len(tris)))
        for t in tris:
            a, b, c = (verts[i] for i in t)
            u = [b[k] - a[k] for k in range(3)]
            v = [c[k] - a[k] for k in range(3)]
            nrm = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
            length = math.sqrt(sum(x * x for x in nrm)) or 1.0
            f.write(struct.pack('<12fH', *(x / length for x in nrm), *a, *b, *c, 0))


def camber_band(ss, ps, x0, x1, half_width_of_x, steps=60):
    """Polygon around the camber line, half width given per x/c (blade frame, x/c units)."""
    upper, lower = [], []
    for k in range(steps + 1):
        x = x0 + (x1 - x0) * k / steps
        xs = min(max(x, 0.0), 1.0)
        m = 0.5 * (interp(ss, xs) + interp(ps, xs))
        h = half_width_of_x(xs)
        upper.append((x, m + h))
        lower.append((x, m - h))
    return upper + lower[::-1]


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    profile_csv, exe = sys.argv[1], sys.argv[2]
    ss, ps = read_profile(profile_csv)

    outer = ss[:-1] + ps[::-1][:-1]  # LE -> TE on SS, TE -> LE on PS; shared points once
    outer = [to_cascade(x, y) for x, y in outer]

    def half_thickness(x):
        return 0.5 * (interp(ss, x) - interp(ps, x))

    cavity = camber_band(ss, ps, CAVITY_X[0], CAVITY_X[1], lambda x: half_thickness(x) - WALL / CHORD)
    cavity = [to_cascade(x, y) for x, y in cavity]
    slot = camber_band(ss, ps, SLOT_X[0], SLOT_X[1], lambda x: SLOT_HALF / CHORD, steps=30)
    slot = [to_cascade(x, y) for x, y in slot]

    work = tempfile.mkdtemp(prefix='flowsculpt-blade-')
    try:
        write_stl(os.path.join(work, 'outer.stl'), *prism(outer, 0.0, SPAN))
        write_stl(os.path.join(work, 'cavity.stl'), *prism(cavity, *CAVITY_Z))
        write_stl(os.path.join(work, 'slot.stl'), *prism(slot, *SLOT_Z))
        with open(os.path.join(work, 'build.toml'), 'w') as f:
            for part in ('cavity.stl', 'slot.stl'):
                f.write('[[tool]]\nshape = "surface"\noperation = "remove"\nfile = "%s"\n\n' % part)
        voxel = SPAN / 300.0
        subprocess.run([exe, '-q', 'sculpt', '--geometry', os.path.join(work, 'outer.stl'), '--tools',
                        os.path.join(work, 'build.toml'), '--voxel', repr(voxel), '--adaptivity', '0.3',
                        '--out', work], check=True)
        shutil.copyfile(os.path.join(work, 'surface.stl'), os.path.join(HERE, 'blade.stl'))
    finally:
        shutil.rmtree(work, ignore_errors=True)

    # The study input: 15 pin fins bridging the cavity, axis along the local thickness direction.
    stations = [0.18, 0.26, 0.34, 0.42, 0.50, 0.58, 0.66]
    pins = []
    for k in range(15):
        x = stations[k % len(stations)]
        z = SPAN * (0.12 + 0.66 * ((k * 0.37) % 1.0))
        r = 0.0012 + 0.0008 * ((k * 0.61) % 1.0)
        m = 0.5 * (interp(ss, x) + interp(ps, x))
        dm = (0.5 * (interp(ss, x + 0.01) + interp(ps, x + 0.01)) - 0.5 * (interp(ss, x - 0.01) + interp(ps, x - 0.01))) / 0.02
        # Normal to the camber line in the blade frame, then in the cascade frame.
        nx, ny = -dm, 1.0
        a = math.radians(-STAGGER_DEG)
        cx, cy = nx * math.cos(a) - ny * math.sin(a), nx * math.sin(a) + ny * math.cos(a)
        theta = math.degrees(math.atan2(-cx, cy))  # R_z(theta) * y-axis = normal
        width = 2.0 * (half_thickness(x) * CHORD - WALL)
        length = width + WALL  # reaches half a wall into each side
        px, py = to_cascade(x, m)
        pins.append((px, py, z, r, length, theta))
    with open(os.path.join(HERE, 'pinfins.cfg'), 'w') as f:
        f.write('%d      --> Number of tools\n' % len(pins))
        for i, (px, py, pz, r, length, theta) in enumerate(pins, 1):
            f.write('2       --> Tool %d: type = cylinder\n' % i)
            f.write('-1      --> Tool %d: operation = add\n' % i)
            for value, label in ((px, 'x-coordinate'), (py, 'y-coordinate'), (pz, 'z-coordinate'),
                                 (r, 'radius'), (length, 'length'), (0.0, 'angle 1'), (0.0, 'angle 2'),
                                 (theta, 'angle 3')):
                f.write('%.6g --> Tool %d: %s\n' % (value, i, label))
    print('wrote', os.path.join(HERE, 'blade.stl'), 'and pinfins.cfg')


if __name__ == '__main__':
    main()
