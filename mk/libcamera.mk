# libcamera capture port (docs/libcamera.md).
#   ports/libcamera/lc_core.c            bookkeeping in C, no libcamera: always built and tested
#   ports/libcamera/libcamera_backend.cpp the C++17 glue: built when `pkg-config libcamera` finds it
#   build/libdhpsf_libcamera.a           both, for a C program (link it before libdhpsf_capture.a,
#                                        then $(LC_LDLIBS))
#   build/tests/test_libcamera           CMocka, the bookkeeping against a fake camera (no libcamera)
#   build/tests/libcamera_probe          the backend from C; tests/ports/test_libcamera_*.sh use it
# Variables: LIBCAMERA=auto (default: build the port when pkg-config finds libcamera),
# LIBCAMERA=0 (never), LIBCAMERA=1 (required: fail without it); CXX, CXXFLAGS, PKG_CONFIG.
#
# For ports/capture.c's dispatch and the tools (see docs/libcamera.md, "Building in"):
#   LC_CAPTURE_CPPFLAGS  -DDHPSF_HAVE_LIBCAMERA when the port is built, else empty
#   LC_CAPTURE_OBJ       the port's objects, to add to libdhpsf_capture.a (empty without it)
#   LC_LDLIBS            libcamera's libraries and the C++ runtime (empty without it)

LIBCAMERA ?= auto
PKG_CONFIG ?= pkg-config
CXX := $(CROSS_COMPILE)$(if $(filter default,$(origin CXX)),g++,$(CXX))
CXXFLAGS ?= -O2 -g

ifneq ($(LIBCAMERA),0)
LC_VERSION := $(shell $(PKG_CONFIG) --modversion libcamera 2>/dev/null)
endif
ifeq ($(LIBCAMERA),1)
ifeq ($(LC_VERSION),)
$(error LIBCAMERA=1 but '$(PKG_CONFIG) libcamera' finds nothing: install libcamera-dev (sh scripts/deps.sh libcamera-dev))
endif
endif

LC_DIR := $(B)/ports/libcamera
LC_CORE_OBJ := $(LC_DIR)/lc_core.o
LC_HDRS := ports/libcamera/lc_core.h ports/libcamera/dhpsf_libcamera.h include/dhpsf/capture.h \
	include/dhpsf/pixfmt.h include/dhpsf/dhpsf.h
LC_UNIT := $(B)/tests/test_libcamera
LC_PROBE := $(B)/tests/libcamera_probe
LC_LIB := $(B)/libdhpsf_libcamera.a

EXTRA_TESTS += $(LC_UNIT)

ifneq ($(LC_VERSION),)
# "0.0.3" -> major 0, minor 0, patch 3, for a libcamera without version.h
LC_VWORDS := $(subst ., ,$(LC_VERSION))
LC_VDEFS := -DDHPSF_LC_MAJOR=$(or $(word 1,$(LC_VWORDS)),0) -DDHPSF_LC_MINOR=$(or $(word 2,$(LC_VWORDS)),0) \
	-DDHPSF_LC_PATCH=$(or $(firstword $(subst +, ,$(subst -, ,$(word 3,$(LC_VWORDS))))),0)
LC_CFLAGS := $(shell $(PKG_CONFIG) --cflags libcamera)
LC_LIBS := $(shell $(PKG_CONFIG) --libs libcamera)
LC_GLUE_OBJ := $(LC_DIR)/libcamera_backend.o
LC_CAPTURE_CPPFLAGS := -DDHPSF_HAVE_LIBCAMERA
LC_CAPTURE_OBJ := $(LC_CORE_OBJ) $(LC_GLUE_OBJ)
LC_LDLIBS := $(LC_LIBS) -lstdc++ -lpthread
export DHPSF_LIBCAMERA_PORT := 1
EXTRA_CHECK_DEPS += $(LC_PROBE)
all: $(LC_LIB)
else
LC_CAPTURE_CPPFLAGS :=
LC_CAPTURE_OBJ :=
LC_LDLIBS :=
export DHPSF_LIBCAMERA_PORT := 0
ifneq ($(LIBCAMERA),0)
$(info libcamera port skipped: '$(PKG_CONFIG) libcamera' finds nothing (install libcamera-dev: sh scripts/deps.sh libcamera-dev; LIBCAMERA=0 silences this))
endif
endif

# Objects compiled with or without the port must follow a change of mind
# (LIBCAMERA=0, libcamera-dev installed or removed): a stamp names the choice.
LC_STAMP := $(B)/.libcamera-$(if $(LC_VERSION),$(LC_VERSION),off)
$(LC_STAMP):
	@mkdir -p $(@D)
	@rm -f $(B)/.libcamera-*
	@touch $@
$(B)/ports/capture.o: $(LC_STAMP)

.PHONY: deps-libcamera clean-libcamera

deps-libcamera:
	@sh scripts/deps.sh libcamera-dev pkg-config g++

$(LC_CORE_OBJ): ports/libcamera/lc_core.c $(LC_HDRS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PIC) $(STRICT) -D_DEFAULT_SOURCE -pthread -Iinclude -Iports -c $< -o $@

$(LC_DIR)/libcamera_backend.o: ports/libcamera/libcamera_backend.cpp $(LC_HDRS)
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) $(PIC) -std=c++17 -Wall -Wextra -Werror $(LC_VDEFS) $(LC_CFLAGS) -Iinclude -Iports -c $< -o $@

$(LC_LIB): $(LC_CORE_OBJ) $(LC_GLUE_OBJ)
	@rm -f $@
	$(AR) rcs $@ $^

# The unit test takes ports/capture.c compiled without the libcamera
# dispatch, so that it never needs libcamera, whatever the tree's build does.
$(B)/tests/lc_capture.o: ports/capture.c $(LC_HDRS) | deps-v4l2
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(STRICT) -D_DEFAULT_SOURCE -Iinclude -Iports -c $< -o $@

# Own rule (an explicit rule: the generic one for tests/unit/ does not apply).
$(LC_UNIT): tests/ports/test_libcamera.c $(LC_CORE_OBJ) $(B)/tests/lc_capture.o $(B)/ports/v4l2/v4l2.o \
		$(B)/tests/testutil.o $(LIB) tests/support/testutil.h | deps-test
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=gnu99 -Wall -Wextra -Werror -pthread -Iinclude -Iports -Itests/support -o $@ \
		tests/ports/test_libcamera.c $(LC_CORE_OBJ) $(B)/tests/lc_capture.o $(B)/ports/v4l2/v4l2.o \
		$(B)/tests/testutil.o $(LIB) -lcmocka -lm

# A plain C program on the backend: gcc links, the C++ runtime comes from LC_LDLIBS.
# (mk/v4l2.mk, read after this file, names the capture library: spelled out here.)
LC_CAPTURE_LIB := $(B)/libdhpsf_capture.a
$(LC_PROBE): tests/ports/libcamera_probe.c $(LC_LIB) $(LC_CAPTURE_LIB) $(LIB) $(LC_HDRS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=c99 -Wall -Wextra -Werror -D_DEFAULT_SOURCE -Iinclude -Iports -o $@ $< \
		$(LC_LIB) $(LC_CAPTURE_LIB) $(LC_LIB) $(LIB) $(LC_LDLIBS) -lm

clean: clean-libcamera
clean-libcamera:
	rm -rf $(LC_DIR) $(LC_LIB) $(LC_UNIT) $(LC_PROBE) $(B)/tests/lc_capture.o
