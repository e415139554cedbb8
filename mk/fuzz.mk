# ---------------------------------------------------------------- fuzzing (docs/fuzzing.md)
#   make fuzz-build            every libFuzzer target, twice: checksum verified and not
#   make fuzz FUZZ_SECONDS=N   build, then run each one N seconds (default 60), one at a time
#   make fuzz FUZZ_TARGETS="model prompt"   a subset
# Needs clang with libFuzzer (Debian: clang, libclang-rt-14-dev). Each target
# is built with -fsanitize=fuzzer,address,undefined; the *_nocrc twin compiles
# src/io/mact.cpp with -DMULTIACT_FUZZ_NO_CHECKSUM, so mutated files reach the
# checks after the CRC. Corpora, logs and crashes go to $(FUZZ_BUILD)/.

FUZZ_CXX     ?= clang++
FUZZ_BUILD   ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_TARGETS ?= model evaluator paramgate prompt args
FUZZ_NICE    ?= nice -n 10
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_FLAGS   := -std=c++17 -O1 -g $(ARCH) -ffp-contract=off $(WARN) -pthread $(FUZZ_SAN)

# The SIMD kernel files (src/cpu/isa_*.cpp) are linked from the ASan build
# (build-asan/: FUZZ_FLAGS without the coverage). Coverage there would steer
# nothing, as their branches follow shapes, not bytes; and clang takes minutes
# over them with AddressSanitizer on (it checks every lane of a masked load).
FUZZ_KERNEL_SRC := $(filter src/cpu/isa_%.cpp,$(LIB_SRC))
FUZZ_KERNEL_OBJ := $(FUZZ_KERNEL_SRC:%.cpp=build-asan/obj/%.o)
FUZZ_LIB_OBJ   := $(patsubst %.cpp,$(FUZZ_BUILD)/obj/%.o,$(filter-out $(FUZZ_KERNEL_SRC),$(LIB_SRC))) $(FUZZ_KERNEL_OBJ)
FUZZ_NOCRC_OBJ := $(filter-out $(FUZZ_BUILD)/obj/src/io/mact.o,$(FUZZ_LIB_OBJ)) $(FUZZ_BUILD)/obj/src/io/mact_nocrc.o
FUZZ_CLI_OBJ   := $(CLI_PART:%.cpp=$(FUZZ_BUILD)/obj/%.o)
# Targets that read a container also get a twin that skips the checksum.
FUZZ_CONTAINER := model evaluator paramgate
FUZZ_BINS      := $(foreach t,$(FUZZ_TARGETS),$(FUZZ_BUILD)/fuzz_$(t) \
                    $(if $(filter $(t),$(FUZZ_CONTAINER)),$(FUZZ_BUILD)/fuzz_$(t)_nocrc))

.PHONY: fuzz fuzz-build clean-fuzz fuzz-kernels
fuzz-build: $(FUZZ_BINS) $(FUZZ_BUILD)/make_seeds

# The ASan build decides whether the kernel objects are current (it knows their headers).
fuzz-kernels:
	$(MAKE) $(ASAN_VARS) CXX=$(FUZZ_CXX) CC=clang $(FUZZ_KERNEL_OBJ)
ifneq ($(BUILD),build-asan)
$(FUZZ_KERNEL_OBJ): fuzz-kernels ;
endif

fuzz: fuzz-build
	test/fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_SECONDS) "$(FUZZ_NICE)" $(FUZZ_TARGETS)

# The library and the tool's parts with coverage for libFuzzer; the tool sees only multiact.hpp.
$(FUZZ_BUILD)/obj/src/%.o: src/%.cpp
	@mkdir -p $(dir $@)
	$(FUZZ_CXX) $(FUZZ_FLAGS) -fsanitize=fuzzer-no-link -I. -Isrc -DMULTIACT_INTERNAL -MMD -MP -c $< -o $@
$(FUZZ_BUILD)/obj/src/io/mact_nocrc.o: src/io/mact.cpp
	@mkdir -p $(dir $@)
	$(FUZZ_CXX) $(FUZZ_FLAGS) -fsanitize=fuzzer-no-link -I. -Isrc -DMULTIACT_INTERNAL -DMULTIACT_FUZZ_NO_CHECKSUM -MMD -MP -c $< -o $@
$(FUZZ_BUILD)/obj/examples/%.o: examples/%.cpp
	@mkdir -p $(dir $@)
	$(FUZZ_CXX) $(FUZZ_FLAGS) -fsanitize=fuzzer-no-link -I. -MMD -MP -c $< -o $@
$(FUZZ_BUILD)/obj/test/fuzz/%.o: test/fuzz/%.cpp
	@mkdir -p $(dir $@)
	$(FUZZ_CXX) $(FUZZ_FLAGS) -fsanitize=fuzzer-no-link -I. -Isrc -DMULTIACT_INTERNAL -MMD -MP -c $< -o $@

$(FUZZ_BUILD)/fuzz_%_nocrc: $(FUZZ_BUILD)/obj/test/fuzz/fuzz_%.o $(FUZZ_NOCRC_OBJ) $(FUZZ_CLI_OBJ)
	$(FUZZ_CXX) $(FUZZ_FLAGS) -fsanitize=fuzzer -o $@ $^
$(FUZZ_BUILD)/fuzz_%: $(FUZZ_BUILD)/obj/test/fuzz/fuzz_%.o $(FUZZ_LIB_OBJ) $(FUZZ_CLI_OBJ)
	$(FUZZ_CXX) $(FUZZ_FLAGS) -fsanitize=fuzzer -o $@ $^
# Writes the generated .mact seeds (run by test/fuzz/run.sh).
$(FUZZ_BUILD)/make_seeds: $(FUZZ_BUILD)/obj/test/fuzz/make_seeds.o $(FUZZ_LIB_OBJ)
	$(FUZZ_CXX) $(FUZZ_FLAGS) -o $@ $^

clean-fuzz:
	rm -rf $(FUZZ_BUILD)
clean: clean-fuzz

-include $(filter $(FUZZ_BUILD)/%,$(FUZZ_LIB_OBJ:.o=.d)) $(FUZZ_CLI_OBJ:.o=.d) $(wildcard $(FUZZ_BUILD)/obj/test/fuzz/*.d) $(FUZZ_BUILD)/obj/src/io/mact_nocrc.d
# Objects reached only through the pattern rules above stay (no rebuild on every make).
.SECONDARY: $(filter $(FUZZ_BUILD)/%,$(FUZZ_LIB_OBJ)) $(FUZZ_CLI_OBJ) $(FUZZ_BUILD)/obj/src/io/mact_nocrc.o \
            $(FUZZ_TARGETS:%=$(FUZZ_BUILD)/obj/test/fuzz/fuzz_%.o) $(FUZZ_BUILD)/obj/test/fuzz/make_seeds.o
