"""The rig emulator (``python -m mvp.rig``, the C program fmus/rig/rig_emulator.c) at the protocol
level, with a real plant FMU.

A small client in this file speaks the protocol over a real UDP socket, as the
adapter FMU does (with the test oracle's codec, tests/oracles/rig_protocol.py); the tests
check the handshake's checks, that lockstep answers are the plant's outputs bit for bit,
that invalid frames are counted and never applied, that the injected faults follow the
seed, and the watchdog's ramp to zero.
"""
from __future__ import annotations

import random
import socket

import numpy as np
import pytest

from mvp.cosim.instance import Instance
from mvp.rig import Faults, start_emulator
from mvp.rig.plant import FORCE_NAMES, reading_names
from oracles import rig_protocol as protocol
from oracles.rig_protocol import Config, Farewell, Frame, FrameError, Kind, Mode, Refuse

TS = 1e-4                   # s, sample period of these tests
PARAMS = {"payloadMass": 10.0}


class Client:
    """The adapter's half of the protocol, in a few lines (a real socket; no retries)."""

    def __init__(self, port: int, session: int = 0x1234):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(("127.0.0.1", port))
        self.sock.settimeout(5.0)
        self.session = session
        self.sequence = 0

    def send(self, frame: Frame) -> None:
        frame.sequence = self.sequence
        self.sequence += 1
        self.sock.send(protocol.encode(frame))

    def receive(self) -> Frame:
        return protocol.decode(self.sock.recv(65536))

    def hello(self, sample_period=TS, mode=Mode.LOCKSTEP, channels=(6, 12)) -> Frame:
        config = protocol.config_vector(sample_period, mode, 64, 0.0)
        config[Config.COMMAND_CHANNELS], config[Config.SENSOR_CHANNELS] = channels
        self.send(Frame(Kind.HELLO, self.session, 0, 0, config[None, :]))
        return self.receive()

    def command(self, first: int, forces: np.ndarray) -> Frame:
        self.send(Frame(Kind.COMMAND, self.session, 0, first, np.atleast_2d(forces)))
        return self.receive()

    def close(self) -> None:
        self.sock.close()


def direct_plant_run(fmu_path, forces: np.ndarray, n_sensors: int = 6) -> np.ndarray:
    """Step the plant FMU directly (the project's FMU wrapper): row j of ``forces`` (N) held over
    [j*TS, (j+1)*TS); returns the readings (n_sensors accelerometers, then platformAccel) at the
    end of each sample, shape (n, n_sensors + 6)."""
    names = reading_names(n_sensors)
    out = np.empty((len(forces), len(names)))
    with Instance("direct", fmu_path, {"payloadMass": PARAMS["payloadMass"], "nSensors": n_sensors}) as inst:
        for j, f in enumerate(forces):
            inst.set_reals(dict(zip(FORCE_NAMES, f)), j * TS)
            inst.step(j * TS, TS)
            out[j] = inst.get_reals(names)
    return out


def drive(n: int, amplitude_N: float = 1.0) -> np.ndarray:
    """A two-line leg-force drive, shape (n, 6), N."""
    t = np.arange(n)[:, None] * TS
    phase = np.arange(6)[None, :]
    return amplitude_N * (np.sin(2 * np.pi * 40 * t + phase) + 0.5 * np.sin(2 * np.pi * 100 * t + 2 * phase))


def test_handshake_checks_period_channels_and_mode(simplified_fmu):
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS, sessions=0) as rig:
        c = Client(rig.port)
        for kwargs, reason in (({"sample_period": 2 * TS}, Refuse.SAMPLE_PERIOD),
                               ({"channels": (6, 6)}, Refuse.CHANNELS),
                               ({"mode": Mode.REALTIME}, Refuse.MODE)):
            answer = c.hello(**kwargs)
            assert (answer.kind, answer.status) == (Kind.REFUSE, reason)
            # REFUSE carries the rig's configuration: what it would have accepted
            assert answer.values.shape == (1, 8) and answer.values[0, Config.SAMPLE_PERIOD] == TS
            assert tuple(answer.values[0, [Config.COMMAND_CHANNELS, Config.SENSOR_CHANNELS]]) == (6, 12)
        welcome = c.hello()
        assert welcome.kind == Kind.WELCOME
        config, reading = welcome.values[0, :8], welcome.values[0, 8:]
        assert config[Config.SAMPLE_PERIOD] == TS and config[Config.MODE] == Mode.LOCKSTEP
        assert np.all(reading == 0.0)          # at rest with zero force: no acceleration
        other = Client(rig.port, session=0x999)
        busy = other.hello()
        assert (busy.kind, busy.status) == (Kind.REFUSE, Refuse.BUSY)
        c.close(), other.close()


