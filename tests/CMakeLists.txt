# Tests: Catch2, one binary per module, registered with CTest. The Catch2 main is compiled
# once (object library) and linked into every binary.
find_package(Catch2 REQUIRED)
# Per test binary; the sanitizer builds (.ci/sanitize) run several times slower and raise it.
set(FLOWSCULPT_TEST_TIMEOUT 900 CACHE STRING "ctest timeout of each test binary, seconds")
include(Catch)

add_library(catch_main OBJECT catch_main.cpp)
target_link_libraries(catch_main PUBLIC Catch2::Catch2 TBB::tbb)

function(flowsculpt_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES} $<TARGET_OBJECTS:catch_main>)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE Catch2::Catch2 ${T_LIBS} flowsculpt_warnings)
  target_compile_definitions(${name} PRIVATE
    FLOWSCULPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    FLOWSCULPT_VALIDATION_DIR="${PROJECT_SOURCE_DIR}/../shared/validation"
    FLOWSCULPT_EXE="$<TARGET_FILE:flowsculpt>")
  add_dependencies(${name} flowsculpt)
  add_test(NAME ${name} COMMAND ${name} --durations yes)
  set_tests_properties(${name} PROPERTIES TIMEOUT ${FLOWSCULPT_TEST_TIMEOUT})
endfunction()

flowsculpt_test(test_engine
  SOURCES engine/test_surface_io.cpp engine/test_level_set.cpp engine/test_tools_document.cpp engine/test_mesher.cpp
          engine/test_mesh_io.cpp engine/test_cli.cpp
  LIBS engine ZLIB::ZLIB TBB::tbb)

flowsculpt_test(test_morph
  SOURCES morph/test_morph.cpp
  LIBS morph engine Eigen3::Eigen TBB::tbb)

flowsculpt_test(test_solver
  SOURCES solver/test_solver.cpp solver/test_turbulence.cpp
  LIBS solver engine)

if(FLOWSCULPT_BUILD_GUI)
  flowsculpt_test(test_app
    SOURCES app/test_viewer.cpp app/test_gui.cpp app/test_flow.cpp app/test_morph_view.cpp
    LIBS flowsculpt_viewer)
endif()

if(FLOWSCULPT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(FLOWSCULPT_FUZZ)
  add_subdirectory(fuzz)
endif()
