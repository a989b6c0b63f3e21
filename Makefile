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

# The GUI where there is a display; a headless demo run where there is none.
run: build
	@if [ -x $(BUILD)/app/flowsculpt-gui-available ] && [ -n "$$DISPLAY$$WAYLAND_DISPLAY" ]; then \
	  $(BUILD)/app/flowsculpt gui assets/blade/blade.stl; \
	else \
	  echo "no display: headless demo run into $(DEMO_OUT)"; \
	  $(BUILD)/app/flowsculpt sculpt --geometry assets/blade/blade.stl --tools assets/blade/pinfins.cfg --out $(DEMO_OUT) && \
	  cat $(DEMO_OUT)/report.json; \
	fi

test: build
	cd $(BUILD) && ctest --output-on-failure --timeout 1200

bench: build
	cmake --build $(BUILD) --target bench

clean:
	rm -rf $(BUILD)
