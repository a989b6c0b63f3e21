# app: the pipeline shared by the GUI and the CLI (flowsculpt_app) and the executable.
add_library(flowsculpt_app STATIC
  Case.cpp
  ConsoleProgress.cpp
  MeshCommand.cpp
  Report.cpp
  SculptCommand.cpp
)
target_include_directories(flowsculpt_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flowsculpt_app PUBLIC solver engine nlohmann_json::nlohmann_json PRIVATE flowsculpt_warnings)

add_executable(flowsculpt main.cpp)
target_link_libraries(flowsculpt PRIVATE flowsculpt_app CLI11::CLI11 flowsculpt_warnings)
