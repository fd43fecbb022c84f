"""Pick a specimen writer from an output file's suffix (``-o specimen.vtu``)."""

from __future__ import annotations

import importlib
import os
from pathlib import Path

from ..errors import OptionError

__all__ = ["WRITERS", "write_specimen", "supported_suffixes"]

#: suffix -> (module, function); every writer is ``fn(path, specimen, **options)`` and writes atomically
WRITERS: dict[str, tuple[str, str]] = {
    ".npz": ("textile_dsl.formats.npz", "save_specimen"),
    ".vtu": ("textile_dsl.formats.meshio_io", "write_vtu"),
    ".msh": ("textile_dsl.formats.meshio_io", "write_msh"),
    ".inp": ("textile_dsl.formats.abaqus", "write_inp"),
    ".vti": ("textile_dsl.formats.voxels", "write_vti"),
    ".npy": ("textile_dsl.formats.voxels", "write_npy"),
}


def supported_suffixes() -> list[str]:
    return sorted(WRITERS)


def write_specimen(path: str | os.PathLike, specimen, **options) -> None:
    """Write ``specimen`` in the format named by ``path``'s suffix."""
    suffix = Path(path).suffix.lower()
    if suffix not in WRITERS:
        raise OptionError(f"cannot write {str(path)!r}: unknown output suffix {suffix or '(none)'!r}; "
                          f"use one of {', '.join(supported_suffixes())}")
    module, func = WRITERS[suffix]
    getattr(importlib.import_module(module), func)(path, specimen, **options)
