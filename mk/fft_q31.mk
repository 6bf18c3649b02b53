# tests/unit/test_fft_q31.c looks at the fixed build's vector transforms
# (src/fft.h's DHPSF_FFT_VEC_Q31), so it is compiled with the core's
# arithmetic; the cross builds pass it already (mk/cross.mk CROSS_TEST_CPPFLAGS).
$(B)/tests/test_fft_q31.o: TEST_CPPFLAGS += $(ARITH_DEF)
