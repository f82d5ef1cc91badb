"""The compiled stepping core (``fmus/core``, built into ``fmus/build/libmvpcore.so``), bound with ctypes.

:class:`SteppingCore` holds one ``mvp_core`` structure (``fmus/core/stepping_core.h``):
the plant's and the controller's FMI functions (the addresses of
``fmi2SetReal``, ``fmi2DoStep``, ``fmi2GetReal`` and ``fmi2GetInteger`` of each
:class:`~mvp.cosim.instance.Instance`'s shared library) and components, their
value references, the master's bus, the noise values and the pacing settings.
:meth:`SteppingCore.run` steps a block of the log in C and returns when the
block ends, the controller's status outputs move, or an FMI call fails
(:attr:`SteppingCore.stop`); the master's loop (:mod:`mvp.cosim.stepping`) turns a
failure into an :class:`~mvp.cosim.instance.FMUError` through
:meth:`Instance.check`, so that the FMU's own log reaches the message.

Noise. :class:`NoiseFeed` takes over a campaign's
:class:`~mvp.noise.AccelerometerNoise`: it draws the same blocks from the same
generator(s) (:meth:`~mvp.noise.AccelerometerNoise.draw_block`, as
``AccelerometerNoise._refill``), starting with what is left of the block the
Python side already began, and hands the core a contiguous array; the core
applies exactly the operations of ``apply_at`` to the channels in use
(``channels``, the plant's nSensors); the controller's inputs beyond them are
never written, so they stay the 0 the bus starts with (``apply_at`` writes 0
there).

Pacing. :data:`PACE_SLEEP` releases step k at ``epoch + k * period`` (absolute
deadlines, ``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)``); a step released
late is never dropped: it starts at once and the following steps run back to
back until the schedule is met again (:data:`MISSED_DEADLINE_POLICY`).
:data:`PACE_MEASURE` sleeps never: something else (a real-time rig, whose samples
the plant's doStep waits for) paces the loop, and the core logs how far behind
that clock each step ends. :meth:`SteppingCore.timing` is the timing log as a
JSON-ready dictionary (summary.json's ``timing``).
"""
from __future__ import annotations

import ctypes
import functools
import time
from pathlib import Path

import numpy as np

from mvp.contract import MAX_SENSORS
from mvp.interrupts import Interrupts
from mvp.cosim.campaign import LOG_COLUMNS, Log
from mvp.paths import BUILD_DIR
from mvp.noise import AccelerometerNoise

__all__ = ["LIBRARY", "CoreUnavailable", "available", "library", "NoiseFeed", "SteppingCore", "BLOCK_STEPS",
           "PACE_OFF", "PACE_MEASURE", "PACE_SLEEP", "STOP_BLOCK_END", "STOP_STATUS", "STOP_FMI_ERROR",
           "STOP_NOT_FINITE", "CALL_NAMES", "MISSED_DEADLINE_POLICY"]

LIBRARY = BUILD_DIR / "libmvpcore.so"
ABI = 5                                   # MVP_CORE_ABI of stepping_core.h
LATENESS_BINS = 16                        # MVP_LATENESS_BINS (fmus/core/lateness.h)

#: most steps in one call into the core: the master (and Ctrl-C) gets control back at least this often
BLOCK_STEPS = 2048

PACE_OFF, PACE_MEASURE, PACE_SLEEP = 0, 1, 2
STOP_BLOCK_END, STOP_STATUS, STOP_FMI_ERROR, STOP_NOT_FINITE, STOP_BAD_CALL = 0, 1, 2, 3, 4
#: enum mvp_core_call -> the FMI function's name (as FMUError names it)
CALL_NAMES = {1: "fmi2SetReal", 2: "fmi2DoStep", 3: "fmi2GetReal", 4: "fmi2GetInteger"}

MISSED_DEADLINE_POLICY = ("a step released late is never dropped: it starts at once and the steps after it run "
                          "back to back, without sleeping, until the schedule (absolute deadlines) is met again")


