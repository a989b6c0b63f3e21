# Benchmarks: print figures, assert nothing. `make bench` runs them.
add_executable(bench_engine bench_engine.cpp)
target_link_libraries(bench_engine PRIVATE engine flowsculpt_warnings)
target_compile_definitions(bench_engine PRIVATE FLOWSCULPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_custom_target(bench
  COMMAND $<TARGET_FILE:bench_engine>
  DEPENDS bench_engine
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  USES_TERMINAL)
