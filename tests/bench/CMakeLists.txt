# Benchmarks: print figures, assert nothing. `make bench` runs them.
add_executable(bench_engine bench_engine.cpp)
target_link_libraries(bench_engine PRIVATE engine flowsculpt_warnings)
target_compile_definitions(bench_engine PRIVATE FLOWSCULPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(bench_solver bench_solver.cpp)
target_include_directories(bench_solver PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_solver PRIVATE solver engine flowsculpt_warnings)
target_compile_definitions(bench_solver PRIVATE FLOWSCULPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(FLOWSCULPT_BUILD_GUI)
  add_executable(bench_viewer bench_viewer.cpp)
  target_link_libraries(bench_viewer PRIVATE flowsculpt_viewer flowsculpt_warnings)
  target_compile_definitions(bench_viewer PRIVATE FLOWSCULPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_executable(bench_edit_latency bench_edit_latency.cpp)
  target_link_libraries(bench_edit_latency PRIVATE flowsculpt_viewer flowsculpt_warnings)
  target_compile_definitions(bench_edit_latency PRIVATE FLOWSCULPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(edit_latency_bench COMMAND $<TARGET_FILE:bench_edit_latency>)
  set(viewer_bench COMMAND ${CMAKE_COMMAND} -E env GLIBC_TUNABLES=glibc.malloc.hugetlb=1 $<TARGET_FILE:bench_viewer>)
  set(live_flow_bench COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench_live_flow.sh $<TARGET_FILE:flowsculpt>)
endif()

add_custom_target(bench
  COMMAND ${CMAKE_COMMAND} -E env GLIBC_TUNABLES=glibc.malloc.hugetlb=1 $<TARGET_FILE:bench_engine>
  ${viewer_bench}
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench_mesher.sh $<TARGET_FILE:flowsculpt>
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench_morph.sh $<TARGET_FILE:flowsculpt>
  COMMAND ${CMAKE_COMMAND} -E env GLIBC_TUNABLES=glibc.malloc.hugetlb=1 $<TARGET_FILE:bench_solver>
  COMMAND $<TARGET_FILE:bench_turbulence> simplefoam sa 7
  COMMAND $<TARGET_FILE:bench_turbulence> simplefoam sst 7
  ${live_flow_bench}
  ${edit_latency_bench}
  DEPENDS bench_engine bench_solver bench_turbulence flowsculpt $<$<BOOL:${FLOWSCULPT_BUILD_GUI}>:bench_viewer> $<$<BOOL:${FLOWSCULPT_BUILD_GUI}>:bench_edit_latency>
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  USES_TERMINAL)
add_executable(bench_turbulence bench_turbulence.cpp)
target_include_directories(bench_turbulence PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_turbulence PRIVATE solver engine flowsculpt_warnings)
