# ThreadSanitizer (docs/distribution.md): clang++ -fsanitize=thread in
# build-tsan/, a test binary of the cases that run threads: the pool's
# (test_pool.cpp), test_threads.cpp (sessions on one shared model generating at
# once, each with its own workers) and the 1-vs-2-thread determinism cases of
# test_api.cpp and test_api_guided.cpp (every kernel under the pool).
#   make tsan          TSAN_TESTS='pattern,...' picks other cases of those files
TSAN_BUILD ?= build-tsan
TSAN_CXX   ?= clang++
TSAN_TESTS ?= alloc hooks*,pool:*,pool_for_chunks:*,split_range:*,threads:*,*1 and 2 threads*
TSAN_SRC   := test/main.cpp test/alloc_hooks.cpp test/test_util.cpp test/test_pool.cpp test/test_threads.cpp \
              test/test_api.cpp test/test_api_guided.cpp
.PHONY: tsan
tsan: fixtures
	$(MAKE) BUILD=$(TSAN_BUILD) FIXDIR=$(FIXDIR) CXX=$(TSAN_CXX) OPT="-O1 -g" \
	    SAN="-fsanitize=thread -fno-omit-frame-pointer" $(TSAN_BUILD)/test_tsan
	TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 $(TSAN_OPTIONS)" MULTIACT_FIXTURES=$(FIXDIR) \
	    $(TSAN_BUILD)/test_tsan -tc='$(TSAN_TESTS)'

$(BUILD)/test_tsan: $(TSAN_SRC:%.cpp=$(BUILD)/obj/%.o) $(LIB)
	$(CXX) $(CXXFLAGS) -o $@ $^ $(LDFLAGS)
