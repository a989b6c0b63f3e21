# FlowSculpt — the two commands of the README, plus benchmarks.
#   make run    install what is missing, build (Release), start the demo
#   make test   install what is missing, build, run the whole test suite
#   make bench  build and run the benchmarks (prints figures)
BUILD ?= build
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
DEMO_OUT ?= out/demo

.PHONY: all deps build run test bench clean

all: build

deps:
	bash third_party/install-deps.sh

build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD) -j $(JOBS)

# The GUI where there is a display; a headless demo run where there is none (the demo
# cascade meshed, and a picture of the sculpted blade rendered through EGL).
run: build
	@if [ -n "$$DISPLAY$$WAYLAND_DISPLAY" ]; then \
	  $(BUILD)/app/flowsculpt gui assets/blade/blade.stl; \
	else \
	  echo "no display: headless demo run into $(DEMO_OUT)"; \
	  mkdir -p $(DEMO_OUT) && \
	  $(BUILD)/app/flowsculpt sculpt --geometry assets/blade/blade.stl --tools assets/blade/pinfins.cfg --out $(DEMO_OUT)/sculpt && \
	  $(BUILD)/app/flowsculpt mesh assets/cascade/cascade.toml --out $(DEMO_OUT)/mesh && \
	  $(BUILD)/app/flowsculpt render assets/cascade/cascade.toml --view iso --slice z@0.45 --clip -o $(DEMO_OUT)/cascade.png && \
	  echo "demo outputs in $(DEMO_OUT): sculpt/, mesh/ (VTU, OpenFOAM, Fluent, report.json), cascade.png"; \
	fi

test: build
	cd $(BUILD) && ctest --output-on-failure --timeout 1200

bench: build
	cmake --build $(BUILD) --target bench

clean:
	rm -rf $(BUILD)
