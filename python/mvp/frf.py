"""Broadband FRF measurement: the 6x6 response from leg forces to platform acceleration.

What a test engineer measures before a test: how the rig really answers, over the
platform's band, so the controller's model can be judged (and the lines chosen
where the rig is well excited and coherent).

The drive (:func:`multisine`): on every leg a periodic multisine of period
``period_s`` (frequency resolution 1/period_s), every bin of the band
[``f_min_Hz``, ``f_max_Hz``] at the same amplitude with random phases, scaled
to ``leg_force_rms_N``. ``patterns`` (at least 6) such drives follow one another; each
is held for ``settle_s`` (transients decay) and then ``periods`` whole periods
are recorded. The patterns are orthogonal: leg j of pattern p is the leg's base
multisine shifted in phase by 2 pi p j / patterns at every bin, so at every bin
the 6 x patterns matrix of force spectra is a diagonal matrix times the first
six columns of a DFT matrix, whose rows are orthogonal: Gxx is a multiple of the
identity (condition number 1) and the six legs' contributions separate as well
as they can.

The estimator (:func:`h1`) is the H1 estimator with scipy's spectral
estimators (:func:`scipy.signal.csd`, rectangular window over whole periods, no
overlap: for a periodic drive there is no leakage): with Gxx the 6x6 cross
spectra of the forces and Gyx those of responses against forces, averaged over
every recorded period of every pattern, H1 = Gyx Gxx^-1 (acceleration per
force, i.e. H(w)^-1 of eq. (11)), the multiple coherence of output i is
(Gyx Gxx^-1 Gxy)_ii / Gyy_ii, and cond(Gxx) says how well the patterns separate
the legs. Noise in the responses lowers the coherence; a nonlinearity too.

The response is what the controller sees: the six accelerometers (after the
noise and ADC model when given) mapped to six DOF with the sensor map's
inverse; the true ``platformAccel`` is estimated alongside. Log rows follow
the masters' convention (row k: accelerations at t_k, force held over
[t_k, t_k+1)), so the estimate includes the one-sample hold delay a
Co-Simulation loop or a rig's DAC adds.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FRFSettings", "FRFResult", "multisine", "h1", "at_frequencies", "line_comparison",
           "incoherence_for_random_error", "adc_saturation", "saturation_text", "FIT_FRACTION"]

#: the share of the ADC's full scale the suggested drive level puts the sensors' peak at
FIT_FRACTION = 0.8


@dataclass(frozen=True)
class FRFSettings:
    """How to excite (see the module docstring); times in s, forces in N. The defaults (2-200 Hz
    every 2 Hz) reach below the first line and the loaded platform's modes: trial2's (10 kg) are
    at 5.0, 8.6, 16.7 and 19.8 Hz with damping ratios 0.10-0.41, so its upper modes' half-power
    bands (2 zeta f, 12-16 Hz wide) hold six bins or more, while the 5.0 Hz pair (1 Hz wide) is
    sampled, not resolved (``period_s = 2`` samples it four times finer, for twice the drive
    time); 8 patterns x (2 s settling + 2 periods) are 24 s of drive (17.6 s at the former
    0.1 s period)."""
    f_min_Hz: float = 2.0
    f_max_Hz: float = 200.0
    period_s: float = 0.5
    patterns: int = 8
    periods: int = 2
    settle_s: float = 2.0
    leg_force_rms_N: float = 0.5
    seed: int = 0

    def check(self, step_s: float) -> None:
        """ValueError naming the setting that cannot work with the sample period ``step_s``."""
        n = self.period_s / step_s
        if abs(n - round(n)) > 1e-9 * n or n < 2:
            raise ValueError(f"frf: period_s = {self.period_s:g} s must be a whole number (>= 2) of steps "
                             f"of {step_s:g} s")
        if not 0 < self.f_min_Hz < self.f_max_Hz < 0.5 / step_s:
            raise ValueError(f"frf: the band {self.f_min_Hz:g}-{self.f_max_Hz:g} Hz must lie in (0, "
                             f"{0.5 / step_s:g} Hz) with f_min_Hz < f_max_Hz")
        if self.f_max_Hz - self.f_min_Hz < 1.0 / self.period_s:
            raise ValueError("frf: the band holds no bin of 1/period_s")
        if self.patterns < 6:
            raise ValueError(f"frf: patterns = {self.patterns}: at least 6 are needed to separate six legs")
        if self.periods < 1 or self.settle_s < 0 or not self.leg_force_rms_N > 0:
            raise ValueError("frf: periods >= 1, settle_s >= 0 and leg_force_rms_N > 0 are required")

    def samples(self, step_s: float) -> tuple[int, int]:
        """(samples per period, samples of settling rounded up to whole periods)."""
        n = int(round(self.period_s / step_s))
        return n, n * int(np.ceil(self.settle_s / self.period_s - 1e-9))


@dataclass
class FRFResult:
    """The estimate at the excited bins (nf of them)."""
    frequency_Hz: np.ndarray           # (nf,)
    accel_per_force: np.ndarray        # (nf, 6, 6): DOF acceleration per leg force, (m/s2, rad/s2)/N
    coherence: np.ndarray              # (nf, 6): multiple coherence of each DOF
    condition: np.ndarray              # (nf,): condition number of Gxx
    true_accel_per_force: np.ndarray | None = None   # from the plant's true platformAccel (simulation only)
    adc_clipped: dict | None = None    # the ADC clipped during the recording: adc_saturation(); None if not


def multisine(s: FRFSettings, step_s: float) -> tuple[np.ndarray, np.ndarray, slice]:
    """The drive: leg forces (n, 6) in N, the excited bin frequencies (nf,), and ``recorded``,
    a boolean mask (n,) of the samples the estimator uses (the whole periods after settling)."""
    s.check(step_s)
    n_period, n_settle = s.samples(step_s)
    df = 1.0 / (n_period * step_s)
    bins = np.arange(int(np.ceil(s.f_min_Hz / df - 1e-9)), int(np.floor(s.f_max_Hz / df + 1e-9)) + 1)
    rng = np.random.Generator(np.random.PCG64(s.seed))
    k = np.arange(n_period)
    per_pattern = n_settle + s.periods * n_period
    force = np.zeros((s.patterns * per_pattern, 6))
    recorded = np.zeros(len(force), dtype=bool)
    base = rng.uniform(0.0, 2 * np.pi, size=(len(bins), 6))
    for p in range(s.patterns):
        phases = base + 2 * np.pi * p * np.arange(6)[None, :] / s.patterns
        # sum over bins of cos(2 pi b k / N + phase): (N, 6)
        arg = 2 * np.pi * np.outer(k, bins)[:, :, None] / n_period + phases[None, :, :]
        one = np.cos(arg).sum(axis=1)
        one *= s.leg_force_rms_N / np.sqrt(np.mean(one ** 2, axis=0))
        start = p * per_pattern
        force[start:start + per_pattern] = np.tile(one, (per_pattern // n_period, 1))
        recorded[start + n_settle:start + per_pattern] = True
    return force, bins * df, recorded


def h1(force_N: np.ndarray, response: np.ndarray, recorded: np.ndarray, step_s: float,
       frequency_Hz: np.ndarray, n_period: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The H1 estimate at ``frequency_Hz`` from the recorded samples: (H (nf, 6, 6), multiple
    coherence (nf, 6), cond(Gxx) (nf,)). ``force_N`` and ``response`` are (n, 6), row k the force
    held over [t_k, t_k+1) and the response at t_k; ``recorded`` selects whole periods."""
    from scipy.signal import csd          # here: the command line reads FRFSettings' defaults without scipy
    x, y = force_N[recorded], response[recorded]
    fs = 1.0 / step_s
    kw = dict(fs=fs, window="boxcar", nperseg=n_period, noverlap=0, detrend=False, axis=0,
              scaling="spectrum")
    # scipy's csd(a, b) averages conj(A) B: Gxx[i, j] = csd(x_j, x_i), Gyx[i, j] = csd(x_j, y_i)
    f, gxx = csd(x[:, None, :], x[:, :, None], **kw)
    _, gyx = csd(x[:, None, :], y[:, :, None], **kw)
    _, gyy = csd(y, y, **kw)
    idx = np.searchsorted(f, frequency_Hz - 1e-9 * fs)
    gxx, gyx, gyy = gxx[idx], gyx[idx], gyy[idx].real
    H = gyx @ np.linalg.inv(gxx)
    explained = np.einsum("fij,fjk,fik->fi", H, gxx, H.conj()).real      # (H Gxx H^H)_ii = (Gyx Gxx^-1 Gxy)_ii
    with np.errstate(invalid="ignore", divide="ignore"):
        coherence = np.where(gyy > 0, explained / gyy, np.nan)
    return H, coherence, np.linalg.cond(gxx)


