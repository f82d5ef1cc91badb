"""The campaign's phase in words (mvp.phases): the terminal's pre-drive progress lines and the live
view's phase, from the controller's (iteration, state, acquisitions).

The status sequence is the one the controller FMU reports for trial2-identified with short timing
(the ``identified_quick`` fixture's campaign: a noise check, the six identification patterns, F0 and
one update), as StatusWatch records it; a Hold in the middle of a pattern is added by hand.
"""
import io

from mvp.cosim.operation import Progress
from mvp.phases import PhaseTracker, progress_printer

# (t_s, iteration, state); acquisitions count from the first drive level's measurement at 5.3008 s
EVENTS = [(0.0, 0, 0), (0.0001, 0, 9), (0.4002, 0, 1), (0.7002, 0, 2), (1.0002, 0, 3), (1.1003, 0, 1),
          (1.4003, 0, 2), (1.7003, 0, 3), (1.8004, 0, 1), (2.1004, 0, 2), (2.4004, 0, 3), (2.5005, 0, 1),
          (2.8005, 0, 2), (3.1005, 0, 3), (3.2006, 0, 1), (3.5006, 0, 2), (3.8006, 0, 3), (3.9007, 0, 1),
          (4.2007, 0, 2), (4.5007, 0, 3), (4.6008, 0, 1), (4.9008, 0, 2), (5.2008, 0, 3), (5.3009, 1, 1),
          (5.6009, 1, 2), (5.9009, 1, 3), (6.001, 1, 5)]


def _progress(events):
    for t, it, state in events:
        yield Progress(t, it, state, 1 if t > 5.3 else 0)


def test_the_terminal_names_each_pre_drive_phase_once():
    out = io.StringIO()
    printer = progress_printer("trial2-identified", {"identification": 1}, stream=out)
    for pr in _progress(EVENTS):
        printer(pr)
    assert out.getvalue().splitlines() == [
        "trial2-identified: [    0.0 s] noise check (drive off)",
        "trial2-identified: [    0.4 s] identification 1/6",
        "trial2-identified: [    1.1 s] identification 2/6",
        "trial2-identified: [    1.8 s] identification 3/6",
        "trial2-identified: [    2.5 s] identification 4/6",
        "trial2-identified: [    3.2 s] identification 5/6",
        "trial2-identified: [    3.9 s] identification 6/6",
        "trial2-identified: [    4.6 s] drive level 0",
    ]


def test_without_identification_the_first_ramp_is_drive_level_0():
    tracker = PhaseTracker(identification=False)
    assert tracker.update(0, 9, 0).text == "noise check (drive off)"
    assert tracker.update(0, 1, 0).text == "drive level 0 (ramping)"
    assert tracker.update(0, 3, 0).text == "drive level 0 (acquiring)"
    assert tracker.update(0, 3, 0) is None                     # no change, no new phase
    later = tracker.update(2, 2, 2)
    assert later.text == "drive level 2 (settling)" and not later.pre_drive
    assert tracker.update(2, 4, 3).kind == "finished"


def test_a_hold_during_identification_does_not_count_as_a_pattern():
    tracker = PhaseTracker(identification=True)
    for _, it, state in EVENTS[:7]:                            # into pattern 2's settling
        tracker.update(it, state, 0)
    assert tracker.phase.text == "identification 2/6 (settling)"
    assert tracker.update(0, 8, 0).kind == "ramp-down"         # Hold: enable 0
    assert tracker.update(0, 1, 0).text == "identification 2/6 (ramping)"   # Resume: the same pattern
