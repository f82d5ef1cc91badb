"""The HardwareAdapter FMU against the rig emulator: a real UDP socket, real FMUs through fmpy.

Each test starts ``python -m mvp.rig`` (``mvp.rig.start_emulator``) with the
compiled simplified plant and drives the compiled adapter FMU exactly as a
master drives a plant: set ``legForce``, ``doStep(k*h, h)``, get the outputs.
The reference is the same plant FMU stepped directly with the same calls.
"""
from __future__ import annotations

import re
import time

import numpy as np
import pytest
from fmpy import read_model_description

from mvp.contract import LINK_COUNTERS, MAX_SENSORS, PLATFORM_ACCEL, SENSOR_ACCEL, vector
from mvp.cosim.instance import FMULog, Instance
from mvp.rig import Faults, start_emulator

TS = 1e-4                                   # s, the campaign's sample period
PARAMS = {"payloadMass": 10.0}
FORCES = vector("legForce", 6)
#: every output channel: sensorAccel[1..MAX_SENSORS] (0 beyond nSensors) then platformAccel[1..6]
OUTPUTS = vector(SENSOR_ACCEL, MAX_SENSORS) + vector(PLATFORM_ACCEL, 6)
WIDTH = len(OUTPUTS)
COUNTERS = list(LINK_COUNTERS) + ["rigStatus"]
#: the plant with its twelve accelerometers mounted (the emulator gives the adapter its nSensors)
PARAMS12 = {**PARAMS, "nSensors": 12}




class Slave:
    """One Co-Simulation FMU driven like the master drives the plant (t = k*h), through the
    project's FMU wrapper; the FMU's log is echoed to stdout (the tests read it with capsys)."""

    def __init__(self, path, start_values: dict, name: str = "fmu"):
        self.inst = Instance(name, path, start_values, logging_on=True, log=FMULog(echo=True))
        self.vr = {n: v.valueReference for n, v in self.inst.vars.items()}
        self.k = 0

    def step(self, force, h: float = TS) -> np.ndarray:
        """Hold ``force`` (N, (6,)) over [k*h, (k+1)*h); the outputs (OUTPUTS) at its end."""
        self.inst.set_reals(dict(zip(FORCES, force)), self.k * h)
        self.inst.step(self.k * h, h)
        self.k += 1
        return self.inst.get_reals(OUTPUTS)

    def counters(self) -> dict[str, int]:
        return dict(zip(COUNTERS, self.inst.get_integers(COUNTERS)))

    def close(self) -> dict[str, int]:
        """fmi2Terminate, then the final counters (adapter; {} for other FMUs), then fmi2FreeInstance."""
        self.inst.terminate()
        final = self.counters() if "framesSent" in self.vr else {}
        self.inst.close()
        return final


def drive(n: int, amplitude_N: float = 1.0) -> np.ndarray:
    """Leg forces (n, 6), N: 40 Hz and 100 Hz lines with a raised-cosine onset over the first half."""
    t = np.arange(n)[:, None] * TS
    phase = np.arange(6)[None, :]
    onset = 0.5 * (1 - np.cos(np.pi * np.minimum(1.0, 2 * np.arange(n) / n)))[:, None]
    return amplitude_N * onset * (np.sin(2 * np.pi * 40 * t + phase) + 0.5 * np.sin(2 * np.pi * 100 * t + 2 * phase))


def run(slave: Slave, forces: np.ndarray, feedback_gain: float = 0.0) -> np.ndarray:
    """Step ``slave`` through ``forces``; with a gain, a closed loop: force_k = drive_k - gain * sensorAccel_{k-1}
    (N per m/s², sensor i on leg i, i = 1..6). Returns the outputs, (n, WIDTH)."""
    out = np.zeros((len(forces), WIDTH))
    last = np.zeros(WIDTH)
    for k, f in enumerate(forces):
        last = out[k] = slave.step(f - feedback_gain * last[:6])
    return out


def direct(plant_fmu, forces: np.ndarray, feedback_gain: float = 0.0, params: dict = PARAMS) -> np.ndarray:
    plant = Slave(plant_fmu, params, "direct")
    try:
        return run(plant, forces, feedback_gain)
    finally:
        plant.close()


# ---- the FMU itself -----------------------------------------------------------------------

