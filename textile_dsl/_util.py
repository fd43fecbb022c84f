"""Small shared helpers: random generators, atomic file writes, resource lookup, ``NXxNY`` pairs."""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from textile_dsl.errors import OptionError

__all__ = [
    "as_rng",
    "atomic_path",
    "resource_dir",
    "bundled_architecture",
    "bundled_names",
    "parse_pair",
    "RngLike",
    "segment_ids",
    "segment_offsets",
    "distinct_rows",
]

#: What every random function of the library accepts as ``rng`` (scikit-image convention).
RngLike = np.random.Generator | int | np.random.SeedSequence | None


def as_rng(rng: RngLike) -> np.random.Generator:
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
    # O_EXCL on a random name, mode 0o666: the file gets the permissions a plain open() would
    # (the process umask applies), without reading or changing the umask
    while True:
        # os.urandom(6).hex() is secrets.token_hex(6), without importing secrets (~3 ms; issue 13)
        tmp_path = dest.parent / f".{dest.name}.{os.urandom(6).hex()}.tmp{sfx}"
        try:
            os.close(os.open(tmp_path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
            break
        except FileExistsError:  # pragma: no cover - 48 random bits
            continue
    try:
        yield tmp_path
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


def bundled_names() -> list[str]:
    """Names of the bundled architectures (``architectures/*.tex``), sorted."""
    return sorted(p.stem for p in resource_dir("architectures").glob("*.tex"))


def bundled_architecture(name: str) -> Path | None:
    """The bundled ``.tex`` file called ``name`` (with or without ``.tex``), or ``None``."""
    stem = name[:-4] if name.endswith(".tex") else name
    if not stem or "/" in stem or "\\" in stem:
        return None
    candidate = resource_dir("architectures") / f"{stem}.tex"
    return candidate if candidate.is_file() else None


def segment_ids(counts: np.ndarray) -> np.ndarray:
    """Owner of each element of concatenated segments: ``[0]*c0 + [1]*c1 + ...``.

    Notes
    -----
    O(sum(counts)).

    Examples
    --------
    >>> segment_ids(np.array([2, 0, 3])).tolist()
    [0, 0, 2, 2, 2]
    """
    counts = np.asarray(counts)
    return np.repeat(np.arange(len(counts)), counts)


def segment_offsets(counts: np.ndarray) -> np.ndarray:
    """Position of each element within its segment: ``[0..c0-1] + [0..c1-1] + ...``.

    Notes
    -----
    O(sum(counts)).

    Examples
    --------
    >>> segment_offsets(np.array([2, 0, 3])).tolist()
    [0, 1, 0, 1, 2]
    """
    counts = np.asarray(counts)
    return np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)


def distinct_rows(cols: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of the table whose columns are ``cols``: ``(rep, inverse)``, the index of
    one row of each and, for every row, the position of its own in ``rep``.

    Rows are equal when their float64 numbers are equal bit for bit (-0.0 is not 0.0, a NaN equals
    only the same NaN), so a function of a row's numbers alone gives, for every row,
    ``f(rows[rep])[inverse]`` exactly.

    Notes
    -----
    O(rows log rows): one lexicographic sort.

    Examples
    --------
    >>> rep, inverse = distinct_rows((np.array([1.0, 2.0, 1.0, -0.0, 0.0]), np.array([5.0, 5.0, 5.0, 5.0, 5.0])))
    >>> rep.tolist(), inverse.tolist()
    ([3, 4, 0, 1], [2, 3, 2, 0, 1])
    """
    n = len(cols[0]) if len(cols) else 0
    if n == 0:
        z = np.zeros(0, np.intp)
        return z, z
    bits = [np.ascontiguousarray(c, dtype=np.float64).view(np.int64) for c in cols]
    order = np.lexsort(bits[::-1])
    first = np.zeros(n, bool)
    first[0] = True
    for b in bits:
        sb = b[order]
        first[1:] |= sb[1:] != sb[:-1]
    inverse = np.empty(n, np.intp)
    inverse[order] = np.cumsum(first) - 1
    return order[first], inverse


_PAIR = re.compile(r"^\s*([0-9]*\.?[0-9]+)\s*[xX\u00d7]\s*([0-9]*\.?[0-9]+)\s*$")


def parse_pair(text: str, what: str, integer: bool = False) -> tuple:
    """Parse ``"2x1"`` (or ``2.5x1``) into a pair of positive numbers.

    ``what`` names the value in the error (the CLI passes its option, the library its parameter).

    Examples
    --------
    >>> parse_pair("3x2", "cells"), parse_pair("2.5 x 1", "size")
    ((3.0, 2.0), (2.5, 1.0))
    """
    m = _PAIR.match(text or "")
    if not m:
        raise OptionError(f"{what} must look like NXxNY (for example 2x1), not {text!r}")
    a, b = float(m.group(1)), float(m.group(2))
    if a <= 0 or b <= 0:
        raise OptionError(f"{what} must be positive, not {text!r}")
    if integer:
        if a != int(a) or b != int(b):
            raise OptionError(f"{what} must be whole numbers, not {text!r}")
        return int(a), int(b)
    return a, b
