"""The rig emulator: a plant FMU behind the MVP6 protocol (``fmus/adapter/PROTOCOL.md``).

:class:`RigEmulator` serves one session at a time on a UDP socket:

- **lockstep** (``Mode.LOCKSTEP``): each COMMAND frame whose first sample is
  the rig's next one is applied (the plant is stepped once per sample) and
  answered with a SENSOR frame for the same samples; a repeated COMMAND is
  answered with the kept answer, so lost frames cost time, never data.
- **real time** (``Mode.REALTIME``): the rig's clock starts at the first
  COMMAND; at the end of each sample period (``sample_period /
  realtime_factor`` wall-clock seconds) it applies the command stamped for
  that sample, or holds the previous one if it has not arrived (counted as
  late), and sends the samples in SENSOR frames of about a millisecond each.

Safety: a watchdog ramps the drive to zero (raised cosine over
``ramp_down_time`` of rig time) when no valid COMMAND has arrived for
``watchdog_timeout`` wall-clock seconds; BYE and stopping the emulator ramp
down the same way. Invalid datagrams are counted by reason and never applied.
The emulator stops (ramp-down, FAREWELL, counters written) on SIGTERM, SIGINT
and SIGHUP, and when the process that started it has gone (``parent_pid``).
A plant FMU that fails during a session ends that session (FAREWELL 2, rig
error) with the plant's reason in the log; the emulator serves on.
"""
from __future__ import annotations

import json
import math
import os
import signal
import sys
import time
from collections import Counter, deque
from dataclasses import dataclass, field

import numpy as np

from mvp.cosim.instance import FMUError
from mvp.rig import protocol
from mvp.rig.faults import FaultyLink
from mvp.rig.plant import PlantError, PlantFMU
from mvp.rig.protocol import Farewell, Frame, FrameError, Kind, Mode, Refuse

#: most SENSOR samples kept for repeats; bounds memory
_HISTORY_SAMPLES = 4096
#: watchdog timeout by mode (s): lockstep rigs are frozen while they wait, so a master may pause
#: (e.g. at the end of an acquisition); a real-time rig's drive runs on, so it must stop soon
DEFAULT_WATCHDOG_S = {"lockstep": 30.0, "realtime": 2.0}
#: real time: commands may be stamped at most this many seconds of rig time ahead
_MAX_COMMAND_LEAD = 10.0
#: s between two looks at the parent process (the main loop wakes at least every 0.1 s)
_PARENT_CHECK_S = 0.05


@dataclass
class RigSettings:
    """How the emulated rig behaves. Times in seconds."""
    sample_period: float = 1e-4
    mode: Mode = Mode.LOCKSTEP
    watchdog_timeout: float = 2.0        # wall clock, without a valid COMMAND
    ramp_down_time: float = 0.1          # rig time for the drive to reach zero
    max_samples_per_frame: int = 256     # most samples in one SENSOR frame
    sensor_frame_samples: int = 0        # real time: new samples per SENSOR frame (0: about 1 ms)
    sensor_repeat_frames: int = 3        # real time: each SENSOR frame repeats this many earlier frames' samples
    realtime_factor: float = 1.0         # rig seconds per wall-clock second (real time)


@dataclass
class _Session:
    id: int
    peer: tuple
    start_time: float                    # s, t0 of sample 0
    welcome: bytes
    last_command_wall: float             # monotonic s
    tx_sequence: int = 1                 # WELCOME was 0
    next_sample: int = 0
    drive: np.ndarray = field(default_factory=lambda: np.zeros(protocol.COMMAND_CHANNELS))
    last_reply: bytes | None = None      # lockstep: the SENSOR frame of the last COMMAND
    last_reply_key: tuple[int, int] = (-1, 0)   # (first sample, count) it answered
    clock_start: float | None = None     # real time: monotonic s of sample 0's start
    first_commanded: int | None = None   # real time: first sample a command was stamped for
    pending: dict[int, np.ndarray] = field(default_factory=dict)
    history: deque = field(default_factory=lambda: deque(maxlen=_HISTORY_SAMPLES))
    ramp: tuple[int, int, np.ndarray, Farewell] | None = None   # (first sample, samples, drive0, reason)


