# make check-sanitize: the library, the CMocka unit tests and the command-line
# tools built with ASan + UBSan (float and FIXED=1) and the thread runner's
# users built with TSan, each run so that any sanitizer report fails.
#   $(SAN_ROOT)/asan        float, -fsanitize=address,undefined -fno-sanitize-recover=all
#   $(SAN_ROOT)/asan-fixed  the same with FIXED=1
#   $(SAN_ROOT)/tsan        float, -fsanitize=thread: test_runner, test_restore_q (the
#                           pthread runner, ports/threads) and tests/cli/test_cli.sh (its
#                           --threads 1 and 3 runs)
# The runtimes are GCC's own (libasan8, libubsan1, libtsan2: Debian's gcc-12
# depends on them through libgcc-12-dev; deps-sanitize checks they are there).
# Every report is written to a file per test (log_path, SAN_ROOT/SET/reports/
# TEST/): a report inside a program a test expects to fail (bad input, exit 1)
# still fails the test. scripts/sanitize-run.sh runs one set (make
# check-sanitize-asan, -asan-fixed, -tsan), building through the top Makefile
# in a sub-make with B, FIXED, CFLAGS and LDFLAGS set (GST=0);
# tests/platform/test_sanitize.sh runs make check-sanitize from make check.
SAN_ROOT ?= $(B)/sanitize
SAN_COMMON := -O1 -g -fno-omit-frame-pointer
SAN_ASAN_CFLAGS := $(SAN_COMMON) -fsanitize=address,undefined -fno-sanitize-recover=all
# -static-libubsan: GCC 12's shared libubsan, loaded beside libasan, ignores
# log_path (its reports only reach stderr, which the tests often capture and
# discard); linked in statically it honours it.
SAN_ASAN_LDFLAGS := -fsanitize=address,undefined -static-libubsan
SAN_TSAN_CFLAGS := $(SAN_COMMON) -fsanitize=thread
SAN_TSAN_LDFLAGS := -fsanitize=thread

# Unit tests left out of the ASan runs, and why (nothing else is left out):
#   test_noalloc  re-executes itself with LD_PRELOAD=tests/noalloc.so, an allocator
#                 that aborts once armed; ASan replaces malloc itself (its interceptors
#                 come first), so the preloaded allocator neither sees the calls nor
#                 can be the one that aborts: the test cannot mean anything under ASan.
SAN_EXCLUDE := test_noalloc
SAN_UNIT := $(filter-out $(SAN_EXCLUDE),$(TEST_NAMES))
SAN_CLI := $(sort $(wildcard tests/cli/test_*.sh))
# the programs and helpers the CLI scripts run (tests/cli/*.sh)
SAN_CLI_DEPS = all @B@/tests/fakev4l2.so @B@/tests/failwrite.so
# TSan: what uses the pthread runner (include/dhpsf/threads.h)
SAN_TSAN_UNIT := test_runner test_restore_q

.PHONY: check-sanitize check-sanitize-asan check-sanitize-asan-fixed check-sanitize-tsan deps-sanitize
deps-sanitize:
	@sh scripts/deps.sh gcc libasan8 libubsan1 libtsan2
DEPS_TARGETS += deps-sanitize

# The three sets side by side (two cores: the runs are one test at a time each),
# -k: every set reports; each set's output comes whole when it ends (-Otarget).
check-sanitize:
	@start=$$(date +%s); \
	 $(MAKE) --no-print-directory -k -j3 -Otarget check-sanitize-asan check-sanitize-asan-fixed check-sanitize-tsan; \
	 rc=$$?; echo "check-sanitize: $$(( $$(date +%s) - start )) s, $$( [ $$rc = 0 ] && echo passed || echo FAILED)"; \
	 exit $$rc

# Known reports in the library (src/, ports/) whose fixes have not landed, by
# FILE:LINE, per set: a test they stop is listed as PENDING (with the report)
# instead of failing the set, every other report fails it, and an entry that
# no report names any more fails it too (the fix landed: delete the entry).
# Temporary, not a suppression: the program still stops at the report.
# (none: the fixed build's `u << 16` on a negative u, the last one, is fixed:
# setup_q31.c's dhpsf_lag_angle multiplies)
SAN_PENDING_asan :=
SAN_PENDING_asan-fixed :=
SAN_PENDING_tsan :=

# san_set,NAME,FIXED,CFLAGS,LDFLAGS,UNIT,SCRIPTS,EXTRA-TARGETS
define san_set
check-sanitize-$(1):
	@SAN_NAME=$(1) SAN_B=$(SAN_ROOT)/$(1) SAN_FIXED=$(2) SAN_CFLAGS="$(3)" SAN_LDFLAGS="$(4)" \
	    SAN_UNIT="$(5)" SAN_SCRIPTS="$(6)" SAN_TARGETS="$(7)" SAN_PENDING="$$(SAN_PENDING_$(1))" MAKE="$(MAKE)" \
	    KISSFFT_DIR=$(KISSFFT_DIR) sh scripts/sanitize-run.sh
endef
$(eval $(call san_set,asan,0,$(SAN_ASAN_CFLAGS),$(SAN_ASAN_LDFLAGS),$(SAN_UNIT),$(SAN_CLI),$(SAN_CLI_DEPS)))
$(eval $(call san_set,asan-fixed,1,$(SAN_ASAN_CFLAGS),$(SAN_ASAN_LDFLAGS),$(SAN_UNIT),$(SAN_CLI),$(SAN_CLI_DEPS)))
$(eval $(call san_set,tsan,0,$(SAN_TSAN_CFLAGS),$(SAN_TSAN_LDFLAGS),$(SAN_TSAN_UNIT),tests/cli/test_cli.sh,@B@/dhpsf))
