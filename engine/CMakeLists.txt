# engine: geometry (surfaces, OpenVDB level sets, tools, edit document) and, later, the
# octree mesher and volume-mesh formats. OpenVDB and Embree stay PRIVATE: they never reach
# the headers other modules include.
add_library(engine STATIC
  Document.cpp
  FluentIO.cpp
  LevelSet.cpp
  MeshIO.cpp
  MeshRepair.cpp
  OctreeMesher.cpp
  OpenFoamIO.cpp
  RayCaster.cpp
  SurfaceChunks.cpp
  SurfaceIO.cpp
  TomlSupport.cpp
  Tool.cpp
  ToolFile.cpp
  VolumeMesh.cpp
  VtuIO.cpp
  WindingNumber.cpp
)
target_include_directories(engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(engine
  PUBLIC flowsculpt_toml TBB::tbb
  PRIVATE OpenVDB::openvdb embree ZLIB::ZLIB flowsculpt_warnings)
