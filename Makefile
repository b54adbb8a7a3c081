# superl: one binary, one test binary. `make run` and `make test` install what is missing first.
#
#   make            build ./superl (release: -O3 -march=x86-64-v3, the same numbers on every CPU
#                   with AVX2 and FMA; ARCH=-march=native is faster here but machine-bound)
#   make test       install deps, build, run the Catch2 suite
#   make run        install deps, build, run the main job on its defaults
#   make bench      ./superl bench
#   make asan       AddressSanitizer + UBSan build of the binary and the tests, and run them
#   make fuzz       libFuzzer targets (clang), each run for FUZZ_SECONDS (default 60)
#   make clean

CXX      ?= g++
ARCH     ?= -march=x86-64-v3
OPT      ?= -O3
CXXSTD   := -std=c++17
WARN     := -Wall -Wextra -Wno-unused-parameter
DEFS     := -DEIGEN_DONT_PARALLELIZE -DEIGEN_MPL2_ONLY
INCS     := -Isrc -isystem /usr/include/eigen3
CXXFLAGS ?= $(OPT) $(ARCH) -g1 -fno-math-errno
ALLFLAGS  = $(CXXSTD) $(WARN) $(DEFS) $(INCS) -fopenmp $(CXXFLAGS) $(EXTRA)
LDLIBS   := -lmujoco -lOSMesa -lglpk -lpthread
# MPI (Debian's OpenMPI) when its compiler wrapper is there, for `mpirun -np K ./superl train`
# (src/core/cluster.h); MPI=0 builds without it, and superl is then one process
MPI      ?= $(if $(shell command -v mpicxx 2>/dev/null),1,0)
ifeq ($(MPI),1)
DEFS     += -DSUPERL_MPI
INCS     += $(patsubst -I%,-isystem %,$(shell mpicxx --showme:compile))
LDLIBS   += $(filter-out -lmpi_cxx,$(shell mpicxx --showme:link))
endif
BUILD    ?= build

SRCS     := $(shell find src -name '*.cc' ! -path src/cli/main.cc | sort)
OBJS     := $(SRCS:%.cc=$(BUILD)/%.o)
MAIN_OBJ := $(BUILD)/src/cli/main.o
TEST_SRCS:= $(shell find tests -name '*.cc' ! -name 'fuzz_*.cc' | sort) tests/fuzz/fuzz_inputs.cc
# main.cc once more, parsing and validating without running a command (tests/fuzz/fuzz_inputs.h)
CLI_OBJ  := $(BUILD)/tests/fuzz/main_cli.o
TEST_OBJS:= $(TEST_SRCS:%.cc=$(BUILD)/%.o) $(CLI_OBJ)
LIB      := $(BUILD)/libsuperl.a
TEST_BIN := $(BUILD)/superl_tests

.PHONY: all deps test run bench reproduce asan fuzz fuzz-build clean FORCE
all: superl

# what a run records of its build (summary.json): the version and the compile flags. Written on
# every make, replaced only when its text changes, so only src/core/build_info.o follows it
BUILD_INFO := $(BUILD)/generated/superl_build.h
INCS       += -I$(BUILD)/generated
$(BUILD_INFO): FORCE
	@mkdir -p $(dir $@)
	@{ echo '#define SUPERL_VERSION "'"$$(git describe --always --dirty 2>/dev/null || echo unknown)"'"'; \
	   echo '#define SUPERL_CXX_FLAGS "$(strip $(CXXFLAGS) $(EXTRA))"'; } > $@.tmp
	@if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv $@.tmp $@; fi
$(BUILD)/src/core/build_info.o: $(BUILD_INFO)

deps:
	@scripts/install-deps.sh

superl: $(MAIN_OBJ) $(LIB)
	$(CXX) $(ALLFLAGS) -o $@ $^ $(LDLIBS)

# the binary inside a build folder (build-asan/superl: the bad-input tests run it under ASan)
$(BUILD)/superl: $(MAIN_OBJ) $(LIB)
	$(CXX) $(ALLFLAGS) -o $@ $^ $(LDLIBS)

