"""Issue "identify the rig before driving it": the controller FMU's noise check, identification,
guards and noise-aware finishing, against plants that differ from its model as a rig does
(tests/plant_variants.py: +60 % mass, an unknown 35-sample delay, a 150 Hz leg mode, a 10 kg
payload on a model told 5 kg, all at once; a reversed leg; a dead leg).

The FMU runs in closed loop with float64 linear plants, tick by tick (test_controller_support);
the float64 twin of the law (:mod:`mvp.control_law`) runs the same settings, and the FMU is
checked against it, so the twin's fast runs can cover the whole matrix of plants and laws and
the 20-seed statistics. Short timing (ramps 0.2-0.5 s, settling 0.5 s, windows 0.2 s) keeps each
FMU run near 10 s. Run with ``pytest -s`` to see the tables.
"""
import numpy as np
import pytest

from oracles import control_law as law
from mvp import model
from mvp.paths import built_fmu
from plant_variants import Noisy, rig, variants
from test_controller_support import ControllerFMU, controller_parameters, law_settings, run_loop

FAST = dict(initialRampTime=0.5, rampTime=0.2, settleTime=0.5, windowTime=0.2)
#: the model parameters a variant's controller is told (the rest are the platform's defaults)
MODEL_KEYS = ("payloadMass", "payloadInertia", "payloadComHeight", "massScale", "inertiaScale")


def ticks(params: dict, iterations: int) -> int:
    """Ticks for the noise check, the identification and F_0 .. F_iterations, plus a window."""
    s = lambda t: int(round(t / 1e-4))  # noqa: E731
    level = s(params["rampTime"]) + s(params["settleTime"]) + s(params["windowTime"]) + 1
    windows = params.get("noiseWindows", 0)
    windows = max(windows, law.IDENTIFICATION_NOISE_WINDOWS) if params.get("identification", 0) else windows
    noise = windows * s(params["windowTime"]) + 1
    ident = 6 * level if params.get("identification", 0) else 0
    # with noise the windows may grow to windowMaxFactor windowTime once the errors are noise sized
    longest = s(params["windowTime"]) * (params.get("windowMaxFactor", 16) if params.get("noiseWindows") else 1)
    return (noise + s(params["initialRampTime"]) + ident + (iterations + 1) * (level + longest)
            + 2 * longest + 10)


def parameters(platform_model: model.Platform, **overrides) -> dict:
    p = controller_parameters(**{**FAST, "maxIterations": 5, "identification": 1, "noiseWindows": 2, **overrides})
    p.update({k: platform_model.values[k] for k in MODEL_KEYS})
    return p


def run_fmu(params: dict, plant, n: int):
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl:
        assert ctrl.initialize() == 0, ctrl.messages
        forces, acquisitions, state = run_loop(ctrl, plant, n)
        report = {name: ctrl.integer(name) for name in ("identProblem", "identLine", "abortReason", "warnings")}
        report["identSnr"], report["identCond"] = ctrl.reals("identSnr", 2), ctrl.reals("identCond", 2)
        messages = [m for _, _, m in ctrl.messages]
    return forces, acquisitions, state, report, messages


def twin(params: dict, platform_model: model.Platform, sensor_to_dof, plant, n: int) -> law.LawRun:
    return law.simulate(law_settings(params, platform_model, sensor_to_dof), plant, n)


def maxima(evaluations) -> list[tuple[float, float]]:
    return [(e.max_amp_err_pct, e.max_phase_err_deg) for e in evaluations]


# ---- the FMU is its float64 twin ------------------------------------------------------------

def test_fmu_identifies_like_the_float64_law_with_noise(platform, sensor_to_dof):
    """Everything at once (10 kg on a model told 5 kg, +60 % mass and inertia, 35 samples of
    delay, 150 Hz leg modes) with trial-level noise: the FMU (float32) and the twin (float64)
    see the same noisy samples and agree on every measured error to 0.01 % / 0.005 deg (the
    float32 floor of test_controller_loop, with noise-sized drives and a 12x12 inversion)."""
    factory, told = variants(platform)["all at once"]
    params = parameters(told, windowMaxFactor=2)
    n = ticks(params, 5)
    _, acquisitions, state, report, _ = run_fmu(params, Noisy(factory(), 7.1e-4, seed=3), n)
    reference = twin(params, told, sensor_to_dof, Noisy(factory(), 7.1e-4, seed=3), n)
    assert state == reference.final_state == law.FINISHED
    np.testing.assert_allclose(report["identSnr"], reference.ident_snr, rtol=1e-4)
    np.testing.assert_allclose(report["identCond"], reference.ident_cond, rtol=1e-4)
    assert len(acquisitions) == len(reference.evaluations) >= 6
    for a, e in zip(acquisitions, reference.evaluations):
        assert np.max(np.abs(a.amp_err_pct - e.amp_err_pct)) < 1e-2, a.iteration
        assert np.max(np.abs(a.phase_err_deg - e.phase_err_deg)) < 5e-3, a.iteration


