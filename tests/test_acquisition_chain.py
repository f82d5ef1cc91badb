"""The acquisition chain: the controller FMU undoes the stated anti-alias filter and converter delay.

Between the platform and the samples a rig's acquisition filters and delays every channel alike:
a measured line phasor is C(jw) times the platform's (``mvp.calibration.chain_response``). The
controller FMU (``acquisitionDelaySamples``, ``acquisitionCutoff``, ``acquisitionFilterOrder``)
multiplies every window's 6-DOF phasors by 1/C of their line. Here the FMU reads synthetic
accelerometer signals (the targets' motion through the sensor matrix, with and without the chain)
and its first window's measurement is compared: the chain compensated must read as no chain at
all, and the chain uncompensated must read as the chain's own response relative to line 1.
"""
import numpy as np
import pytest

from mvp import scenario_values
from mvp import calibration, model, scenario
from test_controller_support import TS, ControllerFMU, controller_parameters

LINES = [40.0, 60.0, 100.0]
AMP = [0.02] * 6 + [0.03] * 6 + [0.05, 0.05, 0.03, 0.02, 0.03, 0.04]
PHASE = [0, 10, 30, 45, 20, 10] + [10, 20, 30, 45, 50, 60] + [45] * 6
CHAIN = dict(acquisitionDelaySamples=2.0, acquisitionCutoff=4000.0, acquisitionFilterOrder=2)
# the prototype's chain as PrototypeEffects.mo builds it: 2-pole Butterworth at 4 kHz, 2 samples


def _first_window(signal_chain: bool, compensate: bool):
    """(measAmp, measPhase) of F0's window, the FMU reading the targets' motion as six channels."""
    params = controller_parameters(nLines=3, lineFreq=LINES, targetAmp=AMP, targetPhase=PHASE, maxIterations=0,
                                   initialRampTime=TS, rampTime=TS, settleTime=0.05, windowTime=0.1,
                                   forceLimit=1e6, **(CHAIN if compensate else {}))
    S = model.sensor_matrix(model.load_platform())
    target = np.array(AMP).reshape(3, 6) * np.exp(1j * np.radians(PHASE).reshape(3, 6))
    C = (calibration.chain_response(LINES, 2.0, TS, 4000.0, 2) if signal_chain else np.ones(3))
    channel = (C[:, None] * target) @ S.T                            # (lines, channels) phasors
    w = 2 * np.pi * np.array(LINES)
    with ControllerFMU(**params) as fmu:
        assert fmu.initialize() == 0
        for k in range(1, 3000):
            fmu.step(np.imag(channel.T @ np.exp(1j * w * k * TS)))      # sine convention
            if fmu.status()[2] >= 1:
                break
        assert fmu.status()[2] >= 1, "no acquisition"
        return fmu.reals("measAmp", 18).reshape(3, 6), fmu.reals("measPhase", 18).reshape(3, 6)


def test_the_compensated_chain_reads_as_no_chain_at_all():
    amp_c, ph_c = _first_window(signal_chain=True, compensate=True)
    amp_0, ph_0 = _first_window(signal_chain=False, compensate=False)
    # single precision (the GALEC C): a few 1e-6 relative per operation over 1000-sample sums
    np.testing.assert_allclose(amp_c, amp_0, rtol=2e-4)
    np.testing.assert_allclose(ph_c, ph_0, atol=5e-3)


def test_the_uncompensated_chain_shows_its_own_response_relative_to_line_1():
    amp_u, ph_u = _first_window(signal_chain=True, compensate=False)
    amp_0, ph_0 = _first_window(signal_chain=False, compensate=False)
    C = calibration.chain_response(LINES, 2.0, TS, 4000.0, 2)
    lag = np.degrees(np.angle(C) - np.angle(C[0]))                     # the relative phase's reference is line 1
    np.testing.assert_allclose(ph_u - ph_0, np.repeat(lag[:, None], 6, 1), atol=5e-3)
    np.testing.assert_allclose(amp_u / amp_0, np.repeat(np.abs(C)[:, None], 6, 1), rtol=2e-4)
    assert lag[2] == pytest.approx(-5.54, abs=0.05)      # the 5.5 deg at 100 Hz against 40 Hz


def test_the_scenario_table_sets_the_controller_and_rejects_half_a_filter(tmp_path):
    base = (scenario.scenario_path("trial2")).read_text()
    good = base + "\n[acquisition]\ndelay_samples = 2\nanti_alias_hz = 4000.0\nanti_alias_order = 2\n"
    path = tmp_path / "trial2.toml"
    path.write_text(good)
    values = scenario_values.controller_start_values(scenario.load(path))
    assert (values["acquisitionDelaySamples"], values["acquisitionCutoff"], values["acquisitionFilterOrder"]) \
        == (2.0, 4000.0, 2)
    path.write_text(base + "\n[acquisition]\ndelay_samples = 2\nanti_alias_hz = 4000.0\nanti_alias_order = 0\n")
    with pytest.raises(scenario.ScenarioError, match=r"trial2.toml.*acquisition.anti_alias_order"):
        scenario.load(path)
    # absent: nothing is compensated, the controller's defaults stand
    assert "acquisitionDelaySamples" not in scenario_values.controller_start_values(scenario.load("trial2"))


def test_check_warns_when_the_rig_as_built_states_no_chain():
    sc = scenario.load("trial2-prototype")
    assert any("[acquisition]" in w for w in scenario.warnings(sc))
    assert not any("[acquisition]" in w for w in scenario.warnings(scenario.load("trial2-prototype-chain")))
