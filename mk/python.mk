# The Python module dhpsf (ports/python/, docs/python.md): a CPython extension
# over the public C API, NumPy arrays in and out.
#   make python      builds build/python/dhpsf.so (PYTHONPATH=build/python /usr/bin/python3 -c 'import dhpsf')
#   make check-python   builds it and the programs its tests compare with, runs tests/python/test_python.sh
#   pip install --no-build-isolation --no-index ports/python   into a venv (ports/python/setup.py)
# Debian's interpreter and NumPy (python3-dev, python3-numpy), never another
# python3 found first on PATH: PYTHON=... to choose one. The module links the
# static libdhpsf.a and libdhpsf_threads.a (PIC objects), so it needs no
# libdhpsf.so at run time; --exclude-libs keeps their symbols inside it: it
# exports PyInit_dhpsf only. `make lib` is untouched by this file: only
# `make python`, `make deps` and `make check` install packages.
# tests/python/test_python.sh (make check) runs pytest on tests/python/test_*.py.
PYTHON ?= /usr/bin/python3
PY_BUILD_PKGS := python3-dev python3-numpy python3-setuptools
PY_TEST_PKGS := python3-pytest python3-venv python3-pip
PY_DIR := $(B)/python
PY_MODULE := $(PY_DIR)/dhpsf.so
PY_OBJ := $(PY_DIR)/dhpsfmodule.o
PY_HDRS := include/dhpsf/dhpsf.h include/dhpsf/pixfmt.h include/dhpsf/threads.h include/dhpsf/calib_blob.h
# asked only when the module is compiled (recursive variables: `make lib` never runs Python)
PY_INCLUDES = -I$(shell $(PYTHON) -c 'import sysconfig; print(sysconfig.get_paths()["include"])') \
	-I$(shell $(PYTHON) -c 'import numpy; print(numpy.get_include())')
PY_CFLAGS := -std=gnu11 -fPIC -fvisibility=hidden -Wall -Wextra -Werror -Wno-missing-field-initializers

.PHONY: python python-build check-python deps-python deps-python-build clean-python

deps-python-build:
	@sh scripts/deps.sh $(PY_BUILD_PKGS)
deps-python: deps-python-build
	@sh scripts/deps.sh $(PY_TEST_PKGS)
DEPS_TARGETS += deps-python

# the packages and KissFFT first, then a sub-make builds (as `make gst` does)
python: deps-python-build kissfft-fetch
	@$(MAKE) --no-print-directory python-build

python-build: $(PY_MODULE)

# the module's tests alone: the module and the programs they compare it with
check-python: deps-python kissfft-fetch
	@$(MAKE) --no-print-directory python-build $(B)/dhpsf $(B)/dhpsf-sim $(B)/dhpsf-calib $(B)/dhpsf-caltool
	@B=$(B) sh tests/python/test_python.sh

$(PY_OBJ): ports/python/dhpsfmodule.c $(PY_HDRS) mk/python.mk
	@mkdir -p $(@D)
	@echo "  CC      $<"
	@$(CC) $(CFLAGS) $(PY_CFLAGS) $(PY_INCLUDES) -Iinclude -c $< -o $@

# the pthread runner (mk/threads.mk, read after this file: spelled out here)
$(PY_MODULE): $(PY_OBJ) $(LIB) $(B)/libdhpsf_threads.a
	$(CC) $(CFLAGS) $(LDFLAGS) -shared -o $@ $(PY_OBJ) $(B)/libdhpsf_threads.a $(LIB) -Wl,--exclude-libs,ALL \
		-lpthread -lm

# the host's interpreter: not for a cross build
ifeq ($(CROSS_COMPILE),)
EXTRA_CHECK_DEPS += $(PY_MODULE)
endif

clean: clean-python
clean-python:
	rm -rf $(PY_DIR) build/python-setup
