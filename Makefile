# dhpsf — plain GNU make build.
# Variables a vendor sets: CC, AR, CROSS_COMPILE, CFLAGS, LDFLAGS, KISSFFT_DIR, B (build dir),
# FIXED=1, and for install DESTDIR, PREFIX, LIBDIR, INCLUDEDIR, BINDIR.
#   make lib        libdhpsf.a and libdhpsf.so only: needs a C compiler and a KissFFT tree
#                   (KISSFFT_DIR, or the one `make deps` fetched); never runs apt or the network
#   make            library + tools (the tools also need libpng)
#   make deps       installs the Debian packages of every target and fetches KissFFT (root)
#   make check      make deps, then every test
#   make check-sanitize  ASan+UBSan (float, FIXED=1) and TSan runs of the tests (mk/sanitize.mk)
#   make demo       make deps, then simulated scene -> calibrate -> depth + restored image in out/demo
#   make bench      timing figures, one "name value unit" per line
#   make sched      the two-worker speed-up the batch schedule allows (callgrind counts, no clock)
#   make install    headers, libdhpsf.a, libdhpsf.so.*, dhpsf.pc and the tools (install-lib: no tools)

CROSS_COMPILE ?=
FIXED ?= 0
CC := $(if $(filter default,$(origin CC)),$(CROSS_COMPILE)gcc,$(CC))
AR := $(if $(filter default,$(origin AR)),$(CROSS_COMPILE)ar,$(AR))
PREFIX ?= /usr/local
LIBDIR ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include
BINDIR ?= $(PREFIX)/bin
PKGCONFIGDIR ?= $(LIBDIR)/pkgconfig
ifeq ($(FIXED),1)
B ?= build/fixed
else
B ?= build
endif
CFLAGS ?= -O2 -g
LDFLAGS ?=
KISSFFT_DIR ?= build/kissfft
KISSFFT_CHECK ?= 1

# The version has one source, the public header; the SONAME carries the major.
version_of = $(shell awk '$$1 == "\043define" && $$2 == "DHPSF_VERSION_$(1)" { print $$3 }' include/dhpsf/dhpsf.h)
VERSION_MAJOR := $(call version_of,MAJOR)
VERSION := $(VERSION_MAJOR).$(call version_of,MINOR).$(call version_of,PATCH)
SONAME := libdhpsf.so.$(VERSION_MAJOR)

# Header dependencies: every compile writes a .d beside its object.
DEPFLAGS := -MMD -MP
# Only what a public header declares with DHPSF_API leaves the shared library.
VISIBILITY := -fvisibility=hidden

STRICT := -std=c99 -Wall -Wextra -Wpedantic -Werror
# FIXED=1: the whole core in integers (KissFFT with FIXED_POINT=32, *_q31.c
# kernels); otherwise float (*_f32.c). One arithmetic per library build.
ARITH_DEF := -DDHPSF_FIXED=$(if $(filter 1,$(FIXED)),1,0)
CPPFLAGS_CORE := -Iinclude -Isrc -I$(KISSFFT_DIR) -D_DEFAULT_SOURCE $(ARITH_DEF)
PIC := -fPIC
# the core's headers; capture.h and threads.h go with their own libraries
# (mk/v4l2.mk, mk/threads.mk)
PUBLIC_HEADERS := include/dhpsf/dhpsf.h include/dhpsf/pixfmt.h include/dhpsf/calib_blob.h