$(LIB): $(OBJS)
	@rm -f $@
	ar rcs $@ $^

$(TEST_BIN): $(TEST_OBJS) $(LIB)
	$(CXX) $(ALLFLAGS) -o $@ $^ -lCatch2WithMain $(LDLIBS)

$(BUILD)/%.o: %.cc
	@mkdir -p $(dir $@)
	$(CXX) $(ALLFLAGS) -MMD -MP -c $< -o $@

$(CLI_OBJ): src/cli/main.cc
	@mkdir -p $(dir $@)
	$(CXX) $(ALLFLAGS) -DSUPERL_FUZZ_CLI -Dmain=superl_cli_main -MMD -MP -c $< -o $@

# the test binary finds the scenes through SUPERL_MODEL_DIR and runs ./superl for the bad-input
# corpus (tests/bad_inputs.tsv; SUPERL_BIN picks another binary); the summary line is Catch2's
test: deps
	@$(MAKE) --no-print-directory superl $(TEST_BIN)
	SUPERL_MODEL_DIR=$(CURDIR)/model ./$(TEST_BIN) $(TEST_ARGS)

run: deps
	@$(MAKE) --no-print-directory superl
	./superl --task aquatic --algo gppo

bench: superl
	./superl bench

# the paper's whole evaluation and its report (scripts/reproduce.py: hours on 2 cores;
# REPRODUCE_ARGS=--quick for a first look, --jobs J, --seeds N)
reproduce: deps
	@$(MAKE) --no-print-directory superl
	/usr/bin/python3 scripts/reproduce.py $(REPRODUCE_ARGS)

# the whole suite, the bad-input corpus run by the sanitized binary too
SAN_FLAGS := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
SAN_ENV    = SUPERL_MODEL_DIR=$(CURDIR)/model ASAN_OPTIONS=detect_leaks=1 \
             LSAN_OPTIONS=suppressions=$(CURDIR)/tools/lsan.supp:print_suppressions=0
# everything but the mpirun checks: `make test` runs those, and OpenMPI's own allocations and
# shared-memory transport are not ours to sanitise
ASAN_TESTS ?= "~[mpi]"
asan:
	@$(MAKE) --no-print-directory BUILD=build-asan OPT=-O1 EXTRA="$(SAN_FLAGS)" \
	  build-asan/superl build-asan/superl_tests
	$(SAN_ENV) SUPERL_BIN=build-asan/superl ./build-asan/superl_tests $(or $(TEST_ARGS),$(ASAN_TESTS))

clean:
	rm -rf build build-asan build-fuzz superl

# --- fuzzing ---
# libFuzzer targets tests/fuzz/fuzz_{checkpoint,config,cli}.cc, built with clang, ASan and UBSan in
# build-fuzz/ (every superl source compiled again there). `make fuzz` runs each target for
# FUZZ_SECONDS from the seeds in tests/fuzz/corpus/<target>/ plus what earlier runs found
# (build-fuzz/corpus/<target>/); a crashing input is written to build-fuzz/crashes/<target>/ and
# the run stops. Keep such inputs in tests/regressions/<target>/: tests/test_regressions.cc
# replays them. FUZZ_TARGETS picks targets, FUZZ_ARGS adds libFuzzer flags.
FUZZ_BUILD   := build-fuzz
FUZZ_TARGETS ?= checkpoint config cli
FUZZ_SECONDS ?= 60
FUZZ_BINS     = $(FUZZ_TARGETS:%=$(FUZZ_BUILD)/fuzz_%)
# one process, one thread each (libFuzzer's default): the machine is shared
FUZZ_FLAGS   := -timeout=20 -rss_limit_mb=2048 -print_final_stats=1
FUZZ_FLAGS_cli := -close_fd_mask=3

# the targets' own objects are kept (make would delete them as intermediate)
.SECONDARY: $(FUZZ_TARGETS:%=$(FUZZ_BUILD)/tests/fuzz/fuzz_%.o)

