"""Checksummed HDF5 files, written in memory and put on disk in one plain write.

Every HDF5 file forcetopo writes and later trusts (run files, realization measures, ensemble
summaries) is protected by HDF5's own mechanisms (``docs/file-format.md``, "Checksums"):

- every dataset with more than zero dimensions is chunked with the **Fletcher-32** filter, so
  that reading any damaged chunk fails;
- scalar datasets (which cannot be chunked) are stored *compact*, inside their object header;
- the file is written with the HDF5 1.10 object format (``libver=("v110", "latest")``), whose
  superblock, object headers (attributes and compact data included) and chunk indexes carry
  checksums of their own; the root group keeps up to :data:`MAX_COMPACT_ATTRIBUTES`
  attributes in its object header (HDF5 moves more than 8 to a heap without checksums);
- text (string attributes such as ``config`` and ``status``, string datasets) lives in HDF5's
  global heap, which has no checksum: the root attribute :data:`STRINGS_ATTRIBUTE` holds the
  SHA-256 of every string attribute and string dataset of the file (:func:`seal`), itself
  inside the checksummed root object header.

:func:`verify_hdf5` reads every dataset and attribute of a file and raises
:class:`~forcetopo.errors.FormatError` naming the file and the damaged object. Files written
before checksums existed have none and read as before (nothing to verify).

Writing: :func:`write_hdf5` builds the file in memory (HDF5's ``core`` driver without a
backing store) and writes the finished image with one ordinary, atomic file write
(:func:`forcetopo._atomic.write_bytes_atomically`). HDF5 itself never writes to the disk, so a
full disk, a file-size limit or a read-only directory is one clean :class:`OSError` naming the
file, never a half-closed HDF5 file (which can end the process with a segmentation fault).
:func:`edit_hdf5` does the same for a change to an existing file (loaded into memory, edited,
written back as a whole).
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Any, Callable, Iterator

import numpy as np

from ..errors import FormatError

__all__ = ["DamagedFileError", "LIBVER", "STRINGS_ATTRIBUTE", "seal", "create_dataset", "verify_hdf5", "write_hdf5", "edit_hdf5", "reading",
           "damaged", "memory_file", "file_image", "reseal"]

#: The HDF5 object format of every file written (checksummed metadata).
LIBVER = ("v110", "latest")


def create_dataset(group, name: str, data: Any, **options: Any):
    """Create dataset ``name`` in ``group`` with a checksum (``options`` as for h5py's
    ``create_dataset``: ``compression``, ``shuffle``, ``chunks``, ``dtype``).

    Arrays of one or more dimensions get the Fletcher-32 filter (h5py chooses the chunks
    unless ``chunks`` is given); scalars are stored compact, inside their checksummed object
    header; variable-length strings (which HDF5 cannot filter) are stored as they are.
    """
    import h5py

    dtype = options.get("dtype")
    vlen = dtype is not None and h5py.check_string_dtype(np.dtype(dtype)) is not None \
        and h5py.check_string_dtype(np.dtype(dtype)).length is None
    if vlen:
        return group.create_dataset(name, data=data, **options)
    array = np.asarray(data, dtype=dtype)
    if array.ndim == 0:
        tid = h5py.h5t.py_create(array.dtype, logical=True)
        sid = h5py.h5s.create(h5py.h5s.SCALAR)
        dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
        dcpl.set_layout(h5py.h5d.COMPACT)
        dsid = h5py.h5d.create(group.id, name.encode(), tid, sid, dcpl=dcpl)
        dsid.write(h5py.h5s.ALL, h5py.h5s.ALL, np.ascontiguousarray(array))
        return group[name]
    if not options and array.size and array.dtype.kind in "biuf":
        return _checksummed(group, name, array)
    if options.get("chunks") is None and array.size == 0:
        options["chunks"] = None  # h5py picks a chunk shape for an empty array too
    return group.create_dataset(name, data=array, fletcher32=True, **options)


#: Largest chunk [bytes] of :func:`create_dataset`'s numeric arrays: one chunk per array up to
#: this size (one checksum, one index entry), more chunks of this size beyond it.
MAX_CHUNK_BYTES = 16 << 20


def _checksummed(group, name: str, array: np.ndarray):
    """A numeric, non-empty array as dataset ``name``, Fletcher-32 filtered, in chunks of up to
    :data:`MAX_CHUNK_BYTES` along the first axis (most arrays: one chunk), written with HDF5's
    low-level calls (what h5py's ``create_dataset(..., fletcher32=True)`` makes, without its
    per-call overhead and its chunks of a few kB)."""
    import h5py

    array = np.ascontiguousarray(array)
    row = max(array.itemsize * (array.size // array.shape[0]), 1)
    rows = int(min(array.shape[0], max(MAX_CHUNK_BYTES // row, 1)))
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_chunk((rows,) + array.shape[1:])
    dcpl.set_fletcher32()
    dcpl.set_fill_time(h5py.h5d.FILL_TIME_NEVER)  # every element is written
    dcpl.set_obj_track_times(False)  # no time stamps: the same data, the same bytes
    tid = h5py.h5t.py_create(array.dtype, logical=True)
    sid = h5py.h5s.create_simple(array.shape)
    dsid = h5py.h5d.create(group.id, name.encode(), tid, sid, dcpl=dcpl)
    dsid.write(h5py.h5s.ALL, h5py.h5s.ALL, array)
    return h5py.Dataset(dsid)


class DamagedFileError(FormatError):
    """A forcetopo file that fails a checksum or structure check when read (a
    :class:`~forcetopo.errors.FormatError`): damage from outside, not a wrong input kind."""


def damaged(path: str | os.PathLike, exc: BaseException, where: str = "") -> FormatError:
    """The :class:`DamagedFileError` of a file that does not read back (``exc``: HDF5's
    error)."""
    reason = " ".join(str(exc).split()) or type(exc).__name__
    if len(reason) > 160:
        reason = reason[:160] + "..."
    at = f" in {where}" if where else ""
    return DamagedFileError(f"{os.fspath(path)!r} is damaged{at} ({reason}); a checksum or "
                       "structure check failed: restore the file or make it again")


@contextmanager
def reading(path: str | os.PathLike, where: str = "") -> Iterator[None]:
    """Turn an HDF5 read failure (a checksum mismatch, a damaged structure) in the body into
    :func:`damaged`'s :class:`FormatError` naming ``path``."""
    try:
        yield
    except FormatError:
        raise
    except OSError as exc:
        if exc.errno is not None or "errno = " in str(exc):
            raise  # the system refused something (a write in the body, a full disk): no damage
        raise damaged(path, exc, where) from None
    except (KeyError, RuntimeError) as exc:
        raise damaged(path, exc, where) from None


