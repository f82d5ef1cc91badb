"""The accelerometer noise and ADC model that the master puts between plant and controller."""
from __future__ import annotations

import numpy as np
from scipy import signal

from mvp.noise import AccelerometerNoise, adc_lsb, sample_sigma
from mvp.scenario import NoiseSpec

STEP_S = 1e-4
SPEC = NoiseSpec(seed=3, density=1e-5, adc_bits=16, adc_full_scale=20.0)   # noise ~1.2 ADC steps rms


def _clean(n: int) -> np.ndarray:
    t = np.arange(n) * STEP_S
    return 0.03 * np.sin(2 * np.pi * 60 * t)[:, None] * np.linspace(0.5, 1.5, 6)[None, :]


def test_same_seed_same_bits_other_seed_other_noise():
    x = _clean(10_000)
    a = AccelerometerNoise(SPEC, STEP_S).apply_array(x)
    b = AccelerometerNoise(SPEC, STEP_S).apply_array(x)
    c = AccelerometerNoise(NoiseSpec(4, SPEC.density, SPEC.adc_bits, SPEC.adc_full_scale), STEP_S).apply_array(x)
    assert a.tobytes() == b.tobytes()
    assert np.mean(a != c) > 0.5


def test_streamed_and_whole_array_agree_bit_for_bit():
    x = _clean(9_000)                      # spans more than two noise blocks
    streamed = AccelerometerNoise(SPEC, STEP_S)
    flat_in, flat_out = x.ravel().tolist(), [0.0] * x.size
    for k in range(len(x)):
        streamed.apply_at(flat_in, 6 * k, flat_out, 6 * k)
    out = np.array(flat_out).reshape(x.shape)
    assert out.tobytes() == AccelerometerNoise(SPEC, STEP_S).apply_array(x).tobytes()
    # and without an ADC
    spec = NoiseSpec(seed=3, density=1e-5)
    streamed = AccelerometerNoise(spec, STEP_S)
    for k in range(len(x)):
        streamed.apply_at(flat_in, 6 * k, flat_out, 6 * k)
    assert np.array(flat_out).tobytes() == AccelerometerNoise(spec, STEP_S).apply_array(x).ravel().tobytes()
    # one numpy row at a time
    streamed, row = AccelerometerNoise(SPEC, STEP_S), np.empty(6)
    rows = []
    for k in range(len(x)):
        streamed.apply(x[k], row)
        rows.append(row.copy())
    assert np.array(rows).tobytes() == AccelerometerNoise(SPEC, STEP_S).apply_array(x).tobytes()


def test_quantised_to_the_adc_step_and_clipped_to_its_range():
    lsb = adc_lsb(16, 20.0)
    assert np.isclose(lsb, 2 * 20.0 / 65536)
    x = _clean(4_000)
    y = AccelerometerNoise(SPEC, STEP_S).apply_array(x)
    codes = y / lsb
    assert np.allclose(codes, np.rint(codes), rtol=0, atol=1e-9)
    big = np.full((10, 6), 500.0)
    y = AccelerometerNoise(SPEC, STEP_S).apply_array(big)
    assert np.all(y == (2 ** 15 - 1) * lsb)
    y = AccelerometerNoise(SPEC, STEP_S).apply_array(-big)
    assert np.all(y == -(2 ** 15) * lsb)


def test_noise_level_and_density():
    n = 200_000
    spec = NoiseSpec(seed=5, density=1e-5)          # no ADC: the analogue noise alone
    err = AccelerometerNoise(spec, STEP_S).apply_array(np.zeros((n, 6)))
    sigma = sample_sigma(1e-5, STEP_S)
    assert np.isclose(sigma, 1e-5 * np.sqrt(5000.0))
    # 1.2e6 samples: the std estimate's relative scatter is 1/sqrt(2N) ~ 6e-4; allow 1 %
    assert np.isclose(err.std(), sigma, rtol=0.01)
    # one-sided PSD (Welch, 200 averages per channel): flat at density^2 within 5 %
    f, psd = signal.welch(err, fs=1 / STEP_S, nperseg=8192, axis=0)
    band = (f > 10) & (f < 4000)
    assert np.isclose(np.sqrt(psd[band].mean()), 1e-5, rtol=0.05)
    # independent channels
    corr = np.corrcoef(err.T)
    assert np.max(np.abs(corr - np.eye(6))) < 0.01


def test_quantisation_adds_its_uniform_noise():
    n = 100_000
    err = AccelerometerNoise(SPEC, STEP_S).apply_array(np.zeros((n, 6)) + 0.0123) - 0.0123
    expected = np.hypot(sample_sigma(1e-5, STEP_S), adc_lsb(16, 20.0) / np.sqrt(12))
    # the analogue noise (1.2 steps rms) dithers the converter, so the errors add in power; 2 %
    assert np.isclose(err.std(), expected, rtol=0.02)
