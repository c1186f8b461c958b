"""Files of learned primitives (a movement library): save / load, a documented and versioned format.

Format "tabletennis.dmp_library", version 1: one NumPy .npz archive (a zip of .npy arrays, written
without pickles and read with allow_pickle=False), holding L >= 1 primitives:

    key                          dtype / shape     meaning
    format                       str, ()           "tabletennis.dmp_library"
    version                      int, ()           1
    count                        int, ()           L
    p{i}.name                    str, ()           free text (may be empty), i = 0 .. L-1
    p{i}.formulation             str, ()           "ijspeert" | "kober" | "muelling" (dmp.Formulation)
    p{i}.config                  str, ()           the DmpConfig as JSON (tabletennis.config.to_dict)
    p{i}.weights                 float64, (D, N)   forcing-term weights, N = config n_basis
    p{i}.start_position          float64, (D,)     the demonstration's y_0, rad
    p{i}.start_velocity          float64, (D,)     its velocity at t = 0, rad/s
    p{i}.start_acceleration      float64, (D,)     its acceleration at t = 0, rad/s^2
    p{i}.goal_position           float64, (D,)     g_f, rad (position at the hitting time T_f)
    p{i}.goal_velocity           float64, (D,)     g-dot_f, rad/s
    p{i}.duration                float64, ()       T_f, s
    p{i}.augmented_state         float64, (S,)     the context the primitive was demonstrated in (the
                                                   MoMP's augmented state s~_i, thesis Section 3.2.1);
                                                   S may be 0

Basis centres and widths are not stored: they follow from the config. A file that is missing, not an
.npz, truncated or damaged (every member's CRC-32 is checked), holds a member that is not a .npy array,
is of another format or version, lacks a key, or has a wrong shape or a non-finite value raises
DataFormatError naming the file and the problem. Later versions add a key and bump `version`; readers
refuse versions they do not know.
"""

from __future__ import annotations

import io
import json
import lzma
import os
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from tabletennis.config import from_dict, to_dict
from tabletennis.errors import ConfigError, DataFormatError, DmpError
from tabletennis.primitives.config import DmpConfig, Formulation
from tabletennis.primitives.primitive import DmpPrimitive

FORMAT_NAME = "tabletennis.dmp_library"
FORMAT_VERSION = 1
_VECTORS = ("start_position", "start_velocity", "start_acceleration", "goal_position", "goal_velocity")
# What zipfile and numpy's .npy reader raise on a damaged archive: bad headers or CRC (BadZipFile), a
# compression method, flag or zip version they do not support (NotImplementedError), an "encrypted"
# flag (RuntimeError), undecodable compressed data (zlib.error, lzma.LZMAError, OSError from bz2),
# short reads (EOFError) and malformed .npy headers (ValueError).
_DAMAGED = (zipfile.BadZipFile, NotImplementedError, RuntimeError, zlib.error, lzma.LZMAError, OSError,
            EOFError, ValueError, KeyError)


@dataclass(frozen=True, eq=False)
class LibraryEntry:
    """One stored primitive with its name and augmented state (S,) (empty if none)."""

    primitive: DmpPrimitive
    name: str = ""
    augmented_state: np.ndarray = field(default_factory=lambda: np.zeros(0))


