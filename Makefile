# multicam_localization: out-of-tree catkin build in .ws/. Its src/multicam_localization is a real
# directory of links to this repo's entries, .ws/ itself left out: a link to the whole repo would
# put the workspace inside the package tree, where rosrun's `find -L` sees the repo again and again
# (copies of every executable, "File system loop detected").
#   make demo    build everything and run the simulated lab end to end
#   make record-demo  record a replayable bag of the simulated lab (demo.bag; RECORD_S=30)
#   make test    build, run every gtest and rostest, summarize, lint, a 20 s fuzz smoke run per target
#   make bench   build and run the benchmarks in bench/ (each prints a ratio against a peer)
#   make fuzz    build the libFuzzer targets in fuzz/ with clang and run each FUZZ_SECONDS (600; 0: build only)
#   make lint    catkin_lint, docs/nodes parameter tables vs the code, docs/conventions.md rules, clang-format
#   make docs    API reference from the public headers (Doxygen) in .ws/docs/html
SHELL := /bin/bash
# Debian's python3 must come first: a pyenv python breaks catkin (no catkin_pkg).
export PATH := /usr/bin:/bin:/usr/sbin:/sbin:$(PATH)
ROOT := $(CURDIR)
WS := $(ROOT)/.ws
PKG := $(WS)/src/multicam_localization
JOBS ?= 2
FUZZ_SMOKE_SECONDS ?= 20
BUILD_TYPE ?= Release
CATKIN_MAKE := cd $(WS) && catkin_make -j$(JOBS) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) -DCATKIN_ENABLE_TESTING=ON
SETUP := source $(WS)/devel/setup.bash

.PHONY: all build demo record-demo test bench fuzz lint docs clean workspace

all: build

workspace:
	@mkdir -p $(WS)/src
	@# (an older checkout linked the whole repo here)
	@if [ -L $(PKG) ]; then rm $(PKG); fi
	@mkdir -p $(PKG)
	@find $(PKG) -maxdepth 1 -type l ! -exec test -e {} \; -delete
	@shopt -s dotglob && for f in $(ROOT)/*; do case $${f##*/} in .ws|.git) ;; *) ln -sfn $$f $(PKG)/$${f##*/} ;; esac; done

build: workspace
	@start=$$(date +%s) && $(CATKIN_MAKE) && echo "build: $$(( $$(date +%s) - start )) s"

# DEMO_ARGS: roslaunch args for sim_lab.launch, e.g. DEMO_ARGS="blind_all_but:=cam1" (a one-camera
# stretch from 20 to 26 s) or DEMO_ARGS="timing:=synchronized speed_mps:=0.5".
demo: build
	@$(SETUP) && scripts/run-demo $(DEMO_ARGS)

# A replayable bag of the simulated lab (RECORD_S seconds, default 30) in demo.bag.
RECORD_S ?= 30
record-demo: build
	@rm -f $(ROOT)/demo.bag.tmp.yaml
	@$(SETUP) && roslaunch multicam_localization record_demo.launch output:=$(ROOT)/demo.bag duration_s:=$(RECORD_S) extrinsics_file:=$(ROOT)/demo.bag.tmp.yaml && rm -f $(ROOT)/demo.bag.tmp.yaml $(ROOT)/demo.bag.tmp.yaml.bak $(ROOT)/demo.bag.tmp_time_offsets.yaml $(ROOT)/demo.bag.tmp_time_offsets.yaml.bak

test: build
	@rm -rf $(WS)/build/test_results
	@$(CATKIN_MAKE) tests
	@# run_tests exits 0 even when tests fail: the summary below decides. The gtests run $(JOBS) at a
	@# time, the rostests one by one after them (CMakeLists.txt orders them).
	@$(SETUP) && cd $(WS) && catkin_make -j$(JOBS) run_tests > $(WS)/run_tests.log 2>&1 || true
	@$(SETUP) && scripts/test-summary $(WS)/build/test_results $(WS)/run_tests.log
	@$(MAKE) --no-print-directory lint
	@# Fuzz smoke run: each libFuzzer target for FUZZ_SMOKE_SECONDS on its seed corpus (a crash or a
	@# violated property fails the target); `make fuzz` is the long run.
	@FUZZ_SECONDS=$(FUZZ_SMOKE_SECONDS) scripts/build-fuzzers $(WS)/fuzz > $(WS)/fuzz_smoke.log 2>&1 \
	  || { tail -40 $(WS)/fuzz_smoke.log; echo "fuzz smoke run failed (log: $(WS)/fuzz_smoke.log)"; exit 1; }
	@grep -h "^stat::number_of_executed_units\|^Done" $(WS)/fuzz_smoke.log | sed 's/^/fuzz smoke: /'

# lint: catkin_lint, the parameter tables of docs/nodes against the code, clang-format on every
# C++ file git tracks (each step runs, any failure fails the target).
lint:
	@status=0; \
	catkin_lint --strict -W1 $(WS)/src/multicam_localization 2>&1 | { grep -v rosdep || true; }; \
	if [ $${PIPESTATUS[0]} -eq 0 ]; then echo "catkin_lint: clean"; else status=1; fi; \
	scripts/check-node-docs $(ROOT) || status=1; \
	scripts/check-conventions $(ROOT) || status=1; \
	if git ls-files '*.cpp' '*.hpp' '*.h' '*.c' '*.cc' | xargs clang-format --dry-run --Werror; then \
	  echo "clang-format: $$(git ls-files '*.cpp' '*.hpp' '*.h' '*.c' '*.cc' | wc -l) files formatted"; else status=1; fi; \
	exit $$status

# docs: the API reference from the public headers (Doxygen) into .ws/docs/html.
docs:
	@mkdir -p $(WS)/docs && doxygen Doxyfile > $(WS)/docs/doxygen.log 2> $(WS)/docs/warnings.log; status=$$?; \
	echo "docs: $(WS)/docs/html/index.html ($$(wc -l < $(WS)/docs/warnings.log) warnings in $(WS)/docs/warnings.log)"; exit $$status

bench: build
	@$(SETUP) && scripts/run-benchmarks $(WS)/devel/lib/multicam_localization

FUZZ_SECONDS ?= 600
fuzz:
	@FUZZ_SECONDS=$(filter-out 0,$(FUZZ_SECONDS)) scripts/build-fuzzers $(WS)/fuzz

clean:
	rm -rf $(WS)
