#!/usr/bin/env bash
# Morphing benchmark (prints figures, asserts nothing): a blockMesh hex mesh of about 1 M nodes
# (100^3 cells, graded 8:1 towards the bottom wall) and a bump on the bottom wall.
#   FlowSculpt: morph flag, morph apply (FFD + layers + springs, optimiser) with seconds per stage
#   OpenFOAM:   moveMesh with the displacementLaplacian solver on the same mesh, the bottom
#               wall given exactly the displacement our FFD gave it
# and both meshes' worst quality: checkMesh's max non-orthogonality and skewness, our ΔRPI.
#   usage: bench_morph.sh FLOWSCULPT_EXE [CELLS_PER_EDGE]   (OPTIMISE_SECONDS caps the tabu
#   search, default 120 s; the best state so far is kept and the report says it timed out;
#   MORPH_ARGS adds options to morph apply, default "--stiffness-exponent 3"; LEVELS sets the
#   layer levels flagged, default 1 = the wall nodes alone, every other node by springs. These
#   defaults are the settings that beat moveMesh on every measure at 100^3; the morph's own
#   defaults, LEVELS=5 MORPH_ARGS=" " (5 rigid layer levels, Batina's 1/length springs), keep
#   the layers orthogonal to the wall at the price of a worse worst cell on this bump)
set -euo pipefail
exe=$(readlink -f "$1")
n=${2:-100}
export WM_PROJECT_DIR=${WM_PROJECT_DIR:-/usr/share/openfoam}
for t in blockMesh moveMesh checkMesh; do
  if ! command -v $t >/dev/null 2>&1; then echo "bench_morph: $t not installed"; exit 0; fi
done
work=$(mktemp -d /tmp/flowsculpt-bench-morph.XXXXXX)
trap '[ -n "${KEEP:-}" ] || rm -rf "$work"' EXIT
base=$work/base
mkdir -p "$base/system" "$base/constant" "$base/0"
cat > "$base/system/controlDict" <<DICT
FoamFile { version 2.0; format ascii; class dictionary; object controlDict; }
application moveMesh; startFrom startTime; startTime 0; stopAt endTime; endTime 1; deltaT 1;
writeControl timeStep; writeInterval 1; writeFormat ascii; writePrecision 12; writeCompression off;
timeFormat general; timePrecision 6; runTimeModifiable false;
DICT
cat > "$base/system/blockMeshDict" <<DICT
FoamFile { version 2.0; format ascii; class dictionary; object blockMeshDict; }
scale 1;
vertices ( (0 0 0) (1 0 0) (1 1 0) (0 1 0) (0 0 1) (1 0 1) (1 1 1) (0 1 1) );
blocks ( hex (0 1 2 3 4 5 6 7) ($n $n $n) simpleGrading (1 8 1) );
boundary (
  bottom { type wall; faces ((0 1 5 4)); }
  top { type wall; faces ((3 7 6 2)); }
  sides { type patch; faces ((0 4 7 3) (1 2 6 5) (0 3 2 1) (4 5 6 7)); }
);
DICT
cat > "$base/system/fvSchemes" <<DICT
FoamFile { version 2.0; format ascii; class dictionary; object fvSchemes; }
ddtSchemes { default steadyState; } gradSchemes { default Gauss linear; } divSchemes { default none; }
laplacianSchemes { default Gauss linear corrected; } interpolationSchemes { default linear; } snGradSchemes { default corrected; }
DICT
cat > "$base/system/fvSolution" <<DICT
FoamFile { version 2.0; format ascii; class dictionary; object fvSolution; }
solvers { "cellDisplacement.*" { solver GAMG; smoother GaussSeidel; tolerance 1e-8; relTol 0; } }
DICT
cat > "$base/constant/dynamicMeshDict" <<DICT
FoamFile { version 2.0; format ascii; class dictionary; object dynamicMeshDict; }
dynamicFvMesh dynamicMotionSolverFvMesh; motionSolverLibs (fvMotionSolvers); solver displacementLaplacian;
displacementLaplacianCoeffs { diffusivity inverseDistance (bottom); }
DICT
( cd "$base" && blockMesh > log.blockMesh )
# The bump: the middle of the bottom wall rises by up to about a tenth of the height.
cat > "$work/bump.toml" <<DICT
origin = [0.25, -0.01, 0.25]
edges = [[0.5, 0, 0], [0, 0.3, 0], [0, 0, 0.5]]
resolution = [4, 3, 4]
walls = ["bottom"]
levels = 5
DICT
for i in 1 2; do for k in 1 2; do printf '[[move]]\nindex = [%d, 0, %d]\ndelta = [0, 0.1, 0]\n' $i $k >> "$work/bump.toml"; done; done

