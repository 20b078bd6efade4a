"""The compiled core's ctypes loader, for the plant and controller code: uvms.common.ccore, which the
FMI engine (orchestration/cosim) loads without importing uvms.plant. One loader, one loaded library
per process."""

from uvms.common.ccore import ABI, LIBRARY_ENV, address, declare, lib, library_path

__all__ = ["ABI", "LIBRARY_ENV", "address", "declare", "lib", "library_path"]
