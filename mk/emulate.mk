# Emulated x86 CPUs (docs/distribution.md §4): the run-time dispatch build
# (build-dispatch/, as `make install` builds it) under qemu-x86_64 -cpu MODEL.
# For each MODEL=KERNELS pair the CLI must report those kernels (`multiact
# --version`), then the kernel cases (every kernel table against the scalar
# oracle; the kernel-name case checks CPUID itself) and one forward of each
# small-twin network run there; with AVX2 also the 50-step small-twin
# generation against PyTorch. QEMU 7.2's TCG executes AVX2, FMA and F16C but
# no AVX-512, so Haswell (AVX2, no AVX-512) and Nehalem (SSE4.2, no AVX) stand
# for the machines the dispatch build must serve besides this one. The Haswell
# features TCG lacks are switched off (they only draw warnings; none is used).
#   make test-emulated-x86    EMU_CPUS='MODEL=KERNELS ...'  EMU_TESTS='pattern,...'
EMU_BUILD ?= build-dispatch
QEMU_X86  ?= qemu-x86_64
EMU_CPUS  ?= Haswell,-pcid,-x2apic,-tsc-deadline,-hle,-invpcid,-rtm=avx2 Nehalem=scalar
# doctest -tc patterns, comma-separated ("?" stands for a comma inside a name),
# on one line, as a continuation would add spaces. The scalar kernels are slow
# (the 50-step small-twin generation takes 27 s natively, 0.5 s with AVX2), so
# that case runs only where AVX2 is (EMU_TESTS_AVX2), and so do the packed-weights
# and bf16-linear cases: on a pre-AVX CPU the scalar backend is the only one, so
# they would compare the scalar oracle with itself (most of that run's 230 s).
EMU_TESTS ?= kernels:*,linear: hand*,linear: K = 0*,linear_scalar*,linear: every kernel table*,gemm_nt*,dot_f32*,quantize_row_q8_0*,ops: every SIMD*,bert: small twin*,mdm: one forward matches PyTorch TransformerDecoder? small twin*,motion: recover_from_ric matches*,bf16: rounding*,bf16: one linear*,bf16: the accumulation*,bf16: every backend*,bf16: no packed*
EMU_TESTS_AVX2 ?= linear_packed*,bf16: linear_bf16 equals*,api: end to end equals PyTorch (DistilBERT + MDM + sampler + recover_from_ric)? small twin
.PHONY: test-emulated-x86
test-emulated-x86: fixtures
	$(MAKE) MULTIACT_DISPATCH=1 BUILD=$(EMU_BUILD) FIXDIR=$(FIXDIR) $(EMU_BUILD)/test_multiact $(EMU_BUILD)/multiact
	@for pair in $(EMU_CPUS); do \
	    cpu=$${pair%=*}; want=$${pair##*=}; name=$${cpu%%,*}; \
	    got=$$($(QEMU_X86) -cpu $$cpu $(EMU_BUILD)/multiact --version) || exit 1; \
	    echo "emulated $$name: $$got"; \
	    case "$$got" in *"($$want)"*) ;; *) echo "FAIL: $$name should run the $$want kernels" >&2; exit 1;; esac; \
	    tests='$(EMU_TESTS)'; [ "$$want" = avx2 ] && tests="$$tests,$(EMU_TESTS_AVX2)"; \
	    t0=$$(date +%s); \
	    MULTIACT_FIXTURES=$(FIXDIR) $(QEMU_X86) -cpu $$cpu $(EMU_BUILD)/test_multiact -tc="$$tests" || exit 1; \
	    echo "emulated $$name: tests took $$(( $$(date +%s) - t0 )) s"; \
	done
