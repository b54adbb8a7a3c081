# superl: one binary, one test binary. `make run` and `make test` install what is missing first.
#
#   make            build ./superl (release: -O3 -march=native; override ARCH= or OPT=)
#   make test       install deps, build, run the Catch2 suite
#   make run        install deps, build, run the main job on its defaults
#   make bench      ./superl bench
#   make asan       AddressSanitizer + UBSan build of the tests, and run them
#   make clean

CXX      ?= g++
ARCH     ?= -march=native
OPT      ?= -O3
CXXSTD   := -std=c++17
WARN     := -Wall -Wextra -Wno-unused-parameter
DEFS     := -DEIGEN_DONT_PARALLELIZE -DEIGEN_MPL2_ONLY
INCS     := -Isrc -isystem /usr/include/eigen3
CXXFLAGS ?= $(OPT) $(ARCH) -g1
ALLFLAGS  = $(CXXSTD) $(WARN) $(DEFS) $(INCS) -fopenmp $(CXXFLAGS) $(EXTRA)
LDLIBS   := -lmujoco -lOSMesa -lpthread
BUILD    ?= build

SRCS     := $(shell find src -name '*.cc' ! -name main.cc | sort)
OBJS     := $(SRCS:%.cc=$(BUILD)/%.o)
MAIN_OBJ := $(BUILD)/src/main.o
TEST_SRCS:= $(shell find tests -name '*.cc' | sort)
TEST_OBJS:= $(TEST_SRCS:%.cc=$(BUILD)/%.o)
LIB      := $(BUILD)/libsuperl.a
TEST_BIN := $(BUILD)/superl_tests

.PHONY: all deps test run bench asan clean
all: superl

deps:
	@scripts/install-deps.sh

superl: $(MAIN_OBJ) $(LIB)
	$(CXX) $(ALLFLAGS) -o $@ $^ $(LDLIBS)

$(LIB): $(OBJS)
	@rm -f $@
	ar rcs $@ $^

$(TEST_BIN): $(TEST_OBJS) $(LIB)
	$(CXX) $(ALLFLAGS) -o $@ $^ -lCatch2WithMain $(LDLIBS)

$(BUILD)/%.o: %.cc
	@mkdir -p $(dir $@)
	$(CXX) $(ALLFLAGS) -MMD -MP -c $< -o $@

# the test binary finds the scenes through SUPERL_MODEL_DIR; the summary line is Catch2's
test: deps
	@$(MAKE) --no-print-directory superl $(TEST_BIN)
	SUPERL_MODEL_DIR=$(CURDIR)/model ./$(TEST_BIN) $(TEST_ARGS)

run: deps
	@$(MAKE) --no-print-directory superl
	./superl --task aquatic --algo gppo

bench: superl
	./superl bench

asan:
	@$(MAKE) --no-print-directory BUILD=build-asan OPT=-O1 \
	  EXTRA="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" \
	  build-asan/superl_tests
	SUPERL_MODEL_DIR=$(CURDIR)/model ASAN_OPTIONS=detect_leaks=1 ./build-asan/superl_tests $(TEST_ARGS)

clean:
	rm -rf build build-asan superl

-include $(OBJS:.o=.d) $(MAIN_OBJ:.o=.d) $(TEST_OBJS:.o=.d)
