"""The MVP6 wire protocol in Python: frame encode/decode mirroring ``fmus/adapter/frame.c``.

The specification is ``fmus/adapter/PROTOCOL.md``; this module is its Python
half (the rig emulator uses it, the tests compare it with the C codec).

A frame carries ``values``, a float64 array of shape ``(n, c)``: ``n`` samples
of ``c`` channels starting at sample index ``first_sample``. On the wire
everything is little-endian; a frame is ``32 + 8*n*c`` bytes.

Version 2: a rig has ``nSensors`` accelerometers (6..:data:`MAX_SENSORS`), so a
sensor sample is ``c = nSensors + 6`` channels (:func:`sensor_channels`): the
accelerometers, then the six ``platformAccel``. A session's ``c`` is agreed in
the handshake (the configuration vector's ``SENSOR_CHANNELS``); the decoder
accepts any ``c`` of that range, the session layer only the session's.
"""
from __future__ import annotations

import enum
import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

from mvp.contract import MAX_SENSORS

MAGIC = b"MVP6"
VERSION = 2
HEADER = struct.Struct("<4sBBHIIqHH")   # magic version kind status session sequence first_sample n c
HEADER_BYTES = HEADER.size               # 28
OVERHEAD_BYTES = HEADER_BYTES + 4        # header + CRC-32
MAX_SAMPLES = 1024
MAX_CHANNELS = 64
MAX_VALUES = 4096
MAX_FRAME_BYTES = OVERHEAD_BYTES + 8 * MAX_VALUES

COMMAND_CHANNELS = 6    # leg forces (N)
PLATFORM_CHANNELS = 6   # platformAccel[1..6] (m/s², rad/s²), after the accelerometers in a sensor sample
MIN_SENSORS = 6         # accelerometers a rig has at least (as many as the DOFs); at most MAX_SENSORS
CONFIG_VALUES = 8


def sensor_channels(n_sensors: int) -> int:
    """Channels of a sensor sample of a rig with ``n_sensors`` accelerometers: sensorAccel[1..n_sensors]
    (m/s²) then platformAccel[1..6]."""
    return int(n_sensors) + PLATFORM_CHANNELS


#: the channel counts a SENSOR frame may have (12..18 for 6..12 accelerometers)
SENSOR_CHANNELS_RANGE = range(sensor_channels(MIN_SENSORS), sensor_channels(MAX_SENSORS) + 1)


class Kind(enum.IntEnum):
    HELLO = 1
    WELCOME = 2
    REFUSE = 3
    COMMAND = 4
    SENSOR = 5
    BYE = 6
    FAREWELL = 7


class Mode(enum.IntEnum):
    LOCKSTEP = 0
    REALTIME = 1


class Config(enum.IntEnum):
    """Index into the configuration vector of HELLO and WELCOME."""
    SAMPLE_PERIOD = 0          # s
    COMMAND_CHANNELS = 1
    SENSOR_CHANNELS = 2
    MODE = 3
    MAX_SAMPLES_PER_FRAME = 4
    START_TIME = 5             # s
    WATCHDOG_TIMEOUT = 6       # s (rig)
    RAMP_DOWN_TIME = 7         # s (rig)


class Refuse(enum.IntEnum):
    SAMPLE_PERIOD = 1
    CHANNELS = 2
    MODE = 3
    BUSY = 4
    CONFIG = 5


class Farewell(enum.IntEnum):
    BYE = 0
    WATCHDOG = 1
    RIG_ERROR = 2
    UNKNOWN_SESSION = 3


SENSOR_STATUS_RAMPING = 0x0001
SENSOR_STATUS_COMMAND_LATE = 0x0002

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