def test_adapter_fmu_has_the_plant_interface(adapter_fmu, simplified_fmu):
    # fmpy's validation of the source and the build: tests/test_fmus.py, as for every FMU
    ours = {v.name: v for v in read_model_description(str(adapter_fmu)).modelVariables}
    plant = {v.name: v for v in read_model_description(str(simplified_fmu)).modelVariables}
    for name in FORCES + OUTPUTS:
        assert ours[name].causality == plant[name].causality, name
        assert ours[name].type == plant[name].type == "Real", name
        if plant[name].unit:
            assert ours[name].unit == plant[name].unit, name


# ---- lockstep: bit-identical --------------------------------------------------------------

def test_lockstep_open_and_closed_loop_are_bit_identical_to_the_plant(adapter_fmu, simplified_fmu):
    """Open loop and a closed loop (force fed back from the measured sensorAccel): the adapter's
    outputs through the emulator equal the plant stepped directly, to the last bit."""
    forces = drive(1500)
    gain = 2.0                                           # N per m/s²: a loop that reacts to every bit
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS) as rig:
        for g in (0.0, gain):
            adapter = Slave(adapter_fmu, rig.adapter_parameters(), "adapter")
            got = run(adapter, forces, g)
            counters = adapter.counters()
            adapter.close()
            want = direct(simplified_fmu, forces, g)
            assert got.tobytes() == want.tobytes(), f"gain {g}: max |diff| {np.max(np.abs(got - want)):.3g}"
            assert np.max(np.abs(want)) > 1e-3                # the run did move the platform
            assert counters["framesReceived"] == 1 + len(forces)   # WELCOME + one answer per step
            # (retransmissions may happen on a busy machine: an answer later than retransmitInterval)
            assert counters["framesRejected"] == counters["framesLost"] == 0


def test_lockstep_steps_of_many_samples(adapter_fmu, simplified_fmu):
    """A communication step of 10 samples is 10 plant samples with the force held: the outputs at the
    communication points equal the plant stepped sample by sample, bit for bit."""
    coarse = drive(1000)[::10]
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS) as rig:
        adapter = Slave(adapter_fmu, {**rig.adapter_parameters(), "maxSamplesPerFrame": 4}, "adapter")
        got = np.array([adapter.step(f, h=10 * TS) for f in coarse])
        adapter.close()
    want = direct(simplified_fmu, np.repeat(coarse, 10, axis=0))[9::10]
    assert got.tobytes() == want.tobytes()


def test_twelve_accelerometers_through_the_rig_are_bit_identical_to_the_plant(adapter_fmu, simplified_fmu):
    """nSensors = 12 on the emulated plant: the emulator reports it (the adapter's start values carry
    it), SENSOR frames carry 12 + 6 channels, and the adapter's sensorAccel[1..12] and platformAccel
    equal the 12-sensor plant stepped directly, to the last bit, open and closed loop; so do steps of
    300 samples, more than an 18-channel SENSOR frame holds (227: the adapter sends fewer a frame)."""
    forces = drive(800)
    with start_emulator(simplified_fmu, PARAMS12, sample_period=TS) as rig:
        assert rig.adapter_parameters()["nSensors"] == 12
        for g in (0.0, 2.0):
            adapter = Slave(adapter_fmu, rig.adapter_parameters(), "adapter")
            got = run(adapter, forces, g)
            counters = adapter.close()
            want = direct(simplified_fmu, forces, g, PARAMS12)
            assert got.tobytes() == want.tobytes(), f"gain {g}: max |diff| {np.max(np.abs(got - want)):.3g}"
            assert np.max(np.abs(want[:, 6:12])) > 1e-3           # accelerometers 7..12 measure
            assert counters["framesRejected"] == counters["framesLost"] == 0
        coarse = drive(1500)[::300]
        adapter = Slave(adapter_fmu, rig.adapter_parameters(), "adapter")     # maxSamplesPerFrame 256
        got = np.array([adapter.step(f, h=300 * TS) for f in coarse])
        counters = adapter.close()
    want = direct(simplified_fmu, np.repeat(coarse, 300, axis=0), params=PARAMS12)[299::300]
    assert got.tobytes() == want.tobytes()
    assert counters["framesReceived"] == 2 + 2 * len(coarse)          # WELCOME, 227 + 73 per step, FAREWELL


def test_six_accelerometers_leave_channels_7_to_12_at_zero(adapter_fmu, simplified_fmu):
    """The default (nSensors = 6 on both sides): sensorAccel[7..12] of the adapter read exactly 0."""
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS) as rig:
        adapter = Slave(adapter_fmu, rig.adapter_parameters(), "adapter")
        got = run(adapter, drive(300))
        adapter.close()
    assert np.max(np.abs(got[:, :6])) > 1e-3 and not np.any(got[:, 6:MAX_SENSORS])


