"""Atomic file writes: a temporary file beside the target, then a rename.

A reader never sees a half-written file, and an error or Ctrl-C leaves
nothing behind.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import BinaryIO, Callable

from scarp.errors import ScarpError


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], None]) -> None:
    """Call ``write(stream)`` on a temporary file, then move it to ``path``.

    Args:
        path: the final file.
        write: writes the whole content to a binary stream.
    """
    target = Path(path)
    if not target.parent.is_dir():
        raise ScarpError(f"{path}: the folder {target.parent} does not exist")
    if target.is_dir():
        raise ScarpError(f"{path}: is a folder; give a file name")
    try:
        handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as error:
        raise ScarpError(f"{path}: cannot write there ({error.strerror})") from None
    try:
        with os.fdopen(handle, "wb") as stream:
            write(stream)
        # mkstemp creates the file 0600; give it the permissions open() would have.
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, target)
    except BaseException:
        os.unlink(temporary)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
