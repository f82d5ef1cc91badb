"""``python -m mvp.rig``: run the rig emulator (a plant FMU behind the MVP6 protocol).

Example (lockstep, the compiled simplified plant, 10 kg payload)::

    python -m mvp.rig --plant fmus/build/SimplifiedPlant.fmu --param payloadMass=10 \\
        --sample-period 1e-4 --port 50600

Then point the HardwareAdapter FMU at it (``rigAddress``, ``rigPort``,
``samplePeriod``, ``mode``). Most callers use :func:`mvp.rig.start_emulator`.

The emulator is the C program ``fmus/build/mvp-rig-emulator``
(``fmus/rig/rig_emulator.c``, built by ``make fmus``), in lockstep and in real
time. This process checks the options and the plant's interface (its model
description), binds the socket, extracts the plant's binary, resolves the
value references of its interface and parameters, and replaces itself with
the C program (same pid, same socket), which initialises the plant once with
the parameters before it listens. Every option is checked before the emulator
listens, the plant's parameters included: a bad one is one line on stderr,
``mvp.rig: error: argument --OPTION: what was expected``, and exit code 2.
SIGTERM, SIGINT and SIGHUP ramp the drive down and exit (code 0).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import socket
import sys
from pathlib import Path

#: the prefix of the one-line error the emulator prints before exiting with code 2
#: (:func:`mvp.rig.start_emulator` looks for it)
ERROR_PREFIX = "mvp.rig: error: "


def _fail(message: str):
    """Refuse the options: one line on stderr, ``mvp.rig: error: ...``, exit code 2."""
    print(f"{ERROR_PREFIX}{' '.join(message.split())}", file=sys.stderr, flush=True)
    sys.exit(2)


class _Parser(argparse.ArgumentParser):
    """argparse, with errors as one line (no usage block) and exit code 2."""

    def error(self, message: str):
        _fail(f"{message} (see {self.prog} --help)")


def _number(what: str, low: float, high: float = math.inf, *, low_open: bool = False, finite: bool = True):
    """An argparse type: a float in [low, high] (``low_open``: (low, high]), finite unless told."""
    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        ok = (x > low if low_open else x >= low) and x <= high and not math.isnan(x)
        if not ok or (finite and not math.isfinite(x)):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return x
    return parse


def _integer(what: str, low: int, high: int | None = None):
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if n < low or (high is not None and n > high):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return n
    return parse


_positive = _number("a positive finite number of seconds", 0.0, low_open=True)
_positive_or_inf = _number("a positive number of seconds", 0.0, low_open=True, finite=False)
_nonnegative = _number("a finite number of seconds >= 0", 0.0)
_probability = _number("a probability in [0, 1]", 0.0, 1.0)


def _param(text: str) -> tuple[str, float | list[float]]:
    name, _, value = text.partition("=")
    name, value = name.strip(), value.strip()
    if not name or not value:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE (arrays NAME=[a,b,c]), got {text!r}")
    try:
        parsed = [float(x) for x in json.loads(value)] if value.startswith("[") else float(value)
    except (ValueError, TypeError):
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE with a number or [a,b,c] as VALUE, "
                                         f"got {text!r}") from None
    if not all(math.isfinite(x) for x in (parsed if isinstance(parsed, list) else [parsed])):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return name, parsed


def _params_json(path: str) -> dict:
    """The ``--params-json`` file: {name: number or list of numbers}."""
    try:
        data = json.loads(Path(path).read_text())
    except OSError as e:
        raise ValueError(f"cannot read {path}: {e.strerror or e}") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path} is not JSON ({e})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object {{name: value or [values]}}")
    for name, value in data.items():
        values = value if isinstance(value, list) else [value]
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in values):
            raise ValueError(f"{path}: {name}: expected a finite number or a list of them, got {value!r}")
    return data


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m mvp.rig", description=__doc__.splitlines()[0])
    p.add_argument("--plant", required=True, help="plant FMU (Co-Simulation, binary for this platform)")
    p.add_argument("--param", action="append", type=_param, default=[], metavar="NAME=VALUE",
                   help="plant parameter (repeatable); arrays as NAME=[a,b,c]")
    p.add_argument("--params-json", help="JSON file of plant parameters {name: value or list}")
    p.add_argument("--tolerance", type=_number("a positive finite number", 0.0, low_open=True),
                   help="tolerance passed to the plant's fmi2SetupExperiment")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (loopback by default)")
    p.add_argument("--port", type=_integer("a UDP port in [0, 65535]", 0, 65535), default=0,
                   help="UDP port (0: any free port; see --ready-file)")
    p.add_argument("--ready-file", help="write the bound port here once listening")
    p.add_argument("--mode", choices=["lockstep", "realtime"], default="lockstep")
    p.add_argument("--sample-period", type=_positive, default=1e-4, help="rig sample period Ts (s)")
    p.add_argument("--realtime-factor", type=_number("a positive finite factor", 0.0, low_open=True), default=1.0,
                   help="rig seconds per wall-clock second")
    # the frame's limits on these two (fmus/adapter/frame.h) are checked by the C emulator, same wording
    p.add_argument("--sensor-frame-samples", type=_integer("an integer >= 0", 0), default=0,
                   help="real time: new samples per SENSOR frame (0: about 1 ms of wall clock; at most a frame's)")
    p.add_argument("--sensor-repeat-frames", type=_integer("an integer >= 0", 0), default=3,
                   help="real time: each SENSOR frame also repeats this many earlier frames' samples")
    p.add_argument("--max-samples-per-frame", type=_integer("an integer >= 1", 1), default=256,
                   help="most samples in one SENSOR frame (fewer when the plant's nSensors + 6 channels of that "
                        "many samples exceed a frame's values)")
    p.add_argument("--watchdog", type=_positive, default=None,
                   help="s without a command before ramping down (default: 30 lockstep, where a master may "
                        "pause between steps; 2 real time)")
    p.add_argument("--ramp-down", type=_nonnegative, default=0.1, help="ramp-down time (s of rig time)")
    p.add_argument("--sessions", type=_integer("an integer >= 0", 0), default=1,
                   help="sessions to serve before exiting (0: no limit)")
    p.add_argument("--idle-timeout", type=_positive_or_inf, default=60.0,
                   help="exit after this long without a session (s)")
    p.add_argument("--max-runtime", type=_positive_or_inf, default=3600.0, help="exit after this long in any case (s)")
    p.add_argument("--stats-file", help="JSON counters, rewritten at each session's end and at exit")
    p.add_argument("--drive-log", help="write every applied drive sample here (.npz: session, sample, force)")
    p.add_argument("--parent-pid", type=_integer("a process id >= 1", 1), default=None,
                   help="stop (ramp down, exit) when this process, the emulator's parent, is gone")
    g = p.add_argument_group("fault injection (both directions, per datagram)")
    g.add_argument("--latency", type=_nonnegative, default=0.0, help="s")
    g.add_argument("--jitter", type=_nonnegative, default=0.0, help="s, uniform in [0, jitter]")
    g.add_argument("--loss", type=_probability, default=0.0, help="probability")
    g.add_argument("--duplicate", type=_probability, default=0.0, help="probability")
    g.add_argument("--reorder", type=_probability, default=0.0, help="probability of a 2 ms hold-back")
    g.add_argument("--corrupt", type=_probability, default=0.0, help="probability of an invalid variant")
    g.add_argument("--seed", type=int, default=0,
                   help="the faults of the k-th datagram each way are drawn from (seed, direction, k)")
    return p


def _check_output_files(args) -> None:
    for option in ("ready_file", "stats_file", "drive_log"):
        path = getattr(args, option)
        if path and not Path(path).resolve().parent.is_dir():
            _fail(f"argument --{option.replace('_', '-')}: the folder of {path} does not exist")


#: watchdog default by mode (s without a command): a lockstep master may pause between steps
DEFAULT_WATCHDOG_S = {"lockstep": 30.0, "realtime": 2.0}
#: the C emulator's program under fmus/build (python/mvp/fmu/build.py builds it)
C_EMULATOR = "mvp-rig-emulator"


def main(argv: list[str] | None = None) -> int:
    p = parser()
    args = p.parse_args(argv)
    if not Path(args.plant).is_file():
        _fail(f"argument --plant: no such file: {args.plant}")
    params = {}
    if args.params_json:
        try:
            params = _params_json(args.params_json)
        except ValueError as e:
            _fail(f"argument --params-json: {e}")
    params.update(dict(args.param))
    _check_output_files(args)

    from mvp.contract import start_values
    from mvp.paths import BUILD_DIR
    from mvp.rig.plant import PlantError, plant_interface

    program = BUILD_DIR / C_EMULATOR
    if not program.is_file():
        _fail(f"the rig emulator {program} does not exist (run `make fmus`)")
    scalars = start_values(params)
    try:
        plant = plant_interface(args.plant, scalars)
    except PlantError as e:
        _fail(f"argument {e.option}: {e}")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        sock.bind((args.host, args.port))
    except OSError as e:
        sock.close()
        _fail(f"argument --host/--port: cannot listen on {args.host}:{args.port}: {e.strerror or e}")
    host, port = sock.getsockname()
    _exec_c_emulator(program, args, plant, scalars, sock, host, port)     # does not return
    return 0


def _exec_c_emulator(program: Path, args, plant, scalars: dict, sock, host: str, port: int) -> None:
    """Replace this process with the C emulator (fmus/rig/rig_emulator.c; its options are the
    internal interface of fmus/rig/README.md), handing over the bound socket. The plant's binary
    is extracted to a temporary folder the C program removes once it has loaded it (at exit if
    the plant has resources)."""
    import shutil
    import tempfile
    import zipfile

    from fmpy import platform as fmpy_platform

    md = plant.model_description
    member = f"binaries/{fmpy_platform}/{md.coSimulation.modelIdentifier}.so"
    folder = tempfile.mkdtemp(prefix="mvp-rig-c-")

    def refuse(message: str):
        shutil.rmtree(folder, ignore_errors=True)
        _fail(message)

    try:
        with zipfile.ZipFile(args.plant) as z:
            names = set(z.namelist())
            if member not in names:
                refuse(f"argument --plant: {Path(args.plant).name} has no binary for this platform ({member})")
            z.extractall(folder, [n for n in names if n == member or n.startswith("resources/")])
    except (OSError, zipfile.BadZipFile) as e:
        refuse(f"argument --plant: cannot read {args.plant}: {e}")
    library = Path(folder) / member
    resources = Path(folder) / "resources"
    resources.mkdir(exist_ok=True)
    options = {
        "fd": sock.fileno(), "host": host, "port": port, "library": library, "remove-dir": folder, "guid": md.guid,
        "resource-uri": resources.as_uri() + "/", "label": args.plant, "mode": args.mode,
        "sample-period": repr(args.sample_period), "realtime-factor": repr(args.realtime_factor),
        "watchdog": repr(args.watchdog or DEFAULT_WATCHDOG_S[args.mode]), "ramp-down": repr(args.ramp_down),
        "sensor-frame-samples": args.sensor_frame_samples,
        "sensor-repeat-frames": args.sensor_repeat_frames,
        "max-samples-per-frame": args.max_samples_per_frame,
        "sessions": args.sessions, "idle-timeout": repr(args.idle_timeout), "max-runtime": repr(args.max_runtime),
        "latency": repr(args.latency), "jitter": repr(args.jitter), "loss": repr(args.loss),
        "duplicate": repr(args.duplicate), "reorder": repr(args.reorder), "corrupt": repr(args.corrupt),
        "seed": args.seed,
        "force-vr": ",".join(map(str, plant.force_vrs)),
        "sensor-vr": ",".join(map(str, plant.sensor_vrs)),
        "platform-vr": ",".join(map(str, plant.platform_vrs)),
        "given-parameters": ", ".join(f"{n}={v:g}" for n, v in scalars.items()),
    }
    if plant.n_sensors is not None:
        options["n-sensors"] = f"{plant.n_sensors[0]}:{plant.n_sensors[1]}"
    rt_priority = os.environ.get("MVP_RT_PRIORITY", "").strip()
    if rt_priority:        # as the master's stepping thread (mvp.cosim.fmpy_master): SCHED_FIFO, opt-in
        if not rt_priority.isdigit() or not 1 <= int(rt_priority) <= 99:
            refuse(f"MVP_RT_PRIORITY must be an integer from 1 to 99, not {rt_priority!r}")
        options["rt-priority"] = int(rt_priority)
    for key in ("ready_file", "stats_file", "drive_log", "tolerance", "parent_pid"):
        if getattr(args, key) is not None:
            options[key.replace("_", "-")] = getattr(args, key) if key != "tolerance" else repr(args.tolerance)
    argv = [str(program)] + [f"--{k}={v}" for k, v in options.items()]
    argv += [f"--set-{kind}={vr}:{value!r}" for kind, vr, value in plant.parameters.values()]
    os.set_inheritable(sock.fileno(), True)
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(argv[0], argv)


if __name__ == "__main__":
    sys.exit(main())
