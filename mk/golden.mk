# Golden test vectors (docs/golden.md).
#   make golden           regenerate tests/golden/*.bin with the library as built (float)
#   make golden FIXED=1   the same for the fixed build: tests/golden/fixed/*.bin
# The test (tests/unit/test_golden.c) is a CMocka test like the others.
GOLDEN_DIR := tests/golden
GOLDEN_COMMIT = $(shell git rev-parse --short=12 HEAD 2>/dev/null || echo unknown)$(shell git diff --quiet HEAD -- src include 2>/dev/null || echo +dirty)

.PHONY: golden

$(B)/dhpsf-golden: $(B)/tools/golden/dhpsf-golden.o $(LIB)
	$(CC) $(CFLAGS) -o $@ $< $(LIB) -lm

golden: $(B)/dhpsf-golden
	@mkdir -p $(GOLDEN_DIR)/fixed
	$(B)/dhpsf-golden --commit $(GOLDEN_COMMIT) $(GOLDEN_DIR)
