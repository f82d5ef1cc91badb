"""The MVP6 frame codec (fmus/adapter/frame.c) against PROTOCOL.md and the test oracle's
(tests/oracles/rig_protocol.py), which the emulator tests speak to the rig with.

The C decoder runs in a small driver program (fmus/adapter/tests/decode_cases.c)
built with the address and undefined-behaviour sanitizers, so that any read
outside the datagram or any undefined operation fails the test instead of
passing silently.
"""
from __future__ import annotations

import random
import shutil
import struct
import subprocess
import zlib
from pathlib import Path

import re

import numpy as np
import pytest

from mvp.contract import MAX_SENSORS
from mvp.paths import FMUS_DIR
from oracles import rig_protocol as protocol
from oracles.rig_protocol import Frame, FrameError, Kind

ADAPTER_DIR = FMUS_DIR / "adapter"

#: the C decoder's result codes (frame.h, mvp_frame_result), by the Python reason
C_RESULT = {"ok": 0, "too_short": 1, "bad_magic": 2, "bad_version": 3, "bad_kind": 4, "too_large": 5,
            "bad_length": 6, "bad_checksum": 7, "bad_shape": 8, "not_finite": 9}


@pytest.fixture(scope="module")
def c_decoder(tmp_path_factory) -> Path:
    """The C decode driver, with sanitizers if the compiler has them."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.fail("no C compiler: the adapter FMU cannot be built either")
    out = tmp_path_factory.mktemp("codec") / "decode_cases"
    sources = [str(ADAPTER_DIR / "frame.c"), str(ADAPTER_DIR / "tests" / "decode_cases.c")]
    base = [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O1", "-g", "-I", str(ADAPTER_DIR), *sources,
            "-o", str(out), "-lm"]
    sanitized = subprocess.run(base[:1] + ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"] + base[1:],
                               capture_output=True, text=True)
    if sanitized.returncode != 0:
        subprocess.run(base, check=True, capture_output=True, text=True)
    return out


def c_decode(driver: Path, datagrams: list[bytes]) -> list[list[int]]:
    """Decode each datagram with the C codec: [code] or [0, kind, status, session, seq, first, n, c, crc]."""
    stdin = b"".join(struct.pack("<I", len(d)) + d for d in datagrams)
    run = subprocess.run([str(driver)], input=stdin, capture_output=True, timeout=120)
    assert run.returncode == 0, run.stderr.decode(errors="replace")[-3000:]
    lines = run.stdout.decode().splitlines()
    assert len(lines) == len(datagrams)
    return [[int(x) for x in line.split()] for line in lines]


def py_decode(data: bytes) -> list[int]:
    """The same summary as :func:`c_decode` from the Python codec."""
    try:
        f = protocol.decode(data)
    except FrameError as e:
        return [C_RESULT[e.reason]]
    return [0, int(f.kind), f.status, f.session, f.sequence, f.first_sample, f.values.shape[0],
            f.values.shape[1], zlib.crc32(data)]


def random_valid_frame(rng: np.random.Generator) -> Frame:
    kind = Kind(int(rng.integers(1, 8)))
    want_n, channels = protocol.SHAPES[kind]
    c = int(rng.choice(channels))             # SENSOR and WELCOME: any accelerometer count, 6..12
    n = int(rng.integers(1, 40)) if want_n is None else want_n
    # values of every magnitude, signed zeros and subnormals included
    values = rng.standard_normal((n, c)) * 10.0 ** rng.integers(-310, 300, size=(n, c))
    return Frame(kind, int(rng.integers(1, 2**32)), int(rng.integers(0, 2**32)),
                 int(rng.integers(-2**40, 2**40)), values, int(rng.integers(0, 2**16)))


def test_crc32_check_value(c_decoder):
    """The CRC is the standard CRC-32 (check value of "123456789" is 0xCBF43926)."""
    assert zlib.crc32(b"123456789") == 0xCBF43926
    # a valid frame the C codec accepts proves the C CRC equals zlib's on real data
    frame = protocol.encode(Frame(Kind.BYE, 7))
    assert c_decode(c_decoder, [frame])[0][0] == 0


def test_layout_matches_the_spec():
    """Offsets of PROTOCOL.md: 28-byte header, values from byte 28, CRC last; float64 little-endian."""
    values = np.arange(12.0).reshape(1, 12) + 0.5
    data = protocol.encode(Frame(Kind.SENSOR, 0x01020304, 5, -3, values, 0x0102))
    assert len(data) == 32 + 8 * 12
    assert data[:4] == b"MVP6" and data[4] == 2 and data[5] == 5
    assert struct.unpack_from("<HIIqHH", data, 6) == (0x0102, 0x01020304, 5, -3, 1, 12)
    assert struct.unpack_from("<12d", data, 28) == tuple(values.ravel())
    assert struct.unpack_from("<I", data, len(data) - 4)[0] == zlib.crc32(data[:-4])


def test_the_frame_constants_are_frame_hs_and_the_specs():
    """The frame's constants are defined once, in fmus/adapter/frame.h, which the oracle reads:
    its MVP_MAX_SENSORS is mvp.contract.MAX_SENSORS (read from modelica/MVP/PlatformData.mo), and
    its kinds, configuration indices and sizes are PROTOCOL.md's tables."""
    header = (ADAPTER_DIR / "frame.h").read_text()
    assert int(re.search(r"^#define MVP_MAX_SENSORS (\d+)\b", header, re.M).group(1)) == MAX_SENSORS == 12
    assert protocol.MAX_SENSORS == MAX_SENSORS and protocol.VERSION == 2
    assert protocol.SENSOR_CHANNELS_RANGE == range(12, MAX_SENSORS + 6 + 1)
    assert (protocol.HEADER_BYTES, protocol.OVERHEAD_BYTES) == (protocol.HEADER.size, protocol.HEADER.size + 4) == (28, 32)
    spec = (ADAPTER_DIR / "PROTOCOL.md").read_text()
    kinds = dict(re.findall(r"^\| (\d) \| ([A-Z]+) \| (?:adapter|rig) ", spec, re.M))
    assert {k.name: k.value for k in Kind} == {name: int(value) for value, name in kinds.items()}
    config = re.search(r"^\| index \| meaning \|\n\|[-:|]+\|\n((?:\| \d \|.*\n)+)", spec, re.M).group(1)
    assert [int(i) for i in re.findall(r"^\| (\d) \|", config, re.M)] == [c.value for c in protocol.Config] \
        == list(range(protocol.CONFIG_VALUES))
    assert "4D 56 50 36" in spec and protocol.MAGIC == bytes.fromhex("4D565036")


