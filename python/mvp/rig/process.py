"""Start and stop the rig emulator as a subprocess (for the master and the tests).

The emulator is told this process's pid (``--parent-pid``) and stops by itself,
ramping its drive down, if this process dies without stopping it (even by
SIGKILL). If it refuses its options (an unknown plant parameter, one the plant
rejects, ...) it exits before listening and :func:`start_emulator` raises
:class:`~mvp.rig.errors.RigError` with the emulator's one-line reason.

The emulator is the C program ``fmus/build/mvp-rig-emulator`` (``fmus/rig/rig_emulator.c``,
started through ``python -m mvp.rig``, which checks the options first), in lockstep and in
real time. While a ``with start_emulator(...)`` block runs, :func:`rig_for_port` finds the
emulator by its port (the master reads its counters for summary.json).
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Mapping, Sequence

from mvp.liveness import owned_tempdir
from mvp.rig.adapter_interface import ADAPTER_PARAMETERS
from mvp.rig.errors import RigError
from mvp.rig.faults import Faults
from mvp.rig.settings import RIG_SETTINGS_DEFAULTS, rig_settings
from mvp.paths import built_fmu

__all__ = ["ADAPTER_PARAMETERS", "RIG_SETTINGS_DEFAULTS", "RigError", "RigProcess", "emulator_for",
           "realtime_lead_samples", "rig_settings", "start_emulator", "rig_for_port"]

#: emulators running in a ``with start_emulator(...)`` block, by port
_RUNNING: dict[int, "RigProcess"] = {}

#: the emulator's one-line error before it exits (mvp.rig.__main__.ERROR_PREFIX)
_ERROR_PREFIX = "mvp.rig: error: "


class RigProcess:
    """A running emulator: ``host``, ``port``, ``stats()``, ``stop()``, ``kill()``."""

    def __init__(self, process: subprocess.Popen, host: str, port: int, mode: str, sample_period: float,
                 workdir: Path):
        self.process = process
        self.host = host
        self.port = port
        #: the accelerometers of the emulated plant (its nSensors), as the emulator reported them
        self.n_sensors = 6
        self.mode = mode
        self.sample_period = sample_period
        self.workdir = workdir
        self.stats_path = workdir / "stats.json"
        self.log_path = workdir / "rig.log"
        self.drive_log_path = workdir / "drive.npz"
        self._final_stats: dict | None = None
        self._final_log: str | None = None

    def adapter_parameters(self) -> dict[str, object]:
        """Start values that point a HardwareAdapter FMU at this emulator (and give it the rig's
        accelerometers, ``nSensors``)."""
        return {"rigAddress": self.host, "rigPort": self.port, "mode": 0 if self.mode == "lockstep" else 1,
                "samplePeriod": self.sample_period, "nSensors": self.n_sensors}

    def stats(self) -> dict:
        """The emulator's counters as last written (after each session and at exit; kept after
        the ``with`` block): ``{"rig": {...}, "faults": {...}, "sessions": n, "stopped": why}``."""
        if self._final_stats is not None:
            return self._final_stats
        try:
            return json.loads(self.stats_path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return {}

    def log(self) -> str:
        """What the emulator printed so far (kept after the ``with`` block)."""
        if self._final_log is not None:
            return self._final_log
        try:
            return self.log_path.read_text()
        except FileNotFoundError:
            return ""

    def _keep_final(self) -> None:
        """Keep the stats and the log once the process has exited (its folder may be removed)."""
        if self.process.poll() is not None and self._final_stats is None:
            self._final_stats, self._final_log = self.stats(), self.log()

    def running(self) -> bool:
        return self.process.poll() is None

    def stats_after_sessions(self, sessions: int = 1, timeout: float = 2.0) -> dict:
        """The counters once at least ``sessions`` sessions have ended (the emulator writes them
        just after its FAREWELL), waiting at most ``timeout`` s; what there is otherwise."""
        deadline = time.monotonic() + timeout
        while True:
            stats = self.stats()
            if stats.get("sessions", 0) >= sessions or time.monotonic() >= deadline or not self.running():
                return stats
            time.sleep(0.01)

    def wait(self, timeout: float = 10.0) -> int:
        """Wait for the emulator to exit by itself (after its sessions); its exit code."""
        code = self.process.wait(timeout=timeout)
        self._keep_final()
        return code

    def stop(self, timeout: float = 10.0) -> int | None:
        """Ask the emulator to ramp down and exit (SIGTERM); kill it if it has not after ``timeout`` s."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            # a stopped emulator (SIGSTOP: a stalled rig) gets SIGTERM only once it runs again: let it
            self.process.send_signal(signal.SIGCONT)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=timeout)
        self._keep_final()
        return self.process.returncode

    def kill(self) -> None:
        """Kill the emulator at once (SIGKILL), as a crashed rig computer would vanish."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=10.0)
        self._keep_final()


@contextmanager
def start_emulator(plant_fmu: str | Path, params: Mapping[str, float | Sequence[float]] | None = None, *,
                   mode: str = "lockstep", sample_period: float = 1e-4, host: str = "127.0.0.1",
                   port: int = 0, faults: Faults | None = None, watchdog_timeout: float | None = None,
                   ramp_down_time: float = 0.1, sessions: int = 0, idle_timeout: float = 600.0,
                   max_runtime: float = 3600.0, realtime_factor: float = 1.0,
                   sensor_frame_samples: int = 0, sensor_repeat_frames: int = 3,
                   tolerance: float | None = None, drive_log: bool = False,
                   workdir: str | Path | None = None, ready_timeout: float = 60.0) -> Iterator[RigProcess]:
    """Run ``python -m mvp.rig`` for the duration of a ``with`` block.

    ``plant_fmu`` is a compiled plant FMU (e.g. ``fmus/build/SimplifiedPlant.fmu``)
    and ``params`` its parameters (arrays as lists). ``sessions=0`` serves any
    number of sessions (one per adapter instance) until the block ends. The
    emulator's stats, log and drive log live in ``workdir`` (a temporary
    folder, removed afterwards, unless given). Leaving the block stops the
    emulator (SIGTERM: ramp-down, then exit); so does this process's death.

    Raises :class:`~mvp.rig.errors.RigError` if the emulator exits before listening
    (its options or the plant's parameters refused: the message is its reason).
    """
    if mode not in ("lockstep", "realtime"):
        raise ValueError(f"mode must be 'lockstep' or 'realtime', not {mode!r}")
    faults = faults or Faults()
    tmp = None
    if workdir is None:
        tmp = owned_tempdir("mvp-rig-")          # and a killed run's folder removed (mvp.liveness)
        workdir = tmp.name
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    ready = workdir / "port"
    ready.unlink(missing_ok=True)
    params_file = workdir / "params.json"
    params_file.write_text(json.dumps({k: (list(map(float, v)) if hasattr(v, "__len__") else float(v))
                                       for k, v in (params or {}).items()}))
    options = {"--plant": plant_fmu, "--params-json": params_file, "--mode": mode,
               "--sample-period": repr(float(sample_period)), "--host": host, "--port": port,
               "--ready-file": ready, "--stats-file": workdir / "stats.json", "--ramp-down": repr(ramp_down_time),
               "--sessions": sessions, "--idle-timeout": repr(idle_timeout), "--max-runtime": repr(max_runtime),
               "--realtime-factor": repr(realtime_factor), "--sensor-frame-samples": sensor_frame_samples,
               "--sensor-repeat-frames": sensor_repeat_frames,
               "--latency": repr(faults.latency), "--jitter": repr(faults.jitter), "--loss": repr(faults.loss),
               "--duplicate": repr(faults.duplicate), "--reorder": repr(faults.reorder),
               "--corrupt": repr(faults.corrupt), "--seed": faults.seed,
               "--parent-pid": os.getpid()}          # the emulator stops when this process is gone
    if tolerance is not None:
        options["--tolerance"] = repr(tolerance)
    if watchdog_timeout:
        options["--watchdog"] = repr(watchdog_timeout)
    if drive_log:
        options["--drive-log"] = workdir / "drive.npz"
    # --name=value: a negative number stays the option's value (the emulator then says what it expected)
    cmd = [sys.executable, "-m", "mvp.rig", *(f"{k}={v}" for k, v in options.items())]
    env = dict(os.environ)
    package_root = str(Path(__file__).resolve().parents[2])      # python/, holding mvp
    env["PYTHONPATH"] = package_root + os.pathsep + env.get("PYTHONPATH", "")
    log = open(workdir / "rig.log", "w")
    process = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
    log.close()
    rig = RigProcess(process, host, 0, mode, float(sample_period), workdir)
    try:
        deadline = time.monotonic() + ready_timeout
        while not ready.exists():
            if process.poll() is not None:
                raise _start_error(process.returncode, rig.log())
            if time.monotonic() > deadline:
                raise TimeoutError(f"rig emulator not listening after {ready_timeout:g} s:\n{rig.log()}")
            time.sleep(0.02)
        fields = ready.read_text().split()          # "port nSensors" (the emulator's ready file)
        rig.port = int(fields[0])
        rig.n_sensors = int(fields[1]) if len(fields) > 1 else 6
        _RUNNING[rig.port] = rig
        yield rig
    finally:
        if _RUNNING.get(rig.port) is rig:
            del _RUNNING[rig.port]
        rig.stop()
        if tmp is not None:
            tmp.cleanup()


def rig_for_port(port: int) -> RigProcess | None:
    """The emulator of a running ``with start_emulator(...)`` block listening on ``port``, if any."""
    return _RUNNING.get(int(port))


def _start_error(returncode: int, log: str) -> RigError:
    """The emulator exited before listening: its own one-line reason, or the last line it printed."""
    reasons = [line[len(_ERROR_PREFIX):] for line in log.splitlines() if line.startswith(_ERROR_PREFIX)]
    if reasons:
        return RigError(f"rig emulator refused to start: {reasons[-1]}", reason=reasons[-1],
                        returncode=returncode, log=log)
    lines = [line for line in log.splitlines() if line.strip()]
    last = lines[-1].strip() if lines else "it printed nothing"
    return RigError(f"rig emulator exited with code {returncode} before listening: {last}", reason=last,
                    returncode=returncode, log=log)


def realtime_lead_samples(sample_period: float, faults: Faults, realtime_factor: float = 1.0) -> int:
    """Samples a real-time command must be stamped ahead so that it reaches the rig in time:
    the loop's wall-clock round trip (latency and jitter both ways, up to 1 ms of sensor
    batching, 2 ms for the master's computing and scheduling) in rig samples.

    This is also the loop's delay as the controller sees it (PROTOCOL.md, real-time mode)."""
    round_trip_wall = 2 * (faults.latency + faults.jitter) + 1e-3 + 2e-3
    return max(1, math.ceil(round_trip_wall * realtime_factor / sample_period))


def _summary(stats: dict, returncode: int | None) -> str:
    if not stats:
        return f"mvp.rig: the emulator left no counters (exit code {returncode}: killed?)"
    rig, faults = stats.get("rig", {}), stats.get("faults", {})
    injected = ", ".join(f"{k} {v}" for k, v in sorted(faults.items())
                         if k.split("_")[0] in ("dropped", "duplicated", "reordered", "corrupted") and k.count("_") == 1)
    return (f"mvp.rig: emulator done: {stats.get('sessions', 0)} session(s), {rig.get('samples_stepped', 0)} samples, "
            f"{rig.get('frames_rejected', 0)} invalid frames, {rig.get('samples_command_late', 0)} samples with a late "
            f"command, {rig.get('watchdog_trips', 0)} watchdog trips; injected: {injected or 'nothing'}")


@contextmanager
def emulator_for(scenario, plant_values: dict | None = None, workdir: str | Path | None = None,
                 report=None) -> Iterator[dict[str, object]]:
    """The master's hook for ``PLANT=rig``: run the emulator for ``scenario`` and yield the
    HardwareAdapter start values that point at it.

    The emulator runs the scenario's plant (``[plant].fmu``, unless that is the rig
    itself, then ``rig.plant``) with the plant's start values of the scenario
    (``plant_values``: the caller's, e.g. :func:`mvp.scenario_values.plant_start_values`, with the
    accelerometers of ``[sensors]``: its nSensors, which the emulator reports and the adapter's
    start values carry; default ``[plant.parameters]`` alone), at the
    scenario's communication step as its sample period. When the block ends, ``report`` (default:
    print to stderr) gets a one-line summary of the rig's counters.
    """
    cfg = rig_settings(scenario)
    params = dict(scenario.plant.parameters) if plant_values is None else dict(plant_values)
    plant = str(scenario.plant.fmu)
    if plant in ("rig", "HardwareAdapter") or plant.endswith("HardwareAdapter.fmu"):
        plant = cfg["plant"]
    aliases = {"simplified": "SimplifiedPlant", "prototype": "VirtualPrototype"}
    plant_fmu = Path(plant) if plant.endswith(".fmu") else built_fmu(aliases.get(plant, plant))
    sample_period = float(scenario.simulation.step_s)
    faults = Faults(**{k: cfg[k] for k in ("latency", "jitter", "loss", "duplicate", "reorder", "corrupt", "seed")})
    with start_emulator(plant_fmu, params, mode=cfg["mode"], sample_period=sample_period,
                        faults=faults, watchdog_timeout=cfg["watchdog_timeout"],
                        ramp_down_time=cfg["ramp_down_time"], realtime_factor=cfg["realtime_factor"],
                        workdir=workdir) as rig:
        values = rig.adapter_parameters()
        if cfg["mode"] == "realtime":
            lead = cfg["command_lead_samples"] or realtime_lead_samples(sample_period, faults, cfg["realtime_factor"])
            values.update(commandLeadSamples=int(lead), commandRepeatSamples=int(cfg["command_repeat_samples"]))
        try:
            yield values
        finally:
            rig.stop()
            (report or (lambda line: print(line, file=sys.stderr)))(_summary(rig.stats(), rig.process.returncode))
