"""The stepped-sine survey's format: the steps and the 6-DOF profile against frequency.

A scenario with a ``[stepped]`` table (instead of ``[[line]]`` tables) is a survey: one line at a
time, at each of the steps' frequencies, controlled to the tolerance and ramped down before the
next (:mod:`mvp.cosim.stepped` runs it). The table::

    [stepped]
    start_Hz = 20.0                  # either start_Hz, stop_Hz and steps_per_octave:
    stop_Hz = 200.0                  #   start_Hz * 2^(k / steps_per_octave) up to stop_Hz, and
    steps_per_octave = 6             #   stop_Hz itself as the last step; each frequency rounded
                                     #   to the nearest multiple of 1 / controller.window_s
    frequencies_Hz = [20.0, 40.0]    # ... or the steps as a list (increasing; each a whole number
                                     #   of periods in controller.window_s)
    amplitude_tolerance_pct = 1.0    # optional (3): the survey's acceptance, per step and DOF,
    phase_tolerance_deg = 0.5        #   optional (1): ... (the verdict, the figure's bands)

    [[stepped.breakpoint]]           # one or more, frequency increasing
    frequency_Hz = 20.0
    amplitude = [0.05, 0.05, 0.05, 0.05, 0.05, 0.05]   # Ax Ay Az m/s2, Arx Ary Arz rad/s2 (peak)
    phase_deg = [0, 10, 30, 45, 20, 10]                # sine phase, relative to Ax (deg)

The profile between breakpoints: the amplitude is interpolated **log-log** (a straight line on
log amplitude against log frequency, i.e. a power law between two breakpoints, as sine test
specifications are drawn); the phase is interpolated **linearly in log frequency** (the same
abscissa), on the numbers as written (no wrapping: 170 to -170 passes through 0). One breakpoint
is a flat profile; with two or more every step must lie within their span (nothing is
extrapolated). A DOF's amplitude is either > 0 at every breakpoint or 0 at every one (log-log
has no zero); Ax must be > 0 (it is the phase reference).

Why the rounding of generated steps: the controller measures a line over windows of whole
periods (``controller.window_s``), so a step's frequency is a multiple of 1 / window_s; the
nominal frequency each step stands for is kept beside it (summary.json ``steps``).

Nothing here runs a campaign; :func:`parse` is called by :mod:`mvp.scenario` with its Table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mvp.contract import DOF_NAMES
from mvp.tables import Table

__all__ = ["SteppedSpec", "parse", "parse_breakpoints", "profile_at", "DEFAULT_TOLERANCE"]

#: the survey's acceptance when the table states none: the paper's 3 % / 1 deg
DEFAULT_TOLERANCE = (3.0, 1.0)
#: most steps a survey may have (each is a campaign of its own)
MAX_STEPS = 400


@dataclass(frozen=True)
class SteppedSpec:
    """The survey: the steps (as run, and as nominally asked for) and the profile's breakpoints."""
    frequencies_Hz: tuple[float, ...]              # as run: whole periods in controller.window_s
    nominal_frequencies_Hz: tuple[float, ...]      # as given or generated, before rounding
    breakpoint_Hz: tuple[float, ...]
    breakpoint_amplitude: tuple[tuple[float, ...], ...]   # per breakpoint, 6
    breakpoint_phase_deg: tuple[tuple[float, ...], ...]
    amplitude_tolerance_pct: float = DEFAULT_TOLERANCE[0]
    phase_tolerance_deg: float = DEFAULT_TOLERANCE[1]
    start_Hz: float | None = None
    stop_Hz: float | None = None
    steps_per_octave: float | None = None

    @property
    def n_steps(self) -> int:
        return len(self.frequencies_Hz)

    def target(self, k: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(amplitude (6), phase_deg (6)) of step ``k`` (0-based), from the profile."""
        a, p = profile_at(self, self.frequencies_Hz[k])
        # 12 significant digits: a step on a breakpoint gets the breakpoint's value as written
        return tuple(float(f"{v:.12g}") for v in a), tuple(float(f"{v:.12g}") for v in p)

    def as_dict(self) -> dict:
        """The survey as summary.json states it."""
        return {"frequencies_Hz": list(self.frequencies_Hz), "nominal_frequencies_Hz": list(self.nominal_frequencies_Hz),
                "start_Hz": self.start_Hz, "stop_Hz": self.stop_Hz, "steps_per_octave": self.steps_per_octave,
                "amplitude_tolerance_pct": self.amplitude_tolerance_pct,
                "phase_tolerance_deg": self.phase_tolerance_deg,
                "breakpoints": [{"frequency_Hz": f, "amplitude": list(a), "phase_deg": list(p)}
                                for f, a, p in zip(self.breakpoint_Hz, self.breakpoint_amplitude,
                                                   self.breakpoint_phase_deg)],
                "interpolation": "amplitude log-log, phase linear in log frequency"}


def profile_at(spec: SteppedSpec, frequency_Hz) -> tuple[np.ndarray, np.ndarray]:
    """The profile at ``frequency_Hz`` (a number or an array of m): amplitude and phase_deg, each
    (6,) or (m, 6): log-log for the amplitude, linear in log frequency for the phase."""
    f = np.atleast_1d(np.asarray(frequency_Hz, float))
    amp = np.asarray(spec.breakpoint_amplitude, float)
    ph = np.asarray(spec.breakpoint_phase_deg, float)
    if len(spec.breakpoint_Hz) == 1:
        a, p = np.repeat(amp, len(f), axis=0), np.repeat(ph, len(f), axis=0)
    else:
        x, xq = np.log(np.asarray(spec.breakpoint_Hz)), np.log(f)
        a = np.empty((len(f), 6))
        p = np.empty((len(f), 6))
        for d in range(6):
            a[:, d] = 0.0 if amp[0, d] == 0 else np.exp(np.interp(xq, x, np.log(amp[:, d])))
            p[:, d] = np.interp(xq, x, ph[:, d])
    if np.ndim(frequency_Hz) == 0:
        return a[0], p[0]
    return a, p


def _generated(t: Table, window_s: float) -> tuple[tuple[float, ...], tuple[float, ...], dict]:
    start = t.number("start_Hz", minimum=0.0, strict_minimum=True, what="a frequency in Hz")
    stop = t.number("stop_Hz", minimum=0.0, strict_minimum=True, what="a frequency in Hz")
    if stop <= start:
        raise t.error("stop_Hz", f"a frequency above start_Hz ({start:g} Hz)", stop)
    per_octave = t.number("steps_per_octave", minimum=0.0, strict_minimum=True, maximum=1000.0,
                          what="steps per octave")
    count = int(math.floor(per_octave * math.log2(stop / start) + 1e-9)) + 1
    nominal = [start * 2.0 ** (k / per_octave) for k in range(count)]
    if stop / nominal[-1] > 1 + 1e-9:        # the band's end is always surveyed
        nominal.append(stop)
    resolution = 1.0 / window_s
    used = [round(f * window_s) / window_s for f in nominal]
    for k in range(1, len(used)):
        if used[k] <= used[k - 1]:
            raise t.error("steps_per_octave", f"steps that stay distinct once rounded to the window's resolution "
                          f"1 / controller.window_s = {resolution:g} Hz ({nominal[k - 1]:.4g} and {nominal[k]:.4g} Hz "
                          f"both give {used[k]:g} Hz; fewer steps per octave or a longer window_s)", per_octave)
    if used[0] <= 0:
        raise t.error("start_Hz", f"a frequency of at least the window's resolution {resolution:g} Hz "
                      f"(1 / controller.window_s)", start)
    return tuple(used), tuple(nominal), {"start_Hz": start, "stop_Hz": stop, "steps_per_octave": per_octave}


def _listed(t: Table, window_s: float) -> tuple[float, ...]:
    value = t.raw("frequencies_Hz")
    if not (isinstance(value, list) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                      and math.isfinite(v) and v > 0 for v in value)):
        raise t.error("frequencies_Hz", "a non-empty array of frequencies in Hz, each > 0", value)
    freqs = tuple(float(v) for v in value)
    if any(b <= a for a, b in zip(freqs, freqs[1:])):
        raise t.error("frequencies_Hz", "frequencies in increasing order, each once", value)
    for f in freqs:
        periods = f * window_s
        if abs(periods - round(periods)) > 1e-6 * max(1.0, periods):
            raise t.error("frequencies_Hz", f"frequencies with a whole number of periods in controller.window_s = "
                          f"{window_s:g} s (multiples of {1 / window_s:g} Hz; {f:g} Hz gives {periods:g})", value)
    return freqs


def parse_breakpoints(t: Table, max_amplitude: float, max_phase_deg: float) -> tuple[list, list, list]:
    """The ``[[<table>.breakpoint]]`` rows of ``t`` (a ``[stepped]`` or ``[sweep]`` table): their
    frequencies, amplitudes (6 each) and phases (6 each), checked as the profile needs them
    (frequencies increasing, a DOF > 0 at every breakpoint or 0 at every one, Ax > 0)."""
    rows = t.tables("breakpoint", minimum=1, what="tables (frequency_Hz, amplitude, phase_deg)")
    bf, ba, bp = [], [], []
    for row in rows:
        bf.append(row.number("frequency_Hz", minimum=0.0, strict_minimum=True, what="a frequency in Hz"))
        ba.append(row.vector("amplitude", 6, "peak amplitudes, m/s2 and rad/s2", names=DOF_NAMES, minimum=0.0,
                             maximum=max_amplitude))
        bp.append(row.vector("phase_deg", 6, "sine phases in deg", names=DOF_NAMES, minimum=-max_phase_deg,
                             maximum=max_phase_deg))
        row.finish()
        if len(bf) > 1 and bf[-1] <= bf[-2]:
            raise row.error("frequency_Hz", f"a frequency above the previous breakpoint's ({bf[-2]:g} Hz)", bf[-1])
    amp = np.array(ba)
    for d, dof in enumerate(DOF_NAMES):
        zero = amp[:, d] == 0
        if zero.any() and not zero.all():
            i = int(np.flatnonzero(zero)[0])
            raise rows[i].error("amplitude", f"{dof} > 0 here as at the other breakpoints, or 0 at every one "
                                f"(log-log interpolation has no zero)", list(ba[i]))
    if (amp[:, 0] <= 0).any():
        i = int(np.flatnonzero(amp[:, 0] <= 0)[0])
        raise rows[i].error("amplitude", "a non-zero Ax amplitude (the reference of the relative phase)", list(ba[i]))
    return bf, ba, bp


def parse(t: Table, window_s: float, step_s: float, max_amplitude: float, max_phase_deg: float) -> SteppedSpec:
    """The ``[stepped]`` table ``t`` of a scenario whose controller measures over ``window_s`` at
    the step ``step_s``; amplitudes up to ``max_amplitude``, phases within +-``max_phase_deg``
    (the limits of a ``[[line]]``). Raises the Table's error naming the field."""
    listed, generated = t.has("frequencies_Hz"), any(t.has(k) for k in ("start_Hz", "stop_Hz", "steps_per_octave"))
    if listed == generated:
        raise t.error("frequencies_Hz" if listed else "start_Hz",
                      "either frequencies_Hz or start_Hz, stop_Hz and steps_per_octave (one of the two)")
    band: dict = {}
    if listed:
        freqs = nominal = _listed(t, window_s)
    else:
        freqs, nominal, band = _generated(t, window_s)
    key = "frequencies_Hz" if listed else "stop_Hz"
    if len(freqs) > MAX_STEPS:
        raise t.error(key, f"at most {MAX_STEPS} steps (each is a campaign)", f"{len(freqs)} steps")
    nyquist = 0.5 / step_s
    if freqs[-1] >= nyquist:
        raise t.error(key, f"steps below the Nyquist frequency {nyquist:g} Hz of simulation.step_s", freqs[-1])
    tolerance = dict(minimum=0.0, strict_minimum=True, maximum=1.0e3)
    amp_tol = t.number("amplitude_tolerance_pct", default=DEFAULT_TOLERANCE[0], what="a percentage", **tolerance)
    phase_tol = t.number("phase_tolerance_deg", default=DEFAULT_TOLERANCE[1], what="an angle in deg", **tolerance)
    bf, ba, bp = parse_breakpoints(t, max_amplitude, max_phase_deg)
    if len(bf) > 1 and (freqs[0] < bf[0] * (1 - 1e-9) or freqs[-1] > bf[-1] * (1 + 1e-9)):
        outside = freqs[0] if freqs[0] < bf[0] else freqs[-1]
        raise t.error("breakpoint", f"breakpoints spanning every step ({freqs[0]:g} to {freqs[-1]:g} Hz; nothing is "
                      f"extrapolated), they span {bf[0]:g} to {bf[-1]:g} Hz", outside)
    t.finish()
    return SteppedSpec(frequencies_Hz=tuple(freqs), nominal_frequencies_Hz=tuple(nominal), breakpoint_Hz=tuple(bf),
                       breakpoint_amplitude=tuple(ba), breakpoint_phase_deg=tuple(bp),
                       amplitude_tolerance_pct=amp_tol, phase_tolerance_deg=phase_tol, **band)
