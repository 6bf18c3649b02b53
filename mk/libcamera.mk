# libcamera capture port (docs/libcamera.md).
#   ports/capture/libcamera/lc_core.c            bookkeeping in C, no libcamera: always built and tested
#   ports/capture/libcamera/libcamera_backend.cpp the C++17 glue: built when `pkg-config libcamera` finds it
#   build/libdhpsf_libcamera.a           both, for a C program (link it before libdhpsf_capture.a,
#                                        then $(LC_LDLIBS))
#   build/tests/test_libcamera           CMocka, the bookkeeping against a fake camera (no libcamera)
#   build/tests/libcamera_probe          the backend from C; tests/ports/test_libcamera_*.sh use it
# Variables: LIBCAMERA=auto (default: build the port when pkg-config finds libcamera),
# LIBCAMERA=0 (never), LIBCAMERA=1 (required: fail without it); CXX, CXXFLAGS, PKG_CONFIG.
#
# For ports/capture/capture.c's dispatch and the tools (see docs/libcamera.md, "Building in"):
#   LC_CAPTURE_CPPFLAGS  -DDHPSF_HAVE_LIBCAMERA when the port is built, else empty
#   LC_CAPTURE_OBJ       the port's objects, to add to libdhpsf_capture.a (empty without it)
#   LC_LDLIBS            libcamera's libraries and the C++ runtime (empty without it)

LIBCAMERA ?= auto
comma := ,
PKG_CONFIG ?= pkg-config
CXX := $(CROSS_COMPILE)$(if $(filter default,$(origin CXX)),g++,$(CXX))
CXXFLAGS ?= -O2 -g

ifneq ($(LIBCAMERA),0)
LC_VERSION := $(shell $(PKG_CONFIG) --modversion libcamera 2>/dev/null)
endif
# make check tests the port, so it installs libcamera-dev when pkg-config
# does not find it (as root; else deps.sh prints the apt-get line): the rule
# of an included makefile installs, and make reads the makefiles again,
# this time with the package (first pass only: MAKE_RESTARTS is then set).
ifneq ($(filter check test,$(MAKECMDGOALS)),)
ifeq ($(LC_VERSION)$(MAKE_RESTARTS),)
ifneq ($(LIBCAMERA),0)
LC_DEPS_MK := $(B)/.libcamera-deps.mk
-include $(LC_DEPS_MK)
.PHONY: lc-deps-force
lc-deps-force:
$(LC_DEPS_MK): lc-deps-force
	@sh scripts/deps.sh libcamera-dev pkg-config g++
	@mkdir -p $(@D) && echo '# written by mk/libcamera.mk after installing libcamera-dev' >$@
endif
endif
endif
ifeq ($(LIBCAMERA),1)
ifeq ($(LC_VERSION),)
$(error LIBCAMERA=1 but '$(PKG_CONFIG) libcamera' finds nothing: install libcamera-dev (sh scripts/deps.sh libcamera-dev))
endif
endif

LC_DIR := $(B)/ports/capture/libcamera
LC_CORE_OBJ := $(LC_DIR)/lc_core.o
LC_HDRS := ports/capture/libcamera/lc_core.h ports/capture/libcamera/dhpsf_libcamera.h include/dhpsf/capture.h \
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
# A libcamera outside the system's library directories (a custom prefix, the
# archive builds of check-libcamera-versions): programs find it at run time
# through an rpath. LC_RPATH= turns that off (e.g. for a sysroot's paths).
LC_LIBDIR := $(shell $(PKG_CONFIG) --variable=libdir libcamera)
LC_RPATH ?= $(if $(filter /usr/lib /usr/lib/% /lib /lib/%,$(LC_LIBDIR)),,$(LC_LIBDIR))
LC_LIBS += $(if $(LC_RPATH),-Wl$(comma)-rpath$(comma)$(LC_RPATH))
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
# (not on the pass that is about to install it for make check)
ifneq ($(LIBCAMERA),0)
ifeq ($(LC_DEPS_MK),)
$(info libcamera port skipped: '$(PKG_CONFIG) libcamera' finds nothing (install libcamera-dev: sh scripts/deps.sh libcamera-dev; LIBCAMERA=0 silences this))
endif
endif
endif

# Objects compiled with or without the port must follow a change of mind
# (LIBCAMERA=0, libcamera-dev installed or removed): a stamp names the choice.
LC_STAMP := $(B)/.libcamera-$(if $(LC_VERSION),$(LC_VERSION),off)
$(LC_STAMP):
	@mkdir -p $(@D)
	@rm -f $(B)/.libcamera-*
	@touch $@
$(B)/ports/capture/capture.o $(LC_DIR)/libcamera_backend.o: $(LC_STAMP)

.PHONY: deps-libcamera clean-libcamera

