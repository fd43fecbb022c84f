"""``topology.npz`` and ``specimen.npz`` (keys documented in ``docs/formats.md``).

Both files are plain ``numpy.savez`` zip archives, written atomically, and loadable
with ``numpy.load(path)`` alone.  ``topology.npz`` is deflate-compressed (it is small);
``specimen.npz`` is stored uncompressed unless ``compress="deflate"`` is asked for:
deflate halves a panel's file but costs more CPU than generating it (the records' floats
hardly compress; figures in docs/performance.md).  Bytes are reproducible: the same
topology/specimen gives the same file (zip timestamps are fixed by numpy).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from textile_dsl._util import atomic_path
from textile_dsl.errors import FormatError, OptionError
from textile_dsl.generator.specimen import Occupancy, Specimen
from textile_dsl.topology.topology import TOPOLOGY_KEYS, Topology

__all__ = [
    "topology_arrays",
    "specimen_arrays",
    "save_topology",
    "save_specimen",
    "load_arrays",
    "load_specimen",
    "SPECIMEN_KEYS",
    "COMPRESSIONS",
]

#: the ``compress`` choices of :func:`save_specimen`: zip entries stored, or deflated (zlib level 6,
#: as ``numpy.savez_compressed``); both are read by ``numpy.load``
COMPRESSIONS = ("none", "deflate")

SPECIMEN_KEYS = TOPOLOGY_KEYS + ("x", "y", "occ_tow", "occ_i", "occ_j", "occ_zlo", "occ_zhi", "seed")


def topology_arrays(topo: Topology) -> dict[str, np.ndarray]:
    arrays = topo.to_arrays()
    arch = topo.architecture
    arrays["cells"] = np.asarray(topo.cells, dtype=np.float64)
    arrays["size"] = np.asarray(topo.size, dtype=np.float64)
    arrays["tow_index"] = np.asarray(topo.tow_index, dtype=np.int64)
    arrays["tow_phase"] = np.asarray(topo.tow_phase, dtype=np.float64)
    arrays["tow_normal"] = np.asarray(topo.tow_normal, dtype=np.float64)
    arrays["architecture_name"] = np.asarray(arch.name)
    arrays["architecture_source"] = np.asarray(arch.source_text or "")
    return arrays


def specimen_arrays(spec: Specimen) -> dict[str, np.ndarray]:
    arrays = topology_arrays(spec.topology)
    arrays["x"] = np.asarray(spec.x, dtype=np.float64)
    arrays["y"] = np.asarray(spec.y, dtype=np.float64)
    arrays.update(spec.occ.arrays())
    arrays["seed"] = np.asarray(-1 if spec.seed is None else spec.seed, dtype=np.int64)
    arrays["procedure"] = np.asarray(spec.procedure)
    if spec.periodic:  # written only for periodic-deviation specimens (other files keep their bytes)
        arrays["periodic"] = np.asarray(True)
    arrays["contacts"] = np.asarray(spec.contacts, dtype=np.int32).reshape(-1, 5)
    if spec.trial is not None:
        arrays.update(spec.trial.arrays(prefix="trial_"))
    return arrays


def _compression(compress: str | bool) -> str:
    if compress is True or compress is False:  # -O compress=true / false
        return "deflate" if compress else "none"
    if compress not in COMPRESSIONS:
        raise OptionError(f"compress must be one of {', '.join(COMPRESSIONS)}, not {compress!r}")
    return compress


def _write_stored(fh, arrays: dict[str, np.ndarray]) -> None:
    """``numpy.savez(fh, **arrays)``, byte for byte, with each array's data written from its memory.

    ``numpy.savez`` copies every array through ``tobytes`` in 16 MB pieces before the zip entry
    computes its CRC and writes it; here the same zip entries (zip64 forced, numpy's fixed
    timestamps, version 1.0 ``.npy`` headers) get the array's own buffer, which the zip module
    checksums and writes without a copy.  Arrays that numpy would not write as one C-ordered
    block (strings, objects, Fortran order, a header too long for version 1.0) go through
    ``numpy.lib.format.write_array`` itself.
    """
    import zipfile

    from numpy.lib import format as npformat

    with zipfile.ZipFile(fh, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
        for key, value in arrays.items():
            val = np.asanyarray(value)
            with zf.open(key + ".npy", "w", force_zip64=True) as fid:
                if val.dtype.kind in "biuf" and val.flags.c_contiguous and val.size:
                    try:
                        npformat.write_array_header_1_0(fid, npformat.header_data_from_array_1_0(val))
                    except ValueError:  # pragma: no cover - a header beyond version 1.0 (nothing written)
                        npformat.write_array(fid, val)
                        continue
                    fid.write(val.reshape(-1).data.cast("B"))
                else:
                    npformat.write_array(fid, val)


def _save(path: str | os.PathLike, arrays: dict[str, np.ndarray], *, compress: str) -> None:
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            if compress == "deflate":
                kw: dict[str, Any] = arrays  # numpy's stub types the keywords as allow_pickle's bool
                np.savez_compressed(fh, **kw)
            else:
                _write_stored(fh, arrays)


def save_topology(path: str | os.PathLike, topo: Topology) -> None:
    """Write ``topology.npz`` atomically.

    Notes
    -----
    O(size of the topology arrays).
    """
    _save(path, topology_arrays(topo), compress="deflate")


def save_specimen(path: str | os.PathLike, spec: Specimen, *, compress: str | bool = "none") -> None:
    """Write ``specimen.npz`` atomically.

    Parameters
    ----------
    path : path
    spec : Specimen
    compress : {"none", "deflate"} or bool, default "none"
        ``"none"`` stores the arrays (about 28 bytes per record, written at disk speed);
        ``"deflate"`` compresses them as ``numpy.savez_compressed`` does (about half the size,
        but about 0.6 us of CPU per record, more than generating it). ``True``/``False`` mean
        ``"deflate"``/``"none"``. Either file is read by ``numpy.load``.

    Notes
    -----
    O(P) for P occupied grid points.
    """
    _save(path, specimen_arrays(spec), compress=_compression(compress))


def load_arrays(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """All arrays of an npz file, loaded eagerly; a clear error for a bad file.

    Notes
    -----
    O(file size).
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise FormatError(f"{path}: not a readable .npz file ({exc})") from None


