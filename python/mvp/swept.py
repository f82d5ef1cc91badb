"""The closed-loop swept sine's format: the sweep, its 6-DOF profile, its bands and its law.

A scenario with a ``[sweep]`` table (instead of ``[[line]]`` tables) is a swept-sine test: the
SweepController FMU (``controller.fmu = "SweepController"``) ramps the drive up at start_Hz,
sweeps to stop_Hz keeping the response on the profile, and ramps down (:mod:`mvp.cosim.swept`
runs it; the design is python/mvp/cosim/SWEPT_SINE.md). The table::

    [sweep]
    start_Hz = 10.0
    stop_Hz = 200.0
    rate_oct_per_min = 2.0           # a logarithmic sweep ... or rate_Hz_per_s = 1.0 (linear); one of the two
    h_source = "frf"                 # H = force per acceleration from: "frf" (measured before the sweep by
                                     #   python -m mvp frf's multisine on the same plant), "model" (the
                                     #   controller's model, [controller.model]), or an frf.npz of
                                     #   `python -m mvp frf` (a path relative to the scenario)
    law = "model-step"               # optional: "model-step" (c <- c - gain H e per block) or
    gain = 1.0                       #   "proportional" (c <- c - alpha H e, alpha = 0.15)
    alpha = 0.15
    block_s = 0.05                   # optional: the tracking filter's block, whole periods lasting at least this
    amplitude_tolerance_pct = 5.0    # optional (5): the acceptance over the sweep, per DOF
    phase_tolerance_deg = 3.0        #   optional (3)
    warning_amplitude_pct = 3.0      # optional, a number or 6 (per DOF): the FMU counts warnings
    warning_phase_deg = 2.0          #   beyond these ...
    abort_amplitude_pct = 20.0       # ... and aborts the sweep (ramp down, status "aborted") beyond
    abort_phase_deg = 15.0           #   these

    [[sweep.breakpoint]]             # 1 to 16, as [[stepped.breakpoint]] (mvp.stepped): amplitude
    frequency_Hz = 10.0              #   log-log, phase linear in log frequency, spanning the sweep
    amplitude = [0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
    phase_deg = [0, 10, 30, 45, 20, 10]

``[controller]`` gives the ramps (``initial_ramp_s``: up at start_Hz; ``settle_s``: the drive held
at start_Hz before the sweep starts; ``ramp_s``: down at the end), ``force_limit_N``, the
controller's model (``[controller.model]``, for ``h_source = "model"``) and optionally ``window_s``
(the in-situ calibration's window); the fixed-line fields (``update_law``, ``gain``,
``max_iterations``, the tolerances, the guards) are refused there (:func:`mvp.scenario._controller`).

Nothing here runs anything; :func:`parse` is called by :mod:`mvp.scenario` with its Table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mvp.contract import DOF_NAMES
from mvp.stepped import parse_breakpoints, profile_at
from mvp.tables import Table

__all__ = ["SweepSpec", "parse", "LAWS", "H_SOURCES", "DEFAULT_TOLERANCE", "MAX_BREAKPOINTS", "TENTH_OCTAVE"]

#: the acceptance when the table states none: the issue's 5 % / 3 deg
DEFAULT_TOLERANCE = (5.0, 3.0)
#: the FMU's bands when the table states none (SweepController's defaults)
DEFAULT_BANDS = {"warning_amplitude_pct": 3.0, "warning_phase_deg": 2.0, "abort_amplitude_pct": 20.0,
                 "abort_phase_deg": 15.0}
#: the update laws: the FMU's updateLaw
LAWS = {"proportional": 0, "model-step": 1}
H_SOURCES = ("frf", "model")
#: breakpoints the FMU holds (MVP.SweepFunctions.maxBreakpoints)
MAX_BREAKPOINTS = 16
#: the part of the sweep the summary's maxima leave out: its first tenth of an octave
TENTH_OCTAVE = 0.1
#: the longest sweep the FMU's single-precision tick count allows (MVP.SweepFunctions.problemRate)
MAX_DURATION_S = 1500.0


@dataclass(frozen=True)
class SweepSpec:
    """The sweep (rates: one of the two is None), its profile (the attribute names of
    :class:`mvp.stepped.SteppedSpec`'s, so :func:`mvp.stepped.profile_at` reads it), bands and law."""
    start_Hz: float
    stop_Hz: float
    rate_oct_per_min: float | None
    rate_Hz_per_s: float | None
    breakpoint_Hz: tuple[float, ...]
    breakpoint_amplitude: tuple[tuple[float, ...], ...]
    breakpoint_phase_deg: tuple[tuple[float, ...], ...]
    h_source: str = "frf"                   # "frf", "model" or a path to an frf.npz
    law: str = "model-step"
    gain: float = 1.0
    alpha: float = 0.15
    block_s: float = 0.05
    amplitude_tolerance_pct: float = DEFAULT_TOLERANCE[0]
    phase_tolerance_deg: float = DEFAULT_TOLERANCE[1]
    warning_amplitude_pct: tuple[float, ...] = (DEFAULT_BANDS["warning_amplitude_pct"],) * 6
    warning_phase_deg: tuple[float, ...] = (DEFAULT_BANDS["warning_phase_deg"],) * 6
    abort_amplitude_pct: tuple[float, ...] = (DEFAULT_BANDS["abort_amplitude_pct"],) * 6
    abort_phase_deg: tuple[float, ...] = (DEFAULT_BANDS["abort_phase_deg"],) * 6

    @property
    def duration_s(self) -> float:
        """How long the sweep from start_Hz to stop_Hz lasts."""
        if self.rate_oct_per_min:
            return 60.0 * math.log2(self.stop_Hz / self.start_Hz) / self.rate_oct_per_min
        return (self.stop_Hz - self.start_Hz) / self.rate_Hz_per_s

    def frequency_at(self, t_s):
        """The sweep's frequency ``t_s`` seconds after it started (numbers or arrays), at most stop_Hz."""
        t = np.asarray(t_s, float)
        if self.rate_oct_per_min:
            f = self.start_Hz * np.exp(math.log(2.0) * self.rate_oct_per_min / 60.0 * t)
        else:
            f = self.start_Hz + self.rate_Hz_per_s * t
        return np.minimum(f, self.stop_Hz)

    @property
    def judged_from_Hz(self) -> float:
        """Where the summary's maxima start: a tenth of an octave above start_Hz."""
        return self.start_Hz * 2.0 ** TENTH_OCTAVE

    def profile(self, frequency_Hz):
        """The profile at ``frequency_Hz``: (amplitude, phase_deg), each (6,) or (m, 6)."""
        return profile_at(self, frequency_Hz)

    def as_dict(self) -> dict:
        return {"start_Hz": self.start_Hz, "stop_Hz": self.stop_Hz, "rate_oct_per_min": self.rate_oct_per_min,
                "rate_Hz_per_s": self.rate_Hz_per_s, "duration_s": self.duration_s, "h_source": self.h_source,
                "law": self.law, "gain": self.gain if self.law == "model-step" else self.alpha,
                "block_s": self.block_s,
                "amplitude_tolerance_pct": self.amplitude_tolerance_pct,
                "phase_tolerance_deg": self.phase_tolerance_deg,
                "bands": {k: list(getattr(self, k)) for k in DEFAULT_BANDS},
                "judged_from_Hz": self.judged_from_Hz,
                "breakpoints": [{"frequency_Hz": f, "amplitude": list(a), "phase_deg": list(p)}
                                for f, a, p in zip(self.breakpoint_Hz, self.breakpoint_amplitude,
                                                   self.breakpoint_phase_deg)],
                "interpolation": "amplitude log-log, phase linear in log frequency"}


def _band(t: Table, key: str, unit: str) -> tuple[float, ...]:
    """A band: one number for every DOF or six (in DOF order), each > 0."""
    if isinstance(t.data.get(key), list):
        return t.vector(key, 6, f"a band in {unit} per DOF, each > 0", names=DOF_NAMES, minimum=1e-12, maximum=1e6)
    return (t.number(key, minimum=0.0, strict_minimum=True, maximum=1e6, default=DEFAULT_BANDS[key],
                     what=f"a band in {unit} (or 6 of them, per DOF)"),) * 6


def parse(t: Table, scenario_dir: Path, step_s: float, max_amplitude: float, max_phase_deg: float) -> SweepSpec:
    """The ``[sweep]`` table ``t`` of a scenario in ``scenario_dir`` stepped at ``step_s``;
    amplitudes up to ``max_amplitude``, phases within +-``max_phase_deg`` (a ``[[line]]``'s
    limits). Raises the Table's error naming the field."""
    start = t.number("start_Hz", minimum=0.0, strict_minimum=True, what="a frequency in Hz")
    stop = t.number("stop_Hz", minimum=0.0, strict_minimum=True, what="a frequency in Hz")
    if stop <= start:
        raise t.error("stop_Hz", f"a frequency above start_Hz ({start:g} Hz)", stop)
    nyquist = 0.5 / step_s
    if stop >= nyquist:
        raise t.error("stop_Hz", f"a frequency below the Nyquist frequency {nyquist:g} Hz of simulation.step_s", stop)
    log_rate, lin_rate = t.has("rate_oct_per_min"), t.has("rate_Hz_per_s")
    if log_rate == lin_rate:
        raise t.error("rate_Hz_per_s" if log_rate else "rate_oct_per_min",
                      "either rate_oct_per_min (a logarithmic sweep) or rate_Hz_per_s (a linear one), one of the two")
    rate_oct = rate_hz = None
    if log_rate:
        rate_oct = t.number("rate_oct_per_min", minimum=0.0, strict_minimum=True, maximum=1e4,
                            what="a sweep rate in octaves per minute")
        duration, key = 60.0 * math.log2(stop / start) / rate_oct, "rate_oct_per_min"
    else:
        rate_hz = t.number("rate_Hz_per_s", minimum=0.0, strict_minimum=True, maximum=1e6,
                           what="a sweep rate in Hz/s")
        duration, key = (stop - start) / rate_hz, "rate_Hz_per_s"
    if duration >= MAX_DURATION_S:
        raise t.error(key, f"a rate that sweeps {start:g}-{stop:g} Hz in less than {MAX_DURATION_S:g} s (the "
                      f"controller's single-precision tick count; this one takes {duration:.0f} s)",
                      rate_oct if log_rate else rate_hz)
    source = t.string("h_source", default="frf")
    if source not in H_SOURCES:
        path = (scenario_dir / source).resolve()
        if not (source.endswith(".npz") and path.is_file()):
            raise t.error("h_source", f"one of {', '.join(repr(s) for s in H_SOURCES)} or an frf.npz of "
                          f"`python -m mvp frf` that exists (relative to the scenario)", source)
        source = str(path)
    law = t.string("law", tuple(LAWS), default="model-step")
    gains = dict(minimum=0.0, strict_minimum=True, maximum=2.0)
    gain = t.number("gain", default=1.0, what="the model step's gain", **gains)
    alpha = t.number("alpha", default=0.15, what="the proportional law's gain", **gains)
    block_s = t.number("block_s", default=0.05, minimum=0.0, maximum=10.0, what="a time in s")
    tolerance = dict(minimum=0.0, strict_minimum=True, maximum=1.0e3)
    amp_tol = t.number("amplitude_tolerance_pct", default=DEFAULT_TOLERANCE[0], what="a percentage", **tolerance)
    phase_tol = t.number("phase_tolerance_deg", default=DEFAULT_TOLERANCE[1], what="an angle in deg", **tolerance)
    bands = {k: _band(t, k, "%" if k.endswith("pct") else "deg") for k in DEFAULT_BANDS}
    for kind in ("amplitude_pct", "phase_deg"):
        warn, abort = bands[f"warning_{kind}"], bands[f"abort_{kind}"]
        if any(a < w for a, w in zip(abort, warn)):
            raise t.error(f"abort_{kind}", f"a band at least warning_{kind} ({', '.join(f'{w:g}' for w in warn)}) "
                          f"for every DOF", list(abort))
    bf, ba, bp = parse_breakpoints(t, max_amplitude, max_phase_deg)
    if len(bf) > MAX_BREAKPOINTS:
        raise t.error("breakpoint", f"at most {MAX_BREAKPOINTS} breakpoints (the controller's table)",
                      f"{len(bf)} breakpoints")
    if len(bf) > 1 and (start < bf[0] * (1 - 1e-9) or stop > bf[-1] * (1 + 1e-9)):
        raise t.error("breakpoint", f"breakpoints spanning the sweep ({start:g} to {stop:g} Hz; nothing is "
                      f"extrapolated), they span {bf[0]:g} to {bf[-1]:g} Hz", start if start < bf[0] else stop)
    t.finish()
    return SweepSpec(start_Hz=start, stop_Hz=stop, rate_oct_per_min=rate_oct, rate_Hz_per_s=rate_hz,
                     breakpoint_Hz=tuple(bf), breakpoint_amplitude=tuple(ba), breakpoint_phase_deg=tuple(bp),
                     h_source=source, law=law, gain=gain, alpha=alpha, block_s=block_s, amplitude_tolerance_pct=amp_tol,
                     phase_tolerance_deg=phase_tol, **bands)
