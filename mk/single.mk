# Single-file distribution (docs/distribution.md).
#   make single       dist/multiact.hpp: multiact.hpp, then under
#                     #ifdef MULTIACT_IMPLEMENTATION every src/ file (tools/amalgamate.py)
#   make test-single  programs built against dist/multiact.hpp alone behave as
#                     this build's (test/single/run.sh; needs the fixtures)
#   make single-names names with internal linkage that two src/ files define
#                     (they would meet in the one translation unit)
SINGLE := dist/multiact.hpp

.PHONY: single test-single single-names
single: $(SINGLE)

$(SINGLE): multiact.hpp tools/amalgamate.py $(wildcard src/*/*.cpp src/*/*.h src/*/*.inc)
	$(PY) tools/amalgamate.py --out $@

test-single: $(SINGLE) $(BUILD)/examples/print_joints $(CLI) fixtures
	CXX="$(CXX)" CC="$(CC)" ARCH="$(ARCH)" WERROR="$(WERROR)" test/single/run.sh $(SINGLE) $(BUILD) $(FIXDIR)

# Every src/ file at -O0 with its static and inline functions kept; nm lists
# what each defines and where (functions only: clashing types, variables and
# same-signature functions fail to compile in the single file anyway).
NAMES_DIR := $(BUILD)/single_names
single-names:
	@mkdir -p $(NAMES_DIR)
	@for f in $(LIB_SRC); do \
	    o=$(NAMES_DIR)/$$(echo $$f | tr / _).o; \
	    $(CXX) -std=c++17 -O0 -g $(ARCH) -fkeep-inline-functions -fkeep-static-functions $(CPPFLAGS) \
	        -DMULTIACT_INTERNAL -c $$f -o $$o || exit 1; \
	    nm -C -l --defined-only $$o | sed "s|^|$$f	|" > $$o.nm; \
	done
	$(PY) tools/amalgamate.py --check-names $(NAMES_DIR)/*.nm
