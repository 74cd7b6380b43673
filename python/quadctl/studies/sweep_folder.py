"""A Monte Carlo sweep's folder, owned by one sweep at a time.

``monte_carlo(..., out_dir=d)`` writes each finished chunk's rows to ``d`` so that an interrupted
sweep resumes. Job arrays, Dask clusters and two terminals reuse folders by accident, so the
folder guards itself:

- **One sweep at a time.** While a sweep runs, it holds an exclusive lock (``flock``) on
  ``d/.lock``. A second sweep into the folder is refused at once, naming the process that holds
  it. The kernel drops the lock when the holder exits or crashes, so a lock is never stale: the
  file may stay, a lock without a living holder does not.
- **Nothing half-written.** Every file is written to a temporary file of a name no other writer
  uses, then renamed over its target: a file is complete or absent.
- **Nothing foreign.** The manifest (``manifest.json``) records the settings and their SHA-256,
  the sweep's identity; every chunk file carries that identity, its first run and a SHA-256 of
  its rows. On resume, a chunk of another sweep is refused naming the file; a chunk whose
  checksum fails or that does not parse is flown again (with a warning naming the file).

On a system without ``fcntl`` (Windows) the folder is not locked; the rest holds.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

from ..errors import ParameterError
from ..io.results import jsonable

__all__ = ["MANIFEST", "LOCK", "SweepFolder", "settings_hash"]

MANIFEST = "manifest.json"
"""The file in a sweep's folder that says which settings its chunks were flown with."""
LOCK = ".lock"
"""The file a running sweep holds its lock on."""


def _canonical(doc: Any) -> bytes:
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def settings_hash(settings: dict[str, Any]) -> str:
    """The sweep's identity: the SHA-256 of its settings as canonical JSON."""
    return hashlib.sha256(_canonical(settings)).hexdigest()