class CoreUnavailable(RuntimeError):
    """The stepping core's library is missing or does not match this binding."""


_u32p = ctypes.POINTER(ctypes.c_uint)
_f64p = ctypes.POINTER(ctypes.c_double)
_i32p = ctypes.POINTER(ctypes.c_int)


class _Stage(ctypes.Structure):
    _fields_ = [("component", ctypes.c_void_p), ("set_real", ctypes.c_void_p), ("get_real", ctypes.c_void_p),
                ("do_step", ctypes.c_void_p), ("in_vr", _u32p), ("n_in", ctypes.c_int64),
                ("in_col", ctypes.c_int64), ("out_vr", _u32p), ("n_out", ctypes.c_int64),
                ("out_col", ctypes.c_int64)]


class _Timing(ctypes.Structure):
    _fields_ = [("steps", ctypes.c_int64), ("late_steps", ctypes.c_int64), ("missed_deadlines", ctypes.c_int64),
                ("sleeps", ctypes.c_int64), ("sleep_ns", ctypes.c_int64), ("worst_lateness_ns", ctypes.c_int64),
                ("worst_lateness_step", ctypes.c_int64), ("longest_step_ns", ctypes.c_int64),
                ("longest_step", ctypes.c_int64), ("last_lateness_ns", ctypes.c_int64),
                ("histogram", ctypes.c_int64 * LATENESS_BINS)]


class _Profile(ctypes.Structure):
    _fields_ = [("do_step_ns", ctypes.c_int64 * 2), ("exchange_ns", ctypes.c_int64)]


class _Core(ctypes.Structure):
    _fields_ = [("abi", ctypes.c_int32), ("jacobi", ctypes.c_int32), ("h", ctypes.c_double),
                ("bus", _f64p), ("width", ctypes.c_int64), ("stage", _Stage * 2),
                ("get_integer", ctypes.c_void_p), ("status_vr", _u32p), ("n_status", ctypes.c_int64),
                ("status", _i32p), ("last", ctypes.c_int * 4),
                ("noise", ctypes.c_int32), ("quantise", ctypes.c_int32), ("channels", ctypes.c_int64),
                ("sensor_col", ctypes.c_int64), ("input_col", ctypes.c_int64),
                ("inv_lsb", ctypes.c_double), ("lsb", ctypes.c_double),
                ("code_min", ctypes.c_double), ("code_max", ctypes.c_double),
                ("noise_values", _f64p), ("noise_len", ctypes.c_int64), ("noise_next", ctypes.c_int64),
                ("clipped", ctypes.c_int64),
                ("pace", ctypes.c_int32), ("profile", ctypes.c_int32), ("period_ns", ctypes.c_int64),
                ("deadline_ns", ctypes.c_int64),
                ("epoch_ns", ctypes.c_int64), ("epoch_step", ctypes.c_int64), ("epoch_set", ctypes.c_int32),
                ("pad0", ctypes.c_int32), ("timing", _Timing),
                ("lateness_us", ctypes.POINTER(ctypes.c_float)), ("lateness_len", ctypes.c_int64),
                ("prof", _Profile),
                ("stop", ctypes.c_int32), ("stop_stage", ctypes.c_int32), ("stop_call", ctypes.c_int32),
                ("stop_status", ctypes.c_int32), ("stop_step", ctypes.c_int64)]


