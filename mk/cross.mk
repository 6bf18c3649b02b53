# Other architectures (docs/cross.md).
#   make cross         the static library for Cortex-M7 (arm-none-eabi-gcc) in $(B)/cortex-m7
#                      (with FIXED=1: build/fixed/cortex-m7, -mfloat-abi=soft); prints object
#                      sizes, the code of a linked image using the whole pipeline, the float
#                      and libm symbols the library needs, and the workspace for M = 128 and
#                      256 computed by the target's own code (tools/cross-probe/cross-probe.c, qemu-arm)
#   make check-cross   the CMocka tests built for aarch64 and armhf Linux with Debian's cross
#                      compilers (static, CMocka built from Debian's source for the target)
#                      and run under qemu-user; FIXED=1 passes through. make check runs it
#                      through tests/platform/test_cross.sh (skipped when the tools cannot be installed).
# Both reuse the top Makefile's library rules through a sub-make with B, CROSS_COMPILE,
# CFLAGS and PIC set, so whatever FIXED changes there applies here too.

CROSS_FIXED := $(if $(filter 1,$(FIXED)),-fixed)

# ---------------------------------------------------------------- Cortex-M7
M7_PREFIX := arm-none-eabi-
M7_B := $(B)/cortex-m7
M7_FPU := $(if $(CROSS_FIXED),-mfloat-abi=soft,-mfloat-abi=hard -mfpu=fpv5-d16)
M7_CFLAGS := -O2 -g -mcpu=cortex-m7 -mthumb $(M7_FPU) -ffunction-sections -fdata-sections

.PHONY: cross cross-deps check-cross check-cross-deps FORCE-cross

cross-deps:
	@sh scripts/deps.sh gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-user

cross: cross-deps $(KISSFFT_DIR)/kiss_fft.c
	@$(MAKE) --no-print-directory B=$(M7_B) CROSS_COMPILE=$(M7_PREFIX) CC=$(M7_PREFIX)gcc PIC= \
	    KISSFFT_DIR=$(KISSFFT_DIR) CFLAGS="$(M7_CFLAGS)" $(M7_B)/libdhpsf.a
	@$(M7_PREFIX)gcc $(M7_CFLAGS) -std=c99 -Wall -Wextra -Werror -Iinclude \
	    -c tools/cross-probe/cross-probe.c -o $(M7_B)/cross-probe.o
	@$(M7_PREFIX)gcc $(M7_CFLAGS) -nostartfiles -Wl,--gc-sections -Wl,-Map=$(M7_B)/cross-probe.map \
	    -o $(M7_B)/cross-probe.elf $(M7_B)/cross-probe.o $(M7_B)/libdhpsf.a -lm -lc -lgcc
	@sh scripts/cross-report.sh $(M7_PREFIX) $(M7_B) "$(M7_CFLAGS)"

# ------------------------------------------------------- Linux cross tests
CROSS_ARCHES := aarch64 armhf
CROSS_TRIPLE_aarch64 := aarch64-linux-gnu
CROSS_TRIPLE_armhf := arm-linux-gnueabihf
CROSS_QEMU_aarch64 := qemu-aarch64
CROSS_QEMU_armhf := qemu-arm
CROSS_CFLAGS ?= -O2 -g
# Debian's armhf baseline has no NEON (VFPv3-D16); the cameras this runs on do,
# and the float build's vector transforms need it (src/fft.h DHPSF_FFT_VEC).
CROSS_ARCH_CFLAGS_armhf ?= -mfpu=neon
CROSS_LDFLAGS ?= -static
# Test programs: all but those that cannot run on the target (test_noalloc preloads a
# host .so and inspects host objects) and, unless CROSS_FULL=1, those too slow under
# qemu's floating-point emulation for CI (measured 40-200 s each, ~40x the host).
CROSS_TEST_EXCLUDE ?= test_noalloc
CROSS_TEST_SLOW ?= test_cepstrum test_bands test_e2e
CROSS_TESTS ?= $(filter-out $(CROSS_TEST_EXCLUDE) $(if $(filter 1,$(CROSS_FULL)),,$(CROSS_TEST_SLOW)),$(TEST_NAMES))
# -D flags of the core (e.g. the arithmetic) reach the tests that look at internals
CROSS_TEST_CPPFLAGS = $(filter -D%,$(CPPFLAGS_CORE)) -Iinclude -Isrc -Itools/common -Itools/golden -Itests/support
CMOCKA_SRC := $(B)/cmocka-src
CMOCKA_DEFS := -D_GNU_SOURCE -DHAVE_SIGNAL_H=1 -DHAVE_STRINGS_H=1 -DHAVE_INTTYPES_H=1 -DHAVE_MALLOC_H=1 \
    -DHAVE_GCC_THREAD_LOCAL_STORAGE=1 -DHAVE_CLOCK_REALTIME=1 -DHAVE_SIGLONGJMP=1 -DHAVE_STRSIGNAL=1 \
    -DHAVE_STRUCT_TIMESPEC=1

