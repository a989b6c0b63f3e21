#!/usr/bin/env bash
# Makes the morphing tool's test meshes with tools not written here (OpenFOAM's blockMesh and
# foamMeshToFluent, Debian package openfoam) and copies the results beside this script:
#   channel.msh  a 20 x 12 x 4 hex channel, cells graded 8:1 towards the bottom wall (a
#                viscous layer), patches bottom (wall), top (wall), inlet, outlet, sides (symmetry planes);
#                Fluent ASCII with standard hex cells.
#   blade.msh    the Kiock blade in a box (make_blade_mesh.py, Gmsh): 4 quad layers on the
#                blade extruded in span into hexahedra, prisms elsewhere, 8 span layers graded
#                towards the endwalls; patches blade, hub, tip (walls), inlet, outlet, sides
#                (symmetry); through gmshToFoam and foamMeshToFluent.
# usage: make_fixtures.sh  (needs WM_PROJECT_DIR or /usr/share/openfoam)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
export WM_PROJECT_DIR=${WM_PROJECT_DIR:-/usr/share/openfoam}
work=$(mktemp -d /tmp/flowsculpt-morph-fixture.XXXXXX)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/system" "$work/constant"
cat > "$work/system/controlDict" <<'DICT'
FoamFile { version 2.0; format ascii; class dictionary; object controlDict; }
application blockMesh; startFrom startTime; startTime 0; stopAt endTime; endTime 1; deltaT 1;
writeControl timeStep; writeInterval 1; writeFormat ascii; writePrecision 12; writeCompression off;
timeFormat general; timePrecision 6; runTimeModifiable false;
DICT
cat > "$work/system/blockMeshDict" <<'DICT'
FoamFile { version 2.0; format ascii; class dictionary; object blockMeshDict; }
convertToMeters 1;
vertices ( (0 0 0) (1 0 0) (1 0.5 0) (0 0.5 0) (0 0 0.2) (1 0 0.2) (1 0.5 0.2) (0 0.5 0.2) );
blocks ( hex (0 1 2 3 4 5 6 7) (20 12 4) simpleGrading (1 8 1) );
boundary (
  bottom { type wall; faces ((0 1 5 4)); }
  top { type wall; faces ((3 7 6 2)); }
  inlet { type patch; faces ((0 4 7 3)); }
  outlet { type patch; faces ((1 2 6 5)); }
  sides { type symmetry; faces ((0 3 2 1) (4 5 6 7)); }
);
DICT
( cd "$work" && blockMesh > log.blockMesh && foamMeshToFluent > log.foamMeshToFluent )
cp "$work/fluentInterface/"*.msh "$here/channel.msh"
echo "wrote $here/channel.msh"

blade=$work/blade
mkdir -p "$blade/constant"
cp -r "$work/system" "$blade/"
/usr/bin/python3 "$here/make_blade_mesh.py" "$here/../../../../shared/validation/kiock_turbine_cascade_profile.csv" "$blade/blade.msh"
(
  cd "$blade"
  gmshToFoam blade.msh > log.gmshToFoam
  for p in blade hub tip; do foamDictionary -entry entry0/$p/type -set wall constant/polyMesh/boundary > /dev/null; done
  foamDictionary -entry entry0/sides/type -set symmetry constant/polyMesh/boundary > /dev/null
  foamMeshToFluent > log.foamMeshToFluent
)
cp "$blade/fluentInterface/"*.msh "$here/blade.msh"
echo "wrote $here/blade.msh"
