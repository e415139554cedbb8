# mk/cross.mk — the aarch64 cross build and its runs under qemu-user
# (docs/determinism.md §6: the same bits on x86-64 and aarch64).
#   make cross-aarch64    library, CLI, examples and the test binary for aarch64
#                         (NEON with the dot-product extension) in $(CROSS_BUILD)/
#   make test-aarch64     a subset of the doctest suite under qemu-aarch64: the
#                         NEON kernels against the scalar oracle, the own maths,
#                         small-twin parity with PyTorch, determinism
#   make cross-identical  one demo motion generated natively (best backend and
#                         MULTIACT_KERNELS=scalar) and under qemu-aarch64;
#                         features.npy (and results.npy, joints.json) must be the
#                         same bytes (cmp); about 3 minutes here
#   make install-aarch64  make install of that build (DESTDIR, PREFIX as there)
# Needs g++-aarch64-linux-gnu, libc6-dev-arm64-cross and qemu-user.

CROSS_CXX    ?= aarch64-linux-gnu-g++
CROSS_AR     ?= aarch64-linux-gnu-ar
CROSS_ARCH   ?= -march=armv8.2-a+dotprod
CROSS_BUILD  ?= build-aarch64
QEMU_AARCH64 ?= qemu-aarch64 -L /usr/aarch64-linux-gnu

# GCC 12 for aarch64 stops with an internal compiler error in
# vect_transform_reduction on test files (test_guidance, test_paramgate,
# test_rotations so far); the tests are compiled without the loop vectorizer on
# that target only (the library is not affected).
ifeq ($(MULTIACT_CROSS),aarch64)
$(BUILD)/obj/test/%.o: ISAFLAGS += -fno-tree-vectorize
endif

CROSS_VARS := CXX=$(CROSS_CXX) AR=$(CROSS_AR) ARCH= EXTRA_CXXFLAGS="$(CROSS_ARCH)" BUILD=$(CROSS_BUILD) \
              MULTIACT_CROSS=aarch64 MULTIACT_DISPATCH= WERROR=$(WERROR)

# The subset run under emulation (qemu's soft floating point is ~50x slower than
# native: about 3 minutes here): doctest -tc patterns, ? for a space or a comma.
comma := ,
empty :=
space := $(empty) $(empty)
AARCH64_TESTS ?= kernels:?the?kernel?name* linear:?hand-derived* linear:?K?=?0* linear_scalar* \
    linear:?every?kernel?table* linear_packed* gemm_nt* dot_f32* quantize* ops:* mathf* determinism:?noise* \
    schedule* rng* motion:* grad:?layer?norm?and?gelu mdm:?one?forward?matches?PyTorch?TransformerDecoder??small* \
    bert:?small?twin* api:?end?to?end?equals?PyTorch?(DistilBERT* guidance:?MultiAct?gradient*small?twin* \
    bf16:?every?backend?s?kernel* bf16:?linear_bf16?equals*
AARCH64_TC = $(subst $(space),$(comma),$(strip $(AARCH64_TESTS)))

# The demo motion of cross-identical (README's prompt; MultiAct guidance too).
CROSS_PROMPT ?= a person walks backward while waving his right hand
CROSS_GEN    ?= generate --no-render --frames 24 --seed 10 --threads 2 --mode fixed --word backward --layer 5 --tstop 47 --eta 20
CROSS_OUT    := $(BUILD)/cross-identical

.PHONY: cross-aarch64 test-aarch64 cross-identical
cross-aarch64:
	$(MAKE) $(CROSS_VARS) lib cli examples $(CROSS_BUILD)/test_multiact

test-aarch64: cross-aarch64 fixtures
	MULTIACT_FIXTURES=$(FIXDIR) $(QEMU_AARCH64) $(CROSS_BUILD)/test_multiact -tc='$(AARCH64_TC)'

cross-identical: cli cross-aarch64
	rm -rf $(CROSS_OUT)
	$(CLI) $(CROSS_GEN) --out $(CROSS_OUT)/native "$(CROSS_PROMPT)" > /dev/null
	MULTIACT_KERNELS=scalar $(CLI) $(CROSS_GEN) --out $(CROSS_OUT)/scalar "$(CROSS_PROMPT)" > /dev/null
	$(QEMU_AARCH64) $(CROSS_BUILD)/multiact $(CROSS_GEN) --out $(CROSS_OUT)/aarch64 "$(CROSS_PROMPT)" > /dev/null
	@sha256sum $(CROSS_OUT)/native/features.npy $(CROSS_OUT)/scalar/features.npy $(CROSS_OUT)/aarch64/features.npy
	for f in features.npy results.npy joints.json; do \
	    cmp $(CROSS_OUT)/native/$$f $(CROSS_OUT)/scalar/$$f && cmp $(CROSS_OUT)/native/$$f $(CROSS_OUT)/aarch64/$$f || exit 1; \
	done
	@echo "cross-identical: features.npy, results.npy, joints.json identical (native best, native scalar, aarch64 under qemu)"

# Installs the aarch64 build (library, header, tool, pkg-config and CMake files)
# under $(DESTDIR)$(PREFIX), e.g. a robot's sysroot.
.PHONY: install-aarch64
install-aarch64:
	$(MAKE) $(CROSS_VARS) NATIVE=1 install
