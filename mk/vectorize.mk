# GCC 12 vectorises at -O2 only loops it can replace whole (the "very cheap"
# cost model), which leaves the core's per-pixel loops (runtime lengths)
# scalar; the dynamic model vectorises them with a scalar tail. Element-wise
# only: no reassociation, so results do not change. Instruction counts per
# tile (callgrind, make bench): 9.5 M -> 8.0 M float. Clang vectorises anyway.
VECTORIZE_FLAG := $(shell $(CC) -Werror -fvect-cost-model=dynamic -x c -c /dev/null -o /dev/null 2>/dev/null && echo -fvect-cost-model=dynamic)
CPPFLAGS_CORE += $(VECTORIZE_FLAG)
