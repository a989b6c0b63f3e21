#!/usr/bin/env bash
# Live flow in the application (prints figures, asserts nothing): the demo cascade opened in
# the real window under Xvfb (llvmpipe), the flow solving in the background.
#   - open -> first field and -> convergence on the demo mesh (about 240k fluid cells)
#   - frame time with the solver idle (converged) and while it iterates (after a reset)
#   - an edit (a sphere added in the passage ahead of the leading edge) -> first updated
#     field on screen, and -> convergence again (the worker remeshes, maps the old solution
#     onto the new mesh and goes on iterating); then two more edits while the flow settles
#   usage: bench_live_flow.sh FLOWSCULPT_EXE
set -euo pipefail
exe=$(readlink -f "$1")
root=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d /tmp/flowsculpt-bench-live.XXXXXX)
trap '[ -n "${KEEP:-}" ] || rm -rf "$work"' EXIT
if ! command -v xvfb-run >/dev/null 2>&1; then echo "bench_live_flow: xvfb-run not installed"; exit 0; fi

cat > "$work/session.txt" <<EOF
window 1280 720
open $root/assets/cascade/cascade.toml
wait-idle
slice on
slice axis z
slice-field speed
echo --- opened: waiting for convergence
wait-flow 100000
print flow-timing
echo --- frame time, solver idle (converged)
measure-frames 120
flow reset
wait 150
echo --- frame time, solver iterating (after a reset; while the window is busy the solver takes one thread and half of the time)
measure-frames 120
print flow-timing
wait-flow 100000
echo --- edit: a sphere added ahead of the leading edge
mode tool
tool shape sphere
tool operation add
tool center -0.012 0.004 0.075
tool radius 0.008
apply-tool
wait-flow 1
print flow-timing
wait-flow 100000
print flow-timing
echo --- two more edits, each while the flow still settles from the one before (the sphere nudged up 1 mm)
tool center -0.012 0.005 0.075
apply-tool
wait-flow 1
print flow-timing
wait-flow 10
tool center -0.012 0.006 0.075
apply-tool
wait-flow 1
print flow-timing
expect errors 0
EOF
echo "bench_live_flow: demo cascade in the window (Xvfb, llvmpipe), $(nproc) CPUs, solver threads: all cores up to two, else all but one (one thread at a duty cycle of a half while the window is busy), nice 10; the window draws on demand"
xvfb-run -a -s '-screen 0 1280x720x24' "$exe" gui --script "$work/session.txt" 2>&1 | grep -E "^---|flow:|frame time" | sed 's/^/  /'
