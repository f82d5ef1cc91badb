"""Accelerometer noise and ADC quantisation between the plant and the controller.

The controller sees what a rig's acquisition would give it: each accelerometer
signal in use plus white Gaussian noise, then quantised by an ADC.

- Noise: a one-sided density ``density`` in (m/s2)/sqrt(Hz), white up to the
  Nyquist frequency of the sample rate ``1/step_s`` (the anti-alias filter of
  the acquisition), hence a per-sample standard deviation
  ``sigma = density * sqrt(1 / (2 step_s))`` m/s2, independent on every channel.
- ADC: ``adc_bits`` over ``+- adc_full_scale`` m/s2, i.e. a step
  ``lsb = 2 adc_full_scale / 2**adc_bits``; values are rounded to the nearest
  step and clipped to the converter's range ``[-2**(bits-1), 2**(bits-1) - 1]``
  steps. ``adc_bits = 0`` skips quantisation.
- Channels: the model acquires ``channels`` signals (the plant's ``nSensors``,
  6..:data:`mvp.contract.MAX_SENSORS`) out of a row of ``width`` (the interface's
  ``sensorAccel[1..MAX_SENSORS]``); the channels beyond ``channels`` are not
  acquired: they are written as exactly 0 (no noise, no ADC), so the
  controller sees 0 there, as it does from the plant.

Seeded: the same seed gives the same noise, bit for bit. The noise is drawn in
blocks from ``numpy.random.Generator(PCG64(seed))``, so a streamed run
(:meth:`AccelerometerNoise.apply_at`, one sample per call, no allocation per call)
and a whole-array run (:meth:`AccelerometerNoise.apply_array`) of the same
length give identical values. Channels 1..6 always come from that generator,
drawn ``(BLOCK_SAMPLES, 6)`` at a time, exactly as when the platform had six
sensors: a six-channel run is the same bits whatever ``width``. Channels 7..12
have their own stream, ``PCG64(seed).jumped()`` (about 2.1e38 draws further on,
so never overlapping the first), drawn ``(BLOCK_SAMPLES, 6)`` at a time whatever
``channels``: channel k's noise does not depend on how many channels follow it.

A twin in C, on purpose: the stepping core (``fmus/core/stepping_core.c``,
``apply_noise``) applies :meth:`AccelerometerNoise.apply_at`'s arithmetic (scale, add,
round half to even, clip, back to m/s2) to blocks this class draws
(:class:`mvp.cosim.core.NoiseFeed`), so that the fmpy master's loop stays in C; the
libcosim master, the open-loop runs and the FRF use this class directly. The draws are
made only here; ``tests/test_core.py`` and ``tests/test_libcosim_master.py`` pin the two
together bit for bit (see ``fmus/core/README.md``).
"""
from __future__ import annotations

import math

import numpy as np

from mvp.scenario import NoiseSpec

BLOCK_SAMPLES = 4096   # noise samples drawn at once (per channel)
#: channels drawn from each generator (channels 1..6 from the seed's, 7..12 from the jumped one)
STREAM_CHANNELS = 6


def sample_sigma(density: float, step_s: float) -> float:
    """Per-sample standard deviation (m/s2) of white noise of one-sided ``density``
    ((m/s2)/sqrt(Hz)) band-limited to the Nyquist frequency of ``step_s`` (s)."""
    return density * math.sqrt(0.5 / step_s)


def adc_lsb(bits: int, full_scale: float) -> float:
    """ADC step (m/s2) of a ``bits``-bit converter over ``+- full_scale`` m/s2."""
    return 2.0 * full_scale / 2.0 ** bits