ifeq ($(FIXED),1)
CORE_SRC := $(filter-out %_f32.c,$(wildcard src/*.c))
else
CORE_SRC := $(filter-out %_q31.c,$(wildcard src/*.c))
endif
CORE_OBJ := $(CORE_SRC:src/%.c=$(B)/core/%.o)
KISS_OBJ := $(B)/kiss/kiss_fft.o $(B)/kiss/kiss_fftr.o
LIB := $(B)/libdhpsf.a
SOLIB := $(B)/libdhpsf.so
SOLIB_REAL := $(B)/libdhpsf.so.$(VERSION)

# the tools' shared helpers (tools/common/); the programs' rules are in mk/tools.mk
TOOL_COMMON_SRC := $(wildcard tools/common/*.c)
TOOL_COMMON_OBJ := $(TOOL_COMMON_SRC:tools/%.c=$(B)/tools/%.o)
TOOL_HDRS := $(wildcard tools/*/*.h)
TOOLS := $(B)/dhpsf $(B)/dhpsf-calib $(B)/dhpsf-sim $(B)/dhpsf-agree
TOOL_LIBS := $(LIB) -lpng -lm

# tests/unit/test_*.c: the core's CMocka tests; tests/support/: what they share
TEST_NAMES := $(basename $(notdir $(wildcard tests/unit/test_*.c)))
TESTS := $(TEST_NAMES:%=$(B)/tests/%)

.PHONY: all lib tools check check-run test demo demo-run bench sched install install-lib install-tools \
        clean deps deps-build deps-test deps-locale kissfft kissfft-fetch

all: lib tools

# keep intermediate objects (test objects are made through pattern chains)
.SECONDARY:

# Feature fragments (ports, converters, evaluation) add to these lists.
EXTRA_TOOLS :=
EXTRA_TESTS :=
EXTRA_CHECK_DEPS :=
# Targets that install packages (scripts/deps.sh); `make deps` runs them all.
# Object and link rules never do: a vendor's build has no apt.
DEPS_TARGETS :=
-include $(sort $(wildcard mk/*.mk))

lib: $(LIB) $(SOLIB)
tools: $(TOOLS) $(EXTRA_TOOLS)

deps-build:
	@sh scripts/deps.sh gcc make libpng-dev pkg-config dpkg-dev

deps-test: deps-build
	@sh scripts/deps.sh libcmocka-dev binutils g++

# tests/unit/test_locale.c runs under a comma-decimal locale
deps-locale:
	@sh scripts/deps.sh locales
	@sh scripts/locale-de.sh

deps: deps-build deps-test deps-locale $(DEPS_TARGETS) kissfft-fetch

# KissFFT: `make deps` fetches Debian's source (apt-get source); `make lib`
# only checks the tree it is given against the pinned version and checksums.
kissfft-fetch:
	@sh scripts/fetch-kissfft.sh $(KISSFFT_DIR)

$(KISSFFT_DIR)/kiss_fft.c:
	@echo "dhpsf: no KissFFT source in $(KISSFFT_DIR) (kiss_fft.c missing)." >&2; \
	 echo "  pass KISSFFT_DIR=/path/to/kissfft-131.1.0, or run 'make deps' to fetch Debian's source." >&2; \
	 exit 1

# the other files arrive with kiss_fft.c
$(KISSFFT_DIR)/kiss_fftr.c $(KISSFFT_DIR)/kiss_fftr.h $(KISSFFT_DIR)/kiss_fft.h: $(KISSFFT_DIR)/kiss_fft.c ;

kissfft: $(B)/kiss/pinned

# Rewritten when the tree or the pin changes; KISSFFT_CHECK=0 accepts another tree (warns).
$(B)/kiss/pinned: $(KISSFFT_DIR)/kiss_fft.c scripts/check-kissfft.sh scripts/kissfft.pin
	@mkdir -p $(@D)
	@KISSFFT_CHECK=$(KISSFFT_CHECK) sh scripts/check-kissfft.sh $(KISSFFT_DIR)
	@echo $(KISSFFT_DIR) > $@

$(B)/kiss/%.o: $(KISSFFT_DIR)/%.c src/kiss_config.h $(B)/kiss/pinned
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PIC) $(VISIBILITY) $(DEPFLAGS) -std=c99 -w $(ARITH_DEF) -include src/kiss_config.h -I$(KISSFFT_DIR) -c $< -o $@

$(B)/core/%.o: src/%.c $(B)/kiss/pinned
	@mkdir -p $(@D)
	@echo "  CC      $<"
	@$(CC) $(CFLAGS) $(PIC) $(VISIBILITY) $(DEPFLAGS) $(STRICT) $(CPPFLAGS_CORE) -c $< -o $@

$(LIB): $(CORE_OBJ) $(KISS_OBJ)
	@rm -f $@
	$(AR) rcs $@ $^

# libdhpsf.so.X.Y.Z with SONAME libdhpsf.so.X, and the two links to it.
$(SOLIB_REAL): $(CORE_OBJ) $(KISS_OBJ)
	$(CC) $(CFLAGS) $(LDFLAGS) -shared -Wl,-soname,$(SONAME) -Wl,--no-undefined -o $@ $^ -lm
$(B)/$(SONAME): $(SOLIB_REAL)
	ln -sf $(notdir $<) $@
$(SOLIB): $(B)/$(SONAME)
	ln -sf $(SONAME) $@

# ------------------------------------------------------------------ tests
TEST_CPPFLAGS := -D_DEFAULT_SOURCE -Iinclude -Isrc -Itools/common -Itools/golden -Itests/support
$(B)/tests/%.o: tests/unit/%.c $(wildcard tests/support/*.h) include/dhpsf/dhpsf.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(DEPFLAGS) -std=c99 -Wall -Wextra $(TEST_CPPFLAGS) -c $< -o $@
$(B)/tests/%.o: tests/support/%.c $(wildcard tests/support/*.h) include/dhpsf/dhpsf.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(DEPFLAGS) -std=c99 -Wall -Wextra $(TEST_CPPFLAGS) -c $< -o $@

$(B)/tests/test_%: $(B)/tests/test_%.o $(B)/tests/testutil.o $(TOOL_COMMON_OBJ) $(LIB)
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $< $(B)/tests/testutil.o $(TOOL_COMMON_OBJ) $(TOOL_LIBS) -lcmocka

# A libc malloc that aborts: the processing runs under it (tests/support/noalloc.c).
$(B)/tests/noalloc.so: tests/support/noalloc.c
	@mkdir -p $(@D)
	$(CC) -O2 -shared -fPIC -o $@ $< -ldl

# check and demo install first, then build in a second make (which also sees
# what the installation changed, e.g. a pkg-config file that appeared).
check:
	@$(MAKE) --no-print-directory deps
	@$(MAKE) --no-print-directory check-run

check-run: all $(TESTS) $(EXTRA_TESTS) $(EXTRA_CHECK_DEPS) $(B)/tests/noalloc.so
	@B=$(B) sh tests/run.sh $(TESTS) $(EXTRA_TESTS)

test: check

demo:
	@$(MAKE) --no-print-directory deps
	@$(MAKE) --no-print-directory demo-run

demo-run: all
	@B=$(B) sh scripts/demo.sh

bench: deps-build $(LIB) $(B)/dhpsf-bench
	@$(MAKE) --no-print-directory FIXED=1 B=build/fixed build/fixed/dhpsf-bench >/dev/null
	@B=$(B) sh scripts/bench.sh

sched: deps-build $(LIB) $(B)/dhpsf-bench
	@B=$(B) sh scripts/sched.sh
	@B=$(B) RESTORE_Q=2 sh scripts/sched.sh
	@B=$(B) PLANES=3 sh scripts/sched.sh

# ---------------------------------------------------------------- install
# Every step fails the install when it fails (no "|| true").
install: install-lib install-tools

$(B)/dhpsf.pc: dhpsf.pc.in include/dhpsf/dhpsf.h
	@mkdir -p $(@D)
	sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@LIBDIR@|$(LIBDIR)|' -e 's|@INCLUDEDIR@|$(INCLUDEDIR)|' \
	    -e 's|@VERSION@|$(VERSION)|' -e 's|@ARITH@|$(if $(filter 1,$(FIXED)),1,0)|' $< > $@

# the .pc records PREFIX/LIBDIR: regenerate it on every install
install-lib: lib
	@rm -f $(B)/dhpsf.pc
	@$(MAKE) --no-print-directory $(B)/dhpsf.pc
	install -d $(DESTDIR)$(INCLUDEDIR)/dhpsf $(DESTDIR)$(LIBDIR) $(DESTDIR)$(PKGCONFIGDIR)
	install -m 644 $(PUBLIC_HEADERS) $(DESTDIR)$(INCLUDEDIR)/dhpsf/
	install -m 644 $(LIB) $(DESTDIR)$(LIBDIR)/
	install -m 755 $(SOLIB_REAL) $(DESTDIR)$(LIBDIR)/
	ln -sf libdhpsf.so.$(VERSION) $(DESTDIR)$(LIBDIR)/$(SONAME)
	ln -sf $(SONAME) $(DESTDIR)$(LIBDIR)/libdhpsf.so
	install -m 644 $(B)/dhpsf.pc $(DESTDIR)$(PKGCONFIGDIR)/dhpsf.pc

install-tools: tools
	install -d $(DESTDIR)$(BINDIR)
	install -m 755 $(TOOLS) $(EXTRA_TOOLS) $(DESTDIR)$(BINDIR)/

clean:
	rm -rf $(B)/core $(B)/kiss $(B)/tools $(B)/tests $(B)/fuzz $(LIB) $(SOLIB) $(SOLIB_REAL) $(B)/$(SONAME) \
	    $(B)/dhpsf.pc $(TOOLS) $(EXTRA_TOOLS) $(B)/dhpsf-bench out

# The .d files the compiles wrote (any subdirectory of the build). -MP covers
# a header that went away; a source that moved (its old .d still names it)
# gets an empty rule too, so the object is remade from its new place.
DEP_FILES := $(shell find $(B) -name '*.d' 2>/dev/null)
-include $(DEP_FILES)
DEP_SOURCES := $(sort $(if $(DEP_FILES),$(shell sed -n 's/^[^:]*: *\([^ \\]*\.c[p]*\)\( .*\)\{0,1\}$$/\1/p' $(DEP_FILES))))
$(foreach f,$(filter-out $(wildcard $(DEP_SOURCES)),$(DEP_SOURCES)),$(eval $(f):))
