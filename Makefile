# multiact — build, test, bench.
#   make            library, CLI and examples
#   make test       fixtures from PyTorch + every test
#   make asan       the tests under AddressSanitizer + UndefinedBehaviorSanitizer
#   make bench      speed and memory against PyTorch on this machine (BENCH_ONLY=generate,peak: a selection; docs/benchmark.md)
#   make bench-quality  the demo world's ground-truth benchmark (detectors, modes)
#   make deps       Debian packages that building and testing need
#   make install    library, header, tool, pkg-config and CMake files under
#                   $(DESTDIR)$(PREFIX); a portable dispatch build (build-dispatch/)
#                   unless NATIVE=1 (then this machine's -march=native build)
#   make test-install  install into $(BUILD)/stage and build test/consumer against it
#   make cross-aarch64 / test-aarch64 / cross-identical   aarch64 build, its tests under
#                   qemu, the demo motion byte-identical across targets (mk/cross.mk)
#   make single     dist/multiact.hpp: the library as one header (docs/distribution.md)
#   make test-single / tsan / soak / soak-asan / test-emulated-x86   shipping checks
#                   (docs/distribution.md)
#
# Variables (override on the command line):
#   ARCH=-march=native   target ISA for the whole build; ARCH= gives a portable
#                        baseline build that runs the scalar kernels.
#   MULTIACT_DISPATCH=1  portable build (ARCH=-march=x86-64 -mtune=generic) that
#                        picks AVX2/AVX-512 kernels at run time; only the per-ISA
#                        files src/cpu/*_avx2.cpp, *_avx512.cpp get -m flags.
#   WERROR=1             warnings are errors (CI sets it); warnings stay on without it.
#   BUILD=build          output folder.
#   PREFIX=/usr/local DESTDIR=   where make install puts files; NATIVE=1 installs
#                        the -march=native build instead of the dispatch one.
# -ffast-math stays off: padded keys are masked with -inf before softmax and
# the parity tests compare against IEEE arithmetic.

CXX      ?= g++
AR       ?= ar
PY       ?= /usr/bin/python3
BUILD    ?= build
OPT      ?= -O2
SAN      ?=
# The ISA is settled before CXXFLAGS (:=) reads it: a dispatch build compiles
# every file for the x86-64 baseline, except the per-ISA files (ISAFLAGS below).
ifeq ($(MULTIACT_DISPATCH),1)
  ifneq ($(filter x86_64-% i686-% i386-%,$(shell $(CXX) -dumpmachine)),)
    ARCH ?= -march=x86-64 -mtune=generic
  else
    ARCH ?=
  endif
  DISPATCH_DEF := -DMULTIACT_DISPATCH=1
else
  ARCH ?= -march=native
  DISPATCH_DEF :=
endif
WARN     := -Wall -Wextra -Wpedantic -Wshadow $(if $(filter 1,$(WERROR)),-Werror)
CPPFLAGS := -I. -Isrc
# No FMA contraction outside the kernels' explicit fma(): the same source then
# rounds the same on every target (docs/determinism.md).
CXXFLAGS := -std=c++17 $(OPT) $(ARCH) -ffp-contract=off $(WARN) -pthread $(SAN) $(EXTRA_CXXFLAGS)
CXXFLAGS += $(DISPATCH_DEF)
LDFLAGS  := -pthread $(SAN)

