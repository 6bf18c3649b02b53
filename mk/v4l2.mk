# V4L2 capture port, live streaming and the fake camera (docs/v4l2.md).
#   build/libdhpsf_capture.a   ports/capture/capture.c (the dispatcher) over ports/capture/v4l2/v4l2.c over
#                              ports/capture/capture_handle.c (include/dhpsf/capture.h)
#   build/dhpsf-stream         live depth from /dev/videoN
#   build/tests/fakev4l2.so    LD_PRELOAD fake V4L2 device (tests/ports/fakev4l2/)
#   build/tests/test_v4l2       CMocka tests of the port, system calls wrapped with --wrap
#   build/tests/z16tool        reads --z16 streams for tests/ports/test_v4l2_stream.sh
#   make bench-stream          frames per second through the fake device (also part of make bench)
# The pixel-format converters are core (src/pixfmt.c, tests/unit/test_pixfmt.c) and
# ride on the Makefile's generic rules.

# With libcamera (mk/libcamera.mk, read before this file) its backend joins
# the library and capture.c dispatches to it; LC_* are empty without it.
# One way down: capture.o calls the back-ends, they call capture_handle.o
# (tests/ports/test_layers.sh checks the objects).
CAPTURE_HANDLE_OBJ := $(B)/ports/capture/capture_handle.o
CAPTURE_OBJ := $(B)/ports/capture/capture.o $(B)/ports/capture/v4l2/v4l2.o $(LC_CAPTURE_OBJ) $(CAPTURE_HANDLE_OBJ)
CAPTURE_LIB := $(B)/libdhpsf_capture.a
FAKEV4L2_SO := $(B)/tests/fakev4l2.so
FAKEV4L2_SRC := tests/ports/fakev4l2/fakev4l2.c tests/ports/fakev4l2/fakedev.c
V4L2_HDRS := include/dhpsf/capture.h include/dhpsf/pixfmt.h include/dhpsf/dhpsf.h ports/capture/v4l2/dhpsf_v4l2.h
# Every name the port may reference for a system call: _FORTIFY_SOURCE turns
# open into __open_2, _FILE_OFFSET_BITS=64 on 32-bit hosts adds the *64 ones.
V4L2_WRAP := -Wl,--wrap=open,--wrap=open64,--wrap=__open_2,--wrap=__open64_2,--wrap=close,--wrap=ioctl,--wrap=mmap,--wrap=mmap64,--wrap=munmap,--wrap=poll,--wrap=__poll_chk

EXTRA_TOOLS += $(B)/dhpsf-stream
EXTRA_TESTS += $(B)/tests/test_v4l2
EXTRA_CHECK_DEPS += $(FAKEV4L2_SO) $(B)/tests/z16tool

.PHONY: deps-v4l2 bench-stream clean-v4l2 install-v4l2

deps-v4l2:
	@sh scripts/deps.sh linux-libc-dev
DEPS_TARGETS += deps-v4l2

# the converters' public header is not in the core pattern rule's prerequisites
$(B)/core/pixfmt.o $(B)/tests/test_pixfmt.o: include/dhpsf/pixfmt.h

$(B)/ports/%.o: ports/%.c $(V4L2_HDRS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(DEPFLAGS) $(PIC) $(STRICT) -D_DEFAULT_SOURCE $(LC_CAPTURE_CPPFLAGS) -Iinclude -Iports/capture -c $< -o $@

$(CAPTURE_LIB): $(CAPTURE_OBJ)
	@rm -f $@
	$(AR) rcs $@ $^

$(B)/tools/stream/dhpsf-stream.o: include/dhpsf/capture.h include/dhpsf/pixfmt.h

$(B)/dhpsf-stream: $(B)/tools/stream/dhpsf-stream.o $(TOOL_COMMON_OBJ) $(CAPTURE_LIB) $(LIB)
	$(CC) $(CFLAGS) -o $@ $< $(TOOL_COMMON_OBJ) $(CAPTURE_LIB) $(TOOL_LIBS) $(LC_LDLIBS)

$(FAKEV4L2_SO): $(FAKEV4L2_SRC) tests/ports/fakev4l2/fakedev.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=gnu99 -Wall -Wextra -Werror -shared -fPIC -o $@ $(FAKEV4L2_SRC) -ldl -lm

# Own rule (an explicit rule: the generic one for tests/unit/ does not apply).
$(B)/tests/test_v4l2: tests/ports/test_v4l2.c tests/ports/fakev4l2/fakedev.c tests/ports/fakev4l2/fakedev.h $(CAPTURE_OBJ) $(LIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=gnu99 -Wall -Wextra -Werror -Iinclude -Iports/capture -Itests/ports/fakev4l2 -o $@ \
		tests/ports/test_v4l2.c tests/ports/fakev4l2/fakedev.c $(CAPTURE_OBJ) $(LIB) -lcmocka -lm $(V4L2_WRAP) $(LC_LDLIBS)

$(B)/tests/z16tool: tests/ports/z16tool.c $(TOOL_COMMON_OBJ) $(LIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=c99 -Wall -Wextra -Werror -D_DEFAULT_SOURCE -Iinclude -Itools/common -o $@ $< $(TOOL_COMMON_OBJ) $(TOOL_LIBS)

bench-stream: $(B)/dhpsf-stream $(FAKEV4L2_SO) $(B)/dhpsf-sim $(B)/dhpsf-calib
	@B=$(B) sh scripts/bench-stream.sh

bench: bench-stream

# the Makefile's install takes the core's headers and $(EXTRA_TOOLS); the capture
# library and its header are ours
install: install-v4l2
install-v4l2: $(CAPTURE_LIB)
	install -d $(DESTDIR)$(LIBDIR) $(DESTDIR)$(INCLUDEDIR)/dhpsf
	install -m 644 $(CAPTURE_LIB) $(DESTDIR)$(LIBDIR)/
	install -m 644 include/dhpsf/capture.h $(DESTDIR)$(INCLUDEDIR)/dhpsf/

clean: clean-v4l2
clean-v4l2:
	rm -rf $(B)/ports $(CAPTURE_LIB) $(B)/dhpsf-stream
