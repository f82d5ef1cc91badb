"""The uncertainty budget and the verdict (mvp.uncertainty), and the coverage count (mvp.report)."""
import numpy as np
import pytest

from mvp import calibration, model, report, scenario, uncertainty
from mvp.records import IterationRecord


def test_verdict_rules_met_not_met_not_verifiable():
    err_a = np.array([[0.5, 0.5, 0.5, 0.5, 2.9, 0.1]])
    err_p = np.array([[0.0, 0.1, 0.1, 0.1, 0.1, 0.1]])
    ci_a = np.array([[0.3, 0.3, 0.3, 3.5, 0.3, 0.3]])        # Arx: U beyond 3 %
    ci_p = np.full((1, 6), 0.1)
    (v,) = uncertainty.verdict(err_a, err_p, ci_a, ci_p, ((3.0, 1.0),))
    assert v["dof"] == {"Ax": "met", "Ay": "met", "Az": "met", "Arx": "not verifiable", "Ary": "not met",
                        "Arz": "met"}
    assert v["overall"] == "not met" and v["not_verifiable"] == ["Arx"]
    # the worst line-DOF takes the largest share of its tolerance, error and interval together
    assert v["worst"]["dof"] == "Arx" and v["worst"]["share_of_tolerance"] == pytest.approx((0.5 + 3.5) / 3.0)
    (v,) = uncertainty.verdict(err_a, err_p, None, None, ((3.0, 1.0),))       # no intervals: U = 0
    assert v["overall"] == "met"


def test_the_systematic_terms_add_in_quadrature_at_their_coverage_factor():
    sc = scenario.load("trial2-prototype-calibrated")
    p = model.load_platform(nSensors=12)
    c = calibration.Calibration.nominal(p.sensor_positions, p.sensor_directions, uncertainty.sensor_class(sc))
    b = uncertainty.budget(sc, c)
    sa, sp = calibration.dof_uncertainty(c, uncertainty.target_phasors(sc))
    noise = np.full((3, 6), 0.4)
    amp, ph = b.combine(noise, noise)
    np.testing.assert_allclose(amp, np.hypot(0.4, uncertainty.K_SYSTEMATIC * sa))
    assert ph[0, 0] == pytest.approx(0.4)                    # the reference's own phase: noise only
    # capability: the class alone leaves the rotations unverifiable on this ring (issue 20's 14-34 %)
    cap_a, _ = b.capability()
    assert np.nanmax(cap_a[:, 3:]) > 10 and np.nanmax(cap_a[:, :3]) < 3


def test_coverage_counts_the_intervals_that_hold_the_truth():
    target = np.array([[0.02] * 6, [0.03] * 6])
    phase = np.zeros((2, 6))
    measured = target * 1.01                                          # +1 % measured everywhere
    true = target.copy()
    true[1, 4] *= 1.05                                               # Ary at line 2 truly +5 %
    rec = IterationRecord(iteration=0, time_s=1.0, state=3, measured_amplitude=measured,
                          measured_phase_deg=phase, true_amplitude=true, true_phase_deg=phase,
                          amplitude_ci_pct=np.full((2, 6), 2.0), phase_ci_deg=np.full((2, 6), 0.1))
    c = report.interval_coverage(rec, target, phase)
    assert c["total"] == 12 + 11 and c["covered"] == c["total"] - 1
