# Soak (docs/distribution.md): test/tools/soak.cpp generates hundreds of motions
# with the demo model in one process and fails if peak or resident memory
# (VmHWM, VmRSS) grew past a margin after the warm-up; soak-asan runs a short
# pass in the AddressSanitizer build, whose LeakSanitizer fails on any leak.
#   make soak        SOAK_ARGS='--count N --frames F --threads T --margin-kib K'
#   make soak-asan   SOAK_ASAN_ARGS likewise
SOAK_ARGS      ?=
SOAK_ASAN_ARGS ?= --count 20 --frames 16
.PHONY: soak soak-asan
soak: $(BUILD)/test_tools/soak
	$(BUILD)/test_tools/soak $(SOAK_ARGS)

# The same flags as `make asan`, so build-asan's objects serve both.
soak-asan:
	$(MAKE) $(ASAN_VARS) build-asan/test_tools/soak
	ASAN_OPTIONS=detect_leaks=1 build-asan/test_tools/soak $(SOAK_ASAN_ARGS)
