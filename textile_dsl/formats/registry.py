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


def write_specimen(path: str | os.PathLike, specimen, **options):
    """Write ``specimen`` in the format named by ``path``'s suffix.

    Returns what the writer returns (the ``TowMesh`` of a mesh writer, the ``VoxelImage`` of a
    voxel writer, None for ``.npz``).
    """
    suffix = Path(path).suffix.lower()
    if suffix not in WRITERS:
        raise OptionError(f"cannot write {str(path)!r}: unknown output suffix {suffix or '(none)'!r}; "
                          f"use one of {', '.join(supported_suffixes())}")
    module, func = WRITERS[suffix]
    writer = getattr(importlib.import_module(module), func)
    try:
        return writer(path, specimen, **options)
    except TypeError as exc:  # an option the writer does not know: the user's error, not a bug
        if "unexpected keyword argument" not in str(exc):
            raise
        name = str(exc).rsplit("argument", 1)[-1].strip(" '\"")
        raise OptionError(f"the {suffix} writer has no option {name!r} (see docs/formats.md)") from None