def lockstep_answers(client, forces: np.ndarray, sizes: list[int]) -> np.ndarray:
    """Send ``forces`` in commands of ``sizes`` samples; the answers' sensor values, stacked."""
    got, j = [], 0
    for size in sizes:
        answer = client.command(j, forces[j:j + size])
        assert (answer.kind, answer.first_sample, answer.sample_count) == (Kind.SENSOR, j, size)
        got.append(answer.values)
        j += size
    return np.vstack(got)


def test_lockstep_answers_are_the_plant_bit_for_bit(simplified_fmu):
    """Commands of 1, 7 and 64 samples per frame; the answers equal a direct fmpy run exactly."""
    forces = drive(600)
    want = direct_plant_run(simplified_fmu, forces)
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS) as rig:
        c = Client(rig.port)
        assert c.hello().kind == Kind.WELCOME
        got = lockstep_answers(c, forces, [1] * 50 + [7] * 50 + [64] * 3)
        j = len(got)
        # a repeated command (the adapter lost our answer) gets the same answer, without stepping
        again = c.command(j - 64, forces[j - 64:j])
        assert again.values.tobytes() == got[-64:].tobytes()
        c.close()
    assert got.tobytes() == want[:j].tobytes()
    assert rig.stats()["rig"]["commands_repeated"] == 1


def test_twelve_accelerometers_make_sensor_frames_of_eighteen_channels(simplified_fmu):
    """A plant with nSensors = 12: the emulator says so (ready file, the adapter's start values), refuses
    a HELLO for six accelerometers (CHANNELS, with its 18 channels in the REFUSE), welcomes one for
    twelve with an 18-channel reading and at most 227 samples a frame (4096 / 18), answers commands
    with 18-channel samples equal to the plant run directly, and applies no command whose answer
    would not fit a frame."""
    forces = drive(300)
    want = direct_plant_run(simplified_fmu, forces, n_sensors=12)
    with start_emulator(simplified_fmu, {**PARAMS, "nSensors": 12}, sample_period=TS, sessions=0) as rig:
        assert rig.n_sensors == 12 and rig.adapter_parameters()["nSensors"] == 12
        c = Client(rig.port)
        refused = c.hello()
        assert (refused.kind, refused.status) == (Kind.REFUSE, Refuse.CHANNELS)
        assert refused.values[0, Config.SENSOR_CHANNELS] == 18
        welcome = c.hello(channels=(6, 18))
        assert welcome.kind == Kind.WELCOME and welcome.values.shape == (1, 8 + 18)
        assert welcome.values[0, Config.SENSOR_CHANNELS] == 18
        assert welcome.values[0, Config.MAX_SAMPLES_PER_FRAME] == 4096 // 18
        got = lockstep_answers(c, forces, [1] * 20 + [7] * 20 + [64] * 2)
        j = len(got)
        c.send(Frame(Kind.COMMAND, c.session, 0, j, np.ones((300, 6))))      # 300 x 18 > 4096: not applied
        answer = c.command(j, forces[j:j + 1])
        assert (answer.kind, answer.first_sample, answer.values.shape) == (Kind.SENSOR, j, (1, 18))
        got = np.vstack([got, answer.values])
        c.close()
        rig.stop()
        assert "the rig's plant has 12 accelerometers (18 sensor channels)" in rig.log()
    assert got.tobytes() == want[:j + 1].tobytes()
    assert np.abs(want[:, 6:12]).max() > 0                                 # accelerometers 7..12 measured
    assert rig.stats()["rig"]["frames_unexpected"] == 1