check-cross-deps:
	@sh scripts/deps.sh dpkg-dev qemu-user $(foreach a,$(CROSS_ARCHES),gcc-$(CROSS_TRIPLE_$(a))) \
	    libc6-dev-arm64-cross libc6-dev-armhf-cross

$(CMOCKA_SRC)/src/cmocka.c:
	@sh scripts/fetch-cmocka.sh $(CMOCKA_SRC)

# One architecture: $(1) = name. Objects in $(B)/cross-NAME[-fixed]/{t,tools}.
define cross_arch
XB_$(1) := $(B)/cross-$(1)$(CROSS_FIXED)
XCC_$(1) := $(CROSS_TRIPLE_$(1))-gcc
XTESTS_$(1) := $$(CROSS_TESTS:%=$$(XB_$(1))/t/%)

$$(XB_$(1))/libcmocka.a: $(CMOCKA_SRC)/src/cmocka.c | check-cross-deps
	@mkdir -p $$(@D)
	@$$(XCC_$(1)) $(CROSS_CFLAGS) -std=gnu99 -w $(CMOCKA_DEFS) -I$(CMOCKA_SRC)/include \
	    -c $(CMOCKA_SRC)/src/cmocka.c -o $$(XB_$(1))/cmocka.o
	@$(CROSS_TRIPLE_$(1))-ar rcs $$@ $$(XB_$(1))/cmocka.o

# The library through the top Makefile (FORCE: the sub-make decides what is stale).
$$(XB_$(1))/libdhpsf.a: FORCE-cross $(KISSFFT_DIR)/kiss_fft.c | check-cross-deps
	@$$(MAKE) --no-print-directory B=$$(XB_$(1)) CROSS_COMPILE=$(CROSS_TRIPLE_$(1))- CC=$(CROSS_TRIPLE_$(1))-gcc PIC= \
	    KISSFFT_DIR=$(KISSFFT_DIR) CFLAGS="$(CROSS_CFLAGS) $(CROSS_ARCH_CFLAGS_$(1))" $$@

$$(XB_$(1))/libdhpsf_threads.a: $$(XB_$(1))/libdhpsf.a
	@$$(MAKE) --no-print-directory B=$$(XB_$(1)) CROSS_COMPILE=$(CROSS_TRIPLE_$(1))- CC=$(CROSS_TRIPLE_$(1))-gcc PIC= \
	    KISSFFT_DIR=$(KISSFFT_DIR) CFLAGS="$(CROSS_CFLAGS) $(CROSS_ARCH_CFLAGS_$(1))" $$@

$$(XB_$(1))/t/%.o: tests/unit/%.c $$(wildcard tests/support/*.h) $$(wildcard tools/*/*.h) include/dhpsf/dhpsf.h \
                   $(CMOCKA_SRC)/src/cmocka.c | check-cross-deps
	@mkdir -p $$(@D)
	@echo "  CC      $$< ($(1))"
	@$$(XCC_$(1)) $(CROSS_CFLAGS) $(CROSS_ARCH_CFLAGS_$(1)) -std=c99 -Wall -Wextra $(CROSS_TEST_CPPFLAGS) -I$(CMOCKA_SRC)/include \
	    -c $$< -o $$@
$$(XB_$(1))/t/%.o: tests/support/%.c $$(wildcard tests/support/*.h) include/dhpsf/dhpsf.h \
                   $(CMOCKA_SRC)/src/cmocka.c | check-cross-deps
	@mkdir -p $$(@D)
	@$$(XCC_$(1)) $(CROSS_CFLAGS) -std=c99 -Wall -Wextra $(CROSS_TEST_CPPFLAGS) -I$(CMOCKA_SRC)/include \
	    -c $$< -o $$@

# the tools' helpers without the PNG previews (no libpng for the target)
$$(XB_$(1))/tools/%.o: tools/%.c $$(wildcard tools/*/*.h) | check-cross-deps
	@mkdir -p $$(@D)
	@$$(XCC_$(1)) $(CROSS_CFLAGS) -std=c99 -Wall -Wextra -D_DEFAULT_SOURCE -Iinclude -Itools/common -c $$< -o $$@

$$(XB_$(1))/libtools.a: $(patsubst tools/%.c,$$(XB_$(1))/tools/%.o,$(filter-out %/preview.c,$(TOOL_COMMON_SRC)))
	@$(CROSS_TRIPLE_$(1))-ar rcs $$@ $$^

