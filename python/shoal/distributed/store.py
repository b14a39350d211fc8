"""The result store of a distributed sweep: one Parquet file per unit.

A sweep's directory is ``STORE/<kind>-<hash>/``, where ``hash`` is the first
16 hex digits of the SHA-256 of the sweep's canonical description (its kind,
every parameter that changes a result, the unit size and shoal's version).
It holds ``sweep.json`` (that description, for people) and
``units/<unit>.parquet``, one file per finished unit, named by the unit's
coordinates (e.g. ``p000012r000000000-p000014r000000100``: from run 0 of
point 12 to run 100 of point 14 of the chapter 6 sweep).

A unit's file is written to a temporary name in the same directory and
renamed into place (``os.replace``), so a file that exists is complete: a
sweep killed at any moment leaves finished units and nothing half-written,
and the next run of the same sweep skips them.

Parquet (pyarrow) rather than Zarr: a unit's result is a small table of
per-run records of mixed types (integers, floats, nullable floats, JSON
text), which is a Parquet row group; float64 columns round-trip bit for
bit, so the reduction of stored units gives the same bits as in memory.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from typing import Any, Dict, Iterable, Mapping, Set

__all__ = ["Store", "sweep_hash"]

#: Bumped when the layout of the stored tables changes.
FORMAT_VERSION = 1


def _canonical(description: Mapping[str, Any]) -> str:
    return json.dumps(description, sort_keys=True, separators=(",", ":"), allow_nan=False)


def sweep_hash(description: Mapping[str, Any]) -> str:
    """The 16-hex-digit key of a sweep's description (canonical JSON)."""
    return hashlib.sha256(_canonical(description).encode()).hexdigest()[:16]


class Store:
    """The units of one sweep under ``root`` (created on first write)."""

    def __init__(self, root: "os.PathLike[str] | str", kind: str, description: Mapping[str, Any]) -> None:
        full = {"format": FORMAT_VERSION, "kind": kind, **description}
        self.kind = kind
        self.description: Dict[str, Any] = full
        self.key = sweep_hash(full)
        self.path = os.path.join(os.fspath(root), f"{kind}-{self.key}")
        self.units_path = os.path.join(self.path, "units")

    def _ensure(self) -> None:
        os.makedirs(self.units_path, exist_ok=True)
        meta = os.path.join(self.path, "sweep.json")
        if not os.path.exists(meta):
            self._atomic_write(meta, (json.dumps(self.description, indent=2, sort_keys=True) + "\n").encode())

    def _file(self, unit: str) -> str:
        return os.path.join(self.units_path, f"{unit}.parquet")

    def done(self) -> Set[str]:
        """The names of the units already stored."""
        try:
            names = os.listdir(self.units_path)
        except FileNotFoundError:
            return set()
        return {n[: -len(".parquet")] for n in names if n.endswith(".parquet")}

    def put(self, unit: str, table: Any) -> None:
        """Stores one unit's result (a ``pyarrow.Table``) atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        self._ensure()
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        self._atomic_write(self._file(unit), sink.getvalue().to_pybytes())

    def get(self, unit: str) -> Any:
        """One stored unit's table."""
        import pyarrow.parquet as pq

        return pq.read_table(self._file(unit))

    def get_all(self, units: Iterable[str]) -> Dict[str, Any]:
        """The tables of the given units."""
        return {u: self.get(u) for u in units}

    def _atomic_write(self, path: str, data: bytes) -> None:
        d = os.path.dirname(path)
        fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp-", suffix=".part")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
            raise
