# make bench links FFTW 3 (single precision, Debian's libfftw3-dev) into the
# benchmark program only, as the reference the timings are compared with; the
# library never links it (GPL). valgrind gives the instruction counts.
.PHONY: deps-bench
deps-bench:
	@sh scripts/deps.sh libfftw3-dev valgrind

$(B)/tools/bench/dhpsf-bench.o: include/dhpsf/threads.h | deps-bench
$(B)/dhpsf-bench: TOOL_LIBS += -lfftw3f
bench: deps-bench
