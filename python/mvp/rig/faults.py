"""The faults the rig emulator injects on its UDP socket, both directions: the settings.

The emulator (``fmus/rig/rig_emulator.c``) may drop a datagram, deliver it twice, delay
it (fixed latency plus uniform jitter), hold it back by 2 ms so that the next one
overtakes it, or corrupt it. Corruption always makes the datagram invalid, each time one
of: a flipped bit, a truncation, a wrong version, a wrong checksum, a wrong magic, a
wrong shape (with a correct checksum) or a NaN value (with a correct checksum).

The faults of the k-th datagram received and of the k-th sent are drawn from ``seed``,
the direction and k alone: the same seed gives the same datagrams the same faults, and
a lockstep session whose datagrams do not depend on timing meets the same faults in
every run (``tests/test_rig_emulator.py``).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Faults:
    """Fault injection settings; probabilities are per datagram and direction."""
    latency: float = 0.0       # s, added to every datagram
    jitter: float = 0.0        # s, extra delay drawn uniformly from [0, jitter]
    loss: float = 0.0          # probability of dropping a datagram
    duplicate: float = 0.0     # probability of delivering it twice
    reorder: float = 0.0       # probability of holding it back by 2 ms
    corrupt: float = 0.0       # probability of replacing it with an invalid variant
    seed: int = 0
