"""Small shared helpers: random generators, atomic file writes, resource lookup."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np

__all__ = ["as_rng", "atomic_path", "resource_dir", "RngLike"]

RngLike = "np.random.Generator | int | None"


def as_rng(rng: np.random.Generator | int | np.random.SeedSequence | None) -> np.random.Generator:
    """Return a ``numpy.random.Generator`` (scikit-image convention).

    ``None`` gives fresh OS entropy, an ``int`` or ``SeedSequence`` seeds a PCG64
    generator, and a ``Generator`` is returned as is.
    """
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(rng)


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    The destination is replaced only once the new file is complete; on any
    exception the temporary file is removed and ``path`` is left untouched.
    ``suffix`` defaults to the destination's suffix (some writers pick the
    format from it).
    """
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    sfx = dest.suffix if suffix is None else suffix
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=f".tmp{sfx}", dir=dest.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp creates 0600 files; give the result the permissions a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)
        os.replace(tmp_path, dest)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def resource_dir(name: str) -> Path:
    """Directory of packaged data: ``grammar`` or ``architectures``.

    In a wheel they are installed as ``textile_dsl/_data/<name>``; in a source
    checkout (editable install) they are the top-level folders of the repository.
    """
    here = Path(__file__).resolve().parent
    packaged = here / "_data" / name
    if packaged.is_dir():
        return packaged
    checkout = here.parent / name
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(f"textile-dsl data folder {name!r} is missing from the installation")
