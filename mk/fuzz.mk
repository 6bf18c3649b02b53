# make fuzz: libFuzzer harnesses for the calibration parsers (text and blob),
# built with clang and ASan + UBSan, each run for FUZZ_SECONDS.
#   make fuzz                    20 s per harness
#   make fuzz FUZZ_SECONDS=600   a longer session
#   make fuzz FUZZ_DEFS=-DFUZZ_STRICT_TEXT=1   also the known text-form nits (fuzz/fuzz_common.h)
# tests/platform/test_fuzz.sh runs a short one inside make check (skipped without clang).
FUZZ_CC ?= clang
FUZZ_SECONDS ?= 20
FUZZ_DEFS ?=
FUZZ_FLAGS := -g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined \
              -fno-sanitize-recover=all -std=c99 -Wall -Wextra -Werror
# only what the parsers need: the core's calibration files
FUZZ_CORE_SRC := src/calib.c src/calib_blob.c src/numtext.c src/errors.c
FUZZ_BINS := $(B)/fuzz/fuzz_calib_text $(B)/fuzz/fuzz_calib_blob

.PHONY: fuzz fuzz-build fuzz-force deps-fuzz
# make deps (and so make check) installs the fuzzers' compiler and runtime
deps-fuzz:
	@sh scripts/deps.sh clang libclang-rt-14-dev
DEPS_TARGETS += deps-fuzz
fuzz-build: $(FUZZ_BINS)

# rewritten only when the compiler or flags change, so FUZZ_DEFS=... rebuilds
$(B)/fuzz/flags.txt: fuzz-force
	@mkdir -p $(@D)
	@echo '$(FUZZ_CC) $(FUZZ_FLAGS) $(FUZZ_DEFS)' | cmp -s - $@ || echo '$(FUZZ_CC) $(FUZZ_FLAGS) $(FUZZ_DEFS)' >$@

$(B)/fuzz/fuzz_calib_%: fuzz/fuzz_calib_%.c fuzz/fuzz_common.h $(FUZZ_CORE_SRC) $(wildcard src/*.h) \
                        include/dhpsf/dhpsf.h include/dhpsf/calib_blob.h $(B)/fuzz/flags.txt
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_FLAGS) $(FUZZ_DEFS) -Iinclude -Isrc -o $@ $< $(FUZZ_CORE_SRC) -lm

fuzz: $(FUZZ_BINS) $(B)/dhpsf-caltool
	@sh fuzz/run.sh $(B) $(FUZZ_SECONDS)
