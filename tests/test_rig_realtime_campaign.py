"""trial2 through the rig in real-time mode (scenarios/trial2-rig-realtime.toml), the whole
campaign: 2 % loss and 1 ms jitter injected both ways, the emulator's clock at 0.1 rig seconds
per wall second, commands stamped 300 samples (30 ms of rig time, 300 ms of wall clock) ahead,
so the loop holds a delay of 30 ms that the controller compensates through ``ioDelay`` (the
master sets it from the adapter's commandLeadSamples).

The lead is that long because the master and the emulator share two cores and either may stall
for 100-230 ms: with a 90 ms lead hundreds of commands reached the rig after their sample, the
rig held the previous force (a step in the drive) and the campaign ended at 4-18 % / 4-11 deg.
With 300 ms, none was late in the runs measured.

What is asserted: the campaign completes; the adapter's counters (and the rig's summary line)
show the injected loss, the reordering the jitter causes and late frames; and after the three
updates the achieved accelerations (the master's phasors of the plant's true acceleration over
the controller's windows) are within the paper's 3 % and 1 deg. The controller's own noisy
measurement is printed beside them (about 1.1 % / 0.9 deg: 0.5 s windows of noisy sensors).
The run takes about a minute of wall clock; no assertion is made on it.
"""
from __future__ import annotations

import re

import numpy as np

from mvp import report, scenario as scen
from mvp.master import resolve_plant, run_closed_loop


def test_trial2_in_real_time_with_loss_and_jitter_meets_the_papers_errors(simplified_fmu, adapter_fmu, capsys):
    s = scen.load("trial2-rig-realtime")
    assert s.rig["mode"] == "realtime" and s.rig["loss"] == 0.02 and s.rig["jitter"] == 1e-3
    via_rig = run_closed_loop(s, resolve_plant("rig"))
    rig_line = capsys.readouterr().err
    assert via_rig.outcome.status == "max-iterations", via_rig.outcome.message
    assert [r.iteration for r in via_rig.records] == [0, 1, 2, 3]
    c = via_rig.run["link_counters"]
    print(f"\nlink counters: {c}\n{rig_line.strip()}")
    # 5 s of rig time at 10 kHz is 50 000 command frames; 2 % of them and of the sensor
    # frames are dropped: about a thousand either way
    assert c["framesLost"] > 200 and c["framesReordered"] > 200 and c["framesLate"] > 0, c
    assert c["framesRejected"] == 0 and c["forceLimitHits"] == 0, c
    injected = re.search(r"dropped_in (\d+), dropped_out (\d+)", rig_line)
    assert injected and int(injected[1]) > 200 and int(injected[2]) > 200, rig_line

    entries = [report.iteration_entry(r, s) for r in via_rig.records]
    for e in entries:
        print(f"  iteration {e['iteration']}: measured {e['max_amplitude_error_pct']:.3f} %, "
              f"{e['max_phase_error_deg']:.3f} deg; achieved {e['true_max_amplitude_error_pct']:.3f} %, "
              f"{e['true_max_phase_error_deg']:.3f} deg")
    last = entries[-1]
    assert last["true_max_amplitude_error_pct"] < 3.0 and last["true_max_phase_error_deg"] < 1.0, last
    assert np.isfinite(last["max_amplitude_error_pct"])