def verify_hdf5(path: str | os.PathLike) -> None:
    """Read every dataset and attribute of the HDF5 file ``path`` (checking their checksums).

    Raises
    ------
    FormatError
        The file cannot be opened, or an object fails to read (damage), naming it.
    """
    import h5py

    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise damaged(path, exc) from None
    with f:
        names: list[str] = []
        current = "/"
        try:
            for value in f.attrs.values():
                del value
            f.visit(names.append)
            for name in names:
                current = "/" + name
                obj = f[name]
                for value in obj.attrs.values():
                    del value
                if isinstance(obj, h5py.Dataset):
                    obj[()]
            current = "its strings"
            stored = f.attrs.get(STRINGS_ATTRIBUTE)
            if stored is not None:
                stored = stored.decode() if isinstance(stored, bytes) else str(stored)
                if stored != _strings_digest(f):
                    raise ValueError("SHA-256 of the string attributes and datasets differs "
                                     "from the one stored")
        except (OSError, KeyError, RuntimeError, ValueError, TypeError,
                UnicodeDecodeError) as exc:
            raise damaged(path, exc, current) from None


#: Root attribute holding the SHA-256 (hex, fixed-length bytes) of the file's strings.
STRINGS_ATTRIBUTE = "checksum_strings"


def _strings_digest(f, below_root: list[tuple[str, str, str]] | None = None) -> str:
    """SHA-256 over every string attribute and string dataset of ``f`` (its path, name and
    value), in sorted order; the digest attribute itself is left out.

    ``below_root``: the items ``(path, attribute, repr(value))`` of every object but the root,
    known to the writer that made them all (the root's attributes are still read); then the
    file is not visited."""
    import hashlib

    import h5py

    items: list[tuple[str, str, str]] = []

    def add(name: str, obj) -> None:
        for key in obj.attrs:
            if name == "/" and key == STRINGS_ATTRIBUTE:
                continue
            value = obj.attrs[key]
            if isinstance(value, str) or (isinstance(value, np.ndarray)
                                          and value.dtype == object):
                items.append((name, key, repr(value.tolist() if isinstance(value, np.ndarray)
                                              else value)))
        if isinstance(obj, h5py.Dataset) and h5py.check_string_dtype(obj.dtype) is not None \
                and h5py.check_string_dtype(obj.dtype).length is None:
            items.append((name, "", repr(obj[()].tolist() if obj.shape != () else obj[()])))

    add("/", f)
    if below_root is None:
        f.visititems(lambda name, obj: add(name, obj))
    else:
        items.extend(below_root)
    digest = hashlib.sha256()
    for item in sorted(items):
        digest.update("\0".join(item).encode("utf-8", "surrogateescape") + b"\1")
    return digest.hexdigest()