def incoherence_for_random_error(relative_error: float, averages: int, inputs: int = 6) -> float:
    """The 1 - coherence at which the H1 estimate's normalised random error of |H|,
    sqrt((1 - g2) / (2 n g2)) (Bendat and Piersol, Random Data, ch. 9, the ordinary coherence in
    place of the partial ones), equals ``relative_error``, with n = ``averages`` - ``inputs`` degrees
    of freedom (the averages beyond those that fit the six legs; every period of every pattern is
    an average). Below it, the random error of |H| is smaller."""
    n = averages - inputs
    if n < 1:
        raise ValueError(f"frf: {averages} averages leave no degree of freedom beyond {inputs} inputs")
    x = 2 * n * relative_error ** 2
    return x / (1 + x)


def adc_saturation(noise, acquired: np.ndarray, clean: np.ndarray, recorded: np.ndarray,
                   leg_force_rms_N: float) -> dict | None:
    """Whether the acquisition's ADC (``noise``, an :class:`mvp.noise.AccelerometerNoise`) clipped in
    the recorded samples of a measurement (None if it did not): ``channels`` (each clipped sensor
    channel and its fraction of the recorded samples, :meth:`~mvp.noise.AccelerometerNoise.clipped_channels`),
    ``full_scale`` (m/s2), ``peak`` (the largest clean sensor signal, m/s2) and ``fit_level_N``, the
    drive level that puts that peak at :data:`FIT_FRACTION` of full scale (the plant is linear: the
    response scales with the level), rounded down to two digits. A clipped periodic drive stays
    periodic, so the coherence does not show it; the estimate is still wrong."""
    if noise is None:
        return None
    channels = noise.clipped_channels(acquired[recorded])
    if not channels:
        return None
    full_scale = float(noise.spec.adc_full_scale)
    peak = float(np.max(np.abs(clean[recorded][:, :noise.channels])))
    fit = leg_force_rms_N * FIT_FRACTION * full_scale / peak if peak > 0 else leg_force_rms_N
    digits = 10.0 ** (np.floor(np.log10(fit)) - 1)
    return {"channels": channels, "full_scale": full_scale, "peak": peak,
            "fit_level_N": float(np.floor(fit / digits) * digits)}


