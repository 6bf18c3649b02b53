# The command-line programs (tools/README.md has the map):
#   tools/common/   helpers every program links: errors, paths, allocation, option
#                   parsing, image files, previews ($(TOOL_COMMON_OBJ), in the Makefile)
#   tools/NAME/     one folder per program; every .c in it is linked into the program
# Objects land in $(B)/tools/NAME/, each compiled with its own folder and tools/common
# on the include path.
TOOL_CFLAGS = -std=c99 -Wall -Wextra -Werror -D_DEFAULT_SOURCE -Iinclude -Itools/common -I$(<D)

$(B)/tools/%.o: tools/%.c $(TOOL_HDRS) include/dhpsf/dhpsf.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(DEPFLAGS) $(TOOL_CFLAGS) -c $< -o $@

# tool_objs,DIR: the objects of one program's folder
tool_objs = $(patsubst tools/%.c,$(B)/tools/%.o,$(wildcard tools/$(1)/*.c))

# tool_program,BINARY,DIR: BINARY from tools/DIR/*.c, the helpers and the library
define tool_program
$(B)/$(1): $(call tool_objs,$(2)) $(TOOL_COMMON_OBJ) $(LIB)
	$$(CC) $$(CFLAGS) $$(LDFLAGS) -o $$@ $(call tool_objs,$(2)) $(TOOL_COMMON_OBJ) $$(TOOL_LIBS)
endef
$(eval $(call tool_program,dhpsf,dhpsf))
$(eval $(call tool_program,dhpsf-calib,calib))
$(eval $(call tool_program,dhpsf-agree,agree))
$(eval $(call tool_program,dhpsf-sim,sim))
$(eval $(call tool_program,dhpsf-bench,bench))

# dhpsf-caltool: calibration text <-> blob <-> C header (docs/calibration-blob.md).
EXTRA_TOOLS += $(B)/dhpsf-caltool
$(eval $(call tool_program,dhpsf-caltool,caltool))
# the blob's public header is not in the core pattern rule's prerequisites
$(B)/core/calib_blob.o $(B)/tools/caltool/dhpsf-caltool.o $(B)/tests/test_calblob.o: include/dhpsf/calib_blob.h

# the benchmark replays the pipeline's transforms, so it sees the internals (in the
# build's own arithmetic: the context's layout differs between the two)
$(B)/tools/bench/dhpsf-bench.o: TOOL_CFLAGS += -Isrc $(ARITH_DEF)
$(B)/tools/bench/dhpsf-bench.o: src/internal.h src/fft.h

# tests/cli/test_outputs.sh: a full disk where no tmpfs can be mounted
FAILWRITE_SO := $(B)/tests/failwrite.so
EXTRA_CHECK_DEPS += $(FAILWRITE_SO)
$(FAILWRITE_SO): tests/support/failwrite.c
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=c99 -Wall -Wextra -Werror -shared -fPIC -o $@ $< -ldl

# The simulator's FFT: KissFFT in double precision, compiled for it alone
# (tools/sim/cfft.c; the library's KissFFT objects are float or fixed and
# their symbols renamed, so the two never meet).
SIM_KISS_OBJ := $(B)/tools/sim/kiss_fft_double.o
SIM_KISS_DEFS := -Dkiss_fft_scalar=double
$(SIM_KISS_OBJ): $(KISSFFT_DIR)/kiss_fft.c
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=c99 -w $(SIM_KISS_DEFS) -I$(KISSFFT_DIR) -c $< -o $@
$(B)/tools/sim/cfft.o: $(KISSFFT_DIR)/kiss_fft.c
$(B)/tools/sim/cfft.o: TOOL_CFLAGS += $(SIM_KISS_DEFS) -I$(KISSFFT_DIR)
$(B)/dhpsf-sim: $(SIM_KISS_OBJ)
$(B)/dhpsf-sim: TOOL_LIBS := $(SIM_KISS_OBJ) $(TOOL_LIBS)