# ---- identification against the plants a rig is -------------------------------------------

@pytest.mark.parametrize("update_law", [0, 1], ids=["paper", "secant"])
def test_identified_controller_holds_every_plant_within_1pct_0p2deg_from_iteration_2(platform, sensor_to_dof,
                                                                                     update_law):
    """The twin over all five plants (noise free: the platform acceleration is what the sensors
    say): from iteration 2 on below 1 % / 0.2 deg, and no iteration worse than the one before
    (beyond the settling transients). Without the identification the same plants end above 1 % or
    are aborted, which the table printed with -s shows."""
    print()
    for name, (factory, told) in variants(platform).items():
        params = parameters(told, modelUpdate=update_law)
        n = ticks(params, 5)
        run = twin(params, told, sensor_to_dof, factory(), n)
        blind = twin({**params, "identification": 0, "noiseWindows": 0}, told, sensor_to_dof, factory(),
                     ticks({**params, "identification": 0, "noiseWindows": 0}, 5))
        m = maxima(run.evaluations)
        print(f"  {name:32s} identified: " + " ".join(f"{a:.2g}/{p:.2g}" for a, p in m[:6])
              + f"   model H: {law_state(blind)} " + " ".join(f"{a:.3g}/{p:.2g}" for a, p in maxima(blind.evaluations)[:6]))
        assert run.final_state == law.FINISHED, name
        assert all(a < 1.0 and p < 0.2 for a, p in m[2:]), (name, m)
        for (a0, p0), (a1, p1) in zip(m, m[1:]):
            # beyond 1e-3 % / 1e-3 deg: the 0.5 s of settling leaves transients of the lightly
            # damped modes of about 1e-4 % in the windows, the only "noise" of these runs
            assert a1 <= a0 + 1e-3 and p1 <= p0 + 1e-3, (name, m)


def law_state(run: law.LawRun) -> str:
    return {law.ABORTED: "aborted", law.FINISHED: "finished"}.get(run.final_state, str(run.final_state))


def test_fmu_identified_on_all_effects_at_once(platform):
    """The FMU itself on the hardest plant (the twin covers both laws on every plant above): from
    iteration 2 on far below 1 % / 0.2 deg (float32 floor), and the identification's numbers make
    sense: huge SNR without noise, condition numbers near those of a well-scaled 6x6 (the patterns
    ask for one DOF each)."""
    factory, told = variants(platform)["all at once"]
    for update_law in (1,):
        params = parameters(told, modelUpdate=update_law, maxIterations=3)
        _, acquisitions, state, report, _ = run_fmu(params, factory(), ticks(params, 3))
        m = [(a.max_amp_err_pct, a.max_phase_err_deg) for a in acquisitions]
        assert state == law.FINISHED and report["identProblem"] == 0
        assert np.all(report["identSnr"] > 1e6) and np.all((report["identCond"] > 1) & (report["identCond"] < 50))
        assert all(a < 1.0 and p < 0.2 for a, p in m[2:]), m
        assert m[0][0] < 0.05 and m[0][1] < 0.02, m        # F_0 from the identified H: already there


def test_identification_alone_measures_its_noise_floor_first(platform):
    """identification = 1 with noiseWindows left at 0: the controller still measures the floor the
    identification's SNR needs, over ControlFunctions.identificationNoiseWindows windows."""
    params = controller_parameters(**FAST, identification=1)
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl:
        assert ctrl.initialize() == 0, ctrl.messages
        assert ctrl.integer("checkWindows") == law.IDENTIFICATION_NOISE_WINDOWS == 4
        ctrl.step(np.zeros(6))
        assert ctrl.status()[1] == law.NOISE_CHECK


# ---- identification failures ------------------------------------------------------------------

