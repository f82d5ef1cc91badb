"""The accelerometer noise and ADC on the interface's MAX_SENSORS channels, nSensors of them in use.

The channels beyond nSensors are not acquired: exactly 0, no noise. Channels 1..6 draw from the
seed's generator as they always did (a six-sensor run is the same bits as before the interface
grew), channels 7..12 from their own stream; the core's noise feed draws the same values.
"""
from __future__ import annotations

import numpy as np
import pytest

from mvp.contract import MAX_SENSORS
from mvp.noise import BLOCK_SAMPLES, AccelerometerNoise, adc_lsb, sample_sigma
from mvp.scenario import NoiseSpec

STEP_S = 1e-4
SPEC = NoiseSpec(seed=3, density=1e-5, adc_bits=16, adc_full_scale=20.0)   # noise ~1.2 ADC steps rms
ANALOGUE = NoiseSpec(seed=5, density=1e-5)                                  # no ADC


def _clean(n: int, channels: int = MAX_SENSORS) -> np.ndarray:
    t = np.arange(n) * STEP_S
    return 0.03 * np.sin(2 * np.pi * 60 * t)[:, None] * np.linspace(0.5, 1.5, channels)[None, :]


def test_six_channels_are_the_seeds_first_stream_whatever_the_width():
    """nSensors = 6 in a row of MAX_SENSORS: the six channels are the noise of the six-channel model,
    bit for bit, and that is standard_normal((BLOCK_SAMPLES, 6)) of PCG64(seed) (the values every
    seeded result of the six-sensor platform was computed with); the rest of the row is exactly 0."""
    x = _clean(9_000)                        # spans more than two blocks
    wide = AccelerometerNoise(ANALOGUE, STEP_S, 6, MAX_SENSORS).apply_array(x)
    narrow = AccelerometerNoise(ANALOGUE, STEP_S).apply_array(x[:, :6])
    assert wide.shape == x.shape
    assert wide[:, :6].tobytes() == narrow.tobytes()
    assert not np.any(wide[:, 6:]) and not np.any(np.signbit(wide[:, 6:]))
    rng = np.random.Generator(np.random.PCG64(ANALOGUE.seed))
    draws = np.vstack([rng.standard_normal((BLOCK_SAMPLES, 6)) for _ in range(3)])[:len(x)]
    expected = x[:, :6] + draws * sample_sigma(ANALOGUE.density, STEP_S)
    assert narrow.tobytes() == expected.tobytes()
    # with the ADC too
    a = AccelerometerNoise(SPEC, STEP_S, 6, MAX_SENSORS).apply_array(x)
    b = AccelerometerNoise(SPEC, STEP_S).apply_array(x[:, :6])
    assert a[:, :6].tobytes() == b.tobytes() and not np.any(a[:, 6:])


@pytest.mark.parametrize("spec", [SPEC, ANALOGUE], ids=["adc", "analogue"])
def test_twelve_channels_keep_the_first_six_and_add_their_own(spec):
    """nSensors = 12: channels 1..6 carry exactly the six-channel noise; 7..12 have noise of the same
    level from another stream, independent of the first six."""
    x = _clean(20_000)
    twelve = AccelerometerNoise(spec, STEP_S, MAX_SENSORS).apply_array(x)
    six = AccelerometerNoise(spec, STEP_S, 6, MAX_SENSORS).apply_array(x)
    assert twelve[:, :6].tobytes() == six[:, :6].tobytes()
    err = AccelerometerNoise(spec, STEP_S, MAX_SENSORS).apply_array(np.zeros((100_000, MAX_SENSORS)))
    expected = sample_sigma(spec.density, STEP_S)
    if spec.adc_bits:
        expected = np.hypot(expected, adc_lsb(spec.adc_bits, spec.adc_full_scale) / np.sqrt(12))
    assert np.allclose(err.std(axis=0), expected, rtol=0.03)
    corr = np.corrcoef(err.T)
    assert np.max(np.abs(corr - np.eye(MAX_SENSORS))) < 0.02       # 12 independent channels


def test_a_channels_noise_does_not_depend_on_how_many_follow_it():
    """Channel 7's noise with nSensors = 7 is channel 7's with nSensors = 12; channels beyond nSensors 0."""
    x = _clean(5_000)
    seven = AccelerometerNoise(ANALOGUE, STEP_S, 7, MAX_SENSORS).apply_array(x)
    twelve = AccelerometerNoise(ANALOGUE, STEP_S, 12, MAX_SENSORS).apply_array(x)
    assert seven[:, :7].tobytes() == twelve[:, :7].tobytes()
    assert not np.any(seven[:, 7:]) and np.all(twelve[:, 7:] != 0)


@pytest.mark.parametrize("channels", [6, 9, MAX_SENSORS])
def test_streamed_and_whole_array_agree_bit_for_bit(channels):
    """apply_at on a row of MAX_SENSORS (as the masters' bus), one sample a call, is apply_array."""
    x = _clean(9_000)
    flat_in, flat_out = x.ravel().tolist(), [1.0] * x.size     # 1.0: the unused channels must be written
    streamed = AccelerometerNoise(SPEC, STEP_S, channels, MAX_SENSORS)
    for k in range(len(x)):
        streamed.apply_at(flat_in, MAX_SENSORS * k, flat_out, MAX_SENSORS * k)
    whole = AccelerometerNoise(SPEC, STEP_S, channels, MAX_SENSORS)
    assert np.array(flat_out).reshape(x.shape).tobytes() == whole.apply_array(x).tobytes()
    assert streamed.clipped == whole.clipped


def test_the_cores_noise_feed_draws_the_same_values():
    """mvp.cosim.core.NoiseFeed (what the compiled core applies) continues the noise object's stream."""
    from mvp.cosim.core import NoiseFeed
    for channels in (6, MAX_SENSORS):
        ref = AccelerometerNoise(ANALOGUE, STEP_S, channels, MAX_SENSORS)
        values = np.concatenate([ref.draw_block() for _ in range(3)])
        noise = AccelerometerNoise(ANALOGUE, STEP_S, channels, MAX_SENSORS)
        out = [0.0] * MAX_SENSORS
        noise.apply_at([0.0] * MAX_SENSORS, 0, out, 0)           # the Python side began a block
        feed = NoiseFeed(noise)
        feed.ensure(2 * BLOCK_SAMPLES * channels)
        assert feed.values[:2 * BLOCK_SAMPLES * channels].tobytes() == values[channels:(2 * BLOCK_SAMPLES + 1)
                                                                               * channels].tobytes()


def test_channels_must_fit_the_row():
    with pytest.raises(ValueError):
        AccelerometerNoise(SPEC, STEP_S, 13, MAX_SENSORS)
    with pytest.raises(ValueError):
        AccelerometerNoise(SPEC, STEP_S, MAX_SENSORS).apply_array(np.zeros((3, 6)))
