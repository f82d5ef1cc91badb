"""Test oracle: the SweepController's clock in float64, the reference for ``modelica/MVP/SweepController.mo``.

The FMU forms its clock in single precision, tick by tick; this module recomputes it in double
precision from the FMU's parameters (a plan's ``controller_values``): the ramp up over
``initialRampTime`` (whole ticks), the hold at ``startFreq`` for ``settleTime``, the frequency from
the tick count (never by repeated multiplication), the phase accumulated and wrapped at 2 pi, and
the blocks (whole periods of the drive lasting at least ``blockTime``). tests/test_swept.py checks
the FMU's logged clock (``sweepFreq``, ``sweepPhase``, ``sweepBlock``) against it and makes known
responses on it. No product module imports it: the master analyses a sweep with the clock the FMU
logged (:func:`mvp.cosim.swept.analyse`). A hold (the enable input low) is not replicated.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi


@dataclass
class SweepClock:
    """The FMU's sweep clock per tick n = 0 .. n_rows - 1 (float64): frequency, phase after the
    tick, the block each tick belongs to, and whether the drive was fully up (and no stop)."""
    frequency_Hz: np.ndarray
    phase: np.ndarray
    block: np.ndarray          # block index of tick n (block 0 holds the configuration tick)
    full: np.ndarray           # bool
    sweeping: np.ndarray       # bool: the sweep's clock has started (the bands apply)
    stop_tick: int             # the last tick before the drive's ramp down


def clock(p, n_rows: int) -> SweepClock:
    """The sweep clock of plan ``p``'s SweepController over ``n_rows`` ticks."""
    v, s, h = p.controller_values, p.scenario.sweep, p.step_s
    n_up = max(1, math.floor(float(v.get("initialRampTime", 1.0)) / h + 0.5))    # the first tick with the drive up
    n_down = max(1, math.floor(float(v.get("rampTime", 0.5)) / h + 0.5))
    settle = math.floor(float(v.get("settleTime", 1.0)) / h + 0.5)
    total = math.floor(s.duration_s / h + 0.5)
    n = np.arange(n_rows, dtype=float)
    sweep_tick = np.clip(n - n_up - settle, 0, total)
    f = s.frequency_at(sweep_tick * h)
    f[0] = s.start_Hz
    ended = np.flatnonzero(sweep_tick >= total)
    stop = int(ended[0]) if len(ended) else n_rows - 1
    stop = min(stop, n_rows - 1 - n_down)      # an earlier stop (an abort): the run ends after its ramp down
    dtheta = TWO_PI * f * h
    dtheta[0] = 0.0
    cum = np.cumsum(dtheta)
    turns = np.floor(cum / TWO_PI)
    wraps = np.flatnonzero(np.diff(turns) > 0) + 1         # ticks at which theta wrapped
    min_ticks = max(1, math.floor(float(v.get("blockTime", 0.05)) / h + 0.5))
    ends, last = [], -1                                     # a block: whole periods, at least min_ticks
    for w in wraps.tolist():
        if w - last >= min_ticks:
            ends.append(w)
            last = w
    block = np.searchsorted(np.asarray(ends, dtype=np.int64), np.arange(n_rows), side="left")
    full = (n >= n_up + 1) & (n <= stop)
    return SweepClock(frequency_Hz=f, phase=np.mod(cum, TWO_PI), block=block, full=full,
                      sweeping=sweep_tick > 0, stop_tick=stop)
