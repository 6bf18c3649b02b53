# The simulator's optics: a complex FFT of its own (the core's is real-input
# and internal) and the CGH design / Fourier-optics PSF (docs/simulator.md).
# The Makefile's dhpsf-sim rule links $(TOOL_LIBS) after its objects, so the
# optics objects ride along in a target-specific TOOL_LIBS.
SIM_OBJ := $(B)/tools/cfft.o $(B)/tools/optics.o

$(B)/dhpsf-sim: $(SIM_OBJ)
$(B)/dhpsf-sim: TOOL_LIBS := $(SIM_OBJ) $(TOOL_LIBS)
