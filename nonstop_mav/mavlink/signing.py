"""MAVLink 2 message signing for a team: key files, signing what is sent, checking what arrives.

A team shares one secret: a key file holding one passphrase line (created by `nonstop-mav
keygen`); the 32-byte signing key is its SHA-256, as MAVProxy derives it (`signing key
PASSPHRASE` gives a ground station the team's key). Every packet a member sends carries the
MAVLink 2 signature: link id, a 48-bit timestamp (10 microseconds since 2015-01-01 00:00 UTC)
and the first 6 bytes of SHA-256(key, packet). What arrives is checked here, not by pymavlink: pymavlink records a
stream's new timestamp before it checks the signature, so one forged packet with a far-future
timestamp locks the genuine stream out, and it accepts a new stream's timestamp up to a minute
old. Verifier records a timestamp only for a packet whose signature is good, refuses any
timestamp not above the last one of its stream (a replay), and any that runs more than
FUTURE_S ahead of its own clock.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import common as _v20

from ..errors import InputError
from ..files import read_text

PASSPHRASE_MIN_CHARS = 16
EPOCH_2015_S = 1420070400.0
FUTURE_S = 60.0
"""A signed timestamp more than this far ahead of the receiver's clock is refused."""


def timestamp_now() -> int:
    """The current MAVLink signing timestamp (units of 10 us since 2015-01-01 00:00 UTC)."""
    return int((time.time() - EPOCH_2015_S) * 1e5)


def new_passphrase() -> str:
    """A random passphrase (256 bits, URL-safe characters: types into any ground station)."""
    return secrets.token_urlsafe(32)


def key_of(passphrase: str) -> bytes:
    """The 32-byte signing key of a passphrase: SHA-256 of its ASCII bytes (MAVProxy's rule)."""
    return hashlib.sha256(passphrase.encode("ascii")).digest()


def new_key() -> tuple[str, bytes]:
    """A new team passphrase and its key."""
    p = new_passphrase()
    return p, key_of(p)


def write_key(path: str | Path, passphrase: str) -> None:
    """Write a key file (the passphrase, one line) readable by its owner only (0600); refuses
    to overwrite."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise InputError(f"{path}: exists; a team key is not overwritten (remove it first)") from None
    except OSError as e:
        raise InputError(f"{path}: cannot create the key file ({e.strerror})") from None
    with os.fdopen(fd, "w") as f:
        f.write(passphrase + "\n")


def read_key(path: str | Path) -> bytes:
    """The signing key of a key file; InputError naming the problem."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such key file (create one with `nonstop-mav keygen {path}`)")
    text = read_text(path, "key file", encoding="ascii").strip()
    if "\n" in text or not text.isprintable() or " " in text or len(text) < PASSPHRASE_MIN_CHARS:
        raise InputError(f"{path}: not a key file (one line: a passphrase of at least {PASSPHRASE_MIN_CHARS} "
                         "printable ASCII characters, no spaces)")
    return key_of(text)


def sign_outgoing(mav, key: bytes, link_id: int) -> None:
    """Make a pymavlink encoder sign every packet it packs with `key` on link `link_id`."""
    mav.signing.secret_key = key
    mav.signing.link_id = link_id & 0xFF
    mav.signing.timestamp = timestamp_now()
    mav.signing.sign_outgoing = True


def keep_clock(mav) -> None:
    """Keep an encoder's signing timestamp at least the wall clock (pymavlink only counts up)."""
    if mav.signing.sign_outgoing:
        now = timestamp_now()
        if mav.signing.timestamp < now:
            mav.signing.timestamp = now


def pack_next(mav, msg) -> bytes:
    """msg's bytes on the wire, sent by encoder mav: what pymavlink's MAVLink.send does around
    msg.pack besides writing. The signing timestamp is kept at the wall clock, and the packet
    sequence number advances (ground stations count lost packets from its gaps)."""
    keep_clock(mav)
    packet = msg.pack(mav)
    mav.seq = (mav.seq + 1) % 256
    return packet


_HEADER = struct.Struct("<BBBBBBBHB")
_SIGN_HEAD = struct.Struct("<BIH")  # link id, the timestamp's low 32 and high 16 bits
_crc16 = getattr(_v20, "mcrf4xx", None)  # pymavlink's CRC-16/MCRF4XX (fastcrc), when it has one


def _x25(data: bytes) -> int:
    if _crc16 is not None:
        return _crc16(data, 0xFFFF)
    c = _v20.x25crc(data)
    return c.crc


def pack_wire(mav, cls, values: tuple) -> bytes:
    """The bytes pack_next(mav, cls(...)) gives for a message of pymavlink class cls whose field
    values are given in wire order (cls.ordered_fieldnames), without building the message
    object: MAVLink 2 with its trailing zeros cut, the CRC with the message's extra byte, and
    the signature when mav signs. 1.8-2.1 us a lockstep setpoint here, against 5.2-5.4 us for
    pymavlink's encode and pack; the same bytes (tests/test_links.py)."""
    keep_clock(mav)
    payload = cls.unpacker.pack(*values).rstrip(b"\0") or b"\0"
    sg = mav.signing
    signed = sg.sign_outgoing
    frame = _HEADER.pack(0xFD, len(payload), 1 if signed else 0, 0, mav.seq, mav.srcSystem, mav.srcComponent,
                         cls.id & 0xFFFF, cls.id >> 16) + payload
    frame += _x25(frame[1:] + bytes((cls.crc_extra,))).to_bytes(2, "little")
    if signed:
        ts = sg.timestamp
        frame += _SIGN_HEAD.pack(sg.link_id, ts & 0xFFFFFFFF, (ts >> 32) & 0xFFFF)
        frame += hashlib.sha256(sg.secret_key + frame).digest()[:6]
        sg.timestamp = ts + 1
    mav.seq = (mav.seq + 1) % 256
    return frame


@dataclass
class Verifier:
    """Checks the signatures of received packets (key None: accepts everything, signing off).

    Counts: accepted, unsigned (no signature), bad (wrong signature), replayed (timestamp not
    above the stream's last), future (timestamp too far ahead)."""

    key: bytes | None
    last: dict[tuple[int, int, int], int] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=lambda: {"accepted": 0, "unsigned": 0, "bad": 0, "replayed": 0, "future": 0})
    max_streams: int = 1024

    def check(self, msgbuf: bytes, src_system: int, src_component: int) -> str | None:
        """None if the packet may be used, else the reason it is refused."""
        if self.key is None:
            return None
        if len(msgbuf) < 12 + 13 or msgbuf[0] != 0xFD or not msgbuf[2] & 0x01:
            self.counts["unsigned"] += 1
            return "unsigned"
        link_id = msgbuf[-13]
        tlow, thigh = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
        stamp = tlow + (thigh << 32)
        digest = hashlib.sha256(self.key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(msgbuf[-6:])):
            self.counts["bad"] += 1
            return "bad signature"
        stream = (link_id, src_system, src_component)
        if stamp <= self.last.get(stream, -1):
            self.counts["replayed"] += 1
            return "replayed"
        if stamp > timestamp_now() + int(FUTURE_S * 1e5):
            self.counts["future"] += 1
            return "timestamp in the future"
        if stream not in self.last and len(self.last) >= self.max_streams:
            self.last.pop(next(iter(self.last)))  # bounded: forget the oldest stream
        self.last[stream] = stamp
        self.counts["accepted"] += 1
        return None
