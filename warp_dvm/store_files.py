"""Atomic files and the consolidated root: the write layer under :mod:`warp_dvm.store`.

Every file of a store, and every other file a run writes (``summary.json``, the lock), is written
by :func:`write_file`: beside its place, then renamed into it, so that a failed write (ENOSPC,
EIO) or a kill leaves the old file or none, never part of one. zarr writes the store's keys
through :class:`_AtomicLocalStore`, which does the same. The root ``zarr.json`` holds the
attributes and the consolidated metadata of every array; :func:`consolidated_root` makes it from
the node documents on disk so that the store writes it in one such write.

This module knows nothing of the store's layout (:mod:`warp_dvm.store` does): it is what makes
each of the store's writes atomic, kept apart so that a reader of the layout need not read it
and a writer of another file (the lock, the summary) need not import the store.
"""

from __future__ import annotations

import json
import math
import os
import uuid
import warnings
from pathlib import Path

import numpy as np
import zarr
from zarr.core.buffer import default_buffer_prototype
from zarr.storage import LocalStore, MemoryStore

#: Bytes aimed at per chunk (each chunk is one file).
CHUNK_BYTES = 1 << 20
#: Suffix of the files a write fills before renaming them into place.
PARTIAL_SUFFIX = ".partial"


class StoreError(RuntimeError):
    """A store that cannot be written, resumed or read as asked."""


class StoreWriteError(StoreError):
    """An ``OSError`` (a full disk, an I/O error, a vanished mount) while writing ``what``."""

    def __init__(self, what: str, doing: str, err: OSError):
        self.what, self.doing, self.os_error = what, doing, err
        reason = err.strerror or str(err) or type(err).__name__
        code = f"[Errno {err.errno}] " if err.errno else ""
        super().__init__(f"{what}: cannot write {doing}: {code}{reason}")


# ---------------------------------------------------------------------- atomic files
def _write_all(f, data) -> None:
    f.write(data)


def write_file(path: str | Path, data, exclusive: bool = False) -> None:
    """Write ``data`` (bytes-like) to ``path`` atomically: into a file beside it, renamed into
    place once whole, so that a failed write (ENOSPC, EIO) or a kill leaves the old file (or
    none), never part of one. ``exclusive``: fail with FileExistsError if ``path`` exists."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}{PARTIAL_SUFFIX}")
    try:
        with open(tmp, "wb") as f:
            _write_all(f, data)
        if exclusive:
            try:
                os.link(tmp, path)  # fails if path exists, unlike a rename
            except FileExistsError:
                raise
            except OSError:  # a filesystem without hard links: an exclusive create, filled in place
                with open(path, "xb") as f:
                    _write_all(f, data)
            os.unlink(tmp)
        else:
            os.replace(tmp, path)
    except BaseException as err:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(err, OSError) and not isinstance(err, FileExistsError):
            err.filename = str(path)  # the file meant, not the one beside it
        raise


class _AtomicLocalStore(LocalStore):
    """zarr's local store with every key written by :func:`write_file`."""

    def set_sync(self, key: str, value) -> None:  # zarr's synchronous path, where it takes it
        self._check_writable()
        write_file(self.root / key, value.as_buffer_like())

    async def set(self, key: str, value) -> None:
        await self._write(key, value, exclusive=False)

    async def set_if_not_exists(self, key: str, value) -> None:
        try:
            await self._write(key, value, exclusive=True)
        except FileExistsError:
            pass

    async def _write(self, key: str, value, exclusive: bool) -> None:
        import asyncio

        if not self._is_open:
            await self._open()
        self._check_writable()
        await asyncio.to_thread(write_file, self.root / key, value.as_buffer_like(), exclusive)


def _open_group(path: Path, mode: str) -> zarr.Group:
    store = _AtomicLocalStore(path, read_only=mode == "r")
    return zarr.open_group(store=store, mode=mode, use_consolidated=False)


# ---------------------------------------------------------------------- the consolidated root
def _metadata_documents(root: Path) -> dict[str, bytes]:
    """The ``zarr.json`` of every node of the store under ``root``, by key (no chunk is read:
    an array's folder is not walked)."""
    docs = {}

    def walk(folder: Path, prefix: str):
        doc = folder / "zarr.json"
        if not doc.is_file():
            return
        data = doc.read_bytes()
        docs[prefix + "zarr.json"] = data
        if json.loads(data).get("node_type") != "group":
            return
        for child in sorted(folder.iterdir()):
            if child.is_dir():
                walk(child, f"{prefix}{child.name}/")

    walk(root, "")
    return docs


def consolidated_root(docs: dict[str, bytes], attrs: dict | None = None,
                      groups: tuple[str, ...] = ("",)) -> dict[str, bytes]:
    """The ``zarr.json`` of each group in ``groups`` ("" = the root) with its consolidated
    metadata, made by zarr itself from the node documents ``docs``, with ``attrs`` merged into the
    root's attributes first. Nothing is written: the caller writes each document in one go.

    The arrays' time extent in the consolidated metadata is ``frames_written`` of those
    attributes: an array may have grown for frames whose writing then failed or was cut short,
    and a reader is not to see them."""
    prototype = default_buffer_prototype()
    documents = {key: json.loads(data) for key, data in docs.items()}
    root = documents["zarr.json"]
    root["attributes"] = {**root.get("attributes", {}), **(attrs or {})}
    frames = root["attributes"].get("frames_written")
    plain = {}
    for key, doc in documents.items():
        doc.pop("consolidated_metadata", None)
        dims = doc.get("dimension_names") or []
        if frames is not None and doc.get("node_type") == "array" and "time" in dims:
            t = dims.index("time")
            doc["shape"][t] = min(doc["shape"][t], int(frames))
        plain[key] = prototype.buffer.from_bytes(json.dumps(doc).encode())
    memory = MemoryStore(plain)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Consolidated metadata is currently not part")
        for group in groups:
            zarr.consolidate_metadata(memory, path=group or None)
    return {f"{g}/zarr.json" if g else "zarr.json": plain[f"{g}/zarr.json" if g else "zarr.json"].to_bytes()
            for g in groups}


def consolidate(path) -> None:
    """Consolidated metadata (zarr-python's extension to format 3), so readers open it in one
    read; the root ``zarr.json`` written atomically, as every key of a store is."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Consolidated metadata is currently not part")
        zarr.consolidate_metadata(_AtomicLocalStore(Path(path)))


# ---------------------------------------------------------------------- attributes as JSON
def _json_attrs(attrs: dict) -> dict:
    """``attrs`` as plain JSON values (numpy scalars and arrays included)."""
    return json.loads(json.dumps(attrs, default=_jsonable))


def _jsonable(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return None if not math.isfinite(value) else float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON-serialisable: {type(value)}")
