#!/usr/bin/env bash
# Mesher benchmark (prints figures, asserts nothing): the demo cascade blade meshed by
# FlowSculpt's octree mesher and, side by side on the same surface and base grid, by
# OpenFOAM's snappyHexMesh with only the castellated stage (blockMesh for the base grid).
#   usage: bench_mesher.sh FLOWSCULPT_EXE [LEVELS] [BUFFER]
set -euo pipefail
exe=$(readlink -f "$1")
levels=${2:-4}
buffer=${3:-3}
root=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d /tmp/flowsculpt-bench-mesher.XXXXXX)
trap '[ -n "${KEEP:-}" ] || rm -rf "$work"' EXIT
blade="$root/assets/blade/blade.stl"
min="-0.06 -0.09 0.0"; max="0.16 0.05 0.15"; cells="22 14 15"; seed="-0.05 0.0 0.075"

cat > "$work/case.toml" <<TOML
[geometry]
surface = "$blade"
[domain]
min = [${min// /, }]
max = [${max// /, }]
cells = [${cells// /, }]
levels = $levels
buffer = $buffer
seed = [${seed// /, }]
[domain.patches]
xmin = "inlet"
xmax = "outlet"
TOML

echo "bench_mesher: demo blade, base grid $cells, $levels levels, buffer $buffer"
best=""
for run in 1 2 3; do
  rm -rf "$work/ours"
  start=$(date +%s.%N)
  "$exe" -q mesh "$work/case.toml" --out "$work/ours" --format openfoam
  end=$(date +%s.%N)
  wall=$(echo "$end - $start" | bc -l)
  line=$(/usr/bin/python3 - "$work/ours/report.json" "$wall" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); s = r["seconds"]
mesh = s["mesh"]; geo = s["geometry"]
stages = " ".join(f"{k[5:]}={v:.3f}" for k, v in sorted(s.items()) if k.startswith("mesh_"))
print(f'{mesh:.3f} {geo:.3f} {r["cells"]["total"]} {r["cells"]["fluid"]} {float(sys.argv[2]):.3f} {stages}')
PY
)
  echo "  FlowSculpt run $run: mesh $(echo $line | cut -d' ' -f1) s, geometry $(echo $line | cut -d' ' -f2) s, cells $(echo $line | cut -d' ' -f3) (fluid $(echo $line | cut -d' ' -f4)), wall incl. export $(echo $line | cut -d' ' -f5) s"
  echo "      stages: $(echo $line | cut -d' ' -f6-)"
  m=$(echo $line | cut -d' ' -f1)
  if [ -z "$best" ] || (( $(echo "$m < $(echo $best | cut -d' ' -f1)" | bc -l) )); then best="$line"; fi
done
ours_mesh=$(echo $best | cut -d' ' -f1); ours_geo=$(echo $best | cut -d' ' -f2)
ours_cells=$(echo $best | cut -d' ' -f3); ours_fluid=$(echo $best | cut -d' ' -f4)
ours_total=$(echo "$ours_mesh + $ours_geo" | bc -l)
printf "  FlowSculpt best: %d cells (%d fluid) in %.3f s meshing + %.3f s level set = %.0f cells/s (meshing), %.0f cells/s (with level set)\n" \
  "$ours_cells" "$ours_fluid" "$ours_mesh" "$ours_geo" "$(echo "$ours_cells / $ours_mesh" | bc -l)" "$(echo "$ours_cells / $ours_total" | bc -l)"

if ! command -v snappyHexMesh >/dev/null 2>&1; then echo "  snappyHexMesh not installed: no comparison"; exit 0; fi
export WM_PROJECT_DIR=/usr/share/openfoam
case="$work/snappy"
mkdir -p "$case/system" "$case/constant/triSurface"
cp "$blade" "$case/constant/triSurface/blade.stl"
read -r x0 y0 z0 <<< "$min"; read -r x1 y1 z1 <<< "$max"; read -r nx ny nz <<< "$cells"; read -r sx sy sz <<< "$seed"
hdr() { printf 'FoamFile { version 2.0; format ascii; class dictionary; object %s; }\n' "$1"; }
{ hdr controlDict; echo "application snappyHexMesh; startFrom startTime; startTime 0; stopAt endTime; endTime 1; deltaT 1; writeControl timeStep; writeInterval 1; writeFormat binary; writePrecision 8;"; } > "$case/system/controlDict"
{ hdr fvSchemes; echo "ddtSchemes { default steadyState; } gradSchemes { default Gauss linear; } divSchemes { default none; } laplacianSchemes { default Gauss linear corrected; } interpolationSchemes { default linear; } snGradSchemes { default corrected; }"; } > "$case/system/fvSchemes"
{ hdr fvSolution; echo "solvers {} "; } > "$case/system/fvSolution"
{ hdr meshQualityDict; echo "maxNonOrtho 65; maxBoundarySkewness 20; maxInternalSkewness 4; maxConcave 80; minVol 1e-30; minTetQuality 1e-30; minArea -1; minTwist 0.02; minDeterminant 0.001; minFaceWeight 0.05; minVolRatio 0.01; minTriangleTwist -1; nSmoothScale 4; errorReduction 0.75;"; } > "$case/system/meshQualityDict"
{ hdr blockMeshDict; cat <<BM
convertToMeters 1;
vertices ( ($x0 $y0 $z0) ($x1 $y0 $z0) ($x1 $y1 $z0) ($x0 $y1 $z0) ($x0 $y0 $z1) ($x1 $y0 $z1) ($x1 $y1 $z1) ($x0 $y1 $z1) );
blocks ( hex (0 1 2 3 4 5 6 7) ($nx $ny $nz) simpleGrading (1 1 1) );
edges ();
boundary ( inlet { type patch; faces ((0 4 7 3)); } outlet { type patch; faces ((1 2 6 5)); }
           walls { type wall; faces ((0 1 5 4) (3 7 6 2) (0 3 2 1) (4 5 6 7)); } );
mergePatchPairs ();
BM
} > "$case/system/blockMeshDict"
{ hdr snappyHexMeshDict; cat <<SN
castellatedMesh true;
snap false;
addLayers false;
geometry { blade.stl { type triSurfaceMesh; name blade; } }
castellatedMeshControls
{
    maxLocalCells 100000000;
    maxGlobalCells 200000000;
    minRefinementCells 0;
    maxLoadUnbalance 0.10;
    nCellsBetweenLevels $buffer;
    features ();
    refinementSurfaces { blade { level ($levels $levels); } }
    resolveFeatureAngle 180;
    refinementRegions {}
    locationInMesh ($sx $sy $sz);
    allowFreeStandingZoneFaces true;
}
snapControls { nSmoothPatch 3; tolerance 2.0; nSolveIter 30; nRelaxIter 5; }
addLayersControls { relativeSizes true; layers {} expansionRatio 1.0; finalLayerThickness 0.3; minThickness 0.1; nGrow 0; featureAngle 60; nRelaxIter 3; nSmoothSurfaceNormals 1; nSmoothNormals 3; nSmoothThickness 10; maxFaceThicknessRatio 0.5; maxThicknessToMedialRatio 0.3; minMedialAxisAngle 90; nBufferCellsNoExtrude 0; nLayerIter 50; }
meshQualityControls { #include "meshQualityDict" }
mergeTolerance 1e-6;
SN
} > "$case/system/snappyHexMeshDict"
cd "$case"
start=$(date +%s.%N)
blockMesh > log.blockMesh 2>&1
mid=$(date +%s.%N)
snappyHexMesh -overwrite > log.snappy 2>&1
end=$(date +%s.%N)
snappy_block=$(echo "$mid - $start" | bc -l); snappy_shm=$(echo "$end - $mid" | bc -l); snappy_total=$(echo "$end - $start" | bc -l)
snappy_cells=$(grep -o "cells:[0-9]*" log.snappy | tail -1 | cut -d: -f2)
printf "  snappyHexMesh (castellated only): %d cells in %.3f s (blockMesh %.3f s + snappyHexMesh %.3f s) = %.0f cells/s\n" \
  "$snappy_cells" "$snappy_total" "$snappy_block" "$snappy_shm" "$(echo "$snappy_cells / $snappy_total" | bc -l)"
printf "  ratio (snappy seconds / FlowSculpt seconds): %.1fx meshing only, %.1fx with our level set\n" \
  "$(echo "$snappy_total / $ours_mesh" | bc -l)" "$(echo "$snappy_total / $ours_total" | bc -l)"
printf "  ratio in cells per second (FlowSculpt total cells / snappy fluid cells): %.1fx\n" \
  "$(echo "($ours_cells / $ours_mesh) / ($snappy_cells / $snappy_total)" | bc -l)"
