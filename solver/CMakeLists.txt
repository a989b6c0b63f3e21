# solver: incompressible flow on the octree VolumeMesh (finite volumes, SIMPLEC, AMG).
# Builds on engine's VolumeMesh; no OpenVDB or Embree here.
add_library(solver STATIC
  FlowSolver.cpp
  FvMesh.cpp
  ImmersedWall.cpp
  LinearAlgebra.cpp
)
target_include_directories(solver PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(solver PUBLIC morph engine TBB::tbb PRIVATE flowsculpt_warnings)