def test_a_noisy_identification_stops_with_its_state_line_and_reason(platform):
    """Noise far above the patterns' responses: the identification stops (state 10) with
    identProblem 1 and the line, the drive is ramped to zero, and the log says why."""
    params = parameters(platform, identMinSnr=1e3)
    forces, acquisitions, state, report, messages = run_fmu(params, Noisy(rig(platform), 7.1e-4, seed=1),
                                                            ticks(params, 0))
    assert state == law.STOPPED_IDENTIFICATION and acquisitions == []
    assert report["identProblem"] == law.IDENT_LOW_SNR and report["identLine"] == 1
    assert np.all(forces[-2000:] == 0.0)
    assert any("identification failed at line 1 (50 Hz): signal-to-noise ratio" in m for m in messages), messages


def test_a_dead_leg_makes_the_identification_ill_conditioned(platform):
    """Leg 3 without force (a broken actuator): the six patterns' responses span five
    directions; the condition number is far above identMaxCond and the controller says so."""
    params = parameters(platform)
    _, _, state, report, messages = run_fmu(params, rig(platform, leg_sign=[1, 1, 0, 1, 1, 1]), ticks(params, 0))
    assert state == law.STOPPED_IDENTIFICATION
    assert report["identProblem"] == law.IDENT_ILL_CONDITIONED and report["identLine"] == 1
    assert report["identCond"][0] > 1e3
    assert any("condition number" in m and "identMaxCond" in m for m in messages), messages


# ---- guards ----------------------------------------------------------------------------------

def test_a_reversed_leg_is_aborted_within_two_iterations_of_growing(platform, sensor_to_dof):
    """The model's H against a plant with leg 1 reversed (a miswired actuator), abort limit
    off: the errors grow at the first update; the step control steps back once from the best
    level with half the step, they grow again, and the controller aborts (state 11, abortReason
    2) with the drive ramped to zero and a message: never max-iterations at 1000 %. Both laws
    (the twin); the FMU for the paper's law."""
    params = parameters(platform, identification=0, noiseWindows=0, maxIterations=10, abortErrPct=1e6)
    reversed_leg = [-1, 1, 1, 1, 1, 1]
    for update_law in (0, 1):
        run = twin({**params, "modelUpdate": update_law}, platform, sensor_to_dof, rig(platform, leg_sign=reversed_leg),
                   ticks(params, 10))
        norms = [e.error_norm_pct for e in run.evaluations]
        assert run.final_state == law.ABORTED and run.abort_reason == law.ABORT_GREW, norms
        first_growth = next(j for j in range(1, len(norms)) if norms[j] > norms[j - 1])
        assert len(norms) - 1 <= first_growth + 2, norms
    forces, acquisitions, state, report, messages = run_fmu({**params, "modelUpdate": 0},
                                                            rig(platform, leg_sign=reversed_leg), ticks(params, 10))
    print("\n  reversed leg, max |amplitude error| per acquisition:",
          [f"{a.max_amp_err_pct:.3g}" for a in acquisitions])
    assert state == law.ABORTED and report["abortReason"] == law.ABORT_GREW
    assert len(acquisitions) == 3                    # F_0, the growing F_1, the step back F_2
    assert np.all(forces[-2000:] == 0.0)
    assert any(m.startswith("aborted: the error norm grew again") for m in messages), messages


def test_a_reversed_leg_with_the_default_limits_is_aborted_at_the_first_acquisition(platform):
    """With the default abortErrPct (100 %) the reversed leg's F_0 (thousands of per cent off in
    some DOF) is aborted at once, before any update drives it further."""
    params = parameters(platform, identification=0, noiseWindows=0)
    forces, acquisitions, state, report, messages = run_fmu(params, rig(platform, leg_sign=[-1, 1, 1, 1, 1, 1]),
                                                            ticks(params, 2))
    assert state == law.ABORTED and report["abortReason"] == law.ABORT_LIMIT and len(acquisitions) == 1
    assert np.all(forces[-2000:] == 0.0)


def test_an_error_beyond_the_abort_limit_aborts_at_once_and_warns(platform):
    """A 10 kg payload on a model told 5 kg, without identification: F_0 overshoots by more than
    abortErrPct (100 %): aborted at the first acquisition, reason 1, the line and DOF named."""
    factory, told = variants(platform)["10 kg payload, model told 5 kg"]
    params = parameters(told, identification=0, noiseWindows=0)
    forces, acquisitions, state, report, messages = run_fmu(params, factory(), ticks(params, 1))
    assert state == law.ABORTED and len(acquisitions) == 1 and acquisitions[0].max_amp_err_pct > 100
    assert report["abortReason"] == law.ABORT_LIMIT and report["warnings"] == 1
    assert any("beyond warnErrPct" in m for m in messages)
    assert any(m.startswith("aborted: line") and "abortErrPct" in m for m in messages), messages
    assert np.all(forces[-2000:] == 0.0)