@functools.lru_cache(maxsize=None)
def _load(path: str) -> ctypes.CDLL:
    if not Path(path).is_file():
        raise CoreUnavailable(f"the stepping core {path} does not exist (`make fmus` builds it)")
    try:
        lib = ctypes.CDLL(path)        # CDLL: the GIL is released while the core steps
    except OSError as exc:
        raise CoreUnavailable(f"cannot load the stepping core {path} ({exc}; `make fmus` builds it)") from None
    lib.mvp_core_size.restype = ctypes.c_size_t
    lib.mvp_core_abi.restype = ctypes.c_int
    if lib.mvp_core_abi() != ABI or lib.mvp_core_size() != ctypes.sizeof(_Core):
        raise CoreUnavailable(f"{path} is another version of the core (ABI {lib.mvp_core_abi()}, "
                              f"{lib.mvp_core_size()} bytes; this binding: ABI {ABI}, {ctypes.sizeof(_Core)} bytes): "
                              f"run `make fmus`")
    lib.mvp_core_run.restype = ctypes.c_int64
    lib.mvp_core_run.argtypes = [ctypes.POINTER(_Core), ctypes.c_int64, ctypes.c_int64, ctypes.c_void_p]
    lib.mvp_core_bin_edges_ns.restype = ctypes.POINTER(ctypes.c_int64)
    lib.mvp_core_now_ns.restype = ctypes.c_int64
    lib.mvp_core_clock_cost_ns.restype = ctypes.c_double
    lib.mvp_core_clock_cost_ns.argtypes = [ctypes.c_int]
    return lib


def library(path: str | Path | None = None) -> ctypes.CDLL:
    """The loaded core library (default :data:`LIBRARY`); raises :class:`CoreUnavailable` (missing,
    or another version), whose message says that ``make fmus`` builds it."""
    return _load(str(path or LIBRARY))


def available(path: str | Path | None = None) -> bool:
    try:
        library(path)
        return True
    except CoreUnavailable:
        return False


def bin_edges_s() -> list[float]:
    """The lateness histogram's bin edges (s): bin i holds lateness in [edge[i-1], edge[i])."""
    edges = library().mvp_core_bin_edges_ns()
    return [edges[i] * 1e-9 for i in range(LATENESS_BINS - 1)]


def clock_cost_s(reads: int = 200_000) -> float:
    """The cost of one clock read inside the core (s): what profiling adds to each timed call."""
    return library().mvp_core_clock_cost_ns(reads) * 1e-9


def loop_alone_s(steps: int, noise: AccelerometerNoise | None, jacobi: bool = False, width: int = 0) -> float:
    """Seconds spent in the core's C calls over ``steps`` steps with FMI functions that do nothing:
    the C loop's own cost (the row copy into a campaign's :class:`~mvp.cosim.campaign.Log` of that
    many rows, fresh memory as in a run; the noise and ADC; seven calls through pointers; the status
    check), for the benchmark. The Python between the blocks (the noise's draws among it) is not
    in it: a campaign's own Python is timed in the campaign itself (:attr:`SteppingCore.in_core_s`)."""
    lib = library()

    class _Null:                                 # an "instance" whose FMI functions do nothing
        c = ctypes.c_void_p(1)
        set_real, get_real = lib.mvp_core_null_set_real, lib.mvp_core_null_get_real
        do_step, get_integer = lib.mvp_core_null_do_step, lib.mvp_core_null_get_integer

    sensor_col, input_col = LOG_COLUMNS["sensorAccel"].start, LOG_COLUMNS["controllerInput"].start
    force_col, m = LOG_COLUMNS["legForce"].start, MAX_SENSORS
    width = max(width, LOG_COLUMNS["legForce"].stop)
    bus = (ctypes.c_double * width)()
    status, status_vr = (ctypes.c_int * 3)(), (ctypes.c_uint * 3)(0, 1, 2)
    vr6, vr_out, vr_in = ((ctypes.c_uint * n)(*range(n)) for n in (6, 6 + m, m))
    sc = SteppingCore(bus, width, (_Null, vr6, force_col, vr_out, 0),
                      (_Null, vr_in, input_col if noise else sensor_col, vr6, force_col),
                      jacobi=jacobi, h=1e-4, status=status, status_vr=status_vr, noise=noise, sensor_col=sensor_col,
                      input_col=input_col)
    log = Log(width)
    k = 0
    while k < steps:
        chunk, j = log.chunk(k)
        k = sc.run(k, min(steps, k + BLOCK_STEPS, k + len(chunk) - j), chunk.ctypes.data + 8 * width * j, [0, 0, 0])
    sc.close()
    return sc.in_core_s