def test_the_emulator_serves_the_virtual_prototype_like_any_plant_fmu(prototype_fmu):
    """The prototype with its default effects behind the rig protocol: lockstep answers equal a
    direct run of the same FMU bit for bit (300 samples: its states include the actuators' currents,
    the leg modes and the sensor chain, all carried across frames by the emulator's one instance)."""
    forces = drive(300, amplitude_N=0.1)
    want = direct_plant_run(prototype_fmu, forces)
    with start_emulator(prototype_fmu, PARAMS, sample_period=TS) as rig:
        c = Client(rig.port)
        assert c.hello().kind == Kind.WELCOME
        got = lockstep_answers(c, forces, [1] * 20 + [7] * 20 + [64] * 2)
        c.close()
    j = len(got)
    assert got.tobytes() == want[:j].tobytes()
    assert np.abs(want[:j, 6:]).max() > 0          # the acquired signals came through the sensor chain


def test_invalid_command_frames_are_counted_and_never_applied(simplified_fmu):
    """Between valid commands, invalid variants of *other* commands (big forces) are sent:
    the answers still equal the plant driven by the valid commands only."""
    forces = drive(120)
    want = direct_plant_run(simplified_fmu, forces)
    rng = random.Random(7)
    sent_bad = {how: 0 for how in protocol.CORRUPTIONS}
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS) as rig:
        c = Client(rig.port)
        assert c.hello().kind == Kind.WELCOME
        got = []
        for j in range(len(forces)):
            how = protocol.CORRUPTIONS[j % len(protocol.CORRUPTIONS)]
            evil = Frame(Kind.COMMAND, c.session, 1000 + j, j, np.full((1, 6), 1e4))
            bad = protocol.corrupt(protocol.encode(evil), how, rng)
            with pytest.raises(FrameError):
                protocol.decode(bad)
            c.sock.send(bad)
            sent_bad[how] += 1
            got.append(c.command(j, forces[j]).values[0])
        c.close()
        rig.stop()                         # the counters are written at exit
    assert np.array(got).tobytes() == want.tobytes()
    stats = rig.stats()["rig"]
    assert stats["frames_rejected"] == sum(sent_bad.values())
    for reason in ("bad_version", "bad_checksum", "bad_magic", "bad_shape", "not_finite"):
        assert stats[f"frames_rejected_{reason}"] > 0


def _drive_under_faults(simplified_fmu, seed: int, stack) -> "RigProcess":
    """A real-time session whose datagrams do not depend on timing: eight HELLOs, then commands for
    samples 100..149 (force k on every leg for sample k), all sent at once, long before they are
    due (1 ms samples: the first is due 100 ms after the clock starts with the first command);
    then silence, so that the watchdog ends the session and the emulator exits."""
    faults = Faults(loss=0.15, duplicate=0.15, corrupt=0.15, seed=seed)
    rig = stack.enter_context(start_emulator(simplified_fmu, PARAMS, mode="realtime", sample_period=1e-3,
                                             faults=faults, watchdog_timeout=0.3, ramp_down_time=0.005,
                                             drive_log=True, sessions=1))
    c = Client(rig.port, session=0x77)
    stack.callback(c.close)
    config = protocol.config_vector(1e-3, Mode.REALTIME, 64, 0.0)
    for _ in range(8):
        c.send(Frame(Kind.HELLO, c.session, 0, 0, config[None, :]))
    for k in range(100, 150):
        c.send(Frame(Kind.COMMAND, c.session, 0, k, np.full((1, 6), float(k))))
    return rig


def test_the_injected_faults_follow_the_seed(simplified_fmu):
    """The emulator draws the faults of the k-th datagram each way from (seed, direction, k): the
    same datagrams sent twice with the same seed meet the same losses, duplicates and corruptions
    (the same commands applied, the held ones the same), another seed meets others. Lockstep or
    real time alike; the datagrams here are fixed before any answer, so timing cannot change them."""
    from contextlib import ExitStack
    with ExitStack() as stack:
        rigs = [_drive_under_faults(simplified_fmu, seed, stack) for seed in (7, 7, 8)]
        for rig in rigs:
            assert rig.wait(timeout=30) == 0                 # the watchdog ended its one session
        drives = [np.load(rig.drive_log_path)["force"][:150] for rig in rigs]
    incoming = [{k: v for k, v in rig.stats()["faults"].items() if k.endswith("_in") or "_in_" in k}
                for rig in rigs]
    applied = [{k for k in range(100, 150) if drive[k, 0] == k} for drive in drives]
    assert np.all(drives[0][:100] == 0.0) and 0 < len(applied[0]) < 50, applied[0]      # some held
    assert {"dropped_in", "duplicated_in", "corrupted_in"} <= set(incoming[0]), incoming[0]
    assert incoming[0]["dropped_in"] + incoming[0]["corrupted_in"] >= 50 - len(applied[0])
    assert drives[0].tobytes() == drives[1].tobytes() and incoming[0] == incoming[1]
    assert applied[2] != applied[0] and incoming[2] != incoming[0]