def test_sensor_frames_carry_each_accelerometer_count(c_decoder):
    """SENSOR frames of 6 + 6 to 12 + 6 channels (and WELCOME of 8 more) are valid for both codecs; 11
    or 19 channels (5 or 13 accelerometers) are not, nor a REFUSE without the rig's configuration."""
    good, bad = [], []
    for c in range(10, 21):
        sensor = protocol.encode(Frame(Kind.SENSOR, 9, 0, 0, np.ones((3, c))))
        welcome = protocol.encode(Frame(Kind.WELCOME, 9, 0, 0, np.ones((1, 8 + c))))
        (good if 12 <= c <= 18 else bad).extend([sensor, welcome])
    bad.append(protocol.encode(Frame(Kind.REFUSE, 9, 0, 0, np.zeros((0, 0)), 2)))
    good.append(protocol.encode(Frame(Kind.REFUSE, 9, 0, 0, protocol.config_vector(1e-4, 0, 64, 0.0)[None, :], 2)))
    assert [r[0] for r in (py_decode(d) for d in good)] == [0] * len(good)
    assert {py_decode(d)[0] for d in bad} == {C_RESULT["bad_shape"]}
    assert c_decode(c_decoder, good + bad) == [py_decode(d) for d in good + bad]
    config = protocol.config_vector(1e-4, protocol.Mode.LOCKSTEP, 64, 0.0, n_sensors=12)
    assert config[protocol.Config.SENSOR_CHANNELS] == 18


