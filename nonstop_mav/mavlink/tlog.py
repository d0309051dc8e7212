"""Telemetry logs (.tlog): every record is an 8-byte big-endian timestamp (microseconds since
the Unix epoch) followed by one raw MAVLink packet, the format MAVProxy and QGroundControl write
and pymavlink's log tools (mavlogdump.py, mavutil.mavlink_connection) read.

Timestamps are the simulation clock on a fixed epoch, so a lockstep run writes the same log
every time.
"""

from __future__ import annotations

import struct
from pathlib import Path

EPOCH_US = 1_767_225_600_000_000  # 2026-01-01T00:00:00Z: sim t = 0


class TlogWriter:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._tmp = self.path.with_name(f".{self.path.name}.part")
        self._f = open(self._tmp, "wb")
        self.records = 0

    def write(self, time_s: float, packet: bytes) -> None:
        self._f.write(struct.pack(">Q", EPOCH_US + int(round(time_s * 1e6))) + packet)
        self.records += 1

    def close(self) -> None:
        """Finish the log and move it into place (a crashed run leaves only the .part file)."""
        if not self._f.closed:
            self._f.close()
            self._tmp.replace(self.path)
