# dhpsf-caltool: calibration text <-> blob <-> C header (docs/calibration-blob.md).
EXTRA_TOOLS += $(B)/dhpsf-caltool

$(B)/dhpsf-caltool: $(B)/tools/dhpsf-caltool.o $(TOOL_COMMON_OBJ) $(LIB)
	$(CC) $(CFLAGS) -o $@ $< $(TOOL_COMMON_OBJ) $(TOOL_LIBS)

# the blob's public header is not in the core pattern rule's prerequisites
$(B)/core/calib_blob.o $(B)/tools/dhpsf-caltool.o $(B)/tests/test_calblob.o: include/dhpsf/calib_blob.h
