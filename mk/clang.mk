# ---------------------------------------------------------------- clang build
#   make clang        library, tool, examples and tests with clang/clang++, warnings as errors
#   make test-clang   that build's whole test suite (reuses the fixtures of $(FIXDIR))
# Output in build-clang/. Debian: clang (clang 14 is the oldest checked).
CLANG_VARS := CXX=clang++ CC=clang BUILD=build-clang WERROR=1

.PHONY: clang test-clang clean-clang
clang:
	$(MAKE) $(CLANG_VARS) all build-clang/test_multiact build-clang/test_c_api

test-clang: fixtures
	$(MAKE) $(CLANG_VARS) FIXDIR=$(abspath $(FIXDIR)) test

clean-clang:
	rm -rf build-clang
clean: clean-clang
