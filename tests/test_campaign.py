"""The campaign core (mvp.cosim.campaign) and the contract it serves every master with."""
from __future__ import annotations

import contextlib
import dataclasses

import numpy as np
import pytest
from fmpy import read_model_description

from mvp import contract
from mvp.cosim import campaign
from mvp.cosim import fmpy_master, libcosim_master
from mvp.scenario import load


def quick(iterations: int = 1, coupling: str = "jacobi"):
    s = load("trial2").with_overrides(noise=False, max_iterations=iterations)
    c = dataclasses.replace(s.controller, initial_ramp_s=0.3, ramp_s=0.3, settle_s=0.3, window_s=0.1,
                            noise_windows=None)     # no noise check: the campaign starts at once
    s = dataclasses.replace(s, controller=c)
    return dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, coupling=coupling,
                                                                 stop_time_s=s.campaign_time_s() + 0.1))


def test_state_codes_come_from_the_controller_model(controller_fmu):
    # the table is read from Controller.mo; the FMU's own description of `state` lists the same codes
    assert sorted(contract.STATES) == list(range(12))
    assert contract.TERMINAL_STATES == {4: "converged", 5: "max-iterations", 6: "force-limit", 7: "stopped",
                                        10: "identification-failed", 11: "aborted"}
    assert contract.STATES[9].name == "noiseCheck" and contract.STATES[9].outcome is None
    assert contract.STATES[8].name == "disabled" and contract.STATES[8].outcome is None
    md = read_model_description(str(controller_fmu))
    state = next(v for v in md.modelVariables if v.name == "state")
    for code in contract.STATES:
        assert f"{code} " in state.description, (code, state.description)


def test_log_grows_in_chunks_and_reads_across_them():
    log = campaign.Log(3, chunk_rows=4)
    for k in range(10):
        chunk, j = log.chunk(k)
        chunk[j] = [k, 2 * k, 3 * k]
    assert len(log.chunks) == 3                       # 12 rows of room for 10 written
    assert np.array_equal(log.rows(np.array([2, 3, 4, 9]))[:, 0], [2, 3, 4, 9])
    assert np.array_equal(log.array(10)[:, 1], 2 * np.arange(10))


@pytest.mark.parametrize("master", [fmpy_master, libcosim_master])
def test_a_log_of_many_chunks_is_the_log_of_one(simplified_fmu, controller_fmu, monkeypatch, master):
    # campaigns longer than a chunk (65536 steps, 6.5 s) write across chunk boundaries
    s = quick()
    one = master.run_closed_loop(s)
    monkeypatch.setattr(campaign.Log, "CHUNK_ROWS", 1000)
    many = master.run_closed_loop(s)
    assert one.outcome.steps > 5000
    assert many.series.platform_accel.tobytes() == one.series.platform_accel.tobytes()
    assert many.series.controller_input.tobytes() == one.series.controller_input.tobytes()
    assert [r.true_amplitude.tobytes() for r in many.records] == [r.true_amplitude.tobytes() for r in one.records]


def test_both_masters_return_the_same_run_record(simplified_fmu, controller_fmu):
    s = quick()
    a = fmpy_master.run_closed_loop(s)
    b = libcosim_master.run_closed_loop(s)
    assert a.outcome.status == b.outcome.status == "max-iterations"
    assert set(a.run) == set(b.run)
    assert a.run["coupling"] == b.run["coupling"] == "jacobi"
    assert (a.run["master"], b.run["master"]) == ("fmpy", "libcosim")
    assert a.run["io_delay_s"] == b.run["io_delay_s"] == 0.0
    # Jacobi in both: the controller's measurements are the same computation
    for ra, rb in zip(a.records, b.records):
        assert np.array_equal(ra.measured_amplitude, rb.measured_amplitude)
        np.testing.assert_allclose(ra.true_amplitude, rb.true_amplitude, rtol=1e-9)


def test_the_core_gives_the_controller_the_rigs_loop_delay(simplified_fmu, controller_fmu, adapter_fmu):
    # a real-time rig applies commands commandLeadSamples late: every master's controller gets ioDelay
    s = quick()
    p = campaign.plan(s, campaign.resolve_plant("rig"))
    adapter_values = {"rigAddress": "127.0.0.1", "rigPort": 9, "mode": 1, "samplePeriod": p.step_s,
                      "commandLeadSamples": 30}
    with campaign.Campaign(p, "libcosim", context=contextlib.nullcontext(adapter_values)) as cp:
        assert cp.controller_values["ioDelay"] == pytest.approx(30 * p.step_s)
        assert cp.plant_values == adapter_values          # the physics' parameters go to the emulator


def test_libcosim_reports_the_adapters_link_counters(simplified_fmu, controller_fmu, adapter_fmu):
    s = quick()
    r = libcosim_master.run_closed_loop(s, campaign.resolve_plant("rig"))
    assert r.outcome.status == "max-iterations", r.outcome.message
    c = r.run["link_counters"]
    assert c["framesSent"] >= r.outcome.steps and c["framesRejected"] == 0
    assert r.run["emulated_plant_fmu"].endswith("SimplifiedPlant.fmu")


def test_an_fmu_error_carries_the_fmus_own_reason(simplified_fmu, controller_fmu):
    from mvp.cosim.instance import FMUError, Instance
    with pytest.raises(FMUError) as err:
        Instance("controller", controller_fmu, {"payloadMass": -1.0})
    assert "fmi2ExitInitializationMode" in str(err.value) and "payloadMass" in str(err.value)
