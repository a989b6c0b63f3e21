# morph: FFD, viscous-layer flagging, spring smoothing, quality metrics, tabu optimiser.
# Builds on engine. (Interface-only until its sources land; see the morphing-tool issue.)
add_library(morph INTERFACE)
target_link_libraries(morph INTERFACE engine)