def saturation_text(clipped: dict) -> str:
    """One line on :func:`adc_saturation`'s finding, with the ``--level`` that would fit."""
    shown = [f"sensorAccel[{c['channel']}] on {100 * c['fraction']:.1f} %" for c in clipped["channels"][:3]]
    shown[0] += " of the recorded samples"
    more = len(clipped["channels"]) - 3
    return (f"the ADC clipped {', '.join(shown)}{f' and {more} more channels' if more > 0 else ''} (full scale "
            f"+-{clipped['full_scale']:.4g} m/s2, the sensors' peak {clipped['peak']:.4g} m/s2): "
            f"the estimate is wrong, however coherent; --level {clipped['fit_level_N']:.2g} would fit "
            f"(the peak at {100 * FIT_FRACTION:.0f} % of full scale)")


def at_frequencies(result: FRFResult, frequency_Hz) -> np.ndarray:
    """The estimate at the bins nearest ``frequency_Hz`` (ValueError if a frequency is not a bin)."""
    out = []
    df = result.frequency_Hz[1] - result.frequency_Hz[0] if len(result.frequency_Hz) > 1 else 1.0
    for f in np.atleast_1d(frequency_Hz):
        i = int(np.argmin(np.abs(result.frequency_Hz - f)))
        if abs(result.frequency_Hz[i] - f) > 1e-6 * df:
            raise ValueError(f"frf: {f:g} Hz is not one of the measured bins (resolution {df:g} Hz)")
        out.append(result.accel_per_force[i])
    return np.array(out)


def line_comparison(result: FRFResult, lines_Hz, model_accel_per_force: np.ndarray) -> list[dict]:
    """Per line: the measured FRF against a model's (``model_accel_per_force`` (n_lines, 6, 6),
    e.g. the controller's H(w)^-1): the largest amplitude ratio error (%) and phase difference
    (deg) over the 36 entries, weighted to the entries that matter (those above 1 % of the
    largest), the smallest coherence and cond(Gxx)."""
    out = []
    measured = at_frequencies(result, lines_Hz)
    for f, Hm, Hmod in zip(np.atleast_1d(lines_Hz), measured, model_accel_per_force):
        big = np.abs(Hmod) > 0.01 * np.abs(Hmod).max()
        ratio = Hm[big] / Hmod[big]
        i = int(np.argmin(np.abs(result.frequency_Hz - f)))
        out.append({"frequency_Hz": float(f),
                    "max_amplitude_error_pct": float(100 * np.max(np.abs(np.abs(ratio) - 1))),
                    "max_phase_error_deg": float(np.max(np.abs(np.degrees(np.angle(ratio))))),
                    "min_coherence": float(np.nanmin(result.coherence[i])),
                    "condition": float(result.condition[i])})
    return out