$$(XB_$(1))/t/test_%: $$(XB_$(1))/t/test_%.o $$(XB_$(1))/t/testutil.o $$(XB_$(1))/libtools.a \
                      $$(XB_$(1))/libdhpsf_threads.a $$(XB_$(1))/libdhpsf.a $$(XB_$(1))/libcmocka.a
	@$$(XCC_$(1)) $(CROSS_CFLAGS) $(CROSS_ARCH_CFLAGS_$(1)) $(CROSS_LDFLAGS) -o $$@ $$^ -lm -lpthread

.PRECIOUS: $$(XB_$(1))/t/%.o $$(XB_$(1))/tools/%.o

check-cross-$(1): $$(XTESTS_$(1))
	@sh scripts/run-cross.sh $(1) $(CROSS_QEMU_$(1)) /usr/$(CROSS_TRIPLE_$(1)) $$(XB_$(1))/logs $$(XTESTS_$(1))
endef
$(foreach a,$(CROSS_ARCHES),$(eval $(call cross_arch,$(a))))
.PHONY: $(CROSS_ARCHES:%=check-cross-%)

# The float build's suite on every architecture; and, from a float build, the fixed
# build's golden test on x86-64 and every architecture (bit for bit against the
# committed tests/golden/fixed vectors, so bit-identical across architectures),
# with test_wsize (the fixed build's workspace sizes on a 32-bit size_t) and
# test_fft_q31, test_wiener_q31 (the vector Q31 transforms and Wiener gain bit for bit
# against KissFFT and the scalar gain).
check-cross: check-cross-deps
	@$(MAKE) --no-print-directory -k -Otarget $(CROSS_ARCHES:%=check-cross-%) \
	    $(if $(filter 1,$(FIXED)),,check-cross-fixed-golden)

.PHONY: check-cross-fixed-golden check-cross-host
check-cross-fixed-golden:
	@$(MAKE) --no-print-directory -k -Otarget FIXED=1 B=$(B)/fixed CROSS_TESTS="test_golden test_wsize test_fft_q31 test_wiener_q31" \
	    check-cross-host $(CROSS_ARCHES:%=check-cross-%)

# the host's own build of the selected tests (native, same runner)
check-cross-host: $(CROSS_TESTS:%=$(B)/tests/%)
	@sh scripts/run-cross.sh x86-64 native - $(B)/logs $^

# ------------------------------------------- aarch64 instruction counts
#   make bench-aarch64   executed aarch64 instructions per tile of make bench's workload
#                        (tools/frames: 1024², M = 256, q = 4, depth + restore, one worker)
#                        for the float and the fixed build, counted under qemu-aarch64 by a
#                        TCG plugin (tools/qemu-insn), and their ratio (docs/performance.md)
.PHONY: bench-aarch64
BENCH_A64_TRIPLE := $(CROSS_TRIPLE_aarch64)
BENCH_A64_PLUGIN := $(B)/tools/qemu-insn/insncount.so
BENCH_A64_CFLAGS = $(CROSS_CFLAGS) -std=c99 -Wall -Wextra -Werror -D_DEFAULT_SOURCE -Iinclude

$(BENCH_A64_PLUGIN): tools/qemu-insn/insncount.c
	@mkdir -p $(@D)
	$(CC) -O2 -std=c99 -Wall -Wextra -Werror -shared -fPIC -o $@ $<

# the fixed library through the fixed build's own cross rules (B=$(B)/fixed)
$(B)/fixed/cross-aarch64-fixed/libdhpsf.a: FORCE-cross $(KISSFFT_DIR)/kiss_fft.c | check-cross-deps
	@$(MAKE) --no-print-directory FIXED=1 B=$(B)/fixed $@

$(B)/cross-aarch64$(CROSS_FIXED)/dhpsf-frames: tools/frames/dhpsf-frames.c tools/bench/workload.h $(B)/cross-aarch64$(CROSS_FIXED)/libdhpsf.a
	$(BENCH_A64_TRIPLE)-gcc $(BENCH_A64_CFLAGS) $(CROSS_LDFLAGS) -o $@ $< $(B)/cross-aarch64$(CROSS_FIXED)/libdhpsf.a -lm
$(B)/fixed/cross-aarch64-fixed/dhpsf-frames: tools/frames/dhpsf-frames.c tools/bench/workload.h $(B)/fixed/cross-aarch64-fixed/libdhpsf.a
	$(BENCH_A64_TRIPLE)-gcc $(BENCH_A64_CFLAGS) $(CROSS_LDFLAGS) -o $@ $< $(B)/fixed/cross-aarch64-fixed/libdhpsf.a -lm

bench-aarch64: check-cross-deps $(BENCH_A64_PLUGIN) $(B)/cross-aarch64/dhpsf-frames $(B)/fixed/cross-aarch64-fixed/dhpsf-frames
	@sh scripts/bench-aarch64.sh $(CROSS_QEMU_aarch64) $(BENCH_A64_PLUGIN) $(B)/cross-aarch64/dhpsf-frames \
	    $(B)/fixed/cross-aarch64-fixed/dhpsf-frames
