# engine: the layer every other module builds on, in four rooms:
#   core/      values (Vec3, Aabb), errors, progress, files, strict TOML reading
#   geometry/  surfaces and their repair, OpenVDB level sets, tools, the edit document, rays
#   mesh/      the volume mesh and the octree cut-Cartesian mesher
#   io/        file formats: surfaces, tool files, VTU, OpenFOAM polyMesh, Fluent .msh
#   linear/    the sparse matrix, Krylov solvers and algebraic multigrid solver and morph share
# OpenVDB and Embree stay PRIVATE: they never reach the headers other modules include.
add_library(engine STATIC
  core/AtomicFile.cpp
  core/TomlSupport.cpp
  geometry/Document.cpp
  geometry/LevelSet.cpp
  geometry/MeshRepair.cpp
  geometry/RayCaster.cpp
  geometry/Resolvability.cpp
  geometry/SurfaceChunks.cpp
  geometry/Tool.cpp
  geometry/TriMesh.cpp
  geometry/WindingNumber.cpp
  mesh/OctreeMesher.cpp
  mesh/VolumeMesh.cpp
  io/FluentIO.cpp
  io/MeshIO.cpp
  io/OpenFoamIO.cpp
  io/SurfaceIO.cpp
  io/ToolFile.cpp
  io/VtuIO.cpp
  io/PolyDataIO.cpp
  linear/LinearAlgebra.cpp
)
target_include_directories(engine PUBLIC ${PROJECT_SOURCE_DIR})
# Public: toml++ (core/TomlSupport.h reads case and tool tables); the rest is private.
target_link_libraries(engine
  PUBLIC flowsculpt_toml
  PRIVATE TBB::tbb OpenVDB::openvdb embree ZLIB::ZLIB flowsculpt_warnings)
