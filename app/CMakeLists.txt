# app: the pipeline shared by the GUI and the CLI (flowsculpt_app, no OpenGL), the OpenGL
# renderer (flowsculpt_gl: window and EGL headless), the GLFW/ImGui application
# (flowsculpt_gui), and the executable.
add_library(flowsculpt_app STATIC
  Case.cpp
  ConsoleProgress.cpp
  MemoryTuning.cpp
  MeshCommand.cpp
  MorphCommand.cpp
  MorphSession.cpp
  Report.cpp
  SculptCommand.cpp
  SolveCommand.cpp
  gui/Camera.cpp
  gui/FlowWorker.cpp
  gui/MorphView.cpp
  gui/Project.cpp
  gui/Script.cpp
  gui/Viewer.cpp
  gui/ViewerMorph.cpp
  render/Png.cpp
)
target_include_directories(flowsculpt_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flowsculpt_app PUBLIC solver morph engine nlohmann_json::nlohmann_json glm::glm PRIVATE PkgConfig::MUPARSER flowsculpt_warnings)

if(FLOWSCULPT_BUILD_GUI)
  # Shaders are embedded into the binary (a generated source), so the executable is relocatable.
  file(GLOB shader_files ${PROJECT_SOURCE_DIR}/shaders/*.vert ${PROJECT_SOURCE_DIR}/shaders/*.frag)
  set(shader_cpp ${CMAKE_CURRENT_BINARY_DIR}/EmbeddedShaders.cpp)
  add_custom_command(OUTPUT ${shader_cpp}
    COMMAND ${CMAKE_COMMAND} -DSHADER_DIR=${PROJECT_SOURCE_DIR}/shaders -DOUTPUT=${shader_cpp} -P ${PROJECT_SOURCE_DIR}/cmake/EmbedShaders.cmake
    DEPENDS ${shader_files} ${PROJECT_SOURCE_DIR}/cmake/EmbedShaders.cmake
    COMMENT "Embedding shaders")
  add_library(flowsculpt_gl STATIC render/GlRenderer.cpp render/Headless.cpp render/Pipeline.cpp ${shader_cpp})
  target_link_libraries(flowsculpt_gl PUBLIC flowsculpt_app PRIVATE OpenGL::OpenGL OpenGL::EGL flowsculpt_warnings)

  add_library(flowsculpt_gui STATIC gui/GuiApp.cpp gui/Panels.cpp gui/FileDialog.cpp)
  target_link_libraries(flowsculpt_gui PUBLIC flowsculpt_gl PRIVATE imgui_backends glfw OpenGL::OpenGL flowsculpt_warnings)
endif()

add_executable(flowsculpt main.cpp)
target_link_libraries(flowsculpt PRIVATE flowsculpt_app CLI11::CLI11 flowsculpt_warnings)
if(FLOWSCULPT_BUILD_GUI)
  target_link_libraries(flowsculpt PRIVATE flowsculpt_gui)
  target_compile_definitions(flowsculpt PRIVATE FLOWSCULPT_HAVE_GUI=1)
endif()
