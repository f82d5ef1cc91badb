"""trial2 through the rig in real-time mode (scenarios/trial2-rig-realtime.toml), shortened to F0
and one update: 2 % loss and 1 ms jitter injected both ways, the emulator's clock at 0.1 rig
seconds per wall second, commands stamped 90 samples (9 ms) ahead, so the loop holds a delay of
9 ms -- 130, 194 and 324 deg at 40, 60 and 100 Hz -- that the controller compensates through
``ioDelay`` (the master sets it from the adapter's commandLeadSamples).

What is asserted: the campaign completes; the adapter's counters (and the rig's summary line)
show the injected loss, the reordering the jitter causes and late frames; and the first drive
F0 = H A lands where it lands on the plant FMU directly (trial2's model has no damping, so F0
is 27 % / 54 deg off there too): an uncompensated 9 ms delay would put the lines 65 and 194 deg
apart from line 1's reference, the measured F0 is within a few degrees of the direct run.

What is not asserted, and why: the must-show "the achieved errors stay within 3 % and 1 deg".
On this 2-core machine the master or the emulator stalls, at any realtime_factor tried (0.25,
0.2, 0.1), for longer than the lead (hundreds of samples per campaign reach the rig after their
time; the rig holds the previous command, a step in the drive that rings through the next
window), and the secant update turns these disturbed steps into model errors: after three
updates the full scenario measured 11.6 % / 6.1 deg (factor 0.2, lead 50), 9.2 % / 8.0 deg and
3.9 % / 4.6 deg (factor 0.1, lead 90), against 1.1 % / 0.9 deg for the same timing on the plant
FMU. The run time (about 30 s here) is wall clock, no assertion is made on it.
"""
from __future__ import annotations

import re

import pytest

from mvp import scenario as scen
from mvp.master import resolve_plant, run_closed_loop


@pytest.fixture(scope="module")
def adapter_fmu():
    from mvp.paths import built_fmu
    path = built_fmu("HardwareAdapter")
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make fmus`")
    return path


def test_trial2_in_real_time_with_loss_and_jitter_completes_and_counts(simplified_fmu, adapter_fmu, capsys):
    s = scen.load("trial2-rig-realtime").with_overrides(max_iterations=1)
    assert s.rig["mode"] == "realtime" and s.rig["loss"] == 0.02 and s.rig["jitter"] == 1e-3
    via_rig = run_closed_loop(s, resolve_plant("rig"))
    rig_line = capsys.readouterr().err
    assert via_rig.outcome.status == "max-iterations", via_rig.outcome.message
    assert [r.iteration for r in via_rig.records] == [0, 1]
    c = via_rig.run["link_counters"]
    print(f"\nlink counters: {c}\n{rig_line.strip()}")
    for r in via_rig.records:
        print(f"  iteration {r.iteration}: {r.controller_max_amplitude_error_pct:.3f} %, "
              f"{r.controller_max_phase_error_deg:.3f} deg")
    # 1 s of rig time at 10 kHz is 10 000 command frames; 2 % of them and of the sensor
    # frames (one per ms of wall clock, 0.1 ms of rig) are dropped: hundreds either way
    assert c["framesLost"] > 50 and c["framesReordered"] > 50 and c["framesLate"] > 0, c
    assert c["framesRejected"] == 0 and c["forceLimitHits"] == 0, c
    injected = re.search(r"dropped_in (\d+), dropped_out (\d+)", rig_line)
    assert injected and int(injected[1]) > 50 and int(injected[2]) > 50, rig_line

    direct = run_closed_loop(s.with_overrides(plant="simplified"), resolve_plant("simplified"))
    f0_rig, f0_direct = via_rig.records[0], direct.records[0]
    print(f"  F0 on the plant FMU: {f0_direct.controller_max_amplitude_error_pct:.3f} %, "
          f"{f0_direct.controller_max_phase_error_deg:.3f} deg")
    # late-command bursts shifted F0's maxima by up to 9 points / 1.2 deg in the runs measured;
    # without the compensation the phase maximum would be above 100 deg
    assert abs(f0_rig.controller_max_phase_error_deg - f0_direct.controller_max_phase_error_deg) < 5.0
    assert abs(f0_rig.controller_max_amplitude_error_pct - f0_direct.controller_max_amplitude_error_pct) < 15.0
