"""trial2 through the rig in real-time mode (scenarios/trial2-rig-realtime.toml), the whole
campaign: 2 % loss and 1 ms jitter injected both ways, the C rig emulator's clock at 1.0 rig
seconds per wall second (true real time, 10 kHz), commands stamped 1000 samples (100 ms) ahead,
so the loop holds a delay of 0.1 s that the controller compensates through ``ioDelay`` (the
master sets it from the adapter's commandLeadSamples).

What is asserted: the C emulator served it; the campaign completes; the faults the rig injected
(seeded draws, 2 % of some 50 000 frames each way) are there, and the adapter saw the frames the
rig dropped as lost; the master's timing log (measured against the rig's clock) and the rig's
own lateness histogram are in summary.json and add up (every step, every block); and after the
three updates the achieved accelerations (the master's phasors of the plant's true acceleration
over the controller's windows) are within the paper's 3 % and 1 deg.

The lead covers the master being kept off the CPU for up to 100 ms. On this shared machine other
work sometimes keeps it off for longer (0.1-0.9 s was measured, fmus/core/README.md): commands
then reach the rig after their sample, the rig holds the previous force, and the campaign can
miss the tolerance. The master's timing log says when that happened (missed deadlines: steps
that ended more than the lead behind the rig's clock). Only then, and saying so, the campaign is
run again at half speed (realtime_factor 0.5, the same lead is 200 ms of wall clock, which held
in every run measured) and the tolerance is asserted on that run. A run that misses the
tolerance without a missed deadline fails.

Not asserted, because they depend on wall-clock timing, not on the seeded faults: how many frames
the jitter reorders, how many arrive late, the lateness itself. They are printed.
"""
from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest

from mvp import report, scenario as scen, writer
from mvp.cosim import core
from mvp.cosim.campaign import resolve_plant
from mvp.cosim.fmpy_master import run_closed_loop

#: timing- and signal-sensitive: run alone, after the parallel part of the suite (Makefile)
pytestmark = pytest.mark.serial


def _campaign(s, capsys):
    r = run_closed_loop(s, resolve_plant("rig"))
    rig_line = next((line for line in capsys.readouterr().err.splitlines() if "mvp.rig: emulator done" in line), "")
    return r, rig_line


def _check_run(r, s, rig_line):
    if r.outcome.status not in ("max-iterations", "diverged") and r.run.get("timing", {}).get("missed_deadlines"):
        # late commands (the master kept off the CPU for longer than the lead) made the rig hold
        # steps in the drive, and the controller's guards stopped the campaign: as missing the tolerance
        return False, {"status": r.outcome.status, "message": r.outcome.message}
    assert r.outcome.status in ("max-iterations", "diverged"), r.outcome.message
    assert [rec.iteration for rec in r.records] == [0, 1, 2, 3]
    c = r.run["link_counters"]
    injected = {k: int(v) for k, v in re.findall(r"\b(\w+_(?:in|out)) (\d+)", rig_line.partition("injected:")[2])}
    print(f"\nlink counters: {c}\n{rig_line.strip()}")
    assert rig_line and "lateness_histogram" in r.run["rig"]["timing"], rig_line    # the rig clock's own log
    # 5 s of rig time at 10 kHz is 50 000 command frames (and 5000 sensor frames of 1 ms); the
    # seeded draws drop 2 % of them and reorder, duplicate or corrupt none (reordering comes from
    # the jitter)
    assert injected.get("dropped_in", 0) > 200 and injected.get("dropped_out", 0) > 20, rig_line
    assert set(injected) == {"dropped_in", "dropped_out"}, rig_line
    # each sensor frame the rig dropped is a sequence number the adapter never saw: counted lost,
    # except those of the ramp-down after the last step and a repeated WELCOME or FAREWELL; more
    # may be lost on a loaded machine: a lower bound
    assert c["framesLost"] >= 0.8 * injected["dropped_out"], (c, injected)
    assert c["framesRejected"] == 0 and c["forceLimitHits"] == 0, c

    # the master's timing log against the rig's clock, and the rig's own
    t = r.run["timing"]
    assert t["mode"] == "measured" and t["realtime_factor"] == s.rig["realtime_factor"]
    assert t["steps"] == r.outcome.steps == sum(t["lateness_histogram"]["counts"])
    assert np.isclose(t["deadline_s"], s.rig["command_lead_samples"] * s.simulation.step_s / s.rig["realtime_factor"])
    rt = r.run["rig"]["timing"]
    assert rt["blocks"] == sum(rt["lateness_histogram"]["counts"]) > 0
    assert r.run["rig"]["rig"]["samples_stepped"] >= r.outcome.steps
    print("master: " + core.format_timing(t))
    print(f"rig: {rt['blocks']} blocks of {rt['block_samples']} samples, {rt['late_blocks']} late, worst lag "
          f"{rt['worst_block_lag_s'] * 1e3:.1f} ms; samples with a late command "
          f"{r.run['rig']['rig'].get('samples_command_late', 0)}")
    entries = [report.iteration_entry(rec, s) for rec in r.records]
    for e in entries:
        print(f"  iteration {e['iteration']}: measured {e['max_amplitude_error_pct']:.3f} %, "
              f"{e['max_phase_error_deg']:.3f} deg; achieved {e['true_max_amplitude_error_pct']:.3f} %, "
              f"{e['true_max_phase_error_deg']:.3f} deg")
    last = entries[-1]
    assert np.isfinite(last["max_amplitude_error_pct"])
    return last["true_max_amplitude_error_pct"] < 3.0 and last["true_max_phase_error_deg"] < 1.0, last


