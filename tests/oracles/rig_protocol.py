"""Test oracle: the MVP6 frame codec in Python, the twin of ``fmus/adapter/frame.c``.

The specification is ``fmus/adapter/PROTOCOL.md``. The product has one codec, the C one
(the adapter FMU and the rig emulator, ``fmus/rig/rig_emulator.c``, both use it); this one
exists for the tests: to speak the protocol to the emulator over a real socket
(``tests/test_rig_emulator.py``'s client), to check the C codec frame for frame
(``tests/test_protocol.py``), and to build invalid frames (:func:`corrupt`).

The frame's constants (version, sizes, limits, kinds, modes, configuration indices, status
codes) are read from ``fmus/adapter/frame.h``, where they are defined once; the header's
layout (:data:`HEADER`) and the magic are PROTOCOL.md's, checked against the C codec.

A frame carries ``values``, a float64 array of shape ``(n, c)``: ``n`` samples
of ``c`` channels starting at sample index ``first_sample``. On the wire
everything is little-endian; a frame is ``32 + 8*n*c`` bytes. A rig has ``nSensors``
accelerometers (6..``MAX_SENSORS``), so a sensor sample is ``c = nSensors + 6`` channels
(:func:`sensor_channels`): the accelerometers, then the six ``platformAccel``.
"""
from __future__ import annotations

import enum
import random
import re
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

FRAME_H = Path(__file__).resolve().parents[2] / "fmus" / "adapter" / "frame.h"


def _frame_h_constants(path: Path = FRAME_H) -> dict[str, int]:
    """Every ``#define MVP_X <integer>`` and ``MVP_X = <integer>`` enumerator of frame.h."""
    text = re.sub(r"/\*.*?\*/", " ", path.read_text(), flags=re.S)
    found = {name: int(value, 0) for name, value in re.findall(r"#define\s+(MVP_\w+)\s+(0x[0-9A-Fa-f]+|\d+)u?\b", text)}
    found.update({name: int(value, 0) for name, value in re.findall(r"\b(MVP_\w+)\s*=\s*(0x[0-9A-Fa-f]+|\d+)", text)})
    return found


_H = _frame_h_constants()


def _enum(name: str, prefix: str, *, besides: tuple[str, ...] = ()) -> type[enum.IntEnum]:
    members = {k[len(prefix):]: v for k, v in _H.items() if k.startswith(prefix) and k not in besides}
    if not members:
        raise RuntimeError(f"{FRAME_H}: no {prefix}* constants")
    return enum.IntEnum(name, members)


MAGIC = b"MVP6"
VERSION = _H["MVP_FRAME_VERSION"]
HEADER = struct.Struct("<4sBBHIIqHH")   # magic version kind status session sequence first_sample n c
HEADER_BYTES = _H["MVP_FRAME_HEADER_BYTES"]
OVERHEAD_BYTES = _H["MVP_FRAME_OVERHEAD_BYTES"]
MAX_SAMPLES = _H["MVP_FRAME_MAX_SAMPLES"]
MAX_CHANNELS = _H["MVP_FRAME_MAX_CHANNELS"]
MAX_VALUES = _H["MVP_FRAME_MAX_VALUES"]
MAX_FRAME_BYTES = OVERHEAD_BYTES + 8 * MAX_VALUES

COMMAND_CHANNELS = _H["MVP_COMMAND_CHANNELS"]     # leg forces (N)
PLATFORM_CHANNELS = _H["MVP_PLATFORM_CHANNELS"]   # platformAccel[1..6], after the accelerometers
MIN_SENSORS = _H["MVP_MIN_SENSORS"]
MAX_SENSORS = _H["MVP_MAX_SENSORS"]
CONFIG_VALUES = _H["MVP_CONFIG_VALUES"]
SENSOR_STATUS_RAMPING = _H["MVP_SENSOR_STATUS_RAMPING"]
SENSOR_STATUS_COMMAND_LATE = _H["MVP_SENSOR_STATUS_COMMAND_LATE"]