def test_round_trip_is_bit_exact_in_both_codecs(c_decoder):
    """Random valid frames of every kind: Python decodes its own encoding bit for bit,
    and the C codec decodes them to the same fields and re-encodes the same bytes."""
    rng = np.random.default_rng(1)
    frames = [random_valid_frame(rng) for _ in range(300)]
    datagrams = [protocol.encode(f) for f in frames]
    for f, d in zip(frames, datagrams):
        g = protocol.decode(d)
        assert (g.kind, g.session, g.sequence, g.first_sample, g.status) == \
               (f.kind, f.session, f.sequence, f.first_sample, f.status)
        assert g.values.tobytes() == f.values.tobytes()      # bits, not just ==: -0.0 and subnormals
    assert c_decode(c_decoder, datagrams) == [py_decode(d) for d in datagrams]


@pytest.mark.parametrize("how, reason", [
    ("truncate", None), ("version", "bad_version"), ("checksum", "bad_checksum"), ("magic", "bad_magic"),
    ("shape", "bad_shape"), ("nan", "not_finite"), ("bit_flip", None)])
def test_each_malformation_is_rejected_by_both(c_decoder, how, reason):
    """Every corruption the emulator can inject makes the frame invalid for both codecs, for the same reason."""
    rng = np.random.default_rng(2)
    pyrng = random.Random(3)
    bad = []
    for _ in range(200):
        f = random_valid_frame(rng)
        if how == "nan" and f.values.size == 0:
            continue
        bad.append(protocol.corrupt(protocol.encode(f), how, pyrng))
    py = [py_decode(d) for d in bad]
    assert all(r[0] != 0 for r in py)
    if reason is not None:
        assert {r[0] for r in py} == {C_RESULT[reason]}
    assert c_decode(c_decoder, bad) == py


def test_specific_invalid_frames():
    """The rules of PROTOCOL.md, "Validity", one by one (Python codec; the C one is compared above)."""
    good = protocol.encode(Frame(Kind.COMMAND, 1, 0, 0, np.ones((2, 6))))
    def reason(data):
        with pytest.raises(FrameError) as e:
            protocol.decode(data)
        return e.value.reason
    assert reason(good[:31]) == "too_short"
    assert reason(good[:-1]) == "bad_length"
    assert reason(good + b"\0") == "bad_length"
    wrong_kind = bytearray(good); wrong_kind[5] = 9
    assert reason(protocol.recrc(wrong_kind)) == "bad_kind"
    huge = bytearray(good); struct.pack_into("<HH", huge, 24, 2000, 6)
    assert reason(bytes(huge)) == "too_large"
    empty_command = protocol.encode(Frame(Kind.COMMAND, 1, 0, 0, np.zeros((0, 6))))
    assert reason(empty_command) == "bad_shape"
    inf = protocol.encode(Frame(Kind.COMMAND, 1, 0, 0, np.array([[1, 2, np.inf, 4, 5, 6.0]])))
    assert reason(inf) == "not_finite"


def test_random_bytes_never_crash_the_decoders(c_decoder):
    """Thousands of arbitrary datagrams (random bytes, random bytes behind a valid header, and
    randomly mutated valid frames): no crash or sanitizer report, and the codecs agree on each."""
    rng = np.random.default_rng(4)
    pyrng = random.Random(5)
    cases: list[bytes] = []
    for _ in range(3000):                        # arbitrary bytes, short and long
        cases.append(rng.bytes(int(rng.integers(0, 300))))
    for _ in range(3000):                        # a plausible header, then anything
        n, c = int(rng.integers(0, 5)), int(rng.choice([0, 6, 8, 12, 15, 18, 19, 20, 26, 27, 64, 65]))
        head = struct.pack("<4sBBHIIqHH", b"MVP6", protocol.VERSION, int(rng.integers(0, 9)), 0, 1, 0, 0, n, c)
        cases.append(head + rng.bytes(int(rng.integers(0, 8 * n * c + 12))))
    for _ in range(3000):                        # valid frames with random byte edits (CRC fixed or not)
        data = bytearray(protocol.encode(random_valid_frame(rng)))
        for _ in range(int(rng.integers(1, 4))):
            data[int(rng.integers(0, len(data)))] = int(rng.integers(0, 256))
        if rng.random() < 0.5:
            data = bytearray(protocol.recrc(data))
        cases.append(bytes(data))
    for _ in range(1000):
        cases.append(protocol.corrupt(protocol.encode(random_valid_frame(rng)), pyrng.choice(protocol.CORRUPTIONS),
                                    pyrng))
    assert c_decode(c_decoder, cases) == [py_decode(d) for d in cases]