# The runtime (src/<part>/) is the library; the tool (examples/cli/) uses it and
# adds drawing (draw/) and the ParamGate fitter (calib/).
LIB_SRC  := $(wildcard src/*/*.cpp)
CLI_SRC  := $(wildcard examples/cli/*.cpp examples/cli/*/*.cpp)
CLI_PART := $(filter-out examples/cli/main.cpp,$(CLI_SRC))
TEST_SRC := $(wildcard test/*.cpp)
TOOL_SRC := $(wildcard test/tools/*.cpp)
TOOL_BIN := $(TOOL_SRC:test/tools/%.cpp=$(BUILD)/test_tools/%)
EX_SRC   := $(wildcard examples/*.cpp)
BENCH_SRC:= $(wildcard bench/*.cpp)

LIB_OBJ  := $(LIB_SRC:%.cpp=$(BUILD)/obj/%.o)
CLI_OBJ  := $(CLI_SRC:%.cpp=$(BUILD)/obj/%.o)
TEST_OBJ := $(TEST_SRC:%.cpp=$(BUILD)/obj/%.o)
CLI_PART_OBJ := $(CLI_PART:%.cpp=$(BUILD)/obj/%.o)
EX_BIN   := $(EX_SRC:examples/%.cpp=$(BUILD)/examples/%)
BENCH_BIN:= $(BENCH_SRC:bench/%.cpp=$(BUILD)/bench/%)

LIB      := $(BUILD)/libmultiact.a
CLI      := $(BUILD)/multiact
TESTBIN  := $(BUILD)/test_multiact
FIXDIR   := $(BUILD)/fixtures

.PHONY: all lib cli examples test test-cpp test-py test-c fixtures asan bench bench-quality deps clean check-header
all: lib cli examples

lib: $(LIB)
cli: $(CLI)
examples: $(EX_BIN)

# Per-ISA kernel files get their ISA flags only in a run-time dispatch build.
ifeq ($(MULTIACT_DISPATCH),1)
$(BUILD)/obj/src/cpu/%_avx2.o:   ISAFLAGS := -mavx2 -mfma -mf16c
$(BUILD)/obj/src/cpu/%_avx512.o: ISAFLAGS := -mavx512f -mavx512bw -mavx512vl -mavx512dq -mfma -mf16c
endif

# The runtime and the tests of its internals see multiact.hpp without its C++
# part (MULTIACT_INTERNAL); test_api_cpp.cpp tests that part as a user sees it.
$(BUILD)/obj/src/%.o:  DEFS := -DMULTIACT_INTERNAL
$(BUILD)/obj/test/%.o: DEFS := -DMULTIACT_INTERNAL
$(BUILD)/obj/test/test_api_cpp.o: DEFS :=
# The tool sees only multiact.hpp (and its own folder): no -Isrc.
$(BUILD)/obj/examples/%.o: CPPFLAGS := -I.

$(BUILD)/obj/%.o: %.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) $(CPPFLAGS) $(DEFS) $(ISAFLAGS) -MMD -MP -c $< -o $@

$(LIB): $(LIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	$(AR) rcs $@ $^

# The CLI may use stb (libstb-dev) for PNG; the library never does.
$(CLI): $(CLI_OBJ) $(LIB)
	$(CXX) $(CXXFLAGS) -o $@ $(CLI_OBJ) $(LIB) $(LDFLAGS)

$(BUILD)/examples/%: examples/%.cpp $(LIB) multiact.hpp
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) -I. -o $@ $< $(LIB) $(LDFLAGS)

$(BUILD)/bench/%: bench/%.cpp bench/bench_util.h $(LIB)
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) -I. -Isrc -o $@ $< $(LIB) $(LDFLAGS)

# The tests also cover the tool's drawing and fitting code.
$(TESTBIN): $(TEST_OBJ) $(CLI_PART_OBJ) $(LIB)
	$(CXX) $(CXXFLAGS) -o $@ $(TEST_OBJ) $(CLI_PART_OBJ) $(LIB) $(LDFLAGS)

# Fixtures: every test/ref/gen_*.py writes its files under $(FIXDIR)/<name>/
# from PyTorch modules on seeded weights. Regenerated when a script changes.
FIX_SCRIPTS := $(wildcard test/ref/gen_*.py)
FIX_STAMPS  := $(FIX_SCRIPTS:test/ref/gen_%.py=$(FIXDIR)/%/.stamp)
$(FIXDIR)/%/.stamp: test/ref/gen_%.py $(wildcard test/ref/*.py) $(wildcard weights_converter/*.py)
	@mkdir -p $(dir $@)
	$(PY) $< --out $(dir $@)
	@touch $@
# Guidance fixtures differentiate the MDM twins that gen_mdm.py writes.
$(FIXDIR)/guidance/.stamp: $(FIXDIR)/mdm/.stamp
$(FIXDIR)/steprule/.stamp: $(FIXDIR)/mdm/.stamp
fixtures: $(FIX_STAMPS)

# Small C++ programs that Python tests drive (e.g. numpy reading our files).
# They use multiact.hpp as an app does, except paramgate_rules, which reads the
# library's internal rules struct.
$(BUILD)/test_tools/paramgate_rules: TOOLFLAGS := -Isrc -DMULTIACT_INTERNAL
$(BUILD)/test_tools/%: test/tools/%.cpp $(LIB)
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) -I. $(TOOLFLAGS) -o $@ $< $(LIB) $(LDFLAGS)

test-py: $(TOOL_BIN) $(CLI)
	$(PY) -m unittest discover -s weights_converter -p 'test_*.py'
	MULTIACT_BUILD=$(BUILD) $(PY) -m unittest discover -s test/py -p 'test_*.py'
	$(PY) -m unittest discover -s world -p 'test_*.py'

test-cpp: $(TESTBIN) fixtures
	MULTIACT_FIXTURES=$(FIXDIR) $(TESTBIN) $(TEST_ARGS)

# multiact.hpp's C part as C99, linked by g++ for the runtime's C++ standard library.
CAPI := $(BUILD)/test_c_api
$(BUILD)/obj/test/c_api.o: test/c_api.c multiact.hpp
	@mkdir -p $(dir $@)
	$(CC) -std=c99 -Wall -Wextra -Wpedantic $(if $(filter 1,$(WERROR)),-Werror) $(SAN) -I. -c $< -o $@
$(CAPI): $(BUILD)/obj/test/c_api.o $(LIB)
	$(CXX) -o $@ $< $(LIB) $(LDFLAGS)
test-c: $(CAPI) fixtures
	MULTIACT_FIXTURES=$(FIXDIR) $(CAPI)

test: test-py test-cpp test-c

# The sanitizer build reuses the fixtures of the main build. It skips the cases
# that repeat a path other cases cover at a larger size, more threads or more
# storage types (10-20x slower under ASan: about 9 of its 15 minutes): the
# full-size twins, thread-count and allocation-count repeats, and the q8_0 and
# f16/bf16 end-to-end runs (the mdm and small-twin cases run those kernels).
ASAN_SKIP := *full*,guidance: q8_0 storage*,api: end to end with q8_0*,api: same seed gives bit-identical*,\
  api: the 50-step loop allocates nothing*,guided api: bit-identical for 1 and 2*,guided api: the guided loop allocates*,\
  mdm: thread count does not change*,linear: real layer shapes*,sampler: 50-step CFG sample with f16*,\
  bf16: the memory report counts*,api: q8_0 generation and guidance give the same bits mapped*,\
  timeline: one interval is multiact_generate bit for bit*,timeline: the 50-step loop allocates nothing*,\
  step rule api: normalized is bit-identical at 1 and 2 threads*
comma := ,
ASAN_ARGS ?= -tce="$(subst $(comma) ,$(comma),$(ASAN_SKIP))"
# The flags of the sanitizer build (build-asan/), shared by asan, soak-asan and the fuzz build's kernels.
ASAN_VARS := BUILD=build-asan OPT="-O1 -g" SAN="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all"
asan: fixtures
	$(MAKE) $(ASAN_VARS) FIXDIR=$(FIXDIR) TEST_ARGS='$(ASAN_ARGS) $(TEST_ARGS)' test-cpp

bench: $(BENCH_BIN) $(CLI) fixtures
	$(PY) bench/run.py --build $(BUILD)

# Detectors validated on fresh generator clips, then every mode on the held-out composites, with
# ParamGate calibrated at the paper's φ and at the η the calibration chose for the demo model
# (about 50 minutes on 2 cores; runs are cached under $(BUILD)/world/bench_quality*/runs).
bench-quality: $(CLI)
	$(PY) world/detect.py --validate --out $(BUILD)/world/detect_validation.json
	$(PY) world/bench_quality.py --cli $(CLI) --out $(BUILD)/world/bench_quality --sweep \
	    --paramgate models/paramgate_paper_phi.mact --calib-report models/calib_report_paper_phi.txt
	$(PY) world/bench_quality.py --cli $(CLI) --out $(BUILD)/world/bench_quality_calibrated --sweep --etas calibrated \
	    --modes backbone,fixed,multiact-ad,multiact-tts