@pytest.mark.parametrize("plant_sensors, adapter_sensors", [(6, 12), (12, 6), (12, 9)])
def test_a_different_number_of_accelerometers_is_refused_at_the_handshake(adapter_fmu, simplified_fmu, capsys,
                                                                         plant_sensors, adapter_sensors):
    """The adapter's nSensors against the rig's plant: REFUSE (channels) at the handshake, an fmi2Error
    whose message names the parameter and both counts, and the rig's log line names both too."""
    with start_emulator(simplified_fmu, {**PARAMS, "nSensors": plant_sensors}, sample_period=TS, sessions=0) as rig:
        with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
            Slave(adapter_fmu, {**rig.adapter_parameters(), "nSensors": adapter_sensors, "connectTimeout": 2.0},
                  "adapter")
        log = capsys.readouterr().out
        assert "refused the session: its channel counts differ" in log, log
        assert (f"the rig has {plant_sensors} accelerometers ({plant_sensors + 6} sensor channels), the adapter's "
                f"nSensors = {adapter_sensors} ({adapter_sensors + 6} sensor channels); set nSensors = {plant_sensors}"
                in log), log
        # the rig serves on: the right count is welcome
        adapter = Slave(adapter_fmu, rig.adapter_parameters(), "adapter")
        adapter.step(np.zeros(6))
        adapter.close()
        rig.stop()
        said = (f"refused session .*: channels: the adapter asks for {adapter_sensors + 6} sensor channels "
                f"\\(nSensors = {adapter_sensors} accelerometers \\+ 6\\), the rig's plant has {plant_sensors} "
                f"accelerometers \\({plant_sensors + 6} sensor channels\\)")
        assert re.search(said, rig.log()), rig.log()
        assert rig.stats()["rig"]["hello_refused_channels"] == 1


def test_nsensors_out_of_range_is_an_invalid_parameter(adapter_fmu, capsys):
    for n in (5, 13):
        with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
            Slave(adapter_fmu, {"nSensors": n}, "adapter")
        assert f"invalid parameter: nSensors = {n} is outside 6..12" in capsys.readouterr().out


def test_lockstep_through_a_bad_network_is_still_bit_identical(adapter_fmu, simplified_fmu):
    """Loss, duplication, reordering, jitter and corruption on the rig's socket cost retransmissions,
    never data: still bit-identical, and every fault shows in the counters."""
    forces = drive(800)
    faults = Faults(loss=0.03, duplicate=0.03, reorder=0.03, corrupt=0.03, jitter=5e-4, seed=11)
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS, faults=faults) as rig:
        adapter = Slave(adapter_fmu, {**rig.adapter_parameters(), "retransmitInterval": 0.004}, "adapter")
        got = run(adapter, forces)
        counters = adapter.close()
        rig.stop()
        injected = rig.stats()["faults"]
    assert got.tobytes() == direct(simplified_fmu, forces).tobytes()
    assert counters["retransmissions"] > 0 and counters["framesDuplicated"] > 0
    # every rejected frame was one the rig corrupted (or its duplicate); a few may still have
    # been on their way when the adapter closed
    assert 0 < counters["framesRejected"] <= injected["corrupted_out"] + injected.get("duplicated_out", 0)


def test_corrupted_frames_are_rejected_counted_and_never_applied(adapter_fmu, simplified_fmu):
    """Only corruption (each of: bit flip, truncation, wrong version, wrong checksum, wrong magic,
    wrong shape, NaN): the adapter rejects exactly the corrupted frames, and the outputs are exact."""
    forces = drive(1000)
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS, faults=Faults(corrupt=0.05, seed=5)) as rig:
        adapter = Slave(adapter_fmu, {**rig.adapter_parameters(), "retransmitInterval": 0.004}, "adapter")
        got = run(adapter, forces)
        counters = adapter.close()
        rig.stop()
        injected, answered_late = rig.stats()["faults"], rig.stats()["rig"].get("frames_unknown_session", 0)
    assert got.tobytes() == direct(simplified_fmu, forces).tobytes()
    # exactly the corrupted frames, but for FAREWELLs to repeated BYEs that arrived after the adapter closed
    assert injected["corrupted_out"] - answered_late <= counters["framesRejected"] <= injected["corrupted_out"]
    for how in ("bit_flip", "truncate", "version", "checksum", "magic", "shape", "nan"):
        assert injected.get(f"corrupted_out_{how}", 0) > 0, how