def _encode(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows as JSON holds them: infinities as the strings ``"inf"`` and ``"-inf"``, NaN as null,
    numpy scalars as Python numbers."""

    def value(v: Any) -> Any:
        if isinstance(v, (float, np.floating)) and math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v

    return jsonable([{k: value(v) for k, v in r.items()} for r in rows])


_SPECIAL = {"inf": math.inf, "-inf": -math.inf}


def _decode(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    def value(v: Any) -> Any:
        if v is None:
            return math.nan
        return _SPECIAL.get(v, v) if isinstance(v, str) else v

    return [{k: value(v) for k, v in r.items()} for r in rows]


class SweepFolder:
    """The folder ``path`` of a sweep with ``settings`` (a JSON-able dict), opened for this
    process: ``with SweepFolder(path, settings) as folder: ...``. Opening creates the folder,
    takes its lock and writes or checks its manifest; closing releases the lock."""

    def __init__(self, path: Path, settings: dict[str, Any]) -> None:
        self.path = path
        self.settings = json.loads(json.dumps(settings))  # the form it has once read back
        self.identity = settings_hash(self.settings)
        self._lock: Any = None

    def __enter__(self) -> SweepFolder:
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ParameterError(f"out_dir {str(self.path)!r} cannot be made a folder ({e})", "out_dir") from None
        self._take_lock()
        try:
            self._open_manifest()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        lock, self._lock = self._lock, None
        if lock is not None:
            lock.close()  # closing the descriptor releases the flock

    def _take_lock(self) -> None:
        if fcntl is None:  # pragma: no cover - not POSIX
            return
        lock = open(self.path / LOCK, "a+")  # noqa: SIM115 - held until close()
        try:
            fcntl.flock(lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.seek(0)
            holder = lock.read().strip() or "another process"
            lock.close()
            raise ParameterError(
                f"{self.path} is in use by another sweep ({holder} holds its lock); "
                "wait until it ends, or use another out_dir",
                "out_dir",
            ) from None
        lock.seek(0)
        lock.truncate()
        lock.write(f"process {os.getpid()}\n")
        lock.flush()
        self._lock = lock

    def _open_manifest(self) -> None:
        path = self.path / MANIFEST
        doc = {"sweep": self.identity, "settings": self.settings}
        if not path.exists():
            if any(self.path.glob("chunk_*.json")):
                raise ParameterError(
                    f"{self.path} holds chunk files but no {MANIFEST}, so what they were flown with is unknown; "
                    "use an empty out_dir (or remove the chunk files)",
                    "out_dir",
                )
            self.write(MANIFEST, json.dumps(doc, indent=2, sort_keys=True) + "\n")
            return
        try:
            found = json.loads(path.read_text())
            if not isinstance(found, dict) or not isinstance(found.get("settings"), dict):
                raise ValueError("not a quadctl sweep manifest")
        except (OSError, ValueError) as e:
            raise ParameterError(f"{path} cannot be read ({e}); use another out_dir", "out_dir") from None
        old = found["settings"]
        differ = [k for k in self.settings if old.get(k) != self.settings[k]]
        differ += [k for k in old if k not in self.settings]
        if differ or found.get("sweep") != self.identity:
            detail = "; ".join(f"{k} was {old.get(k)!r}, this call has {self.settings.get(k)!r}" for k in differ)
            what = ", ".join("the scenario" if k == "scenario_sha256" else k for k in differ) or "its identity"
            verb = "differs" if len(differ) <= 1 else "differ"
            said = f"{what} {verb}: {detail}" if detail else f"{what} {verb}"
            raise ParameterError(
                f"{self.path} holds a sweep flown with other settings ({said}); "
                "resume with the same settings, or use another out_dir",
                "out_dir",
            )

    def write(self, name: str, text: str) -> None:
        """Write ``name`` in the folder whole or not at all (a temporary file of a unique name,
        then renamed over it)."""
        fd, tmp = tempfile.mkstemp(dir=self.path, prefix=f".{name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(text)
            os.replace(tmp, self.path / name)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise

    @staticmethod
    def chunk_name(start: int) -> str:
        return f"chunk_{start:08d}.json"

    def save_chunk(self, start: int, rows: list[dict[str, Any]]) -> None:
        """The rows of the chunk whose first run is ``start``, with the sweep's identity and a checksum."""
        encoded = _encode(rows)
        doc = {
            "sweep": self.identity,
            "start": int(start),
            "rows_sha256": hashlib.sha256(_canonical(encoded)).hexdigest(),
            "rows": encoded,
        }
        self.write(self.chunk_name(start), json.dumps(doc, sort_keys=True, allow_nan=False))

    def load_chunk(self, start: int) -> list[dict[str, Any]] | None:
        """The rows of chunk ``start`` if the folder holds them whole, else None (the chunk is
        to be flown). A chunk of another sweep raises :class:`ParameterError` naming the file;
        one that does not parse or fails its checksum is flown again, with a warning."""
        path = self.path / self.chunk_name(start)
        if not path.exists():
            return None
        try:
            doc = json.loads(path.read_text())
            rows = doc["rows"]
            sweep = doc["sweep"]
            checksum = doc["rows_sha256"]
            if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
                raise ValueError("its rows are not a list of records")
        except (OSError, ValueError, KeyError, TypeError) as e:
            warnings.warn(f"{path} is damaged ({type(e).__name__}: {e}); flying its runs again", stacklevel=3)
            return None
        if sweep != self.identity or doc.get("start") != start:
            raise ParameterError(
                f"{path} belongs to another sweep (sweep {str(sweep)[:12]}..., this folder's is "
                f"{self.identity[:12]}...); remove it, or use another out_dir",
                "out_dir",
            )
        if hashlib.sha256(_canonical(rows)).hexdigest() != checksum:
            warnings.warn(f"{path} fails its checksum; flying its runs again", stacklevel=3)
            return None
        return _decode(rows)