def sensor_channels(n_sensors: int) -> int:
    """Channels of a sensor sample of a rig with ``n_sensors`` accelerometers: sensorAccel[1..n_sensors]
    (m/s²) then platformAccel[1..6]."""
    return int(n_sensors) + PLATFORM_CHANNELS


#: the channel counts a SENSOR frame may have (12..18 for 6..12 accelerometers)
SENSOR_CHANNELS_RANGE = range(sensor_channels(MIN_SENSORS), sensor_channels(MAX_SENSORS) + 1)

Kind = _enum("Kind", "MVP_KIND_")
Mode = _enum("Mode", "MVP_MODE_")
Config = _enum("Config", "MVP_CONFIG_", besides=("MVP_CONFIG_VALUES",))          # index into the configuration vector of HELLO and WELCOME
Refuse = _enum("Refuse", "MVP_REFUSE_")
Farewell = _enum("Farewell", "MVP_FAREWELL_")

#: (n, the channel counts c may be) of each kind; ``None`` for n means "any n >= 1". The session
#: layer then takes only its own c (SENSOR: the session's sensor channels, WELCOME: 8 + those).
SHAPES: dict[Kind, tuple[int | None, range]] = {
    Kind.HELLO: (1, range(CONFIG_VALUES, CONFIG_VALUES + 1)),
    Kind.WELCOME: (1, range(CONFIG_VALUES + SENSOR_CHANNELS_RANGE.start, CONFIG_VALUES + SENSOR_CHANNELS_RANGE.stop)),
    Kind.REFUSE: (1, range(CONFIG_VALUES, CONFIG_VALUES + 1)),
    Kind.COMMAND: (None, range(COMMAND_CHANNELS, COMMAND_CHANNELS + 1)),
    Kind.SENSOR: (None, SENSOR_CHANNELS_RANGE),
    Kind.BYE: (0, range(0, 1)),
    Kind.FAREWELL: (0, range(0, 1)),
}


class FrameError(ValueError):
    """A datagram is not a valid frame; ``reason`` names the rule it breaks.

    The reasons, in the order they are checked, are the C codec's:
    ``too_short``, ``bad_magic``, ``bad_version``, ``bad_kind``, ``too_large``,
    ``bad_length``, ``bad_checksum``, ``bad_shape``, ``not_finite``.
    """

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@dataclass
class Frame:
    """One protocol frame. ``values`` has shape (n, c), float64."""
    kind: Kind
    session: int
    sequence: int = 0
    first_sample: int = 0
    values: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    status: int = 0

    @property
    def sample_count(self) -> int:
        return int(self.values.shape[0])

    @property
    def last_sample(self) -> int:
        """Index of the last sample the frame carries."""
        return self.first_sample + self.sample_count - 1


def encode(frame: Frame) -> bytes:
    """The datagram of ``frame`` (does not check the kind's shape, so tests can build bad frames)."""
    values = np.ascontiguousarray(frame.values, dtype="<f8")
    if values.ndim != 2:
        raise ValueError("values must be a 2-D array (samples, channels)")
    n, c = values.shape
    if n > MAX_SAMPLES or c > MAX_CHANNELS or n * c > MAX_VALUES:
        raise ValueError(f"frame of {n} x {c} values exceeds the protocol's limits")
    body = HEADER.pack(MAGIC, VERSION, int(frame.kind), frame.status, frame.session,
                       frame.sequence, frame.first_sample, n, c) + values.tobytes()
    return body + struct.pack("<I", zlib.crc32(body))