def test_watchdog_ramps_the_drive_to_zero(simplified_fmu):
    """Commands stop: after the watchdog timeout the rig ramps its drive from the last command
    to zero (raised cosine over ramp_down_time), ends the session and says so."""
    forces = drive(200, amplitude_N=5.0)
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS, watchdog_timeout=1.0,
                        ramp_down_time=0.02, drive_log=True, sessions=0) as rig:
        c = Client(rig.port)
        assert c.hello().kind == Kind.WELCOME
        for j in range(len(forces)):
            c.command(j, forces[j])
        farewell = c.receive()                 # nothing sent: the watchdog speaks
        assert (farewell.kind, farewell.status) == (Kind.FAREWELL, Farewell.WATCHDOG)
        late = c.command(len(forces), forces[-1])
        assert (late.kind, late.status) == (Kind.FAREWELL, Farewell.WATCHDOG)
        c.close()
        rig.stop()                             # the drive log is written at exit
        log = np.load(rig.drive_log_path)
    assert rig.stats()["rig"]["watchdog_trips"] == 1
    ramp = log["force"][len(forces):]
    assert len(ramp) == round(0.02 / TS)
    shape = 0.5 * (1 + np.cos(np.pi * np.arange(1, len(ramp) + 1) / len(ramp)))
    np.testing.assert_allclose(ramp, shape[:, None] * forces[-1], rtol=0, atol=1e-12)
    assert np.all(ramp[-1] == 0.0)
    assert np.all(np.diff(np.abs(ramp), axis=0) <= 1e-15)   # monotonic towards zero


@pytest.mark.serial
def test_realtime_watchdog_ramps_down_on_the_rig_clock(simplified_fmu):
    """Real time: the rig's clock starts with the first command and runs on without commands
    (holding the last one, flagged late); after the watchdog timeout the drive ramps to zero,
    the SENSOR frames say so (status bit 0), and the session ends with FAREWELL 1.

    How many samples run on before the watchdog trips depends on the wall clock, so the drive
    log and the frames are checked against what the rig recorded (its counters), exactly. Only
    that the clock ran on at all needs the emulator not to stall for almost the whole watchdog
    time (0.5 s, for 20 ms of commands) right after the first command."""
    ts, watchdog, ramp_down = 1e-3, 0.5, 0.05
    with start_emulator(simplified_fmu, PARAMS, mode="realtime", sample_period=ts, watchdog_timeout=watchdog,
                        ramp_down_time=ramp_down, drive_log=True, sessions=0) as rig:
        c = Client(rig.port)
        assert c.hello(sample_period=ts, mode=Mode.REALTIME).kind == Kind.WELCOME
        c.send(Frame(Kind.COMMAND, c.session, 0, 0, np.full((20, 6), 3.0)))
        statuses = []
        for _ in range(5000):                      # about 0.55 s of frames, bounded
            frame = c.receive()
            if frame.kind == Kind.FAREWELL:
                break
            statuses.append(frame.status)
        assert (frame.kind, frame.status) == (Kind.FAREWELL, Farewell.WATCHDOG)
        c.close()
        rig.stop()
        log = np.load(rig.drive_log_path)
    stats = rig.stats()["rig"]
    assert stats["watchdog_trips"] == 1
    force = log["force"]
    ramp_samples = round(ramp_down / ts)
    before, ramp = force[:-ramp_samples], force[-ramp_samples:]
    late = stats.get("samples_command_late", 0)
    assert np.all(before == 3.0)                       # the 20 commanded samples, then the last one held
    assert late == max(0, len(before) - 20)            # every held sample counted, no other
    assert late > 0, "no sample ran on without a command: did the emulator stall for the watchdog time?"
    assert any(s & protocol.SENSOR_STATUS_COMMAND_LATE for s in statuses)
    assert statuses[-1] & protocol.SENSOR_STATUS_RAMPING
    assert np.all(np.diff(ramp[:, 0]) <= 0) and ramp[0, 0] < 3.0 and np.all(ramp[-1] == 0.0)
