# Entry points. `make demo` and `make test` set up the Debian dependencies, build in
# Release and run; everything else is for development (README, Development).
BUILD ?= build
JOBS ?= $(shell nproc)
FUZZ_SECONDS ?= 60
CMAKE_FLAGS ?=

.PHONY: setup build demo test sanitize fuzz bench format clean

setup:
	@scripts/setup-deps.sh

build: setup
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS)

# The demo builds only the program it runs (its libraries, no tests or benchmarks: issue 20).
demo: setup
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS) --target cadinspect
	$(BUILD)/apps/cadinspect/cadinspect demo --out demo-out --overwrite

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# Address + undefined-behaviour sanitizers over the whole test suite.
sanitize: setup
	cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCADINSPECT_SANITIZE=ON -DCADINSPECT_BENCH=OFF
	cmake --build build-asan -j $(JOBS)
	cd build-asan && ASAN_OPTIONS=detect_leaks=1 LSAN_OPTIONS=suppressions=$(CURDIR)/scripts/lsan.supp ctest --output-on-failure -j $(JOBS)

# Every libFuzzer target for FUZZ_SECONDS each (needs clang: setup --fuzz).
fuzz:
	@scripts/setup-deps.sh --fuzz
	CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCADINSPECT_FUZZ=ON -DCADINSPECT_TESTS=OFF -DCADINSPECT_BENCH=OFF
	cmake --build build-fuzz -j $(JOBS)
	scripts/run-fuzzers.sh build-fuzz/fuzz $(FUZZ_SECONDS)

bench: setup
	@scripts/setup-deps.sh --bench
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS) --target render_bench
	bench/run_render_bench.sh $(BUILD)

format:
	find src apps bench fuzz -name '*.h' -o -name '*.cc' | xargs clang-format -i

clean:
	rm -rf $(BUILD) build-asan build-fuzz demo-out
