# tests/platform/kissplan.c: the fixed build's hand-made KissFFT plans (src/fft.c)
# against KissFFT's own. It looks inside KissFFT, so it is compiled like the
# core (its flags, the KissFFT tree) and only for FIXED=1; make check runs it
# through tests/platform/test_kissplan.sh.
$(B)/tests/kissplan: tests/platform/kissplan.c $(LIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(LDFLAGS) $(DEPFLAGS) -std=c99 -Wall -Wextra -Werror $(CPPFLAGS_CORE) -o $@ $< $(LIB) -lm