class AccelerometerNoise:
    """Noise and quantisation for ``channels`` accelerometer signals sampled every ``step_s`` s, in
    rows of ``width`` values (default ``channels``; the values beyond ``channels`` are written 0)."""

    def __init__(self, spec: NoiseSpec, step_s: float, channels: int = 6, width: int | None = None):
        width = channels if width is None else int(width)
        if not 1 <= channels <= width:
            raise ValueError(f"channels must be 1..width ({width}), not {channels}")
        self.spec = spec
        self.channels = channels
        self.width = width
        self.sigma = sample_sigma(spec.density, step_s)
        self.quantise = spec.adc_bits > 0
        self.lsb = adc_lsb(spec.adc_bits, spec.adc_full_scale) if self.quantise else 1.0
        half = 2 ** (spec.adc_bits - 1) if self.quantise else 0
        self.code_min, self.code_max = -half, half - 1
        self._rng = np.random.Generator(np.random.PCG64(spec.seed))
        # channels 7.. (a rig with more than six sensors): their own stream, drawn only if used
        self._rng_more = (np.random.Generator(np.random.PCG64(spec.seed).jumped())
                          if channels > STREAM_CHANNELS else None)
        # the noise is kept in ADC steps, flattened to Python floats: one sample then costs a few
        # float operations per channel (cheaper than numpy's per-call overhead on 6 values)
        self._scale = self.sigma / self.lsb
        self._inv_lsb = 1.0 / self.lsb
        self._block: list[float] = []
        self._next = 0
        self.clipped = 0        # channel samples the ADC clipped at its full scale (a saturated rig)

    def draw_block(self) -> np.ndarray:
        """The next ``BLOCK_SAMPLES`` samples' noise, in ADC steps, flattened sample-major (``channels``
        values a sample). Channels 1..6 are the first generator's ``(BLOCK_SAMPLES, 6)`` draw (of
        ``channels`` columns when fewer), channels 7.. the first columns of the second's."""
        first = self._rng.standard_normal((BLOCK_SAMPLES, min(self.channels, STREAM_CHANNELS)))
        if self._rng_more is not None:
            more = self._rng_more.standard_normal((BLOCK_SAMPLES, STREAM_CHANNELS))
            first = np.hstack([first, more[:, :self.channels - STREAM_CHANNELS]])
        first *= self._scale
        return first.ravel()

    def _refill(self) -> None:
        self._block = self.draw_block().tolist()
        self._next = 0

    def apply(self, clean, out) -> None:
        """One sample: ``out[i] = adc(clean[i] + noise_i)`` for the ``channels`` channels, in m/s2, and
        ``out[i] = 0`` for the rest of the ``width`` (``clean``, ``out``: numpy arrays, ctypes arrays
        or lists of shape (width,))."""
        self.apply_at(clean, 0, out, 0)

    def apply_at(self, clean, clean_offset: int, out, out_offset: int) -> None:
        """One sample: ``out[out_offset + i] = adc(clean[clean_offset + i] + noise_i)`` for the
        ``channels`` channels, in m/s2, and 0 for ``channels <= i < width``. ``clean`` and ``out`` are
        indexable buffers of floats (ctypes arrays in the master's loop); nothing is allocated but
        Python floats."""
        if self._next == len(self._block):
            self._refill()
        block, j, inv = self._block, self._next, self._inv_lsb
        self._next = j + self.channels
        if self.quantise:
            lsb, lo, hi = self.lsb, self.code_min, self.code_max
            for i in range(self.channels):
                code = round(clean[clean_offset + i] * inv + block[j + i])   # half to even, like rint
                if code > hi or code < lo:
                    code = hi if code > hi else lo
                    self.clipped += 1
                out[out_offset + i] = code * lsb
        else:
            for i in range(self.channels):
                out[out_offset + i] = clean[clean_offset + i] * inv + block[j + i]
        for i in range(self.channels, self.width):
            out[out_offset + i] = 0.0

    def apply_array(self, clean: np.ndarray) -> np.ndarray:
        """Many samples at once: ``clean`` shape (n, k) in m/s2, k >= ``channels`` -> noisy, quantised
        copy of the first ``channels`` columns, the other columns 0. Bit for bit what ``n`` calls of
        :meth:`apply` give (same draws, same float operations)."""
        clean = np.asarray(clean, dtype=float)
        n, k = clean.shape
        if k < self.channels:
            raise ValueError(f"{k} columns for {self.channels} accelerometer channels")
        ch = self.channels
        noise = np.empty(n * ch)
        filled = 0
        while filled < noise.size:
            if self._next == len(self._block):
                self._refill()
            take = min(noise.size - filled, len(self._block) - self._next)
            noise[filled:filled + take] = self._block[self._next:self._next + take]
            self._next += take
            filled += take
        out = np.zeros((n, k))
        x = clean[:, :ch] * self._inv_lsb + noise.reshape(n, ch)
        if not self.quantise:
            out[:, :ch] = x
            return out
        codes = np.rint(x)
        self.clipped += int(np.count_nonzero((codes > self.code_max) | (codes < self.code_min)))
        codes = np.clip(codes, self.code_min, self.code_max) + 0.0   # -0.0 -> 0.0, as round() gives
        out[:, :ch] = codes * self.lsb
        return out

    def clipped_channels(self, acquired: np.ndarray) -> list[dict]:
        """The channels of ``acquired`` ((n, >= channels): what the ADC gave, m/s2) with samples at the
        ADC's full scale (its lowest or highest code: clipped, or exactly there), worst first, each
        ``{"channel": k (sensorAccel[k], 1-based), "fraction": of the n samples}``; [] when none is, or
        without quantisation (nothing clips then)."""
        acquired = np.asarray(acquired, dtype=float)
        if not self.quantise or acquired.size == 0:
            return []
        codes = np.rint(acquired[:, :self.channels] * self._inv_lsb)
        fraction = np.mean((codes >= self.code_max) | (codes <= self.code_min), axis=0)
        return [{"channel": int(k) + 1, "fraction": float(fraction[k])}
                for k in np.argsort(-fraction, kind="stable") if fraction[k] > 0]
