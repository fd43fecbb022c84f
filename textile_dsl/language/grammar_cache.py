"""A per-user on-disk cache of the built lark parser, of files' syntax trees and of their validated models (issue 13).

The parser: a process loads it instead of building it.

Building the LALR tables from ``textile.lark`` costs 0.2-0.5 s of CPU in every process
(more when ``interegular`` is installed: lark then checks every pair of terminals for
collisions); loading the serialized parser costs about 10 ms.  The cache file is named
by a SHA-256 of the grammar text, the lark options, the lark version and the Python
version, so an edited grammar or an upgraded lark never loads a stale parser.

The cache is an optimisation only: any failure (no home directory, a read-only or
foreign directory, a corrupt or truncated file, a concurrent writer) falls back
silently to building the parser.  Because a cache file is unpickled, it is only read
from a directory that the current user owns and that nobody else can write to, and
only if the file itself is owned by the user; it is written to a temporary name and
renamed into place, so concurrent processes never see a partial file.

Syntax trees (:func:`cached_syntax`): parsing a file with lark (20 kB of the bundled angle
interlock: 3 500 tokens, 10 000 reductions) costs more than every other step of a unit cell's
start-up but numpy's import, and a user runs the same file again and again (seeds, cell counts,
outputs).  So the syntax tree of a file that parsed is stored, pickled, under a SHA-256 of the file
name, its text, and the text of everything that shapes the tree (the grammar, the syntax nodes'
and the tree builder's modules, lark's version); a later process that reads the same text unpickles
the tree instead of importing lark and parsing.  Only trees of files that parsed are stored (a
syntax error is raised afresh each time, with its message), before any semantic check has touched
them; at most :data:`MAX_SYNTAX_ENTRIES` are kept, the oldest removed first.

Architectures (:func:`cached_architecture`): the validated model of a file that loaded, pickled,
under a SHA-256 of the file's resolved path and name, its text, the syntax tree's sources and the
source of every module that can shape the model (all of ``textile_dsl/language``, and ``errors``,
``geometry``, ``_util``, ``_version``), pydantic's, numpy's and Python's versions.  A later process
that loads the same file unpickles the model: it imports neither the validation nor lark, and
neither parses nor checks (issue 13).  Only a file that loaded without errors and without reading
another file (a ``ply ... use`` of a file or bundled name) is stored, so that the key holds all
that the model depends on; at most :data:`MAX_SYNTAX_ENTRIES` models are kept, as for the trees.

The directory is ``$TEXTILE_DSL_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/textile-dsl``,
else ``~/.cache/textile-dsl``; ``TEXTILE_DSL_CACHE_DIR=`` (empty) turns the cache off.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

__all__ = [
    "cache_dir",
    "cache_key",
    "cached_lark",
    "syntax_key",
    "cached_syntax",
    "architecture_key",
    "cached_architecture",
    "MAX_SYNTAX_ENTRIES",
]

#: bumped when the layout of the cache file changes
_FORMAT = "1"
#: the most syntax trees kept in the cache directory (ours: at most about 12 MB at the bundled files' size)
MAX_SYNTAX_ENTRIES = 64

T = TypeVar("T")


def cache_dir() -> Path | None:
    """The per-user cache directory (not created here), or None when the cache is turned off.

    Examples
    --------
    >>> import os
    >>> old = os.environ.get("TEXTILE_DSL_CACHE_DIR")
    >>> os.environ["TEXTILE_DSL_CACHE_DIR"] = ""
    >>> cache_dir() is None
    True
    >>> os.environ["TEXTILE_DSL_CACHE_DIR"] = "/some/where"
    >>> str(cache_dir())
    '/some/where'
    >>> _ = os.environ.pop("TEXTILE_DSL_CACHE_DIR") if old is None else os.environ.update(TEXTILE_DSL_CACHE_DIR=old)
    """
    explicit = os.environ.get("TEXTILE_DSL_CACHE_DIR")
    if explicit is not None:
        return Path(explicit) if explicit else None
    base = os.environ.get("XDG_CACHE_HOME")
    if base and os.path.isabs(base):
        return Path(base) / "textile-dsl"
    try:
        return Path.home() / ".cache" / "textile-dsl"
    except (RuntimeError, KeyError, OSError):  # no home directory
        return None


def cache_key(grammar: str, options: dict[str, Any]) -> str:
    """Hex SHA-256 of everything the built parser depends on.

    Examples
    --------
    >>> a = cache_key("start: A\\nA: 'a'", {"parser": "lalr"})
    >>> a == cache_key("start: A\\nA: 'a'", {"parser": "lalr"}), a == cache_key("start: A\\nA: 'b'", {"parser": "lalr"})
    (True, False)
    """
    import lark

    text = "\0".join(
        [
            _FORMAT,
            grammar,
            repr(sorted(options.items())),
            lark.__version__,
            "{}.{}".format(*sys.version_info[:2]),
        ]
    )
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _private_dir(path: Path, *, create: bool) -> bool:
    """True when ``path`` is a directory of ours that nobody else can write to (created if asked)."""
    try:
        if create:
            path.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = path.stat()
    except OSError:
        return False
    if not stat.S_ISDIR(st.st_mode):
        return False
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return False
    return not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def _load(path: Path, read: Callable[[Any], Any] | None = None):
    """``read(f)`` of the file at ``path`` (lark's ``Lark.load`` by default) when the file is the
    user's own and nobody else can write to it, else None; None for a missing or unreadable file."""
    try:
        with open(path, "rb") as f:
            st = os.fstat(f.fileno())
            if hasattr(os, "getuid") and st.st_uid != os.getuid():
                return None
            if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
                return None
            if read is None:
                from lark import Lark

                return Lark.load(f)
            return read(f)
    except FileNotFoundError:
        return None
    except Exception:  # a corrupt or foreign file: build afresh (and overwrite it)
        return None


def _save(parser, directory: Path, path: Path, write: Callable[[Any, Any], None] | None = None) -> None:
    """Write ``parser`` with ``write(parser, f)`` (lark's ``save`` by default) to a temporary file
    of ``directory`` and rename it to ``path``; any failure leaves no file behind."""
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".grammar-", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            if write is None:
                parser.save(f)
            else:
                write(parser, f)
        os.replace(tmp, path)
        tmp = None
    except Exception:  # read-only, full or vanished directory: the cache is optional
        pass
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def cached_lark(grammar: str, **options: Any):
    """``lark.Lark(grammar, **options)``, loaded from the per-user cache when it holds this parser.

    The options must be plain values (no transformer or callbacks), as they are part of the key.

    Notes
    -----
    O(size of the grammar): a hash, and one file read (or a build and one file write).

    Examples
    --------
    >>> p = cached_lark('start: A+\\nA: "a"', parser="lalr", lexer="basic")
    >>> len(p.parse("aa").children)
    2
    """
    from lark import Lark

    directory = cache_dir()
    path = None
    if directory is not None and _private_dir(directory, create=False):
        path = directory / f"grammar-{cache_key(grammar, options)[:32]}.lark.pickle"
        parser = _load(path)
        if parser is not None:
            return parser
    parser = Lark(grammar, **options)
    if directory is not None and _private_dir(directory, create=True):
        if path is None:
            path = directory / f"grammar-{cache_key(grammar, options)[:32]}.lark.pickle"
        _save(parser, directory, path)
    return parser


def syntax_key(text: str, filename: str, sources: Iterable[Path]) -> str | None:
    """Hex SHA-256 of everything a file's syntax tree depends on, or None when a source is unreadable.

    ``sources`` are the files whose text shapes the tree (grammar, node classes, tree builder);
    lark's version is part of the key too, read from its package without importing it.

    Examples
    --------
    >>> from pathlib import Path
    >>> src = [Path(__file__)]
    >>> a = syntax_key("textile t {}", "t.tex", src)
    >>> a == syntax_key("textile t {}", "t.tex", src), a == syntax_key("textile u {}", "t.tex", src)
    (True, False)
    >>> a == syntax_key("textile t {}", "u.tex", src)
    False
    """
    import importlib.util

    h = hashlib.sha256()
    for part in (_FORMAT, "syntax", "{}.{}".format(*sys.version_info[:2]), filename, text):
        h.update(part.encode("utf-8", "surrogatepass") + b"\0")
    try:
        spec = importlib.util.find_spec("lark")
        origin = spec.origin if spec is not None else None
        for p in [*sources, *([Path(origin)] if origin else [])]:  # lark's __init__ holds its version
            h.update(Path(p).read_bytes() + b"\0")
    except (OSError, ValueError, ImportError):  # no source to key on (a frozen build): do not cache
        return None
    return h.hexdigest()


def _prune(directory: Path, keep: int, prefix: str = "syntax") -> None:
    """Remove the oldest entries ``<prefix>-*.pickle`` of ``directory`` beyond ``keep`` (errors ignored)."""
    try:
        entries = [(e.stat().st_mtime_ns, e) for e in directory.glob(f"{prefix}-*.pickle")]
    except OSError:
        return
    if len(entries) <= keep:
        return
    entries.sort(key=lambda t: (t[0], t[1].name))
    for _, e in entries[: len(entries) - keep]:
        try:
            e.unlink()
        except OSError:
            pass


def cached_syntax(text: str, filename: str, parse: Callable[[str, str], T], sources: Iterable[Path]) -> T:
    """``parse(text, filename)``, unpickled from the per-user cache when an earlier process parsed it.

    A tree is stored only when ``parse`` returns (its exceptions propagate unchanged), and before
    the caller sees it, so the cache holds what ``parse`` made and a caller may modify the tree it
    gets.  The entry holds its own full key, so that a truncated file name never yields another
    file's tree.

    Notes
    -----
    O(length of the text and the sources): a hash, and one file read (or a parse and one write).

    Examples
    --------
    >>> import os, tempfile
    >>> from pathlib import Path
    >>> old = os.environ.get("TEXTILE_DSL_CACHE_DIR")
    >>> os.environ["TEXTILE_DSL_CACHE_DIR"] = d = tempfile.mkdtemp()
    >>> calls = []
    >>> def parse(text, name):
    ...     calls.append(name)
    ...     return text.split()
    >>> src = [Path(__file__)]
    >>> cached_syntax("a b", "f.tex", parse, src), cached_syntax("a b", "f.tex", parse, src), calls
    (['a', 'b'], ['a', 'b'], ['f.tex'])
    >>> _ = os.environ.pop("TEXTILE_DSL_CACHE_DIR") if old is None else os.environ.update(TEXTILE_DSL_CACHE_DIR=old)
    """
    directory = cache_dir()
    key = syntax_key(text, filename, sources) if directory is not None else None
    if directory is None or key is None:
        return parse(text, filename)
    path = directory / f"syntax-{key[:32]}.pickle"
    if _private_dir(directory, create=False):
        entry = _load(path, pickle.load)
        if isinstance(entry, tuple) and len(entry) == 2 and entry[0] == key:
            return entry[1]
    tree = parse(text, filename)
    if _private_dir(directory, create=True):
        _save(
            (key, tree), directory, path, lambda obj, f: pickle.dump(obj, f, protocol=pickle.HIGHEST_PROTOCOL)
        )
        _prune(directory, MAX_SYNTAX_ENTRIES)
    return tree


def architecture_key(text: str, filename: str, path: str, sources: Iterable[Path]) -> str | None:
    """Hex SHA-256 of everything the validated model of a file depends on, or None when a source is
    unreadable: the syntax tree's key (:func:`syntax_key` of ``sources``), the file's resolved
    ``path``, the source of every module that can shape the model and the versions of pydantic and
    numpy (whose objects the pickle holds).

    Examples
    --------
    >>> from pathlib import Path
    >>> src = [Path(__file__)]
    >>> a = architecture_key("textile t {}", "t.tex", "/d/t.tex", src)
    >>> a == architecture_key("textile t {}", "t.tex", "/d/t.tex", src), a == architecture_key("textile t {}", "t.tex", "/e/t.tex", src)
    (True, False)
    """
    import numpy
    import pydantic

    tree = syntax_key(text, filename, sources)
    if tree is None:
        return None
    h = hashlib.sha256()
    for part in (_FORMAT, "architecture", tree, path, pydantic.VERSION, numpy.__version__):
        h.update(part.encode("utf-8", "surrogatepass") + b"\0")
    package = Path(__file__).resolve().parent.parent
    modules = sorted((package / "language").rglob("*.py"))
    modules += [package / f"{m}.py" for m in ("errors", "geometry", "_util", "_version")]
    try:
        for p in modules:
            h.update(str(p.relative_to(package)).encode("utf-8") + b"\0" + p.read_bytes() + b"\0")
    except (OSError, ValueError):  # no source to key on (a frozen build): do not cache
        return None
    return h.hexdigest()


def cached_architecture(
    text: str, filename: str, path: str, build: Callable[[], tuple[T, bool]], sources: Iterable[Path]
) -> T:
    """``build()[0]``, unpickled from the per-user cache when an earlier process built it.

    ``build`` returns the model and whether it may be stored (False when it read other files); its
    exceptions propagate unchanged and nothing is stored then.  The model is stored before the
    caller sees it; every hit unpickles a fresh copy, so a caller may modify what it gets.

    Notes
    -----
    O(length of the text and of the sources): a hash and one file read (or a build and a write).

    Examples
    --------
    >>> import os, tempfile
    >>> from pathlib import Path
    >>> old = os.environ.get("TEXTILE_DSL_CACHE_DIR")
    >>> os.environ["TEXTILE_DSL_CACHE_DIR"] = d = tempfile.mkdtemp()
    >>> calls = []
    >>> def build():
    ...     calls.append(1)
    ...     return ["model"], True
    >>> src = [Path(__file__)]
    >>> cached_architecture("a", "f.tex", "/f.tex", build, src), cached_architecture("a", "f.tex", "/f.tex", build, src), calls
    (['model'], ['model'], [1])
    >>> _ = os.environ.pop("TEXTILE_DSL_CACHE_DIR") if old is None else os.environ.update(TEXTILE_DSL_CACHE_DIR=old)
    """
    directory = cache_dir()
    key = architecture_key(text, filename, path, sources) if directory is not None else None
    if directory is None or key is None:
        return build()[0]
    entry_path = directory / f"architecture-{key[:32]}.pickle"
    if _private_dir(directory, create=False):
        entry = _load(entry_path, pickle.load)
        if isinstance(entry, tuple) and len(entry) == 2 and entry[0] == key:
            return entry[1]
    model, storable = build()
    if storable and _private_dir(directory, create=True):
        _save(
            (key, model),
            directory,
            entry_path,
            lambda obj, f: pickle.dump(obj, f, protocol=pickle.HIGHEST_PROTOCOL),
        )
        _prune(directory, MAX_SYNTAX_ENTRIES, "architecture")
    return model
