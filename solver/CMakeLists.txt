# solver: incompressible flow on the octree VolumeMesh, in parts (DESIGN.md, "Solver"):
#   fv/         finite-volume geometry of a VolumeMesh: volumes, faces, cyclic couplings,
#               stencils, gradients, and the loops the kernels run in
#   equations/  the transport-equation part and the equations made of it: momentum, a passive scalar
#   coupling/   SIMPLEC's pressure correction (Rhie–Chow fluxes, AMG-preconditioned CG)
#   walls/      immersed walls as cut cells, and the wall treatment (where wall functions go)
#   post/       forces and per-patch reports
#   FlowSolver  the driver of the parts; FlowFields, FlowSettings what they share; SolverMemory
#               its memory, estimated before it allocates
# The linear algebra comes from engine/linear; no OpenVDB or Embree here.
add_library(solver STATIC
  FlowFields.cpp
  FlowSolver.cpp
  SolverMemory.cpp
  coupling/PressureCorrection.cpp
  equations/MomentumEquation.cpp
  equations/PassiveScalar.cpp
  equations/KOmegaSST.cpp
  equations/SpalartAllmaras.cpp
  equations/TurbulenceModel.cpp
  fv/FvMesh.cpp
  post/Forces.cpp
  walls/ImmersedWall.cpp
  walls/WallDistance.cpp
  walls/WallTreatment.cpp
)
target_include_directories(solver PUBLIC ${PROJECT_SOURCE_DIR})
# TBB is public: the kernels' loops (fv/Loops.h) are templates in the headers.
target_link_libraries(solver PUBLIC engine TBB::tbb PRIVATE flowsculpt_warnings)