class RigEmulator:
    """Serves the protocol on ``link`` with ``plant`` as the rig's physics."""

    def __init__(self, plant: PlantFMU, link: FaultyLink, settings: RigSettings, log=None):
        self.plant = plant
        self.link = link
        self.settings = settings
        self.log = log or _print_log
        self.stats: Counter[str] = Counter()
        self.session: _Session | None = None
        self.ended: dict[int, Farewell] = {}     # session id -> why it ended
        self.sessions_done = 0
        self.drive_log: list[tuple[int, int, np.ndarray]] | None = None   # (session, sample, force)
        self.stats_path: str | None = None   # JSON file rewritten at each session's end and at exit
        #: pid of the process that started the emulator: when it is gone, the emulator stops
        self.parent_pid: int | None = None
        self._stop_requested: str | None = None
        self._next_parent_check = 0.0
        #: the rig's accelerometers (its plant's nSensors) and the channels of its sensor samples
        self.n_sensors = int(getattr(plant, "n_sensors", protocol.MIN_SENSORS))
        self.channels = protocol.sensor_channels(self.n_sensors)
        #: most samples in one SENSOR frame: the setting, or fewer when so many channels do not fit
        self.frame_samples = min(settings.max_samples_per_frame, protocol.MAX_VALUES // self.channels)
        ts_wall = settings.sample_period / settings.realtime_factor
        self.block = settings.sensor_frame_samples or max(1, round(1e-3 / ts_wall))
        self.block = min(self.block, self.frame_samples)

    # ---- main loop -------------------------------------------------------
    def request_stop(self, signum: int | None = None, _frame=None) -> None:
        """Ask :meth:`serve` to ramp down and return (also the SIGTERM, SIGINT and SIGHUP handler)."""
        if signum is None:
            self._stop_requested = "stop requested"
        else:
            self._stop_requested = f"stop requested ({signal.Signals(signum).name})"

    def parent_gone(self, now: float) -> bool:
        """Whether the process that started the emulator has ended (looked at every 50 ms).

        How: the parent passes its pid (``--parent-pid``) and the emulator compares it with
        ``os.getppid()``. When a process dies, however it dies (SIGKILL included), the kernel
        re-parents its children to init or to the nearest subreaper, so ``getppid()`` changes
        at once and never changes back; comparing with the pid the parent gave covers the
        parent dying before the emulator first looked. The alternatives are less robust:
        ``prctl(PR_SET_PDEATHSIG)`` is Linux-only, fires when the parent's *thread* that
        started the child ends (a master starting the emulator from a worker thread), and
        must be set between fork and exec; a pipe whose EOF means "gone" stays open as long
        as any other process holds its write end (children the master forks, e.g.
        multiprocessing workers, inherit it), so the EOF may never come.
        """
        if self.parent_pid is None or now < self._next_parent_check:
            return False
        self._next_parent_check = now + _PARENT_CHECK_S
        return os.getppid() != self.parent_pid

    def serve(self, max_sessions: int = 1, idle_timeout: float = 60.0, max_runtime: float = 3600.0) -> str:
        """Serve sessions until ``max_sessions`` ended (0: no limit), ``idle_timeout`` s
        without a session, ``max_runtime`` s in all, or a stop request. Returns why it stopped."""
        t_end = time.monotonic() + max_runtime
        idle_since = time.monotonic()
        while True:
            now = time.monotonic()
            if self._stop_requested:
                why = self._stop_requested
                break
            if self.parent_gone(now):
                why = f"parent process {self.parent_pid} gone"
                break
            if now >= t_end:
                why = "maximum run time reached"
                break
            if self.session is None:
                if max_sessions and self.sessions_done >= max_sessions:
                    why = f"{self.sessions_done} session(s) served"
                    break
                if now - idle_since >= idle_timeout:
                    why = f"no session for {idle_timeout:g} s"
                    break
            deadline = min(t_end, self._next_wakeup(now, idle_since + idle_timeout))
            item = self.link.receive(deadline)
            had_session = self.session is not None
            try:
                if item is not None:
                    self._on_datagram(*item)
                self._on_clock(time.monotonic())
            except FMUError as e:
                self._plant_failed(e)
            if had_session and self.session is None:
                idle_since = time.monotonic()
        if self.session is not None:
            self.log(f"session {self.session.id:#010x}: {why}: ramping the drive to zero")
            try:
                self._ramp_down_now(Farewell.RIG_ERROR)
            except FMUError as e:
                self._plant_failed(e)
        self.link.flush_all()
        self.log(f"stopped: {why}")
        self.write_stats(stopped=why)
        return why

    def write_stats(self, stopped: str | None = None) -> None:
        """Write the counters (and the injected faults) to ``stats_path`` as JSON, atomically."""
        if not self.stats_path:
            return
        record = {"rig": dict(self.stats), "faults": dict(self.link.counts), "sessions": self.sessions_done,
                  "stopped": stopped}
        tmp = f"{self.stats_path}.tmp"
        with open(tmp, "w") as f:
            json.dump(record, f, indent=1, sort_keys=True)
        os.replace(tmp, self.stats_path)

    def _next_wakeup(self, now: float, idle_deadline: float) -> float:
        """When the loop must look at the clock again: watchdog, next real-time block, or at the
        latest in 0.1 s (a signal does not interrupt the wait: the stop request is seen then)."""
        s = self.session
        wake = now + 0.1
        if s is None:
            return min(wake, idle_deadline)
        wake = min(wake, s.last_command_wall + self.settings.watchdog_timeout)
        if self.settings.mode == Mode.REALTIME and s.clock_start is not None:
            wake = min(wake, self._block_due(s))
        return wake

    # ---- datagrams -------------------------------------------------------
    def _on_datagram(self, data: bytes, addr: tuple) -> None:
        try:
            frame = protocol.decode(data)
        except FrameError as e:
            self.stats["frames_rejected"] += 1
            self.stats[f"frames_rejected_{e.reason}"] += 1
            return
        self.stats["frames_received"] += 1
        s = self.session
        if frame.kind == Kind.HELLO:
            self._on_hello(frame, addr)
        elif s is None or frame.session != s.id or addr != s.peer:
            self._answer_stranger(frame, addr)
        elif frame.kind == Kind.COMMAND:
            s.last_command_wall = time.monotonic()
            if self.settings.mode == Mode.LOCKSTEP:
                self._on_command_lockstep(s, frame)
            else:
                self._on_command_realtime(s, frame)
        elif frame.kind == Kind.BYE:
            self._begin_ramp_down(s, Farewell.BYE)
        else:
            self.stats["frames_unexpected"] += 1

    def _send(self, s: _Session | None, frame: Frame, addr: tuple) -> bytes:
        if s is not None:
            frame.sequence = s.tx_sequence
            s.tx_sequence += 1
        data = protocol.encode(frame)
        self.link.send(data, addr)
        self.stats["frames_sent"] += 1
        return data

    def _answer_stranger(self, frame: Frame, addr: tuple) -> None:
        """A frame of a session that is not the current one: tell its sender it has ended."""
        self.stats["frames_unknown_session"] += 1
        if frame.kind in (Kind.COMMAND, Kind.BYE):
            reason = self.ended.get(frame.session, Farewell.UNKNOWN_SESSION)
            self._send(None, Frame(Kind.FAREWELL, frame.session, 0, 0, np.zeros((0, 0)), int(reason)), addr)

    def _on_hello(self, frame: Frame, addr: tuple) -> None:
        s = self.session
        if s is not None:
            if frame.session == s.id and addr == s.peer:
                self.link.send(s.welcome, addr)        # our WELCOME was lost: the same again
            else:
                self._refuse(frame, addr, Refuse.BUSY)
            return
        config = frame.values[0]
        st = self.settings
        C = protocol.Config
        if frame.session == 0 or config[C.MAX_SAMPLES_PER_FRAME] < 1:
            return self._refuse(frame, addr, Refuse.CONFIG, "no session id or no samples per frame")
        if abs(config[C.SAMPLE_PERIOD] - st.sample_period) > 1e-9 * st.sample_period:
            return self._refuse(frame, addr, Refuse.SAMPLE_PERIOD, f"the adapter's sample period is "
                                f"{config[C.SAMPLE_PERIOD]:.9g} s, the rig's {st.sample_period:.9g} s")
        if config[C.COMMAND_CHANNELS] != protocol.COMMAND_CHANNELS:
            return self._refuse(frame, addr, Refuse.CHANNELS, f"the adapter has {config[C.COMMAND_CHANNELS]:g} "
                                f"command channels, the rig {protocol.COMMAND_CHANNELS}")
        if config[C.SENSOR_CHANNELS] != self.channels:
            asked = config[C.SENSOR_CHANNELS]
            return self._refuse(frame, addr, Refuse.CHANNELS, (
                f"the adapter asks for {asked:g} sensor channels (nSensors = {asked - protocol.PLATFORM_CHANNELS:g} "
                f"accelerometers + {protocol.PLATFORM_CHANNELS}), the rig's plant has {self.n_sensors} "
                f"accelerometers ({self.channels} sensor channels)"))
        if config[C.MODE] != st.mode:
            return self._refuse(frame, addr, Refuse.MODE, f"the adapter asks for mode {config[C.MODE]:g}, "
                                f"the rig runs in mode {int(st.mode)} ({st.mode.name.lower()})")
        start_time = float(config[C.START_TIME])
        try:
            reading = self.plant.start(st.sample_period, start_time)
        except (PlantError, FMUError) as e:
            self.stats["plant_errors"] += 1
            self.log(f"session {frame.session:#010x}: the plant did not start: {e}")
            return self._refuse(frame, addr, Refuse.CONFIG)
        values = np.concatenate([self._config(start_time), reading])[None, :]
        welcome = protocol.encode(Frame(Kind.WELCOME, frame.session, 0, 0, values))
        self.session = _Session(frame.session, addr, start_time, welcome, time.monotonic())
        self.link.send(welcome, addr)
        self.stats["frames_sent"] += 1
        self.stats["sessions_started"] += 1
        self.log(f"session {frame.session:#010x} from {addr[0]}:{addr[1]}: "
                 f"{st.mode.name.lower()}, Ts = {st.sample_period:g} s, t0 = {start_time:g} s")

    def _config(self, start_time: float) -> np.ndarray:
        """The rig's configuration vector (WELCOME, REFUSE)."""
        st = self.settings
        return protocol.config_vector(st.sample_period, st.mode, self.frame_samples, start_time,
                                      st.watchdog_timeout, st.ramp_down_time, self.n_sensors)

    def _refuse(self, frame: Frame, addr: tuple, reason: Refuse, detail: str = "") -> None:
        """REFUSE, with the rig's configuration (so that the adapter can say what differs)."""
        self.stats[f"hello_refused_{reason.name.lower()}"] += 1
        self.log(f"refused session {frame.session:#010x}: {reason.name.lower()}" + (f": {detail}" if detail else ""))
        start_time = float(frame.values[0][protocol.Config.START_TIME]) if frame.values.size else 0.0
        self._send(None, Frame(Kind.REFUSE, frame.session, 0, 0, self._config(start_time)[None, :], int(reason)),
                   addr)

    # ---- the plant -------------------------------------------------------
    def _apply(self, s: _Session, force: np.ndarray, late: bool = False) -> np.ndarray:
        """Hold ``force`` (N, (6,)) over the next sample; the reading at its end, (channels,).
        ``late``: the sample's command had not arrived (the previous one is held)."""
        reading = self.plant.step(s.next_sample, force)
        if self.drive_log is not None:
            self.drive_log.append((s.id, s.next_sample, np.array(force, dtype=float)))
        s.history.append((s.next_sample, reading, late))
        s.next_sample += 1
        self.stats["samples_stepped"] += 1
        return reading

    # ---- lockstep --------------------------------------------------------
    def _on_command_lockstep(self, s: _Session, frame: Frame) -> None:
        key = (frame.first_sample, frame.sample_count)
        if s.ramp is not None:
            return
        if frame.sample_count * self.channels > protocol.MAX_VALUES:
            self.stats["frames_unexpected"] += 1      # its answer would not fit a frame: not applied
            return
        if frame.first_sample == s.next_sample:
            readings = np.empty((frame.sample_count, self.channels))
            for i, force in enumerate(frame.values):
                s.drive = force
                readings[i] = self._apply(s, force)
            self.stats["commands_applied"] += frame.sample_count
            reply = Frame(Kind.SENSOR, s.id, 0, frame.first_sample, readings)
            s.last_reply, s.last_reply_key = self._send(s, reply, s.peer), key
        elif key == s.last_reply_key and s.last_reply is not None:
            self.link.send(s.last_reply, s.peer)          # the adapter missed our answer
            self.stats["commands_repeated"] += 1
        else:
            self.stats["commands_out_of_order"] += 1

    # ---- real time -------------------------------------------------------
    def _on_command_realtime(self, s: _Session, frame: Frame) -> None:
        if s.clock_start is None:
            s.clock_start = time.monotonic()
            self.log(f"session {s.id:#010x}: clock started at the first command (sample {frame.first_sample})")
        if s.first_commanded is None or frame.first_sample < s.first_commanded:
            s.first_commanded = max(frame.first_sample, s.next_sample)
        if frame.last_sample < s.next_sample:
            self.stats["command_frames_late"] += 1
        horizon = s.next_sample + _MAX_COMMAND_LEAD / self.settings.sample_period
        for i, force in enumerate(frame.values):
            j = frame.first_sample + i
            if s.next_sample <= j < horizon and j not in s.pending:
                s.pending[j] = force

    def _block_due(self, s: _Session) -> float:
        """Wall-clock time at which the next block of samples ends."""
        ts_wall = self.settings.sample_period / self.settings.realtime_factor
        return s.clock_start + (s.next_sample + self.block) * ts_wall

    def _realtime_block(self, s: _Session) -> None:
        """Step the plant over the next block of samples and send them (with the samples of
        earlier blocks repeated); the status flags a late command of any sample in the frame."""
        status = 0
        first = s.next_sample
        for _ in range(self.block):
            j = s.next_sample
            late = False
            if s.ramp is not None:
                force = self._ramp_force(s, j)
                status |= protocol.SENSOR_STATUS_RAMPING
            else:
                command = s.pending.pop(j, None)
                if command is not None:
                    s.drive = command
                elif s.first_commanded is not None and j >= s.first_commanded:
                    self.stats["samples_command_late"] += 1
                    late = True
                force = s.drive
            self._apply(s, force, late)
            if s.ramp is not None and j >= s.ramp[0] + s.ramp[1] - 1:
                break
        for j in [j for j in s.pending if j < s.next_sample]:
            del s.pending[j]
        new = s.next_sample - first
        total = min(new * (1 + self.settings.sensor_repeat_frames), self.frame_samples, len(s.history))
        recent = list(s.history)[-total:]
        readings = np.array([r for _, r, _ in recent])
        if any(late for _, _, late in recent):
            status |= protocol.SENSOR_STATUS_COMMAND_LATE
        self._send(s, Frame(Kind.SENSOR, s.id, 0, recent[0][0], readings, status), s.peer)

    # ---- clock: watchdog, real-time blocks, ramps --------------------------
    def _on_clock(self, now: float) -> None:
        s = self.session
        if s is None:
            return
        if s.ramp is None and now - s.last_command_wall > self.settings.watchdog_timeout:
            self.stats["watchdog_trips"] += 1
            self.log(f"session {s.id:#010x}: watchdog: no command for {self.settings.watchdog_timeout:g} s, "
                     f"ramping the drive to zero")
            if self.settings.mode == Mode.REALTIME and s.clock_start is None:
                return self._end_session(s, Farewell.WATCHDOG)
            self._begin_ramp_down(s, Farewell.WATCHDOG)
            if self.session is None:
                return
        if self.settings.mode != Mode.REALTIME or s.clock_start is None:
            return
        for _ in range(100):      # catch up at most 100 blocks, then serve the socket again
            if self.session is None or time.monotonic() < self._block_due(s):
                break
            lag_us = round((time.monotonic() - self._block_due(s)) * 1e6)
            self.stats["max_block_lag_us"] = max(self.stats["max_block_lag_us"], lag_us)
            if lag_us > 50_000:
                self.stats["blocks_overrun"] += 1
            self._realtime_block(s)
            if s.ramp is not None and s.next_sample >= s.ramp[0] + s.ramp[1]:
                self._end_session(s, s.ramp[3])

    def _ramp_force(self, s: _Session, j: int) -> np.ndarray:
        first, count, drive0, _ = s.ramp
        x = min(1.0, (j - first + 1) / count)
        return drive0 * 0.5 * (1.0 + math.cos(math.pi * x))

    def _begin_ramp_down(self, s: _Session, reason: Farewell) -> None:
        """Ramp the drive to zero, then end the session (lockstep: at once; real time: on the clock)."""
        if s.ramp is not None:
            return
        samples = max(1, round(self.settings.ramp_down_time / self.settings.sample_period))
        s.ramp = (s.next_sample, samples, s.drive.copy(), reason)
        if self.settings.mode == Mode.LOCKSTEP or s.clock_start is None:
            self._ramp_down_now(reason)

    def _ramp_down_now(self, reason: Farewell) -> None:
        """Step the plant through the whole ramp at once, then end the session."""
        s = self.session
        if s.ramp is None:
            samples = max(1, round(self.settings.ramp_down_time / self.settings.sample_period))
            s.ramp = (s.next_sample, samples, s.drive.copy(), reason)
        if np.any(s.ramp[2] != 0.0):
            while s.next_sample < s.ramp[0] + s.ramp[1]:
                self._apply(s, self._ramp_force(s, s.next_sample))
        self._end_session(s, reason)

    def _plant_failed(self, error: FMUError) -> None:
        """The plant FMU failed (an FMI call returned Error or Fatal): end the session at once
        (a failed plant cannot be stepped through a ramp) and serve on."""
        self.stats["plant_errors"] += 1
        s = self.session
        if s is None:
            self.log(f"the plant failed: {error}")
            self.plant.stop()
            return
        self.log(f"session {s.id:#010x}: the plant failed at sample {s.next_sample}: {error}")
        self._end_session(s, Farewell.RIG_ERROR)

    def _end_session(self, s: _Session, reason: Farewell) -> None:
        self._send(s, Frame(Kind.FAREWELL, s.id, 0, 0, np.zeros((0, 0)), int(reason)), s.peer)
        self.plant.stop()
        self.ended[s.id] = reason
        self.session = None
        self.sessions_done += 1
        self.stats[f"sessions_ended_{reason.name.lower()}"] += 1
        self.log(f"session {s.id:#010x} ended ({reason.name.lower()}) after {s.next_sample} samples")
        self.write_stats()


def _print_log(msg: str) -> None:
    """The emulator's log line on stderr; a closed stderr (a pipe whose reader died) must not
    stop the emulator before it has ramped down."""
    try:
        print(f"mvp.rig: {msg}", file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


#: the signals that stop the emulator like Ctrl-C: a ramp-down, FAREWELL, the counters, exit 0
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGINT", "SIGHUP") if hasattr(signal, name))


def install_signal_handlers(emulator: RigEmulator) -> None:
    """SIGTERM, SIGINT and SIGHUP (its terminal closed) ramp down and stop the emulator
    instead of killing it."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, emulator.request_stop)