DEPS_TARGETS += deps-libcamera
deps-libcamera:
	@sh scripts/deps.sh libcamera-dev pkg-config g++

$(LC_CORE_OBJ): ports/capture/libcamera/lc_core.c $(LC_HDRS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PIC) $(STRICT) -D_DEFAULT_SOURCE -pthread -Iinclude -Iports/capture -c $< -o $@

$(LC_DIR)/libcamera_backend.o: ports/capture/libcamera/libcamera_backend.cpp $(LC_HDRS)
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) $(PIC) -std=c++17 -Wall -Wextra -Werror $(LC_VDEFS) $(LC_CFLAGS) -Iinclude -Iports/capture -c $< -o $@

$(LC_LIB): $(LC_CORE_OBJ) $(LC_GLUE_OBJ)
	@rm -f $@
	$(AR) rcs $@ $^

# The bookkeeping with the layer below it and the core: no dispatcher, no
# V4L2 back-end, no libcamera (the back-ends depend only downwards).
# (mk/v4l2.mk, read after this file, names the handle object: spelled out here.)
LC_HANDLE_OBJ := $(B)/ports/capture/capture_handle.o
# Own rule (an explicit rule: the generic one for tests/unit/ does not apply).
$(LC_UNIT): tests/ports/test_libcamera.c $(LC_CORE_OBJ) $(LC_HANDLE_OBJ) $(B)/tests/testutil.o $(LIB) \
		tests/support/testutil.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=gnu99 -Wall -Wextra -Werror -pthread -Iinclude -Iports/capture -Itests/support -o $@ \
		tests/ports/test_libcamera.c $(LC_CORE_OBJ) $(LC_HANDLE_OBJ) $(B)/tests/testutil.o $(LIB) -lcmocka -lm

# A plain C program on the backend: gcc links, the C++ runtime comes from LC_LDLIBS.
# (mk/v4l2.mk, read after this file, names the capture library: spelled out here.)
LC_CAPTURE_LIB := $(B)/libdhpsf_capture.a
$(LC_PROBE): tests/ports/libcamera_probe.c $(LC_LIB) $(LC_CAPTURE_LIB) $(LIB) $(LC_HDRS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -std=c99 -Wall -Wextra -Werror -D_DEFAULT_SOURCE -Iinclude -Iports/capture -o $@ $< \
		$(LC_LIB) $(LC_CAPTURE_LIB) $(LC_LIB) $(LIB) $(LC_LDLIBS) -lm

clean: clean-libcamera
clean-libcamera:
	rm -rf $(LC_DIR) $(LC_LIB) $(LC_UNIT) $(LC_PROBE)

# ------------------------------------------- other libcamera releases
# make check also builds and tests the port against libcamera releases built
# from the source archives in LC_ARCHIVE_DIR (the nearest shared/third-party/
# above the project root: ../shared/third-party/ for a checkout beside it,
# ../../shared/third-party/ for a git worktree one folder deeper, as in
# wt/NAME/), each built once into a cache by scripts/libcamera-build.sh:
# per release, the port, its unit test, the no-camera test and the virtual
# camera test, in $(B)/libcamera-VERSION. A missing archive is skipped with a
# message. LC_ARCHIVE_VERSIONS= skips them all (the Debian build is tested
# either way); DHPSF_LC_CACHE and DHPSF_LC_JOBS as in the script.
LC_ARCHIVE_DIR ?= $(firstword $(wildcard ../shared/third-party ../../shared/third-party ../../../shared/third-party) \
	../shared/third-party)
LC_ARCHIVE_VERSIONS ?= 0.7.2 0.5.2
LC_CHECK_TESTS := $(LC_UNIT) tests/ports/test_libcamera_nocamera.sh tests/ports/test_libcamera_virtual.sh \
	tests/ports/test_layers.sh

.PHONY: check-libcamera-versions check-libcamera-one
ifneq ($(LIBCAMERA),0)
check-run: check-libcamera-versions
endif
check-libcamera-versions: all
	@MAKE="$(MAKE)" B=$(B) sh scripts/check-libcamera-versions.sh "$(LC_ARCHIVE_DIR)" $(LC_ARCHIVE_VERSIONS)

# One release, in a sub-make with PKG_CONFIG_PATH at it (the script's call).
# The archive builds list the virtual test-pattern cameras; the no-camera
# test wants a machine without cameras, so no pipeline handler is matched
# ("none" names none); tests/ports/test_libcamera_virtual.sh asks for "virtual".
check-libcamera-one: $(LC_UNIT) $(LC_PROBE) $(B)/dhpsf-stream
	@LIBCAMERA_PIPELINES_MATCH_LIST=none B=$(B) RUN_SCRIPTS=0 sh tests/run.sh $(LC_CHECK_TESTS)