nodes=$(head -c 2000 "$base/constant/polyMesh/points" | grep -a -m1 -E '^[0-9]+$')
echo "bench_morph: blockMesh hex mesh ${n}^3 cells, $nodes nodes, $(nproc) CPUs"
t0=$(date +%s.%N)
"$exe" morph flag "$base" --walls bottom --levels "${LEVELS:-1}" > "$work/flag.log"
t1=$(date +%s.%N)
"$exe" morph apply "$base" --ffd "$work/bump.toml" --format openfoam --optimise-seconds "${OPTIMISE_SECONDS:-120}" ${MORPH_ARGS:---stiffness-exponent 3} --out "$work/ours" > "$work/apply.log"
t2=$(date +%s.%N)
/usr/bin/python3 - "$work" "$t0" "$t1" "$t2" <<'PY'
import json, sys
work, t0, t1, t2 = sys.argv[1], *map(float, sys.argv[2:])
r = json.load(open(work + "/ours/report.json"))
m = r["morphs"][0]
s = m["seconds"]
print(f"  FlowSculpt flag: {t1 - t0:.2f} s (whole command, reading the mesh included); layers per level {r['layers']['nodes_per_level']}")
print(f"  FlowSculpt apply: {t2 - t1:.2f} s whole command (read {r['seconds'].get('read', 0):.2f} s, cells+quality {r['seconds'].get('cells', 0):.2f} s, "
      f"ffd {s.get('ffd', 0):.3f} s, layers {s.get('layers', 0):.3f} s, springs {s.get('springs', 0):.2f} s "
      f"({m['springs']['unknowns']} unknowns, {m['springs']['iterations']} CG iterations, {m['springs'].get('amg_levels', 0)} AMG levels; "
      f"edges {s.get('springs_edges', 0):.2f} s, assemble {m['springs'].get('seconds', {}).get('assemble', 0):.2f} s, "
      f"preconditioner {m['springs'].get('seconds', {}).get('preconditioner', 0):.2f} s, CG {m['springs'].get('seconds', {}).get('cg', 0):.2f} s), optimise {s.get('optimise', 0):.2f} s, write {s.get('write', 0):.2f} s)")
o = m["optimiser"]
print(f"  FlowSculpt quality: negative cells {m['after']['negative_cells']}, worst dRPI {m['after']['worst_delta_rpi']:.3g} "
      f"(springs alone {o['worst_delta_rpi_before']:.3g}, {o['flagged_before']} flagged nodes -> {o['flagged_after']}, "
      f"{len(o['steps'])} optimiser steps{', stopped at the time limit' if o.get('timed_out') else ''}), worst warpage {m['after']['worst_warpage_deg']:.2f} deg, "
      f"max skewness (checkMesh's measure) {m['after'].get('max_skewness', 0):.3f} at {m['after'].get('max_skewness_face', {}).get('centre')}")
PY

# moveMesh: the bottom wall gets our FFD's displacement (patch points in OpenFOAM's order).
moved=$work/foam
cp -r "$base" "$moved"
rm -f "$moved"/constant/polyMesh/*.layers "$moved"/constant/polyMesh/layers.ptr
/usr/bin/python3 - "$base/constant/polyMesh" "$work/ours/openfoam/constant/polyMesh" "$moved/0/pointDisplacement" <<'PY'
import re, sys
orig, ours, out = sys.argv[1:]
def read_list(path):
    text = open(path).read()
    m = re.search(r"\n(\d+)\n\(", text)
    start = m.end()
    return text, start, int(m.group(1))
def points(path):
    text, start, n = read_list(path)
    vals = re.findall(r"\(([^()]*)\)", text[start:])
    return [tuple(map(float, v.split())) for v in vals[:n]]
p0, p1 = points(orig + "/points"), points(ours + "/points")
assert len(p0) == len(p1)
btext = open(orig + "/boundary").read()
bm = re.search(r"bottom\s*\{[^}]*nFaces\s+(\d+);[^}]*startFace\s+(\d+);", btext, re.S)
nfaces, start = int(bm.group(1)), int(bm.group(2))
text, fstart, nf = read_list(orig + "/faces")
faces = re.findall(r"\d+\(([^()]*)\)", text[fstart:])
order, seen = [], set()
for f in faces[start:start + nfaces]:
    for q in map(int, f.split()):
        if q not in seen:
            seen.add(q); order.append(q)
with open(out, "w") as o:
    o.write("FoamFile { version 2.0; format ascii; class pointVectorField; object pointDisplacement; }\n")
    o.write("dimensions [0 1 0 0 0 0 0];\ninternalField uniform (0 0 0);\nboundaryField {\n")
    o.write("  bottom { type fixedValue; value nonuniform List<vector> %d (\n" % len(order))
    for q in order:
        o.write("(%.12g %.12g %.12g)\n" % tuple(b - a for a, b in zip(p0[q], p1[q])))
    o.write("); }\n  top { type fixedValue; value uniform (0 0 0); }\n  sides { type fixedValue; value uniform (0 0 0); }\n}\n")
PY
t3=$(date +%s.%N)
( cd "$moved" && moveMesh > log.moveMesh 2>&1 )
t4=$(date +%s.%N)
echo "  moveMesh (displacementLaplacian, inverseDistance diffusivity, GAMG 1e-8): $(echo "$t4 - $t3" | bc) s (whole command); serial"
rm -rf "$moved/constant/polyMesh/points"
cp "$moved/1/polyMesh/points" "$moved/constant/polyMesh/points"
quality() {  # case label
  ( cd "$1" && checkMesh -constant -noZero > log.checkMesh 2>&1 || true )
  local nonorth skew
  nonorth=$(grep -m1 "Mesh non-orthogonality Max" "$1/log.checkMesh" | sed 's/.*Max: *\([0-9.e+-]*\).*/\1/')
  skew=$(grep -m1 "Max skewness" "$1/log.checkMesh" | sed 's/.*Max skewness = *\([0-9.e+-]*\).*/\1/')
  neg=$(grep -c -i "negative" "$1/log.checkMesh" || true)
  echo "  $2: checkMesh max non-orthogonality $nonorth deg, max skewness $skew, lines mentioning negative volumes: $neg"
}
( cd "$work/ours/openfoam" && mkdir -p system && cp "$base"/system/* system/ )
quality "$work/ours/openfoam" "FlowSculpt morph"
quality "$moved" "moveMesh"
# ΔRPI of moveMesh's mesh against the original.
"$exe" morph quality "$moved" --reference "$base" | /usr/bin/python3 -c "
import json, sys; q = json.load(sys.stdin)['quality']
print('  moveMesh ΔRPI: worst %.3g, cells above 2: %d, negative cells: %d' % (q['worst_delta_rpi'], q['cells_delta_rpi_above_2'], q['negative_cells']))"
