# solver: incompressible RANS on the octree VolumeMesh. Builds on morph and engine.
# (Interface-only until its sources land; see the solver issue.)
add_library(solver INTERFACE)
target_link_libraries(solver INTERFACE morph)
