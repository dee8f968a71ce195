"""open3d, imported where the system has no libusb.

The open3d wheels for Linux link ``libusb-1.0.so.0``, which a fresh Debian
or Ubuntu does not have, so ``import open3d`` fails there. PyPI's
``libusb-package`` (a Linux dependency of scarp) ships the library; loading
it with ``RTLD_GLOBAL`` before open3d lets the dynamic linker resolve
open3d's reference to it. Every import of open3d in scarp goes through
:func:`import_open3d`.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
from types import ModuleType

from scarp.errors import ScarpError


def system_libusb() -> str | None:
    """The system's libusb-1.0 as the dynamic linker finds it, or None."""
    return ctypes.util.find_library("usb-1.0")


def packaged_libusb() -> str | None:
    """Path of the libusb that ``libusb-package`` ships, or None where it is not installed."""
    try:
        import libusb_package
    except ImportError:
        return None
    path = libusb_package.get_library_path()
    return None if path is None else str(path)


def preload_libusb() -> str | None:
    """Load the packaged libusb globally when the system has none; return the path loaded, or None."""
    if not sys.platform.startswith("linux") or system_libusb() is not None:
        return None
    path = packaged_libusb()
    if path is not None:
        ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
    return path


def import_open3d() -> ModuleType:
    """The ``open3d`` package; raises ScarpError with what is missing when it cannot load."""
    if "open3d" in sys.modules:
        return sys.modules["open3d"]
    preload_libusb()
    try:
        import open3d
    except ImportError as error:
        raise ScarpError(f"open3d cannot be imported ({error}); reinstall scarp with pip, which brings "
                         "libusb-package on Linux, or install the system's libusb-1.0") from None
    except OSError as error:
        raise ScarpError(f"open3d cannot load a shared library ({error})") from None
    return open3d
