"""MAVLink 2 signing: the key from `--mavlink-key FILE`, and codecs that sign and check with it.

The key file holds a passphrase (its text, surrounding white space stripped, UTF-8); the 32-byte secret
key is its SHA-256, as MAVProxy's `signing setup PASSPHRASE` makes it, so the same passphrase typed there
talks to the simulator. An empty or unreadable file is bad input.

Signing is pymavlink's (`MAVLink.signing`): outgoing packets carry a signature with a timestamp in
10 us units since 2015-01-01 (from the wall clock at start, then incremented per packet, as the
protocol asks); incoming ones are checked by `SigningCodec`. One change to pymavlink's check, in
`SigningCodec.check_signature`: the signature is verified *before* the packet's timestamp is stored
for its stream. pymavlink 2.4 stores it first, so a forged packet (no key needed) can push a stream's
timestamp far ahead, after which the real ground station's packets are refused as replays, and every
forged stream id (link, system, component) adds an entry to an unbounded table.
"""

from __future__ import annotations

import hashlib
import hmac
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

from cosim.errors import UsageError

SIGNING_EPOCH_S = 1420070400
"""2015-01-01T00:00:00Z, the origin of MAVLink signing timestamps."""
MAX_STREAMS = 256
"""Signed streams remembered; only packets with a valid signature make one, so a peer needs the key."""


def load_key(path: Path) -> bytes:
    """The 32-byte secret key of the passphrase in `path`; a one-line `UsageError` when there is none."""
    try:
        passphrase = Path(path).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"--mavlink-key {path}: cannot read it ({exc})") from None
    if not passphrase:
        raise UsageError(f"--mavlink-key {path}: the file is empty; write the passphrase in it")
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def signing_timestamp(wall_s: float | None = None) -> int:
    """Now (or `wall_s`) as a MAVLink signing timestamp, 10 us units since 2015-01-01."""
    return int(((time.time() if wall_s is None else wall_s) - SIGNING_EPOCH_S) * 100_000)


class SigningCodec(mavlink2.MAVLink):
    """pymavlink's MAVLink 2 codec with the signature checked before the replay timestamp is stored."""

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        signing = self.signing
        digest = hashlib.sha256(signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(msgbuf[-6:])):
            return False
        timestamp = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
        stream = (msgbuf[-13], srcSystem, srcComponent)
        known = signing.stream_timestamps.get(stream)
        if known is not None and timestamp <= known:
            return False  # a replay, or an old packet
        if known is None and (timestamp + 6000 * 1000 < signing.timestamp or
                              len(signing.stream_timestamps) >= MAX_STREAMS):
            return False  # a new stream more than a minute behind us, or one too many
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(signing.timestamp, timestamp)
        return True


def make_codecs(system_id: int, component_id: int, key: bytes | None, link_id: int = 0):
    """`(tx, rx)`: the encoder (signing every packet when there is a key) and the parser (checking, and
    letting unsigned packets through to the caller, who refuses them by `message._signed`). With a key
    both share one signing state, so the timestamp is one clock for the link."""
    tx = SigningCodec(None, srcSystem=system_id, srcComponent=component_id)
    rx = SigningCodec(None, srcSystem=system_id, srcComponent=component_id)
    rx.robust_parsing = True
    if key is not None:
        tx.signing.secret_key = key
        tx.signing.link_id = link_id
        tx.signing.timestamp = signing_timestamp()
        tx.signing.sign_outgoing = True
        tx.signing.allow_unsigned_callback = lambda codec, message_id: True
        rx.signing = tx.signing
    return tx, rx
