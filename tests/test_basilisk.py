"""Basilisk and the MVP (mvp.integration.basilisk): the test profile of a known wheel configuration,
its reproduction by the MVP campaign, and the MVP's FMUs inside a Basilisk simulation.

Tolerances:

- Linear DOFs of the profile: 1e-6 relative. The 1x line is Basilisk's JitterSimple force, integrated
  by RK4 within each step; the harmonics are held over each step at their mid-step phase and scaled
  by sinc(w dt/2), which gives each step the continuous harmonic's impulse; the published step-average
  acceleration is turned back into the instantaneous one exactly (sinc(w dt/2) e^{-j w dt/2}). What is
  left is RK4's error and the hub's rotation (1e-8 rad), both far below 1e-6.
- Rotational DOFs: the hub's angular response also feels the wheels (their momentum h = J_s Omega,
  gyroscopic, and their free spin axes, which take J_s gs gs' off the hub's inertia), a few 1e-4
  relative: 2e-3 against D Omega^2 / I, 1e-6 against the exact linear response with both.
- The coupled Basilisk + plant FMU run against the monolithic linear model (solved exactly):
  3e-4 of each DOF's peak. The explicit coupling (the mount's reaction reaches the hub extrapolated
  to mid-step, loop gain = mass ratio, 2 %) and the held base acceleration in the FMU (exact impulse
  per step) leave errors of order (mass ratio) (w dt)^2 and (w dt)^2 / 12; measured 3e-5. Without the
  coupling (the hub as if alone) the same comparison is off by about 1e-2, so the test sees it.
- The hub's linear momentum plus that of the mount's moving parts (trapezoid of their acceleration):
  zero to 0.5 (Ma_k - Ma_k-1) dt, a discrete identity of the scheme; asserted at 1e-2 of the peak.
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Basilisk")

from mvp import paths, report, scenario  # noqa: E402
from mvp.cosim import fmpy_master  # noqa: E402
from mvp.integration import basilisk as bsk  # noqa: E402

HUB_MASS = 750.0
INERTIA = [[900.0, 0.0, 0.0], [0.0, 800.0, 0.0], [0.0, 0.0, 600.0]]
RPM = 3000.0                          # 50 Hz: lines at 50, 100, 150 Hz fit a 0.1 s window
SLOW_RPM = 1200.0                     # 20 Hz: below the band; its 2x and 3x (40, 60 Hz) are in it
HARMONICS = [  # h, radial force C (kg m), radial torque D (kg m2), axial force A (kg m), phase (deg)
    (2.0, 1.0e-6, 3.0e-7, 2.0e-6, 40.0),
    (3.0, 5.0e-7, 1.0e-7, 0.0, -70.0),
    (21.0, 1.0e-12, 0.0, 0.0, 0.0),   # 1050 Hz from RW1 (above the band), 420 Hz from RW2 (too small)
]


def profile_config(**profile):
    return bsk.load({
        "name": "two-wheels", "title": "a known wheel configuration", "kind": "profile",
        "spacecraft": {"hub_mass_kg": HUB_MASS, "hub_inertia_kgm2": INERTIA, "mount_point_m": [0.0, 0.0, 0.0]},
        "wheel": [{"label": "RW1", "spin_axis": [0, 0, 1], "speed_rpm": RPM},
                  {"label": "RW2", "spin_axis": [1, 0, 0], "speed_rpm": SLOW_RPM}],
        "harmonic": [{"h": h, "radial_force_kgm": c, "radial_torque_kgm2": d, "axial_force_kgm": a, "phase_deg": ph,
                      "source": "test values"} for h, c, d, a, ph in HARMONICS],
        "profile": dict({"mvp_scenario": "trial2", "window_s": 0.2, "min_snr": 0.0, "min_amplitude": [1e-9, 1e-9],
                         "max_lines": 4}, **profile),
    })


@pytest.fixture(scope="module")
def prof(simplified_fmu, controller_fmu):
    return bsk.profile(profile_config())


def _line(p, f):
    return next(c for c in p.candidates if abs(c.frequency_Hz - f) < 1e-9)


def test_profile_lines_are_the_wheel_speed_harmonics(prof):
    f1, f2 = RPM / 60, SLOW_RPM / 60
    expected = sorted({h * f for f in (f1, f2) for h in [1.0] + [x[0] for x in HARMONICS]})
    assert [c.frequency_Hz for c in prof.candidates] == pytest.approx(expected)
    assert _line(prof, 50.0).sources == ["RW1 1x"]
    assert _line(prof, 40.0).sources == ["RW2 2x"]


def test_profile_amplitudes_are_the_imbalance_model(prof):
    """RW1 spins about z at B (the centre of mass, the mounting point): its radial force gives Ax = Ay =
    C Omega^2 / m, its axial force Az = A Omega^2 / m; the 1x line has Basilisk's factory values U_s,
    U_d (HR16, 100 N m s). Its radial torque D Omega^2 gives Arx, Ary = D Omega^2 / I to within the
    wheels' two effects on the hub's rotation (relative size J_s / I and h / (I w), a few 1e-4): the
    wheels' momentum h (gyroscopic) and their free spin axes (the hub's inertia less J_s gs gs'); with
    both, the exact linear response (jw I_eff - skew(h)) W = T agrees to 1e-6. RW2 spins about x at
    20 Hz: its lines are at other frequencies; its momentum couples RW1's torques into z (Arz, 1e-4 of
    Arx, a second-order term: 1 % is asked of it)."""
    om = RPM * math.pi / 30
    g = prof.run.wheels[0]
    assert (g.U_s, g.U_d) == (4.8e-6, 1.54e-6)
    inertia = bsk.hub_mass_matrix(prof.config.spacecraft, prof.run.wheels)[3:, 3:]
    h_wheels = sum(w.J_s * s * math.pi / 30 * w.gs for w, s in zip(prof.run.wheels, (RPM, SLOW_RPM)))
    for h, C, D, A, ph in [(1.0, g.U_s, g.U_d, 0.0, 0.0)] + HARMONICS[:2]:
        c = _line(prof, h * RPM / 60)
        w = 2 * math.pi * c.frequency_Hz
        lin = C * om ** 2 / HUB_MASS
        assert c.amplitude[0] == pytest.approx(lin, rel=1e-6)
        assert c.amplitude[1] == pytest.approx(lin, rel=1e-6)
        assert c.amplitude[2] == pytest.approx(A * om ** 2 / HUB_MASS, rel=1e-6, abs=1e-12)
        simple = D * om ** 2 / np.array([INERTIA[0][0], INERTIA[1][1]])
        assert np.allclose(c.amplitude[3:5], simple, rtol=2e-3)
        torque = D * om ** 2 * np.exp(1j * math.radians(ph)) * (g.w2 - 1j * g.w3)
        alpha = np.abs(1j * w * np.linalg.solve(1j * w * inertia - bsk.skew(h_wheels), torque))
        assert np.allclose(c.amplitude[3:5], alpha[:2], rtol=1e-6)
        assert c.amplitude[5] == pytest.approx(alpha[2], rel=1e-2)
        assert c.amplitude[5] < 1e-3 * c.amplitude[3]


def test_profile_phases_follow_the_wheel_angle(prof):
    """F = C Omega^2 (cos(h theta + phase) w2 + sin(h theta + phase) w3) with w2 = y, w3 = -x for a
    z spin axis and theta = Omega t: Ay's sine phase is 90 + phase, Ax's 180 + phase (Basilisk's
    convention for the 1x line, the harmonics' mid-step phase for the others); the axial force is
    along +z with sin(h theta + phase)."""
    for h, _, _, A, ph in [(1.0, 0, 0, 0.0, 0.0)] + HARMONICS[:2]:
        c = _line(prof, h * RPM / 60)
        assert float(report.wrap_deg(c.phase_deg[1] - (90.0 + ph))) == pytest.approx(0.0, abs=1e-4)
        assert float(report.wrap_deg(c.phase_deg[0] - (180.0 + ph))) == pytest.approx(0.0, abs=1e-4)
        if A:
            assert float(report.wrap_deg(c.phase_deg[2] - ph)) == pytest.approx(0.0, abs=1e-4)


def test_lines_left_out_are_reported_with_their_reason(prof):
    assert _line(prof, 20.0).reason.startswith("below the platform's band")
    assert _line(prof, 1050.0).reason.startswith("above the acquisition's limit")
    assert _line(prof, 420.0).reason.startswith("too small")
    beyond = [c for c in prof.candidates if c.reason.startswith("beyond the controller's 4 lines")]
    assert len(prof.kept) == 4 and len(beyond) == 1
    # the smallest in-band line (relative to its floor) is the one left out
    kept_min = min(float(np.max(c.target / prof.floors)) for c in prof.kept)
    assert float(np.max(beyond[0].amplitude / prof.floors)) < kept_min
    assert _line(prof, 50.0).zeroed == ["Az", "Arz"]          # no axial 1x; Arz is 1e-4 of Arx


@pytest.fixture(scope="module")
def generated(prof, tmp_path_factory):
    path = bsk.write_scenario(prof, tmp_path_factory.mktemp("profile") / "two-wheels-profile.toml")
    return scenario.load(path)


def test_the_generated_scenario_is_the_profile(prof, generated):
    lines = bsk.scenario_lines(prof)
    assert generated.n_lines == 4
    assert generated.lines[0].frequency_Hz == max(lines, key=lambda c: c.target[0]).frequency_Hz
    for ln, c in zip(generated.lines, lines):
        assert ln.frequency_Hz == c.frequency_Hz
        assert np.allclose(ln.amplitude, c.target, rtol=1e-5)
    assert generated.plant.parameters == scenario.load("trial2").plant.parameters


def test_the_mvp_reproduces_the_generated_profile(generated):
    """Noise-free campaign with short timing (0.3 s ramps and settling, 0.1 s windows: whole periods of
    the 40 ... 150 Hz lines), trial2's plant, payload and controller model (damping 0, secant update),
    the rig identified first: from the unidentified model F0 misses the profile's small off-axis
    targets (Ary at 40 Hz, 6e-6 rad/s2) by 270 %, beyond the default abort limit (100 %)."""
    s = generated.with_overrides(noise=False, max_iterations=3)
    c = dataclasses.replace(s.controller, initial_ramp_s=0.3, ramp_s=0.3, settle_s=0.3, window_s=0.1,
                            noise_windows=1, identification=True)
    s = dataclasses.replace(s, controller=c)
    s = dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, stop_time_s=s.campaign_time_s() + 0.1))
    r = fmpy_master.run_closed_loop(s)
    assert r.outcome.status == "max-iterations", r.outcome.message
    rec = r.records[-1]
    assert rec.iteration == 3
    _, ta, tp = report.targets(s)
    ea, ep = report.record_errors(rec, ta, tp, "true")
    print(f"\nMVP after 3 iterations: {report.max_abs(ea):.3f} % / {report.max_abs(ep):.3f} deg (true phasors)")
    assert report.max_abs(ea) < 3.0 and report.max_abs(ep) < 1.0


# ---------------------------------------------------------------------------
# the MVP inside Basilisk

MOUNT_S = 0.3
PAYLOAD = {"payloadMass": 8.0, "payloadInertia": [0.03, 0.03, 0.04], "payloadComHeight": 0.07}


def mount_config(mode="passive", rpm=RPM, **mount):
    return bsk.load({
        "name": "mount", "title": "an instrument on the hexapod", "kind": "mount",
        "spacecraft": {"hub_mass_kg": HUB_MASS, "hub_inertia_kgm2": INERTIA, "mount_point_m": [0.5, -0.3, 0.8],
                       "hub_com_m": [0.0, 0.0, 0.0]},
        "wheel": [{"label": "RW1", "spin_axis": [0.3, 0.2, 1.0], "speed_rpm": rpm, "position_m": [0.3, 0.2, -0.2]}],
        "harmonic": [{"h": 2.0, "radial_force_kgm": 1e-6, "radial_torque_kgm2": 3e-7, "axial_force_kgm": 2e-6,
                      "source": "test values"}],
        "mount": dict({"mode": mode, "payload": PAYLOAD, "stop_time_s": MOUNT_S}, **mount),
    })


@pytest.fixture(scope="module")
def passive(simplified_fmu):
    cfg = mount_config()
    base = bsk.run(cfg, MOUNT_S)                    # the same spacecraft without the mount: its cost
    return bsk.mount(cfg, baseline_wall_s=base.wall_time_s)


def test_the_coupled_run_agrees_with_the_linear_reference(passive):
    cfg, r = passive.config, passive
    t = r.run.time_s
    ref = bsk.linear_reference(cfg, r.run.wheels, t)
    alone = bsk.linear_reference(cfg, r.run.wheels, t, coupled=False)
    for key in ("instrument", "absolute"):
        peak = np.max(np.abs(ref[key]), axis=0)
        err = np.max(np.abs(r.log[key][1:] - ref[key][1:]), axis=0) / peak
        err_alone = np.max(np.abs(r.log[key][1:] - alone[key][1:]), axis=0) / peak
        print(f"\n{key}: max |Basilisk+FMU - linear reference| / peak per DOF {np.array2string(err, precision=1)}; "
              f"against the uncoupled reference {np.array2string(err_alone, precision=1)}")
        assert np.all(err < 3e-4)
        assert np.max(err_alone) > 10 * np.max(err)
    # the hexapod isolates at 50 and 100 Hz: the instrument moves less than the hub's point under it
    assert np.max(np.abs(r.log["instrument"][-1000:, :3])) < 0.5 * np.max(np.abs(r.log["hard"][-1000:, :3]))


def test_the_per_step_cost_is_reported(passive):
    c = passive.cost
    print(f"\nper step: Basilisk with the mount {c['per_step_us']:.0f} us, without {c['without_mount_per_step_us']:.0f} us; "
          f"the mount module {c['mount_module_per_step_us']:.0f} us of which the FMU's doStep "
          f"{c['fmu_do_step_per_step_us']:.1f} us")
    assert c["steps"] == int(round(MOUNT_S / 1e-4))
    assert 0 < c["fmu_do_step_per_step_us"] < c["mount_module_per_step_us"] < c["per_step_us"]


@pytest.fixture(scope="module")
def composite_mount(simplified_fmu, controller_fmu, trial2_at_once):
    # trial2 without its noise check, so that the drive is on within MOUNT_S
    return bsk.mount(mount_config("composite", rpm=0.0, mvp_scenario=str(trial2_at_once)))


def test_the_composite_runs_inside_basilisk_as_on_its_own(composite_mount, trial2_at_once):
    """The closed-loop composite (trial2) stepped by the mount module gives the same platform
    accelerations as the composite stepped alone (it has no base input)."""
    from mvp.integration import composite
    sc = scenario.load(trial2_at_once).with_overrides(noise=False)
    fmu = composite.build(sc, paths.BUILD_DIR / "MVPClosedLoop-trial2-at-once.fmu")
    alone = composite.simulate(fmu, MOUNT_S, 1e-4)
    got = composite_mount.log["platform"]
    assert np.max(np.abs(alone["platformAccel"])) > 1e-4
    assert np.array_equal(got[1:], alone["platformAccel"][1:len(got)])


def test_momentum_is_conserved_with_the_mvp_on_board(composite_mount):
    """Wheels at rest: only the MVP's legs push the hub. The hub's linear momentum plus that of the
    mount's moving parts (M's linear rows times their velocity, the trapezoid of the logged absolute
    accelerations) stays zero."""
    r = composite_mount
    h = r.config.spacecraft.step_s
    M = bsk.mount_platform(r.config.mount)[2]
    from mvp import model
    Ma = r.log["absolute"] @ model.mass_matrix(M).T
    p_mount = np.vstack([np.zeros((1, 6)), np.cumsum(0.5 * (Ma[1:] + Ma[:-1]) * h, axis=0)])[:, :3]
    p_hub = HUB_MASS * r.run.v_B
    peak = np.max(np.abs(p_mount))
    residual = np.max(np.abs(p_hub + p_mount)) / peak
    print(f"\nlinear momentum: peak of the mount's {peak:.3e} kg m/s, |hub + mount| / peak {residual:.2e}")
    assert peak > 0
    assert residual < 1e-2


def test_the_example_configs_load():
    paths = sorted(bsk.BASILISK_DIR.glob("*.toml"))
    assert {p.stem for p in paths} >= {"hr16-four-wheels", "instrument-on-hexapod"}
    for path in paths:
        cfg = bsk.load(path)
        assert cfg.name == path.stem
        assert all(hm.source for hm in cfg.harmonics)


# ---------------------------------------------------------------------------
# the documented campaign: the figures the integration README gives, from the command it names

INTEGRATION_README = Path(__file__).resolve().parents[1] / "python" / "mvp" / "integration" / "README.md"
DOCUMENTED = re.compile(r"with noise, the MVP reached\s+\*\*([\d.]+) % / ([\d.]+)°\*\*")
LAST_LINE = re.compile(r"MVP after iteration 3: max \|amplitude error\| ([\d.]+) %, max \|phase error\| ([\d.]+) deg")


def test_the_documented_profile_campaign(tmp_path, simplified_fmu, controller_fmu):
    """``python -m mvp basilisk profile hr16-four-wheels --simulate`` ends with the figures the README
    states, to their printed digits (the run is deterministic: fixed seed, fixed Basilisk steps),
    exit 0, and its last line is the result."""
    doc = DOCUMENTED.search(INTEGRATION_README.read_text(encoding="utf-8"))
    assert doc, f"{INTEGRATION_README}: the paragraph with the documented figures is gone"
    expected = doc.group(1, 2)
    args = [sys.executable, "-m", "mvp", "basilisk", "profile", "hr16-four-wheels", "--simulate", "--no-plot",
            "--out", str(tmp_path)]
    run = subprocess.run(args, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "python")})
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    last = LAST_LINE.search(run.stdout.strip().splitlines()[-1])
    assert last, run.stdout[-2000:]
    digits = [len(e.split(".")[1]) for e in expected]
    assert (f"{float(last.group(1)):.{digits[0]}f}", f"{float(last.group(2)):.{digits[1]}f}") == expected