fuzz-build:
	@$(MAKE) --no-print-directory BUILD=$(FUZZ_BUILD) CXX=clang++ OPT=-O1 \
	  EXTRA="-fsanitize=fuzzer-no-link $(SAN_FLAGS)" $(FUZZ_BINS)

$(FUZZ_BUILD)/fuzz_%: $(FUZZ_BUILD)/tests/fuzz/fuzz_%.o $(FUZZ_BUILD)/tests/fuzz/fuzz_inputs.o $(CLI_OBJ) $(LIB)
	$(CXX) $(ALLFLAGS) -fsanitize=fuzzer -o $@ $^ $(LDLIBS)

fuzz: fuzz-build
	@for t in $(FUZZ_TARGETS); do \
	  mkdir -p $(FUZZ_BUILD)/corpus/$$t $(FUZZ_BUILD)/crashes/$$t; \
	  dict=""; [ -f tests/fuzz/$$t.dict ] && dict=-dict=tests/fuzz/$$t.dict; \
	  echo "fuzz: $$t for $(FUZZ_SECONDS) s"; \
	  $(SAN_ENV) $(FUZZ_BUILD)/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) $(FUZZ_FLAGS) \
	    $$( [ $$t = cli ] && echo "$(FUZZ_FLAGS_cli)") $$dict \
	    -artifact_prefix=$(FUZZ_BUILD)/crashes/$$t/ $(FUZZ_ARGS) \
	    $(FUZZ_BUILD)/corpus/$$t tests/fuzz/corpus/$$t || exit 1; \
	done

# --- lcm types ---
# superl's LCM messages (tools/lcmtypes/*.lcm) are generated by lcm-gen at build time, never
# checked in: C++ headers in $(BUILD)/lcmtypes/superl/ for src/io/lcm_sink.cc and its tests, and
# $(BUILD)/superl_lcmtypes.jar for lcm-spy to decode them (tools/lcm-spy, `make lcm-spy`).
LCM_TYPES    := $(sort $(wildcard tools/lcmtypes/*.lcm))
LCM_GEN_DIR  := $(BUILD)/lcmtypes
LCM_HPP      := $(LCM_TYPES:tools/lcmtypes/%.lcm=$(LCM_GEN_DIR)/superl/%.hpp)
LCM_JAVA_DIR := $(BUILD)/lcmtypes-java
LCM_JAR      := $(BUILD)/superl_lcmtypes.jar
LCM_JAVA_CP  ?= /usr/share/java/lcm.jar
INCS         += -I$(LCM_GEN_DIR)
LDLIBS       += -llcm

# every object may include a generated header: generate them first (then -MMD tracks them)
$(OBJS) $(MAIN_OBJ) $(TEST_OBJS): | $(LCM_HPP)

$(LCM_GEN_DIR)/superl/%.hpp: tools/lcmtypes/%.lcm
	@mkdir -p $(LCM_GEN_DIR)
	lcm-gen -x --cpp-hpath $(LCM_GEN_DIR) $<
	@touch $@

$(LCM_JAR): $(LCM_TYPES)
	@rm -rf $(LCM_JAVA_DIR) && mkdir -p $(LCM_JAVA_DIR)/src $(LCM_JAVA_DIR)/classes
	lcm-gen -j --jpath $(LCM_JAVA_DIR)/src $(LCM_TYPES)
	javac -nowarn -cp $(LCM_JAVA_CP) -d $(LCM_JAVA_DIR)/classes $(LCM_JAVA_DIR)/src/superl/*.java
	jar cf $@ -C $(LCM_JAVA_DIR)/classes .

.PHONY: lcm-jar lcm-spy
lcm-jar: $(LCM_JAR)

# live curves: `make lcm-spy` (pass flags with LCM_SPY_ARGS="--lcm-url udpm://...")
lcm-spy: $(LCM_JAR)
	BUILD=$(BUILD) tools/lcm-spy $(LCM_SPY_ARGS)
# --- end lcm types ---

-include $(OBJS:.o=.d) $(MAIN_OBJ:.o=.d) $(TEST_OBJS:.o=.d)