# ---- noise-aware finishing and the 95 % intervals -----------------------------------------------

TRIAL2 = dict(nLines=3, lineFreq=[40.0, 60.0, 100.0],
              targetAmp=[0.02] * 6 + [0.03] * 6 + [0.05, 0.05, 0.03, 0.02, 0.03, 0.04],
              targetPhase=[0, 10, 30, 45, 20, 10, 10, 20, 30, 45, 50, 60] + [45] * 6,
              windowTime=1.0, initialRampTime=1.5, rampTime=0.5, settleTime=1.0, forceLimit=20.0)


def test_trial2_noise_eight_iterations_true_error_and_interval_coverage(platform, sensor_to_dof):
    """trial2's lines, model and noise (1e-5 (m/s2)/sqrt(Hz), 10 kHz) with its noise check (8
    windows) and eight iterations, 12 seeds (the twin, which the FMU follows, see above): the true errors
    after the last update are below 0.4 % and 0.15 deg (largest over the 18 line-DOF values; at
    least 11 of the 12 seeds: the largest of 17 phase errors of about 0.05 deg RMS passes 0.15 deg
    about once in 60 runs), 0.2 % and 0.1 deg on average, and the reported 95 % intervals
    contain the true error in at least 95 % of the line-DOF values of all windows. (Without the
    finishing the true errors stay at the noise of one window, 0.3-0.8 % and 0.2-0.4 deg.)"""
    disc = {"payloadInertia": [0.0264, 0.0264, 0.050], "payloadComHeight": 0.040, "payloadMass": 10.0}
    plant_platform = model.Platform({**platform.values, **disc})
    told = model.Platform({**plant_platform.values, "legDamping": 0.0})
    params = controller_parameters(**TRIAL2, maxIterations=8, noiseWindows=8)
    s = law_settings(params, told, sensor_to_dof)
    # the noise check, F_0, eight levels with windows growing to 16 s once noise sized, one more window
    n = 8 * 10000 + 1 + 35001 + 8 * 25001 + 10000 * (1 + 2 + 4 + 8 + 16 + 16 + 16) + 170000
    covered, finals = [], []
    for seed in range(12):                                   # 2 s each
        plant = Noisy(rig(plant_platform), 7.1e-4, seed)
        run = law.simulate(s, plant, n)
        assert run.final_state == law.FINISHED
        y = np.vstack(plant.true) @ sensor_to_dof.T          # noise free; row k - 1 is tick k
        for e in run.evaluations:
            k = np.arange(e.tick - s.window_samples * e.window_factor, e.tick)
            true = law.measure(y[k - 1], law.line_phases(k, s.cycles, s.window_samples), s.target_phase_deg)
            ta = law.amplitude_errors_pct(np.abs(true), s.target_amp)
            tp = law.phase_errors_deg(np.degrees(np.angle(true)), s.target_phase_deg, s.target_amp)
            covered.append(np.abs(e.amp_err_pct - ta) <= e.amp_ci_pct)
            # the reference (Ax, line 1) has no phase error of its own: every other phase
            covered.append((np.abs(e.phase_err_deg - tp) <= e.phase_ci_deg).ravel()[1:])
        last = next(e for e in run.evaluations if e.iteration == 8)
        k = np.arange(last.tick - s.window_samples * last.window_factor, last.tick)
        true = law.measure(y[k - 1], law.line_phases(k, s.cycles, s.window_samples), s.target_phase_deg)
        finals.append((np.abs(law.amplitude_errors_pct(np.abs(true), s.target_amp)).max(),
                       np.abs(law.phase_errors_deg(np.degrees(np.angle(true)), s.target_phase_deg,
                                                   s.target_amp)).max()))
    coverage = np.mean(np.concatenate([c.ravel() for c in covered]))
    print(f"\n  true errors at iteration 8 (worst of 12 seeds): {max(f[0] for f in finals):.3f} % "
          f"{max(f[1] for f in finals):.3f} deg; 95 % interval coverage {100 * coverage:.1f} %")
    assert sum(a < 0.4 and p < 0.15 for a, p in finals) >= 11, finals
    assert np.mean([a for a, _ in finals]) < 0.2 and np.mean([p for _, p in finals]) < 0.1, finals
    assert coverage >= 0.95
