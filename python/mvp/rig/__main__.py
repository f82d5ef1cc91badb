"""``python -m mvp.rig``: run the rig emulator (a plant FMU behind the MVP6 protocol).

Example (lockstep, the compiled simplified plant, 10 kg payload)::

    python -m mvp.rig --plant fmus/build/SimplifiedPlant.fmu --param payloadMass=10 \\
        --sample-period 1e-4 --port 50600

Then point the HardwareAdapter FMU at it (``rigAddress``, ``rigPort``,
``samplePeriod``, ``mode``). Most callers use :func:`mvp.rig.start_emulator`.
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import sys

import numpy as np

from .emulator import DEFAULT_WATCHDOG_S, RigEmulator, RigSettings, install_signal_handlers
from .faults import Faults, FaultyLink
from .plant import PlantFMU
from .protocol import Mode


def _param(text: str) -> tuple[str, float | list[float]]:
    name, _, value = text.partition("=")
    if not name or not value:
        raise argparse.ArgumentTypeError(f"expected name=value, got {text!r}")
    value = value.strip()
    if value.startswith("["):
        return name, [float(x) for x in json.loads(value)]
    return name, float(value)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m mvp.rig", description=__doc__.splitlines()[0])
    p.add_argument("--plant", required=True, help="plant FMU (Co-Simulation, binary for this platform)")
    p.add_argument("--param", action="append", type=_param, default=[], metavar="NAME=VALUE",
                   help="plant parameter (repeatable); arrays as NAME=[a,b,c]")
    p.add_argument("--params-json", help="JSON file of plant parameters {name: value or list}")
    p.add_argument("--tolerance", type=float, help="tolerance passed to the plant's fmi2SetupExperiment")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (loopback by default)")
    p.add_argument("--port", type=int, default=0, help="UDP port (0: any free port; see --ready-file)")
    p.add_argument("--ready-file", help="write the bound port here once listening")
    p.add_argument("--mode", choices=["lockstep", "realtime"], default="lockstep")
    p.add_argument("--sample-period", type=float, default=1e-4, help="rig sample period Ts (s)")
    p.add_argument("--realtime-factor", type=float, default=1.0, help="rig seconds per wall-clock second")
    p.add_argument("--sensor-frame-samples", type=int, default=0,
                   help="real time: new samples per SENSOR frame (0: about 1 ms of wall clock)")
    p.add_argument("--sensor-repeat-frames", type=int, default=3,
                   help="real time: each SENSOR frame also repeats this many earlier frames' samples")
    p.add_argument("--max-samples-per-frame", type=int, default=256)
    p.add_argument("--watchdog", type=float, default=None,
                   help="s without a command before ramping down (default: 30 lockstep, where a master may "
                        "pause between steps; 2 real time)")
    p.add_argument("--ramp-down", type=float, default=0.1, help="ramp-down time (s of rig time)")
    p.add_argument("--sessions", type=int, default=1, help="sessions to serve before exiting (0: no limit)")
    p.add_argument("--idle-timeout", type=float, default=60.0, help="exit after this long without a session (s)")
    p.add_argument("--max-runtime", type=float, default=3600.0, help="exit after this long in any case (s)")
    p.add_argument("--stats-file", help="JSON counters, rewritten at each session's end and at exit")
    p.add_argument("--drive-log", help="write every applied drive sample here (.npz: session, sample, force)")
    g = p.add_argument_group("fault injection (both directions, per datagram)")
    g.add_argument("--latency", type=float, default=0.0, help="s")
    g.add_argument("--jitter", type=float, default=0.0, help="s, uniform in [0, jitter]")
    g.add_argument("--loss", type=float, default=0.0, help="probability")
    g.add_argument("--duplicate", type=float, default=0.0, help="probability")
    g.add_argument("--reorder", type=float, default=0.0, help="probability of a 2 ms hold-back")
    g.add_argument("--corrupt", type=float, default=0.0, help="probability of an invalid variant")
    g.add_argument("--seed", type=int, default=0)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    params = dict(json.load(open(args.params_json))) if args.params_json else {}
    params.update(dict(args.param))
    plant = PlantFMU(args.plant, params, tolerance=args.tolerance)
    settings = RigSettings(
        sample_period=args.sample_period, mode=Mode[args.mode.upper()],
        watchdog_timeout=args.watchdog or DEFAULT_WATCHDOG_S[args.mode],
        ramp_down_time=args.ramp_down, max_samples_per_frame=args.max_samples_per_frame,
        sensor_frame_samples=args.sensor_frame_samples, sensor_repeat_frames=args.sensor_repeat_frames,
        realtime_factor=args.realtime_factor)
    faults = Faults(latency=args.latency, jitter=args.jitter, loss=args.loss, duplicate=args.duplicate,
                    reorder=args.reorder, corrupt=args.corrupt, seed=args.seed)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    sock.bind((args.host, args.port))
    host, port = sock.getsockname()
    emulator = RigEmulator(plant, FaultyLink(sock, faults), settings)
    emulator.stats_path = args.stats_file
    if args.drive_log:
        emulator.drive_log = []
    install_signal_handlers(emulator)
    emulator.log(f"listening on {host}:{port} ({args.mode}, Ts = {args.sample_period:g} s, plant {args.plant})")
    if args.ready_file:
        tmp = args.ready_file + ".tmp"
        with open(tmp, "w") as f:
            f.write(f"{port}\n")
        os.replace(tmp, args.ready_file)
    try:
        emulator.serve(args.sessions, args.idle_timeout, args.max_runtime)
    finally:
        if args.drive_log and emulator.drive_log is not None:
            log = emulator.drive_log
            np.savez(args.drive_log,
                     session=np.array([e[0] for e in log], dtype=np.uint32),
                     sample=np.array([e[1] for e in log], dtype=np.int64),
                     force=np.array([e[2] for e in log]).reshape(-1, 6))
        plant.close()
        sock.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