def load_specimen(path: str | os.PathLike) -> Specimen:
    """Rebuild a :class:`Specimen` from ``specimen.npz`` (re-compiles its embedded architecture).

    Notes
    -----
    O(file size) plus compiling the embedded architecture.
    """
    from textile_dsl.language.parser import parse_architecture
    from textile_dsl.topology.compiler import compile_topology

    a = load_arrays(path)
    missing = [k for k in SPECIMEN_KEYS if k not in a]
    if missing:
        raise FormatError(f"{path}: not a specimen file (missing {', '.join(missing)})")
    if not str(a.get("architecture_source", "")):
        raise FormatError(f"{path}: the specimen has no embedded architecture source")
    arch = parse_architecture(str(a["architecture_source"]), filename=f"{path}[architecture]")
    topo = compile_topology(arch, size=(float(a["size"][0]), float(a["size"][1])))
    occ = Occupancy(a["occ_tow"], a["occ_i"], a["occ_j"], a["occ_zlo"], a["occ_zhi"])
    trial = None
    if "trial_occ_tow" in a:
        trial = Occupancy(
            a["trial_occ_tow"], a["trial_occ_i"], a["trial_occ_j"], a["trial_occ_zlo"], a["trial_occ_zhi"]
        )
    seed = int(a["seed"])
    return Specimen(
        topology=topo,
        x=a["x"],
        y=a["y"],
        occ=occ,
        trial=trial,
        contacts=a.get("contacts", np.zeros((0, 5), np.int32)),
        seed=None if seed < 0 else seed,
        procedure=str(a.get("procedure", "markov")),
        periodic=bool(a["periodic"]) if "periodic" in a else False,
    )