# ---- real time ----------------------------------------------------------------------------

@pytest.mark.serial
def test_realtime_with_loss_and_jitter_completes_and_counts(adapter_fmu, simplified_fmu):
    """Real-time mode, 2 % loss and 3 ms jitter each way, at 1 kHz for 3 s: the run completes and
    the counters report the faults (a jitter beyond the frames' spacing of about 1 ms reorders
    some; below it, reordering needs a busy machine to bunch the frames). The rig applies the command of step k at sample k + L
    (L = commandLeadSamples), so until the first command that reached the rig late (rig status
    bit 2, e.g. when a busy machine stalls the master for more than L samples) or the first sensor
    sample that never arrived, the outputs are those of the plant driven by the delayed commands,
    bit for bit."""
    ts, n, lead = 1e-3, 3000, 100      # 100 ms of lead: a busy machine stalls processes for tens of ms
    t = np.arange(n)[:, None] * ts
    forces = np.sin(2 * np.pi * 40 * t + np.arange(6)[None, :]) * np.minimum(1.0, t / 0.5)
    faults = Faults(loss=0.02, jitter=3e-3, seed=3)     # jitter beyond the ~1 ms frame spacing: reorders
    with start_emulator(simplified_fmu, PARAMS, mode="realtime", sample_period=ts, faults=faults) as rig:
        adapter = Slave(adapter_fmu, {**rig.adapter_parameters(), "commandLeadSamples": lead}, "adapter")
        got, disturbed = np.empty((n, WIDTH)), np.zeros(n, dtype=bool)
        missed = 0
        for k, f in enumerate(forces):
            got[k] = adapter.step(f, h=ts)
            c = adapter.counters()
            disturbed[k] = bool(c["rigStatus"] & 2) or c["samplesMissed"] > missed
            missed = c["samplesMissed"]
        counters = adapter.counters()
        adapter.close()
        rig.stop()
        faults_injected = rig.stats()["faults"]
    assert faults_injected["dropped_in"] > 0 and faults_injected["dropped_out"] > 0
    assert counters["framesLost"] > 0 and counters["framesReordered"] > 0       # seen by the adapter
    assert counters["framesReceived"] > 0.9 * n / rig_block_samples(ts)
    delayed = np.vstack([np.zeros((lead, 6)), forces[:-lead]])
    plant = Slave(simplified_fmu, PARAMS, "direct")
    want = np.array([plant.step(f, h=ts) for f in delayed])
    plant.close()
    clean = int(np.argmax(disturbed)) if disturbed.any() else n
    assert clean >= 2 * lead, f"disturbed from step {clean} on: is the machine overloaded?"
    assert got[:clean].tobytes() == want[:clean].tobytes()


def test_realtime_first_command_lost_is_sent_again(adapter_fmu, simplified_fmu):
    """The rig's clock starts at the first COMMAND it receives. With seed 36 and 2 % loss the
    emulator drops the second datagram it receives, the session's first COMMAND (the HELLO and the
    WELCOME pass: the emulator draws each datagram's faults from (seed, direction, index)), so
    without a resend neither side would move until the rig's watchdog ended the session (2 s).
    The adapter sends the command again every retransmitInterval until the first SENSOR frame."""
    ts, n, lead = 1e-3, 300, 100
    with start_emulator(simplified_fmu, PARAMS, mode="realtime", sample_period=ts,
                        faults=Faults(loss=0.02, seed=36)) as rig:
        adapter = Slave(adapter_fmu, {**rig.adapter_parameters(), "commandLeadSamples": lead}, "adapter")
        adapter.step(np.zeros(6), h=ts)                   # the step whose command was lost
        first = adapter.counters()
        for _ in range(n - 1):
            adapter.step(np.zeros(6), h=ts)
        adapter.close()
        rig.stop()
        stats = rig.stats()
    assert stats["faults"]["dropped_in"] >= 1
    assert first["retransmissions"] >= 1                  # the first command went out again
    assert stats["rig"].get("watchdog_trips", 0) == 0 and stats["rig"]["sessions_ended_bye"] == 1


def rig_block_samples(ts: float) -> int:
    """Samples per SENSOR frame the emulator sends in real time (about 1 ms of rig time)."""
    return max(1, round(1e-3 / ts))


# ---- failures: bounded, reported -----------------------------------------------------------