def seal(f, below_root: list[tuple[str, str, str]] | None = None) -> None:
    """Store the digest of ``f``'s strings (:data:`STRINGS_ATTRIBUTE`), before it is written
    (``below_root``: as for :func:`_strings_digest`, from a writer that knows them)."""
    f.attrs[STRINGS_ATTRIBUTE] = np.bytes_(_strings_digest(f, below_root))


def string_item(path: str, name: str, value: str) -> tuple[str, str, str]:
    """The digest's item of the string attribute ``name = value`` of the object ``path``
    (for :func:`seal`'s ``below_root``)."""
    return (path, name, repr(value))


#: Attributes an object keeps in its (checksummed) object header before HDF5 moves them to
#: "dense" storage (a heap without checksums); HDF5's default is 8.
MAX_COMPACT_ATTRIBUTES = 64


#: Step [bytes] by which a file in memory grows (HDF5's default, 64 kB, reallocates a 100 MB
#: import 1,600 times).
CORE_INCREMENT = 4 << 20


def _memory_fapl(image: bytes | None = None):
    import h5py

    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_fapl_core(block_size=CORE_INCREMENT, backing_store=False)
    # the bounds are not stored in a file: set them for edits too, so that what an edit adds
    # uses the checksummed 1.10 structures (not version-1 B-trees)
    fapl.set_libver_bounds(h5py.h5f.LIBVER_V110, h5py.h5f.LIBVER_LATEST)
    if image is not None:
        fapl.set_file_image(image)
    return fapl


def memory_file(path: str | os.PathLike, *, fs_persist: bool = False):
    """A new, empty HDF5 file in memory (nothing on disk) with the checksummed layout: the
    1.10 object format, every attribute of the root group in its object header, and (with
    ``fs_persist``) HDF5's persistent free-space tracking; :func:`file_image` gives its bytes."""
    import h5py

    fcpl = h5py.h5p.create(h5py.h5p.FILE_CREATE)
    fcpl.set_obj_track_times(False)
    fcpl.set_attr_phase_change(MAX_COMPACT_ATTRIBUTES, MAX_COMPACT_ATTRIBUTES - 2)
    if fs_persist:
        fcpl.set_file_space_strategy(h5py.h5f.FSPACE_STRATEGY_FSM_AGGR, True, 1)
    name = f"{os.fspath(path)}.in-memory".encode()
    fid = h5py.h5f.create(name, h5py.h5f.ACC_TRUNC, fcpl=fcpl, fapl=_memory_fapl())
    return h5py.File(fid)


def file_image(f, below_root: list[tuple[str, str, str]] | None = None) -> bytes:
    """The bytes of the (in-memory) HDF5 file ``f``, sealed (:func:`seal`) and flushed."""
    seal(f, below_root)
    f.flush()
    return f.id.get_file_image()


def write_hdf5(path: str | os.PathLike, build: Callable[[Any], Any], *,
               fs_persist: bool = False) -> Any:
    """Write a new HDF5 file ``path`` atomically: ``build(f)`` fills it in memory.

    Parameters
    ----------
    path : str or path-like
    build : callable
        Receives the open (in-memory) ``h5py.File``; its return value is returned.
    fs_persist : bool
        Track free space persistently (a file that is rewritten many times, like a run file,
        then reuses the space of what is replaced).

    Raises
    ------
    OSError
        The file could not be written (named in ``filename``); ``path`` is untouched.
    """
    from .._atomic import write_bytes_atomically

    with memory_file(path, fs_persist=fs_persist) as f:
        result = build(f)
        image = file_image(f)
    write_bytes_atomically(path, image)
    return result


def reseal(path: str | os.PathLike) -> None:
    """Record the strings' checksum of an HDF5 file edited on purpose with another tool
    (h5py, ``h5edit``), so that where forcetopo verifies the file (a resume, an ensemble's
    reuse) the edit is not taken for damage; the file is rewritten atomically. Checksums of
    datasets are kept by HDF5 itself on any edit."""
    edit_hdf5(path, lambda f: None)


def edit_hdf5(path: str | os.PathLike, edit: Callable[[Any], Any]) -> Any:
    """Change the HDF5 file ``path`` atomically: it is read into memory, ``edit(f)`` changes
    it there, and the whole file is written back (:func:`write_hdf5`'s safety)."""
    import h5py

    from .._atomic import write_bytes_atomically

    with open(path, "rb") as fh:
        original = fh.read()
    fapl = _memory_fapl(original)
    del original
    name = f"{os.fspath(path)}.in-memory".encode()
    try:
        fid = h5py.h5f.open(name, h5py.h5f.ACC_RDWR, fapl=fapl)
    except OSError as exc:
        raise damaged(path, exc) from None
    with h5py.File(fid) as f:
        result = edit(f)
        image = file_image(f)
    write_bytes_atomically(path, image)
    return result
