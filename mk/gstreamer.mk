# GStreamer element dhpsfdepth (ports/gstreamer/, docs/gstreamer.md).
#   build/libgstdhpsf.so        the plugin: GST_PLUGIN_PATH=build gst-inspect-1.0 dhpsfdepth
#   build/tests/test_gstreamer  CMocka + GstHarness unit tests of the element (tests/ports/test_gstreamer.c)
#   make gst                    installs GStreamer's dev packages, then builds both
# `make` builds the plugin when pkg-config finds GStreamer's video library
# (GST=auto); GST=0 never, GST=1 requires it. `make check` installs the
# packages first (scripts/deps.sh) and builds through a sub-make, so a fresh
# machine gets the plugin too (a failure to install or build fails the check;
# GST=0 opts out); tests/ports/test_gstreamer.sh runs the unit tests and
# gst-launch-1.0 pipelines.
# The plugin links the core and the capture port's frame processing statically
# (PIC objects) and exports only GStreamer's plugin symbols.

GST ?= auto
GST_PKGS := libgstreamer1.0-dev libgstreamer-plugins-base1.0-dev gstreamer1.0-tools \
	gstreamer1.0-plugins-base gstreamer1.0-plugins-good
GST_MODULES := gstreamer-1.0 gstreamer-base-1.0 gstreamer-video-1.0
GST_PLUGIN := $(B)/libgstdhpsf.so
GST_UNIT := $(B)/tests/test_gstreamer
GST_DIR := $(B)/ports/gstreamer
# the element and the core (its buffers go in through dhpsf_process_image): a
# pipeline links no capture, V4L2 or libcamera code
GST_OBJ := $(GST_DIR)/gstdhpsf.o $(GST_DIR)/gstdhpsfdepth.o
GST_HDRS := ports/gstreamer/gstdhpsfdepth.h include/dhpsf/dhpsf.h \
	include/dhpsf/pixfmt.h include/dhpsf/calib_blob.h include/dhpsf/threads.h

ifneq ($(GST),0)
ifeq ($(CROSS_COMPILE),)
GST_FOUND := $(shell $(or $(PKG_CONFIG),pkg-config) --exists $(GST_MODULES) gstreamer-check-1.0 2>/dev/null && echo 1)
endif
endif
ifeq ($(GST),1)
ifneq ($(GST_FOUND),1)
$(error GST=1 but pkg-config finds no GStreamer 1.x video + check libraries: sh scripts/deps.sh $(GST_PKGS))
endif
endif

.PHONY: gst deps-gst clean-gst gst-check-build

deps-gst:
	@sh scripts/deps.sh $(GST_PKGS) pkg-config python3-numpy python3-pil

# after the packages are in, a sub-make sees them (pkg-config is asked at parse time)
gst: deps-gst
	@$(MAKE) --no-print-directory GST=1 $(GST_PLUGIN) $(GST_UNIT)

ifeq ($(GST_FOUND),1)
GST_CFLAGS := $(shell pkg-config --cflags $(GST_MODULES))
GST_LIBS := $(shell pkg-config --libs $(GST_MODULES))
GST_CHECK_LIBS := $(shell pkg-config --libs gstreamer-check-1.0 $(GST_MODULES))

all: $(GST_PLUGIN)

$(GST_DIR)/%.o: ports/gstreamer/%.c $(GST_HDRS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -fPIC -fvisibility=hidden -std=gnu99 -Wall -Wextra -Werror $(GST_CFLAGS) -Iinclude \
		-Iports/gstreamer -c $< -o $@

# the pthread runner (mk/threads.mk, read after this file: spelled out here)
GST_THREADS_LIB := $(B)/libdhpsf_threads.a
$(GST_PLUGIN): $(GST_OBJ) $(GST_THREADS_LIB) $(LIB) ports/gstreamer/exports.map
	$(CC) -shared -o $@ $(GST_OBJ) $(GST_THREADS_LIB) $(LIB) -Wl,--version-script=ports/gstreamer/exports.map \
		-Wl,-z,defs $(GST_LIBS) -lpthread -lm

# links the element's objects directly (its GObject type is not exported by the plugin)
$(GST_UNIT): tests/ports/test_gstreamer.c $(GST_OBJ) $(GST_THREADS_LIB) $(LIB) $(GST_HDRS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=gnu99 -Wall -Wextra -Werror $(GST_CFLAGS) -Iinclude -Iports/gstreamer -o $@ \
		tests/ports/test_gstreamer.c $(GST_OBJ) $(GST_THREADS_LIB) $(LIB) $(GST_CHECK_LIBS) -lcmocka -lpthread -lm
endif

# make deps installs the packages (before the make that runs the tests reads
# the makefiles); the plugin and its test then build after everything else:
# the sub-make must not race the parent for the library
ifneq ($(GST),0)
DEPS_TARGETS += deps-gst
endif
check-run: gst-check-build
gst-check-build: all
	@if [ "$(GST)" != 0 ] && [ -z "$(CROSS_COMPILE)" ]; then $(MAKE) --no-print-directory gst; fi

clean: clean-gst
clean-gst:
	rm -rf $(GST_DIR) $(GST_PLUGIN) $(GST_UNIT)