deps:
	apt-get update -qq
	DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
	    g++ make doctest-dev libstb-dev python3-torch python3-numpy python3-pil libopenblas0-openmp cmake pkg-config blender
	command -v npm >/dev/null || DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends nodejs npm
	$(MAKE) three

# ---------------------------------------------------------------- install
# The version comes from multiact.hpp's MULTIACT_VERSION_* macros.
PREFIX   ?= /usr/local
DESTDIR  ?=
version_part = $(shell sed -n 's/^\#define MULTIACT_VERSION_$(1)  *\([0-9][0-9]*\).*/\1/p' multiact.hpp)
VERSION_MAJOR := $(call version_part,MAJOR)
VERSION  := $(VERSION_MAJOR).$(call version_part,MINOR).$(call version_part,PATCH)
# An installed library should run on any x86-64: the dispatch build in its own
# folder, unless NATIVE=1 asks for this machine's build ($(BUILD)).
ifeq ($(NATIVE),1)
  INSTALL_BUILD := $(BUILD)
  INSTALL_VARS  :=
else
  INSTALL_BUILD := build-dispatch
  INSTALL_VARS  := BUILD=build-dispatch MULTIACT_DISPATCH=1
endif
INSTALL_TO := $(DESTDIR)$(PREFIX)
SUBST = sed -e 's|@VERSION@|$(VERSION)|g' -e 's|@VERSION_MAJOR@|$(VERSION_MAJOR)|g' \
            -e 's|@SIZEOF_VOID_P@|$(shell echo __SIZEOF_POINTER__ | $(CXX) -E -P -x c++ - | tr -d ' ')|g'

