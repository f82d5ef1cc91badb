"""The emulator's UDP socket, with seeded faults injected on both directions.

Every datagram the emulator sends or receives passes through :class:`FaultyLink`,
which may drop it, deliver it twice, delay it (fixed latency plus uniform
jitter), hold it back so that the next one overtakes it, or corrupt it. The
faults come from one seeded random generator, so a run is reproducible up to
the timing of the operating system.

Corruption always makes the datagram invalid, each time one of: a flipped bit,
a truncation, a wrong version, a wrong checksum, a wrong magic, a wrong shape
(with a correct checksum) or a NaN value (with a correct checksum).
"""
from __future__ import annotations

import heapq
import random
import select
import socket
import struct
import time
import zlib
from collections import Counter
from dataclasses import dataclass

from mvp.rig import protocol

CORRUPTIONS = ("bit_flip", "truncate", "version", "checksum", "magic", "shape", "nan")


@dataclass
class Faults:
    """Fault injection settings; probabilities are per datagram and direction."""
    latency: float = 0.0       # s, added to every datagram
    jitter: float = 0.0        # s, extra delay drawn uniformly from [0, jitter]
    loss: float = 0.0          # probability of dropping a datagram
    duplicate: float = 0.0     # probability of delivering it twice
    reorder: float = 0.0       # probability of holding it back by reorder_delay
    reorder_delay: float = 0.002  # s
    corrupt: float = 0.0       # probability of replacing it with an invalid variant
    seed: int = 0

    def any(self) -> bool:
        return any((self.latency, self.jitter, self.loss, self.duplicate, self.reorder, self.corrupt))


def _recrc(data: bytearray) -> bytes:
    """``data`` with its trailing CRC-32 recomputed."""
    struct.pack_into("<I", data, len(data) - 4, zlib.crc32(bytes(data[:-4])))
    return bytes(data)


#: a kind whose shape differs from the key's (COMMAND 6 channels, SENSOR 12..18, HELLO and REFUSE 8, ...)
_WRONG_SHAPE_KIND = {
    protocol.Kind.HELLO: protocol.Kind.SENSOR, protocol.Kind.WELCOME: protocol.Kind.COMMAND,
    protocol.Kind.REFUSE: protocol.Kind.SENSOR, protocol.Kind.COMMAND: protocol.Kind.SENSOR,
    protocol.Kind.SENSOR: protocol.Kind.COMMAND, protocol.Kind.BYE: protocol.Kind.COMMAND,
    protocol.Kind.FAREWELL: protocol.Kind.SENSOR,
}


def corrupt(data: bytes, how: str, rng: random.Random) -> bytes:
    """An invalid variant of the valid frame ``data`` (``how``: one of :data:`CORRUPTIONS`).

    A datagram too short to be a frame is only ever bit-flipped or truncated.
    """
    if len(data) < protocol.OVERHEAD_BYTES:
        how = "bit_flip" if data and how != "truncate" else "truncate"
        if not data:
            return data
    b = bytearray(data)
    if how == "bit_flip":
        i = rng.randrange(len(b))
        b[i] ^= 1 << rng.randrange(8)
        return bytes(b)
    if how == "truncate":
        return bytes(b[: rng.randrange(len(b))])
    if how == "version":
        b[4] = protocol.VERSION + 1 + rng.randrange(250)
        return _recrc(b)
    if how == "checksum":
        b[-1 - rng.randrange(4)] ^= 1 + rng.randrange(255)
        return bytes(b)
    if how == "magic":
        b[rng.randrange(4)] ^= 1 + rng.randrange(255)
        return _recrc(b)
    if how == "shape":
        # another kind with a correct checksum: its n x c is then the wrong one
        b[5] = _WRONG_SHAPE_KIND.get(b[5], protocol.Kind.COMMAND)
        return _recrc(b)
    if how == "nan":
        n, c = struct.unpack_from("<HH", b, 24)
        if n * c == 0:
            return corrupt(data, "checksum", rng)
        i = rng.randrange(n * c)
        struct.pack_into("<d", b, protocol.HEADER_BYTES + 8 * i, float("nan"))
        return _recrc(b)
    raise ValueError(how)