@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_emulator_killed_mid_run_gives_fmi2error_within_the_timeout(adapter_fmu, simplified_fmu, mode, capsys):
    reply_timeout = 0.5
    ts = 1e-3
    with start_emulator(simplified_fmu, PARAMS, mode=mode, sample_period=ts) as rig:
        adapter = Slave(adapter_fmu, {**rig.adapter_parameters(), "replyTimeout": reply_timeout,
                                      "commandLeadSamples": 5}, "adapter")
        for _ in range(100):
            adapter.step(np.full(6, 0.1), h=ts)
        rig.kill()
        start = time.monotonic()
        with pytest.raises(Exception, match="fmi2DoStep"):
            for _ in range(1000):          # real time: the samples already buffered are used up first
                adapter.step(np.full(6, 0.1), h=ts)
        elapsed = time.monotonic() - start
        adapter.inst.close()
    # bounded: the timeout plus what was buffered (generous, to prove "never hangs", not to time it)
    assert elapsed < reply_timeout + 5.0
    log = capsys.readouterr().out
    assert "no sensor samples from the rig" in log and f"replyTimeout = {reply_timeout:g} s" in log


def test_handshake_refusal_and_absent_rig_are_errors_with_reasons(adapter_fmu, simplified_fmu, capsys):
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS, sessions=0) as rig:
        for wrong, reason in (({"samplePeriod": 2 * TS}, "its sample period differs"),
                              ({"mode": 1}, "does not run in the requested mode")):
            with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
                Slave(adapter_fmu, {**rig.adapter_parameters(), **wrong}, "adapter")
            assert reason in capsys.readouterr().out
        port = rig.port
    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):   # the emulator is gone now
        Slave(adapter_fmu, {"rigPort": port, "samplePeriod": TS, "connectTimeout": 0.3}, "adapter")
    assert "no answer from the rig" in capsys.readouterr().out
    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
        Slave(adapter_fmu, {"rigPort": 0}, "adapter")
    assert "invalid parameter: rigPort = 0" in capsys.readouterr().out


# ---- safety --------------------------------------------------------------------------------

def test_force_limit_is_enforced_in_the_adapter(adapter_fmu, simplified_fmu):
    """forceLimit = 0.5 N on a 1 N drive: the rig receives the clamped forces (outputs equal the plant
    driven by the clipped drive, bit for bit) and the clamped values are counted."""
    forces = drive(600, amplitude_N=1.0)
    limit = 0.5
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS) as rig:
        adapter = Slave(adapter_fmu, {**rig.adapter_parameters(), "forceLimit": limit}, "adapter")
        got = run(adapter, forces)
        hits = adapter.counters()["forceLimitHits"]
        adapter.close()
    clipped = np.clip(forces, -limit, limit)
    assert got.tobytes() == direct(simplified_fmu, clipped).tobytes()
    assert hits == np.count_nonzero(np.abs(forces) > limit) > 0


def test_terminate_ramps_the_drive_down_and_nan_is_never_sent(adapter_fmu, simplified_fmu, capsys):
    """fmi2Terminate: the rig ramps from the last command to zero (raised cosine), then confirms.
    A NaN leg force: fmi2Error, nothing sent, and the rig ramps down too."""
    forces = drive(300, amplitude_N=2.0)
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS, ramp_down_time=0.01, drive_log=True,
                        sessions=2) as rig:
        adapter = Slave(adapter_fmu, rig.adapter_parameters(), "adapter")
        run(adapter, forces)
        adapter.close()
        assert "the rig's drive is at zero" in capsys.readouterr().out
        second = Slave(adapter_fmu, rig.adapter_parameters(), "adapter")
        second.step(forces[0])
        with pytest.raises(Exception, match="fmi2DoStep"):
            second.step([0, 0, np.nan, 0, 0, 0])
        assert "legForce[3] = nan is not finite" in capsys.readouterr().out
        second.inst.close()
        rig.wait(timeout=10)
        log = np.load(rig.drive_log_path)
    first = log["force"][log["session"] == log["session"][0]]
    ramp = first[len(forces):]
    n = round(0.01 / TS)
    shape = 0.5 * (1 + np.cos(np.pi * np.arange(1, n + 1) / n))
    np.testing.assert_allclose(ramp, shape[:, None] * forces[-1], rtol=0, atol=1e-12)
    assert np.all(np.isfinite(log["force"]))
    assert rig.stats()["rig"]["sessions_ended_bye"] == 2
