# The README's two commands, and the steps they are made of.
#   make demo   install dependencies, build (release), run `sylva demo`
#   make test   install dependencies, build, run every test: release (all), ASan+UBSan (unit),
#               TSan (concurrency), the aarch64 cross build under qemu-user, and clang-format
JOBS ?= $(shell nproc)
SYLVA := build/release/rt/app/sylva
WERROR ?= $(if $(CI),ON,OFF)

.PHONY: docs demo test deps deps-cross release dev tsan aarch64 test-release test-dev test-tsan test-aarch64 format format-check clean fuzz

demo: deps release
	$(SYLVA) demo

test: deps-cross format-check test-release test-dev test-tsan test-aarch64
	@echo "make test: every suite passed"

deps:
	bash toolchains/install-deps-debian.sh
deps-cross:
	bash toolchains/install-deps-debian.sh --cross

release:
	cmake --preset release -DSYLVA_WERROR=$(WERROR) >/dev/null
	cmake --build build/release -j $(JOBS)
dev:
	cmake --preset dev -DSYLVA_WERROR=$(WERROR) >/dev/null
	cmake --build build/dev -j $(JOBS)
# TSan runs the concurrency tests only; build just their binaries.
TSAN_TARGETS ?= test_ring_concurrency test_runtime_concurrency test_task_pool_concurrency
tsan:
	cmake --preset tsan -DSYLVA_WERROR=$(WERROR) >/dev/null
	cmake --build build/tsan -j $(JOBS) --target $(TSAN_TARGETS)
aarch64:
	cmake --preset aarch64 -DSYLVA_WERROR=$(WERROR) >/dev/null
	cmake --build build/aarch64 -j $(JOBS)

test-release: release
	ctest --preset release -j $(JOBS)
test-dev: dev
	ctest --preset dev -j $(JOBS)
test-tsan: tsan
	ctest --preset tsan -j $(JOBS) --no-tests=ignore
test-aarch64: aarch64
	ctest --preset aarch64 -j $(JOBS)

FORMAT_FILES = $(shell git ls-files '*.cpp' '*.hpp' '*.h' 2>/dev/null | grep -v '^tests/deps/fixtures/')
format:
	@clang-format -i $(FORMAT_FILES)
format-check:
	@clang-format --dry-run --Werror $(FORMAT_FILES) && echo "format-check: $(words $(FORMAT_FILES)) files clean"

clean:
	rm -rf build

# docs/RESULTS.md and docs/PERFORMANCE.md, regenerated from the real code paths (slow).
docs: release
	bash bench/regenerate_docs.sh

# libFuzzer campaigns, FUZZ_SECONDS per parser (docs/FUZZING.md); not part of `make test`.
FUZZ_SECONDS ?= 600
FUZZ_TARGETS = fuzz_xt32 fuzz_vlp16 fuzz_vlp16_position fuzz_pose fuzz_can_mapping fuzz_candump fuzz_mcap fuzz_las fuzz_ply fuzz_pcd fuzz_toml
fuzz: release
	cmake --preset fuzz >/dev/null
	cmake --build build/fuzz -j $(JOBS) --target $(FUZZ_TARGETS)
	cmake --build build/release -j $(JOBS) --target fuzz_seed_corpus
	bash tests/fuzz/run_campaigns.sh $(FUZZ_SECONDS)