class FaultyLink:
    """A bound UDP socket whose traffic suffers :class:`Faults`.

    :meth:`send` schedules a datagram; :meth:`receive` waits (at most until a
    deadline) for the next incoming datagram that is due, sending the
    scheduled outgoing ones meanwhile. ``counts`` tallies what was injected:
    ``dropped_in``, ``dropped_out``, ``duplicated_in``, ..., ``corrupted_out``.
    """

    def __init__(self, sock: socket.socket, faults: Faults | None = None):
        self.sock = sock
        self.sock.setblocking(False)
        self.faults = faults or Faults()
        self.rng = random.Random(self.faults.seed)
        self.counts: Counter[str] = Counter()
        self._outgoing: list[tuple[float, int, bytes, tuple]] = []
        self._incoming: list[tuple[float, int, bytes, tuple]] = []
        self._order = 0

    # ---- fault decisions ------------------------------------------------
    def _schedule(self, queue: list, data: bytes, addr: tuple, direction: str) -> None:
        f, rng, now = self.faults, self.rng, time.monotonic()
        if f.loss and rng.random() < f.loss:
            self.counts[f"dropped_{direction}"] += 1
            return
        copies = 1
        if f.duplicate and rng.random() < f.duplicate:
            self.counts[f"duplicated_{direction}"] += 1
            copies = 2
        if f.corrupt and rng.random() < f.corrupt:
            how = rng.choice(CORRUPTIONS)
            self.counts[f"corrupted_{direction}"] += 1
            self.counts[f"corrupted_{direction}_{how}"] += 1
            data = corrupt(data, how, rng)
        for _ in range(copies):
            delay = f.latency + (rng.uniform(0.0, f.jitter) if f.jitter else 0.0)
            if f.reorder and rng.random() < f.reorder:
                self.counts[f"reordered_{direction}"] += 1
                delay += f.reorder_delay
            self._order += 1
            heapq.heappush(queue, (now + delay, self._order, data, addr))

    # ---- public ---------------------------------------------------------
    def send(self, data: bytes, addr: tuple) -> None:
        """Send ``data`` to ``addr`` (after the injected delay, if any)."""
        self.counts["sent"] += 1
        if not self.faults.any():
            self._sendto(data, addr)
            return
        self._schedule(self._outgoing, data, addr, "out")
        self._flush(time.monotonic())

    def receive(self, deadline: float) -> tuple[bytes, tuple] | None:
        """The next incoming datagram and its sender, or ``None`` at ``deadline`` (monotonic s)."""
        while True:
            now = time.monotonic()
            self._flush(now)
            if self._incoming and self._incoming[0][0] <= now:
                _, _, data, addr = heapq.heappop(self._incoming)
                return data, addr
            wake = deadline
            for queue in (self._outgoing, self._incoming):
                if queue:
                    wake = min(wake, queue[0][0])
            if now >= deadline and wake >= deadline:
                return None
            readable, _, _ = select.select([self.sock], [], [], max(0.0, wake - now))
            if readable:
                self._drain()

    def _drain(self) -> None:
        """Read every datagram waiting on the socket into the incoming queue."""
        for _ in range(10000):
            try:
                data, addr = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionRefusedError:  # ICMP from an earlier send to a closed port
                continue
            self.counts["received"] += 1
            if self.faults.any():
                self._schedule(self._incoming, data, addr, "in")
            else:
                self._order += 1
                heapq.heappush(self._incoming, (0.0, self._order, data, addr))

    def _flush(self, now: float) -> None:
        while self._outgoing and self._outgoing[0][0] <= now:
            _, _, data, addr = heapq.heappop(self._outgoing)
            self._sendto(data, addr)

    def _sendto(self, data: bytes, addr: tuple) -> None:
        try:
            self.sock.sendto(data, addr)
        except (BlockingIOError, ConnectionRefusedError, InterruptedError):
            self.counts["send_failed"] += 1

    def flush_all(self, timeout: float = 1.0) -> None:
        """Send what is still scheduled (waiting at most ``timeout`` s for its delays)."""
        end = time.monotonic() + timeout
        while self._outgoing and time.monotonic() < end:
            self._flush(time.monotonic())
            if self._outgoing:
                time.sleep(max(0.0, min(self._outgoing[0][0] - time.monotonic(), 0.01)))
