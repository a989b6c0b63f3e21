# morph: cell shapes, quality metrics, FFD, viscous-layer flagging, spring smoothing and the
# tabu optimiser. Builds on engine (VolumeMesh and its readers/writers); Eigen for the springs.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
add_library(morph STATIC
  AggregationAmg.cpp
  CellShapes.cpp
  Ffd.cpp
  Layers.cpp
  Morph.cpp
  Optimiser.cpp
  Quality.cpp
  SkewnessRepair.cpp
  Snap.cpp
  Springs.cpp
  TorsionalSprings.cpp
)
target_include_directories(morph PUBLIC ${PROJECT_SOURCE_DIR})
# Eigen is public: the AMG preconditioner's header is an Eigen preconditioner.
target_link_libraries(morph PUBLIC engine TBB::tbb Eigen3::Eigen PRIVATE flowsculpt_warnings)
