# dhpsf — plain GNU make build.
# Variables a vendor sets: CC, CROSS_COMPILE, CFLAGS, PREFIX, KISSFFT_DIR, B (build dir).
#   make            library + tools
#   make check      every test (installs what is missing when root)
#   make demo       simulated scene -> calibrate -> depth + restored image in out/demo
#   make bench      timing figures, one "name value unit" per line
#   make install    headers, libdhpsf.a, libdhpsf.so, dhpsf.pc under $(PREFIX)

CROSS_COMPILE ?=
FIXED ?= 0
CC := $(CROSS_COMPILE)$(if $(filter default,$(origin CC)),gcc,$(CC))
AR := $(CROSS_COMPILE)ar
PREFIX ?= /usr/local
ifeq ($(FIXED),1)
B ?= build/fixed
else
B ?= build
endif
CFLAGS ?= -O2 -g
KISSFFT_DIR ?= build/kissfft

STRICT := -std=c99 -Wall -Wextra -Wpedantic -Werror
# FIXED=1: the whole core in integers (KissFFT with FIXED_POINT=32, *_q31.c
# kernels); otherwise float (*_f32.c). One arithmetic per library build.
ARITH_DEF := -DDHPSF_FIXED=$(if $(filter 1,$(FIXED)),1,0)
CPPFLAGS_CORE := -Iinclude -Isrc -I$(KISSFFT_DIR) -D_DEFAULT_SOURCE $(ARITH_DEF)
PIC := -fPIC