def _address(f) -> int:
    """The C address of a ctypes foreign function (one of an FMU's FMI functions)."""
    return ctypes.cast(f, ctypes.c_void_p).value


class NoiseFeed:
    """A campaign's noise, drawn ahead for the core: the same values, in the same order, as the
    :class:`AccelerometerNoise` it takes over would give its ``apply_at``.

    On construction it takes what is left of the block the Python side has begun; :meth:`ensure`
    draws further blocks exactly as ``AccelerometerNoise._refill`` does; :meth:`give_back` returns
    the values not used to the noise object (so that it could go on where the core stopped)."""

    def __init__(self, noise: AccelerometerNoise):
        self.noise = noise
        rest = noise._block[noise._next:]
        self.values = np.array(rest, dtype=np.float64) if rest else np.empty(0)
        self.next = 0
        noise._block, noise._next = [], 0

    def ensure(self, count: int) -> None:
        """At least ``count`` values from :attr:`next` on."""
        have = len(self.values) - self.next
        if have >= count:
            return
        parts = [self.values[self.next:]]
        while have < count:
            block = self.noise.draw_block()
            parts.append(block)
            have += block.size
        self.values = np.ascontiguousarray(np.concatenate(parts))
        self.next = 0

    def give_back(self) -> None:
        n = self.noise
        n._block, n._next = self.values[self.next:].tolist(), 0
        self.values, self.next = np.empty(0), 0


