cmake_minimum_required(VERSION 3.24)
project(FlowSculpt VERSION 0.1.0 LANGUAGES C CXX)

# FlowSculpt: level-set sculpting, octree meshing and RANS for turbomachinery designers.
# Layers (DESIGN.md): engine <- {morph, solver} <- app (morph and solver siblings). One library per
# module.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FLOWSCULPT_BUILD_TESTS "Build the Catch2 tests" ON)
option(FLOWSCULPT_BUILD_GUI "Build the GLFW/ImGui application" ON)
option(FLOWSCULPT_BUILD_BENCH "Build the benchmarks (tests/bench)" ON)
# Sanitizer builds (.ci/sanitize): a list for -fsanitize=, e.g. "address,undefined" or "thread".
set(FLOWSCULPT_SANITIZE "" CACHE STRING "Sanitizers to build with (-fsanitize=...), empty for none")
# libFuzzer targets (tests/fuzz): needs clang; every library gets the fuzzer's coverage
# instrumentation, and the fuzz targets link libFuzzer's main.
option(FLOWSCULPT_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only)" OFF)

if(FLOWSCULPT_SANITIZE)
  add_compile_options(-fsanitize=${FLOWSCULPT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${FLOWSCULPT_SANITIZE})
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    add_compile_options(-fsanitize-ignorelist=${PROJECT_SOURCE_DIR}/cmake/sanitizer-ignorelist.txt)
  endif()
endif()
if(FLOWSCULPT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FLOWSCULPT_FUZZ needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Warnings for our own code only (third-party headers are SYSTEM includes).
add_library(flowsculpt_warnings INTERFACE)
target_compile_options(flowsculpt_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter)

add_subdirectory(third_party)
add_subdirectory(engine)
add_subdirectory(morph)
add_subdirectory(solver)
add_subdirectory(app)

if(FLOWSCULPT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