def decode(data: bytes) -> Frame:
    """The frame in the datagram ``data``; raises :class:`FrameError` if it is not valid."""
    if len(data) < OVERHEAD_BYTES:
        raise FrameError("too_short")
    magic, version, kind, status, session, sequence, first, n, c = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise FrameError("bad_magic")
    if version != VERSION:
        raise FrameError("bad_version")
    if kind not in Kind._value2member_map_:
        raise FrameError("bad_kind")
    if n > MAX_SAMPLES or c > MAX_CHANNELS or n * c > MAX_VALUES:
        raise FrameError("too_large")
    if len(data) != OVERHEAD_BYTES + 8 * n * c:
        raise FrameError("bad_length")
    (crc,) = struct.unpack_from("<I", data, len(data) - 4)
    if crc != zlib.crc32(memoryview(data)[:-4]):
        raise FrameError("bad_checksum")
    kind = Kind(kind)
    want_n, want_c = SHAPES[kind]
    if c not in want_c or (n < 1 if want_n is None else n != want_n):
        raise FrameError("bad_shape")
    values = np.frombuffer(data, dtype="<f8", count=n * c, offset=HEADER_BYTES).reshape(n, c)
    if not np.all(np.isfinite(values)):
        raise FrameError("not_finite")
    return Frame(kind, session, sequence, first, values.astype(np.float64), status)


def config_vector(sample_period: float, mode: Mode, max_samples_per_frame: int, start_time: float,
                  watchdog_timeout: float = 0.0, ramp_down_time: float = 0.0,
                  n_sensors: int = MIN_SENSORS) -> np.ndarray:
    """The configuration vector of HELLO, WELCOME and REFUSE (PROTOCOL.md), shape (8,), of a side
    with ``n_sensors`` accelerometers."""
    v = np.zeros(CONFIG_VALUES)
    v[Config.SAMPLE_PERIOD] = sample_period
    v[Config.COMMAND_CHANNELS] = COMMAND_CHANNELS
    v[Config.SENSOR_CHANNELS] = sensor_channels(n_sensors)
    v[Config.MODE] = int(mode)
    v[Config.MAX_SAMPLES_PER_FRAME] = max_samples_per_frame
    v[Config.START_TIME] = start_time
    v[Config.WATCHDOG_TIMEOUT] = watchdog_timeout
    v[Config.RAMP_DOWN_TIME] = ramp_down_time
    return v


# ---- invalid frames (what the emulator's corruption fault makes, for the tests to send) --------

CORRUPTIONS = ("bit_flip", "truncate", "version", "checksum", "magic", "shape", "nan")


def recrc(data: bytearray) -> bytes:
    """``data`` with its trailing CRC-32 recomputed."""
    struct.pack_into("<I", data, len(data) - 4, zlib.crc32(bytes(data[:-4])))
    return bytes(data)


#: a kind whose shape differs from the key's (COMMAND 6 channels, SENSOR 12..18, HELLO and REFUSE 8, ...)
_WRONG_SHAPE_KIND = {
    Kind.HELLO: Kind.SENSOR, Kind.WELCOME: Kind.COMMAND, Kind.REFUSE: Kind.SENSOR, Kind.COMMAND: Kind.SENSOR,
    Kind.SENSOR: Kind.COMMAND, Kind.BYE: Kind.COMMAND, Kind.FAREWELL: Kind.SENSOR,
}


def corrupt(data: bytes, how: str, rng: random.Random) -> bytes:
    """An invalid variant of the valid frame ``data`` (``how``: one of :data:`CORRUPTIONS`).

    A datagram too short to be a frame is only ever bit-flipped or truncated.
    """
    if len(data) < OVERHEAD_BYTES:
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
        b[4] = VERSION + 1 + rng.randrange(250)
        return recrc(b)
    if how == "checksum":
        b[-1 - rng.randrange(4)] ^= 1 + rng.randrange(255)
        return bytes(b)
    if how == "magic":
        b[rng.randrange(4)] ^= 1 + rng.randrange(255)
        return recrc(b)
    if how == "shape":
        # another kind with a correct checksum: its n x c is then the wrong one
        b[5] = _WRONG_SHAPE_KIND.get(b[5], Kind.COMMAND)
        return recrc(b)
    if how == "nan":
        n, c = struct.unpack_from("<HH", b, 24)
        if n * c == 0:
            return corrupt(data, "checksum", rng)
        i = rng.randrange(n * c)
        struct.pack_into("<d", b, HEADER_BYTES + 8 * i, float("nan"))
        return recrc(b)
    raise ValueError(how)