ifeq ($(FIXED),1)
CORE_SRC := $(filter-out %_f32.c,$(wildcard src/*.c))
else
CORE_SRC := $(filter-out %_q31.c,$(wildcard src/*.c))
endif
CORE_OBJ := $(CORE_SRC:src/%.c=$(B)/core/%.o)
KISS_OBJ := $(B)/kiss/kiss_fft.o $(B)/kiss/kiss_fftr.o
LIB := $(B)/libdhpsf.a
SOLIB := $(B)/libdhpsf.so

# the tools' shared helpers (tools/common/); the programs' rules are in mk/tools.mk
TOOL_COMMON_SRC := $(wildcard tools/common/*.c)
TOOL_COMMON_OBJ := $(TOOL_COMMON_SRC:tools/%.c=$(B)/tools/%.o)
TOOL_HDRS := $(wildcard tools/*/*.h)
TOOLS := $(B)/dhpsf $(B)/dhpsf-calib $(B)/dhpsf-sim $(B)/dhpsf-agree
TOOL_LIBS := $(LIB) -lpng -lm

# tests/unit/test_*.c: the core's CMocka tests; tests/support/: what they share
# (a test_*.c still at the top of tests/ is built too, until it moves to its folder)
TEST_NAMES := $(basename $(notdir $(wildcard tests/unit/test_*.c tests/test_*.c)))
TESTS := $(TEST_NAMES:%=$(B)/tests/%)

.PHONY: all lib tools check test demo bench install clean deps-build deps-test kissfft

all: lib tools

# keep intermediate objects (test objects are made through pattern chains)
.SECONDARY:

# Feature fragments (ports, converters, evaluation) add to these lists.
EXTRA_TOOLS :=
EXTRA_TESTS :=
EXTRA_CHECK_DEPS :=
-include $(sort $(wildcard mk/*.mk))

lib: $(LIB) $(SOLIB)
tools: $(TOOLS) $(EXTRA_TOOLS)

deps-build:
	@sh scripts/deps.sh gcc make libpng-dev pkg-config dpkg-dev

deps-test: deps-build
	@sh scripts/deps.sh libcmocka-dev binutils

$(KISSFFT_DIR)/kiss_fft.c:
	@sh scripts/fetch-kissfft.sh $(KISSFFT_DIR)

# the other files arrive with kiss_fft.c
$(KISSFFT_DIR)/kiss_fftr.c $(KISSFFT_DIR)/kiss_fftr.h $(KISSFFT_DIR)/kiss_fft.h: $(KISSFFT_DIR)/kiss_fft.c ;

kissfft: $(KISSFFT_DIR)/kiss_fft.c

$(B)/kiss/%.o: $(KISSFFT_DIR)/%.c src/kiss_config.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PIC) -std=c99 -w $(ARITH_DEF) -include src/kiss_config.h -I$(KISSFFT_DIR) -c $< -o $@

$(B)/core/%.o: src/%.c $(wildcard src/*.h) include/dhpsf/dhpsf.h $(KISSFFT_DIR)/kiss_fft.c
	@mkdir -p $(@D)
	@echo "  CC      $<"
	@$(CC) $(CFLAGS) $(PIC) $(STRICT) $(CPPFLAGS_CORE) -c $< -o $@

$(LIB): $(CORE_OBJ) $(KISS_OBJ)
	@rm -f $@
	$(AR) rcs $@ $^

$(SOLIB): $(CORE_OBJ) $(KISS_OBJ)
	$(CC) -shared -o $@ $^ -lm

# ------------------------------------------------------------------ tests
TEST_CPPFLAGS := -D_DEFAULT_SOURCE -Iinclude -Isrc -Itools/common -Itools/golden -Itests/support
$(B)/tests/%.o: tests/unit/%.c $(wildcard tests/support/*.h) include/dhpsf/dhpsf.h | deps-test
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=c99 -Wall -Wextra $(TEST_CPPFLAGS) -c $< -o $@
$(B)/tests/%.o: tests/support/%.c $(wildcard tests/support/*.h) include/dhpsf/dhpsf.h | deps-test
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=c99 -Wall -Wextra $(TEST_CPPFLAGS) -c $< -o $@
$(B)/tests/%.o: tests/%.c $(wildcard tests/support/*.h) include/dhpsf/dhpsf.h | deps-test
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=c99 -Wall -Wextra $(TEST_CPPFLAGS) -c $< -o $@

$(B)/tests/test_%: $(B)/tests/test_%.o $(B)/tests/testutil.o $(TOOL_COMMON_OBJ) $(LIB)
	$(CC) $(CFLAGS) -o $@ $< $(B)/tests/testutil.o $(TOOL_COMMON_OBJ) $(TOOL_LIBS) -lcmocka

# A libc malloc that aborts: the processing runs under it (tests/support/noalloc.c).
$(B)/tests/noalloc.so: tests/support/noalloc.c
	@mkdir -p $(@D)
	$(CC) -O2 -shared -fPIC -o $@ $< -ldl

check: deps-test all $(TESTS) $(EXTRA_TESTS) $(EXTRA_CHECK_DEPS) $(B)/tests/noalloc.so
	@B=$(B) sh tests/run.sh $(TESTS) $(EXTRA_TESTS)

test: check

demo: deps-build all
	@B=$(B) sh scripts/demo.sh

bench: deps-build $(LIB) $(B)/dhpsf-bench
	@$(MAKE) --no-print-directory FIXED=1 B=build/fixed build/fixed/dhpsf-bench >/dev/null
	@B=$(B) sh scripts/bench.sh

# ---------------------------------------------------------------- install
install: $(LIB) $(SOLIB) $(TOOLS) $(EXTRA_TOOLS)
	install -d $(DESTDIR)$(PREFIX)/include/dhpsf $(DESTDIR)$(PREFIX)/lib/pkgconfig
	install -m 644 include/dhpsf/*.h $(DESTDIR)$(PREFIX)/include/dhpsf/
	install -m 644 $(LIB) $(DESTDIR)$(PREFIX)/lib/
	install -m 755 $(SOLIB) $(DESTDIR)$(PREFIX)/lib/
	sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@VERSION@|0.1.0|' dhpsf.pc.in > $(DESTDIR)$(PREFIX)/lib/pkgconfig/dhpsf.pc
	@for t in $(TOOLS) $(EXTRA_TOOLS); do [ -f $$t ] && install -D -m 755 $$t $(DESTDIR)$(PREFIX)/bin/$$(basename $$t) || true; done

clean:
	rm -rf $(B)/core $(B)/kiss $(B)/tools $(B)/tests $(B)/fuzz $(LIB) $(SOLIB) $(TOOLS) $(EXTRA_TOOLS) $(B)/dhpsf-bench out
