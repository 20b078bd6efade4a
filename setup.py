"""Build of the compiled core: one C11 shared library, loaded by Python with ctypes and carried or
compiled by every FMU.

The core has no Python.h and no dependency beyond libm, so the same sources build the pythonfmu
FMUs' carried library and the native FMUs' binaries. setuptools only drives the compiler here: the
library is an "extension" by name (``uvms.plant._core``) so that ``pip install`` builds it, but it is
loaded with ctypes (``uvms.common.ccore``), never imported.
"""

from glob import glob

from setuptools import Extension, setup

CORE_DIRS = ["plant/core", "controller/core", "orchestration/cosim/core"]
CORE_SOURCES = sorted(path for folder in CORE_DIRS for path in glob(f"{folder}/*.c"))
CORE_FLAGS = ["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror"]

setup(ext_modules=[Extension("uvms.plant._core", sources=CORE_SOURCES, include_dirs=CORE_DIRS,
                             extra_compile_args=CORE_FLAGS, libraries=["m"])])