.PHONY: install test-install
install:
	@test -n "$(VERSION_MAJOR)" || { echo "install: no MULTIACT_VERSION_MAJOR in multiact.hpp" >&2; exit 1; }
	$(MAKE) $(INSTALL_VARS) lib cli
	install -d $(INSTALL_TO)/lib/pkgconfig $(INSTALL_TO)/lib/cmake/multiact $(INSTALL_TO)/include $(INSTALL_TO)/bin
	install -m 644 $(INSTALL_BUILD)/libmultiact.a $(INSTALL_TO)/lib/
	install -m 644 multiact.hpp $(INSTALL_TO)/include/
	install -m 755 $(INSTALL_BUILD)/multiact $(INSTALL_TO)/bin/
	$(SUBST) cmake/multiact.pc.in > $(INSTALL_TO)/lib/pkgconfig/multiact.pc
	$(SUBST) cmake/multiactConfig.cmake.in > $(INSTALL_TO)/lib/cmake/multiact/multiactConfig.cmake
	$(SUBST) cmake/multiactConfigVersion.cmake.in > $(INSTALL_TO)/lib/cmake/multiact/multiactConfigVersion.cmake

# Installs into $(BUILD)/stage and builds test/consumer against it with
# pkg-config and with CMake (needs cmake and pkg-config; no fixtures).
STAGE := $(abspath $(BUILD))/stage
test-install:
	rm -rf $(STAGE)
	$(MAKE) install DESTDIR=$(STAGE) PREFIX=/usr/local
	test/consumer/run.sh $(STAGE)/usr/local

clean:
	rm -rf build build-asan build-dispatch build-aarch64 build-tsan dist

# Further targets, one file each: mk/<topic>.mk (cross builds, fuzzing, thread
# checks, the single-file header).
include $(sort $(wildcard mk/*.mk))

-include $(LIB_OBJ:.o=.d) $(CLI_OBJ:.o=.d) $(TEST_OBJ:.o=.d)