def test_trial2_in_real_time_with_loss_and_jitter_meets_the_papers_errors(simplified_fmu, adapter_fmu, capsys,
                                                                          tmp_path):
    s = scen.load("trial2-rig-realtime")
    assert s.rig["mode"] == "realtime" and s.rig["loss"] == 0.02 and s.rig["jitter"] == 1e-3
    assert s.rig["realtime_factor"] == 1.0 and s.rig["command_lead_samples"] == 1000
    r, rig_line = _campaign(s, capsys)
    within, last = _check_run(r, s, rig_line)
    if not within and "status" in last:          # stopped by late commands: the half-speed run is the test
        r, rig_line = _rerun_at_half_speed(s, r, capsys)
        s = dataclasses.replace(s, rig={**s.rig, "realtime_factor": 0.5})
        within, last = _check_run(r, s, rig_line)
    # what make simulate writes: the frame statistics and both lateness histograms in summary.json
    w = writer.RunWriter(s, {"run_id": "rt", "master": "fmpy", **r.run}, tmp_path)
    w.finish(r.outcome, r.series, plots=False)
    summary = json.loads((w.dir / "summary.json").read_text())
    assert summary["link_counters"] == r.run["link_counters"]
    assert summary["timing"]["lateness_histogram"]["counts"] == r.run["timing"]["lateness_histogram"]["counts"]
    rig_counts = r.run["rig"]["timing"]["lateness_histogram"]["counts"]
    assert summary["rig"]["timing"]["lateness_histogram"]["counts"] == rig_counts
    if not within and s.rig["realtime_factor"] == 1.0:
        r, rig_line = _rerun_at_half_speed(s, r, capsys)
        half = dataclasses.replace(s, rig={**s.rig, "realtime_factor": 0.5})
        within, last = _check_run(r, half, rig_line)
    assert within, last


def _rerun_at_half_speed(s, r, capsys):
    """The campaign again at 0.5x, after one at 1.0x that missed deadlines (and only then)."""
    missed = r.run["timing"]["missed_deadlines"]
    assert missed > 0, f"outside the tolerance without any missed deadline: {r.outcome.message}"
    print(f"\n1.0x: {missed} steps ended more than the lead behind the rig's clock (the machine kept the "
          f"master off the CPU for up to {r.run['timing']['worst_lateness_s'] * 1e3:.0f} ms); again at 0.5x")
    return _campaign(dataclasses.replace(s, rig={**s.rig, "realtime_factor": 0.5}), capsys)