def save_library(path: str | Path, entries: Sequence[LibraryEntry | DmpPrimitive]) -> Path:
    """Writes `entries` (primitives or LibraryEntry) to `path` (written whole, then renamed into place).
    Returns the path."""
    path = Path(path)
    entries = [e if isinstance(e, LibraryEntry) else LibraryEntry(e) for e in entries]
    if not entries:
        raise DataFormatError(f"{path}: a library needs at least one primitive")
    arrays: dict[str, np.ndarray] = {
        "format": np.array(FORMAT_NAME), "version": np.array(FORMAT_VERSION, dtype=np.int64),
        "count": np.array(len(entries), dtype=np.int64)}
    for i, e in enumerate(entries):
        if not isinstance(e.primitive, DmpPrimitive):
            raise DataFormatError(
                f"{path}: entry {i} is a {type(e.primitive).__name__}, not a DmpPrimitive")
        p = e.primitive
        s = np.asarray(e.augmented_state, dtype=float)
        if s.ndim != 1 or not np.all(np.isfinite(s)):
            raise DataFormatError(
                f"{path}: entry {i}'s augmented_state must be a finite vector, got {s}")
        pre = f"p{i}."
        arrays[pre + "name"] = np.array(str(e.name))
        arrays[pre + "formulation"] = np.array(p.formulation.value)
        arrays[pre + "config"] = np.array(json.dumps(to_dict(p.config), sort_keys=True))
        arrays[pre + "weights"] = np.asarray(p.weights, dtype=np.float64)
        for name in _VECTORS:
            arrays[pre + name] = np.asarray(getattr(p, name), dtype=np.float64)
        arrays[pre + "duration"] = np.array(p.duration, dtype=np.float64)
        arrays[pre + "augmented_state"] = s
    write_npz(path, arrays)
    return path


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Writes `arrays` to the .npz file `path` atomically (beside it first, then renamed): an
    interrupted write never leaves a truncated file where a complete one was."""
    tmp = path.with_name(path.name + ".partial")
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    os.replace(tmp, path)


def load_library(path: str | Path) -> list[LibraryEntry]:
    """Reads a library file (format above); raises DataFormatError naming the file and the problem."""
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"{path}: no such primitive library file")
    reader = _Reader(path, _read_arrays(path))
    fmt = reader.text("format")
    if fmt != FORMAT_NAME:
        raise DataFormatError(f"{path}: format is {fmt!r}, expected {FORMAT_NAME!r}")
    version = reader.integer("version")
    if version != FORMAT_VERSION:
        raise DataFormatError(f"{path}: {FORMAT_NAME} version {version} is not supported "
                              f"(this reader knows version {FORMAT_VERSION})")
    count = reader.integer("count")
    if count < 1:
        raise DataFormatError(f"{path}: count is {count}, expected at least 1")
    return [reader.entry(i) for i in range(count)]


def save_primitive(path: str | Path, primitive: DmpPrimitive, *, name: str = "") -> Path:
    """A library of one primitive."""
    return save_library(path, [LibraryEntry(primitive, name=name)])


def load_primitive(path: str | Path) -> DmpPrimitive:
    """The one primitive of a library file (DataFormatError if it holds several)."""
    entries = load_library(path)
    if len(entries) != 1:
        raise DataFormatError(f"{path}: holds {len(entries)} primitives, expected one "
                              f"(use load_library)")
    return entries[0].primitive


def _read_arrays(path: Path, format_name: str = FORMAT_NAME) -> dict[str, np.ndarray]:
    """The archive's arrays by key (member name without ".npy"), each member read whole (so its CRC-32
    is checked) and parsed without pickles; DataFormatError naming the file and the problem (and the
    format it should have been: `format_name`, for the other .npz formats that share this reader)."""
    data: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                name = info.filename
                if not name.endswith(".npy"):
                    raise DataFormatError(f"{path}: member {name!r} is not a .npy array (a "
                                          f"{format_name} archive holds only .npy members)")
                key = name[:-len(".npy")]
                if key in data:
                    raise DataFormatError(f"{path}: member {name!r} appears more than once")
                payload = archive.read(info)
                stream = io.BytesIO(payload)
                data[key] = np.lib.format.read_array(stream, allow_pickle=False)
                if stream.tell() != len(payload):
                    raise DataFormatError(f"{path}: member {name!r} has {len(payload) - stream.tell()} "
                                          f"bytes after its array")
    except DataFormatError:
        raise
    except _DAMAGED as e:
        raise DataFormatError(f"{path}: not a readable {format_name} .npz archive (truncated, damaged "
                              f"or another kind of file): {type(e).__name__}: {e}") from e
    return data


class _Reader:
    """Typed access to the arrays of one file, with errors naming the file and the key."""

    def __init__(self, path: Path, data: dict[str, np.ndarray]):
        self.path, self.data = path, data

    def get(self, key: str) -> np.ndarray:
        if key not in self.data:
            raise DataFormatError(f"{self.path}: key {key!r} is missing")
        return self.data[key]

    def text(self, key: str) -> str:
        a = self.get(key)
        if a.shape != () or a.dtype.kind != "U":
            raise DataFormatError(f"{self.path}: {key!r} must be a string, got dtype {a.dtype} "
                                  f"shape {a.shape}")
        return str(a)

    def integer(self, key: str) -> int:
        a = self.get(key)
        if a.shape != () or a.dtype.kind not in "iu":
            raise DataFormatError(f"{self.path}: {key!r} must be an integer, got dtype {a.dtype} "
                                  f"shape {a.shape}")
        return int(a)

    def floats(self, key: str, shape: tuple) -> np.ndarray:
        a = self.get(key)
        if a.dtype.kind != "f" or a.shape != shape:
            raise DataFormatError(f"{self.path}: {key!r} must be float with shape {shape}, got dtype "
                                  f"{a.dtype} shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise DataFormatError(f"{self.path}: {key!r} has non-finite values")
        return a

    def entry(self, i: int) -> LibraryEntry:
        pre = f"p{i}."
        try:
            formulation = Formulation(self.text(pre + "formulation"))
        except ValueError:
            raise DataFormatError(
                f"{self.path}: {pre}formulation is {self.text(pre + 'formulation')!r}, expected one of "
                f"{[f.value for f in Formulation]}") from None
        try:
            config = from_dict(DmpConfig, json.loads(self.text(pre + "config")))
        except (json.JSONDecodeError, ConfigError) as e:
            raise DataFormatError(f"{self.path}: {pre}config is not a valid DmpConfig: {e}") from e
        weights = self.get(pre + "weights")
        if weights.ndim != 2 or weights.shape[1] != config.n_basis:
            raise DataFormatError(f"{self.path}: {pre}weights must have shape (D, {config.n_basis}), "
                                  f"got {weights.shape}")
        D = weights.shape[0]
        weights = self.floats(pre + "weights", (D, config.n_basis))
        vectors = {name: self.floats(pre + name, (D,)) for name in _VECTORS}
        duration = float(self.floats(pre + "duration", ()))
        s = self.get(pre + "augmented_state")
        augmented = self.floats(pre + "augmented_state", (s.shape[0] if s.ndim == 1 else -1,))
        try:
            primitive = DmpPrimitive(formulation=formulation, config=config, weights=weights,
                                     duration=duration, **vectors)
        except DmpError as e:
            raise DataFormatError(f"{self.path}: primitive {i}: {e}") from e
        return LibraryEntry(primitive=primitive, name=self.text(pre + "name"), augmented_state=augmented)
