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
# Every report is also written to SAN_LOGS (log_path): a report inside a
# program a test expects to fail (bad input, exit 1) still fails the target.
# scripts/sanitize-run.sh runs one set; tests/platform/test_sanitize.sh runs
# this target from make check. Each set builds through the top Makefile in a
# sub-make with B, FIXED, CFLAGS and LDFLAGS set.
SAN_ROOT ?= $(B)/sanitize
SAN_COMMON := -O1 -g -fno-omit-frame-pointer
SAN_ASAN_CFLAGS := $(SAN_COMMON) -fsanitize=address,undefined -fno-sanitize-recover=all
SAN_ASAN_LDFLAGS := -fsanitize=address,undefined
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

# run one after the other (each build uses -j itself); -k: every set reports
check-sanitize:
	@start=$$(date +%s); rc=0; \
	 $(MAKE) --no-print-directory check-sanitize-asan || rc=1; \
	 $(MAKE) --no-print-directory check-sanitize-asan-fixed || rc=1; \
	 $(MAKE) --no-print-directory check-sanitize-tsan || rc=1; \
	 echo "check-sanitize: $$(( $$(date +%s) - start )) s, $$( [ $$rc = 0 ] && echo passed || echo FAILED)"; \
	 exit $$rc

# san_set,NAME,FIXED,CFLAGS,LDFLAGS,UNIT,SCRIPTS,EXTRA-TARGETS
define san_set
check-sanitize-$(1):
	@SAN_NAME=$(1) SAN_B=$(SAN_ROOT)/$(1) SAN_FIXED=$(2) SAN_CFLAGS="$(3)" SAN_LDFLAGS="$(4)" \
	    SAN_UNIT="$(5)" SAN_SCRIPTS="$(6)" SAN_TARGETS="$(7)" MAKE="$(MAKE)" \
	    KISSFFT_DIR=$(KISSFFT_DIR) sh scripts/sanitize-run.sh
endef
$(eval $(call san_set,asan,0,$(SAN_ASAN_CFLAGS),$(SAN_ASAN_LDFLAGS),$(SAN_UNIT),$(SAN_CLI),$(SAN_CLI_DEPS)))
$(eval $(call san_set,asan-fixed,1,$(SAN_ASAN_CFLAGS),$(SAN_ASAN_LDFLAGS),$(SAN_UNIT),$(SAN_CLI),$(SAN_CLI_DEPS)))
$(eval $(call san_set,tsan,0,$(SAN_TSAN_CFLAGS),$(SAN_TSAN_LDFLAGS),$(SAN_TSAN_UNIT),tests/cli/test_cli.sh,@B@/dhpsf))