class SteppingCore:
    """One plant + controller loop in C.

    ``plant`` and ``controller``: ``(instance, input refs, input column, output refs, output
    column)`` with the bus columns (indices into ``bus``) of the first input and output;
    ``status`` the controller's status array (ctypes ints) and ``status_vr`` its references;
    ``noise`` the campaign's noise (or None: the controller reads the plant's columns) between
    the columns ``sensor_col`` and ``input_col``. ``pace``: :data:`PACE_OFF`, :data:`PACE_MEASURE`
    or :data:`PACE_SLEEP` with ``realtime_factor`` simulated seconds per wall second;
    ``deadline_s`` (wall clock): paced, how long after its release a step must end (default one
    period); measured against a rig, how far behind the rig's clock a step may end before its
    command reaches the rig late (the command lead). ``profile`` times every FMI call
    (:meth:`profile_times`). ``steps``: the most steps of the run (for the per-step lateness log)."""

    def __init__(self, bus, width: int, plant: tuple, controller: tuple, *, jacobi: bool, h: float,
                 status, status_vr, noise: AccelerometerNoise | None = None, sensor_col: int = 0,
                 input_col: int = 0, pace: int = PACE_OFF, realtime_factor: float = 1.0,
                 deadline_s: float | None = None, profile: bool = False, steps: int = 0):
        self.lib = library()
        c = self.c = _Core()
        self._keep = [bus, status, status_vr]            # everything the core points to stays alive
        c.abi, c.jacobi, c.h = ABI, int(bool(jacobi)), float(h)
        c.bus, c.width = ctypes.cast(bus, _f64p), int(width)
        for i, (inst, in_vr, in_col, out_vr, out_col) in enumerate((plant, controller)):
            s = c.stage[i]
            s.component = inst.c.value
            s.set_real, s.get_real, s.do_step = _address(inst.set_real), _address(inst.get_real), \
                _address(inst.do_step)
            s.in_vr, s.n_in, s.in_col = ctypes.cast(in_vr, _u32p), len(in_vr), int(in_col)
            s.out_vr, s.n_out, s.out_col = ctypes.cast(out_vr, _u32p), len(out_vr), int(out_col)
            self._keep += [in_vr, out_vr]
        ctrl = controller[0]
        c.get_integer = _address(ctrl.get_integer)
        c.status_vr, c.n_status, c.status = ctypes.cast(status_vr, _u32p), len(status_vr), ctypes.cast(status, _i32p)
        self.feed = None
        if noise is not None:
            self.feed = NoiseFeed(noise)
            c.noise, c.quantise, c.channels = 1, int(noise.quantise), noise.channels
            c.sensor_col, c.input_col = int(sensor_col), int(input_col)
            c.inv_lsb, c.lsb = noise._inv_lsb, noise.lsb
            c.code_min, c.code_max = float(noise.code_min), float(noise.code_max)
        self.noise = noise
        self.h = float(h)
        self.realtime_factor = float(realtime_factor)
        c.pace, c.profile = int(pace), int(bool(profile))
        c.period_ns = max(1, int(round(h / realtime_factor * 1e9))) if pace else 0
        c.deadline_ns = int(round(deadline_s * 1e9)) if pace and deadline_s else 0
        self.lateness = None                  # paced or measured: every step's lateness (us, float32)
        if pace and steps > 0:
            self.lateness = np.zeros(steps, dtype=np.float32)
            c.lateness_us = self.lateness.ctypes.data_as(ctypes.POINTER(ctypes.c_float))
            c.lateness_len = steps
        self._ptr = ctypes.byref(c)
        self.in_core_s = 0.0     # wall time inside mvp_core_run (the FMUs and the C loop), for the benchmark

    # ---- stepping ----------------------------------------------------------------

    def run(self, k0: int, k1: int, rows_address: int, last) -> int:
        """Steps k0 .. k1 - 1 (log row k0 at ``rows_address``), with ``last`` the status the master
        saw last. Returns the next step to take (see :attr:`stop`)."""
        c = self.c
        for i, v in enumerate(last):
            c.last[i] = v
        feed = self.feed
        if feed is not None:
            ch = c.channels
            feed.ensure((k1 - k0) * ch)
            c.noise_values = ctypes.cast(feed.values.ctypes.data, _f64p)
            c.noise_len, c.noise_next = len(feed.values), feed.next
            before = c.clipped
        t0 = time.perf_counter()
        k = self.lib.mvp_core_run(self._ptr, k0, k1, rows_address)
        self.in_core_s += time.perf_counter() - t0
        if feed is not None:
            feed.next = c.noise_next
            self.noise.clipped += c.clipped - before
        if c.stop == STOP_BAD_CALL:
            raise RuntimeError("the stepping core refused its arguments (a bug in mvp.cosim.core)")
        Interrupts.raise_pending()             # a Ctrl-C an FMU's log callback saw during the block
        return k

    @property
    def stop(self) -> int:
        return self.c.stop

    def failure(self) -> tuple[int, str, int, int]:
        """After :data:`STOP_FMI_ERROR`: (stage 0 plant / 1 controller, FMI function, status, step)."""
        c = self.c
        return c.stop_stage, CALL_NAMES.get(c.stop_call, "?"), c.stop_status, c.stop_step

    def close(self) -> None:
        """Hand the unused noise back to the noise object."""
        if self.feed is not None:
            self.feed.give_back()

    # ---- what it measured --------------------------------------------------------

    def profile_times(self) -> tuple[dict[str, float], float]:
        """(doStep seconds per FMU {"plant", "controller"}, exchange seconds) when profiling."""
        p = self.c.prof
        return {"plant": p.do_step_ns[0] * 1e-9, "controller": p.do_step_ns[1] * 1e-9}, p.exchange_ns * 1e-9

    def timing(self) -> dict | None:
        """The timing log of a paced or measured run (None when not paced): counts, the lateness
        histogram (``lateness_histogram.counts[i]`` steps started between ``edges_s[i-1]`` and
        ``edges_s[i]`` after their release time; the first bin also holds early ones, the last
        has no upper edge), late steps, missed deadlines, the worst stall."""
        c = self.c
        if not c.pace:
            return None
        t = c.timing
        counts = [int(x) for x in t.histogram]
        period = c.period_ns * 1e-9
        deadline = (c.deadline_ns or c.period_ns) * 1e-9
        paced = c.pace == PACE_SLEEP
        if paced:
            definitions = {
                "release": "step k is released at epoch + (k - k_epoch) * period_s (absolute deadlines on "
                           "CLOCK_MONOTONIC, clock_nanosleep TIMER_ABSTIME; the epoch is the first step's start)",
                "lateness": "the step's start minus its release time",
                "late_steps": "steps whose lateness exceeded one period (they ran back to back to catch up)",
                "missed_deadlines": "steps that ended more than deadline_s after their release",
                "policy": MISSED_DEADLINE_POLICY,
            }
        else:
            definitions = {
                "schedule": "the rig's clock paces the loop (its samples are waited for): step k cannot end before "
                            "epoch + (k + 1 - k_epoch) * period_s, the epoch being the earliest start of the rig's "
                            "clock the steps are consistent with",
                "lateness": "the step's end minus that schedule: how far behind the rig's clock the master ran",
                "late_steps": "steps whose lateness exceeded one period",
                "missed_deadlines": "steps whose lateness exceeded deadline_s, the command lead: their command "
                                    "reached the rig after its sample (the rig then holds the previous one)",
                "policy": "nothing is paced here: the rig holds the previous command for a sample whose command "
                          "is late, the master never drops a step",
            }
        return {
            "mode": "paced" if paced else "measured",
            "realtime_factor": self.realtime_factor,
            "period_s": period,
            "deadline_s": deadline,
            "steps": int(t.steps),
            "late_steps": int(t.late_steps),
            "missed_deadlines": int(t.missed_deadlines),
            "worst_lateness_s": t.worst_lateness_ns * 1e-9,
            "worst_lateness_at_s": t.worst_lateness_step * self.h,
            "longest_step_s": t.longest_step_ns * 1e-9,
            "longest_step_at_s": t.longest_step * self.h,
            "sleeps": int(t.sleeps),
            "sleep_s": t.sleep_ns * 1e-9,
            "lateness_histogram": {"edges_s": bin_edges_s(), "counts": counts},
            **self._lateness_profile(int(t.steps)),
            "definitions": definitions,
        }

    def _lateness_profile(self, steps: int, interval_s: float = 0.1) -> dict:
        """From the per-step log: lateness percentiles, and the worst lateness in each ``interval_s``
        of simulated time (where in the campaign the stalls were)."""
        if self.lateness is None or steps == 0:
            return {}
        x = self.lateness[:steps].astype(np.float64) * 1e-6        # the run's steps 0 .. steps - 1
        per = max(1, int(round(interval_s / self.h)))
        n = -(-len(x) // per)
        worst = np.full(n * per, -np.inf)
        worst[:len(x)] = x
        q = np.percentile(x, [50, 90, 99, 99.9])
        return {"lateness_percentiles_s": {"p50": float(q[0]), "p90": float(q[1]), "p99": float(q[2]),
                                           "p99.9": float(q[3]), "max": float(x.max())},
                "worst_lateness_per_interval": {"interval_s": per * self.h,
                                                "worst_s": [round(float(v), 6) for v in worst.reshape(n, per).max(1)]}}


def format_timing(t: dict) -> str:
    """A few lines on a timing log (for the benchmark and the CLI)."""
    edges = t["lateness_histogram"]["edges_s"]
    counts = t["lateness_histogram"]["counts"]

    def label(i: int) -> str:
        def fmt(x):
            return f"{x * 1e6:g}us" if x < 1e-3 else f"{x * 1e3:g}ms"
        if i == 0:
            return f"<{fmt(edges[0])}"
        if i == len(edges):
            return f">={fmt(edges[-1])}"
        return f"{fmt(edges[i - 1])}-{fmt(edges[i])}"

    hist = ", ".join(f"{label(i)}: {n}" for i, n in enumerate(counts) if n)
    return (f"{t['mode']} at {t['realtime_factor']:g}x: {t['steps']} steps, {t['late_steps']} late, "
            f"{t['missed_deadlines']} missed deadlines, worst lateness {t['worst_lateness_s'] * 1e3:.3f} ms "
            f"(at t = {t['worst_lateness_at_s']:.4f} s), longest step {t['longest_step_s'] * 1e3:.3f} ms; "
            f"lateness: {hist}")

