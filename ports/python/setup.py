"""Installs the dhpsf module into the running Python (a venv, say), offline.

    python3 -m venv --system-site-packages venv      # sees Debian's numpy and setuptools
    venv/bin/pip install --no-build-isolation --no-index ports/python

The extension is the same C file `make python` compiles (dhpsfmodule.c),
linked against the static libdhpsf.a and libdhpsf_threads.a of the checkout
this file sits in: before building, it runs `make lib` at the top of that
checkout (never apt: `make lib` needs a C compiler and a KissFFT tree, see the
README). DHPSF_B=DIR uses another build directory (the Makefile's B), and
KISSFFT_DIR is passed on to make when set. Details: docs/python.md.
"""
import os
import re
import subprocess
import sys

import numpy
from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
B = os.environ.get("DHPSF_B", "build")
BUILD = B if os.path.isabs(B) else os.path.join(ROOT, B)


def version():
    """DHPSF_VERSION_* of the public header, the version's one source."""
    with open(os.path.join(ROOT, "include", "dhpsf", "dhpsf.h"), encoding="utf-8") as f:
        text = f.read()
    parts = [re.search(r"#define DHPSF_VERSION_%s (\d+)" % k, text).group(1) for k in ("MAJOR", "MINOR", "PATCH")]
    return ".".join(parts)


class build_with_core(build_ext):
    """build_ext after `make lib` has built (or found up to date) the static libraries."""

    def run(self):
        cmd = ["make", "--no-print-directory", "-C", ROOT, "B=" + B, "lib"]
        if os.environ.get("KISSFFT_DIR"):
            cmd.append("KISSFFT_DIR=" + os.environ["KISSFFT_DIR"])
        print("dhpsf: " + " ".join(cmd), file=sys.stderr)
        if subprocess.call(cmd) != 0:
            sys.exit("dhpsf: `%s` failed: the module links libdhpsf.a (see the README's Building)" % " ".join(cmd))
        super().run()


setup(
    name="dhpsf",
    version=version(),
    description="Single-shot depth and image restoration for a double-helix PSF camera",
    ext_modules=[
        Extension(
            "dhpsf",
            sources=["dhpsfmodule.c"],
            include_dirs=[os.path.join(ROOT, "include"), numpy.get_include()],
            define_macros=[],
            extra_compile_args=["-std=gnu11", "-fvisibility=hidden"],
            extra_objects=[os.path.join(BUILD, "libdhpsf_threads.a"), os.path.join(BUILD, "libdhpsf.a")],
            extra_link_args=["-Wl,--exclude-libs,ALL"],
            libraries=["pthread", "m"],
        )
    ],
    cmdclass={"build_ext": build_with_core},
)
