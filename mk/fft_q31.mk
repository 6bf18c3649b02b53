# tests/unit/test_fft_q31.c and test_wiener_q31.c look at the fixed build's vector code
# (src/fft.h's DHPSF_FFT_VEC_Q31, src/wiener_q31.c), so they are compiled with the core's
# arithmetic; the cross builds pass it already (mk/cross.mk CROSS_TEST_CPPFLAGS).
$(B)/tests/test_fft_q31.o: TEST_CPPFLAGS += $(ARITH_DEF)
$(B)/tests/test_wiener_q31.o: TEST_CPPFLAGS += $(ARITH_DEF)
