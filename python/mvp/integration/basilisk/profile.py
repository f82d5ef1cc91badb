"""A test profile from a Basilisk spacecraft: the lines at the instrument's mounting point.

**Profile** (:func:`profile`): the six-DOF acceleration at the instrument's mounting point P
(``mount_point_m``, hub frame): a_P = a_B + alpha x r_P, alpha (rigid hub; the centripetal term,
of order omega^2 r with omega ~ 1e-7 rad/s, is left out). Basilisk publishes a_B and alpha
(``nonConservativeAccelpntB_B``, ``omegaDot_BN_B``) as averages over the last step; the phasor of
each candidate line (h f_wheel for every wheel and harmonic, coinciding lines merged) over the
analysis window is divided by sinc(w dt/2) e^{-j w dt/2}, which makes it the phasor of the
instantaneous acceleration. The window must hold whole periods of every line. Lines are left out,
with the reason reported, when they are below the platform's band (``band_Hz``, default 30 Hz:
its rigid-body modes go up to about 24 Hz), above the acquisition's limit (default 1000 Hz),
too small (every DOF below its floor: ``min_amplitude`` in m/s2 and rad/s2, raised to
``min_snr`` times the acquisition noise of the template scenario's window, through the
accelerometer map), or beyond the controller's 8 lines (the smallest, relative to their floors).
A DOF below its floor, or below ``min_relative`` (1 %) of its line's largest DOF (rad/s2 counted
as the m/s2 they give at 0.1 m), gets target 0 (the MVP holds it still: the iteration's errors are
fractions of the whole line, so a DOF 100 times smaller than the rest would not reach a few % of
itself), also reported. The kept lines become an MVP scenario (the template's plant, controller,
timing and noise, ``mvp_window_s`` for a longer measurement window; first the line with the
largest Ax, the reference of the relative phases, then the others in ascending frequency), and
``--simulate`` runs its campaign and writes the comparison (``report.txt``, ``profile.json``,
``profile.png``).
"""
from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mvp import model
from mvp import scenario as scen
from mvp.cosim.campaign import resolve_plant
from mvp.integration.basilisk.config import LEVER_M, Config
from mvp.integration.basilisk.spacecraft import SpacecraftRun, instantaneous_phasors, run, sine_phase_deg
from mvp.report import line_phasors, max_abs, record_errors, wrap_deg
from mvp.scenario import DOF_NAMES, DOF_UNITS, ScenarioError
from mvp.scenario_values import plant_start_values


@dataclass
class CandidateLine:
    frequency_Hz: float
    sources: list[str]                   # e.g. ["RW1 1x", "RW2 2x"]
    amplitude: np.ndarray                # (6,) predicted at P, x scale (m/s2, rad/s2)
    phase_deg: np.ndarray                # (6,) sine phase, t from the window start
    kept: bool = False
    reason: str = ""                     # why it was left out
    zeroed: list[str] = field(default_factory=list)   # DOFs set to 0 (below their floor)
    target: np.ndarray | None = None     # (6,) the amplitudes in the scenario (zeroed DOFs 0)


@dataclass
class Profile:
    config: Config
    run: SpacecraftRun
    window: slice                        # rows of the analysis window
    candidates: list[CandidateLine]
    floors: np.ndarray                   # (6,) per DOF
    residual_rms: np.ndarray             # (6,) what the lines do not explain, over the window
    signal_rms: np.ndarray               # (6,)
    template: Any                        # the template Scenario

    @property
    def kept(self) -> list[CandidateLine]:
        return [c for c in self.candidates if c.kept]


def _noise_floors(template, window_s: float) -> np.ndarray:
    """Per-DOF standard deviation of a line-amplitude estimate from the template's noisy
    accelerometers over ``window_s``: density / sqrt(window) per sensor, through the inverse sensor map
    (of the accelerometers in use, the plant's nSensors: its least-squares inverse for more than six)."""
    if not template.noise.enabled or template.noise.density <= 0:
        return np.zeros(6)
    fmu = resolve_plant(template.plant.fmu).fmu if template.plant.fmu != "rig" else None
    known = model.parameter_defaults(fmu)
    p = model.load_platform(fmu, **{k: v for k, v in plant_start_values(template).items()
                                    if k.split("[")[0] in known})     # [sensors] (nSensors, layout) included
    g = model.sensor_to_dof(p)                        # 6 x the accelerometers in use
    return template.noise.density / math.sqrt(window_s) * np.sqrt(np.sum(g ** 2, axis=1))


def mvp_window_s(cfg: Config, template) -> float:
    """The generated campaign's measurement window: the config's ``mvp_window_s``, else the template's."""
    return cfg.profile.mvp_window_s or template.controller.window_s


def candidate_frequencies(cfg: Config) -> list[tuple[float, list[str]]]:
    """(frequency, sources) of every wheel's fundamental and harmonics, coinciding ones merged, ascending."""
    lines: list[tuple[float, list[str]]] = []
    for w in cfg.wheels:
        f_w = abs(w.speed_rpm) / 60.0
        if f_w <= 0:
            continue
        for h in [1.0] + [hm.h for hm in cfg.harmonics]:
            f = h * f_w
            label = f"{w.label} {h:g}x"
            for entry in lines:
                if abs(entry[0] - f) <= 1e-9 * max(f, 1.0):
                    entry[1].append(label)
                    break
            else:
                lines.append((f, [label]))
    return sorted(lines, key=lambda e: e[0])


def profile(cfg: Config, *, template=None) -> Profile:
    """Run the spacecraft of ``cfg`` (constant wheel speeds) over its analysis window and turn the
    line spectrum at the mounting point into the lines of an MVP scenario (see the module doc)."""
    if cfg.profile is None:
        raise ScenarioError(cfg.path, "kind", '"profile" for a profile', cfg.kind)
    if any(w.motor_torque_Nm for w in cfg.wheels):
        raise ScenarioError(cfg.path, "wheel.motor_torque_Nm", "0 for a profile (constant wheel speeds)")
    ps, h = cfg.profile, cfg.spacecraft.step_s
    template = template or scen.load(ps.mvp_scenario)
    cands = candidate_frequencies(cfg)
    if not cands:
        raise ScenarioError(cfg.path, "wheel.speed_rpm", "at least one spinning wheel")
    n = int(round(ps.window_s / h))
    for f, src in cands:
        periods = f * ps.window_s
        if abs(periods - round(periods)) > 1e-6 * max(periods, 1.0):
            raise ScenarioError(cfg.path, "profile.window_s", f"a whole number of periods of every line "
                                f"({f:g} Hz from {', '.join(src)} gives {periods:g})", ps.window_s)
    result = run(cfg, n * h)
    rows = slice(1, n + 1)               # averages over [t_0, t_1] ... [t_n-1, t_n]: the window [0, T]
    t = result.time_s[rows]
    a = result.point_accel(np.array(cfg.spacecraft.mount_point_m))[rows]
    freqs = np.array([f for f, _ in cands])
    X = instantaneous_phasors(t, a, freqs, h)
    recon = np.zeros_like(a)
    Xa = line_phasors(t, a, freqs)        # phasors of the step averages themselves, for the residual
    for i, f in enumerate(freqs):
        recon += np.real(Xa[i][None, :] * np.exp(2j * np.pi * f * t)[:, None])
    resid = a - a.mean(axis=0) - recon
    floors = np.array([ps.min_amplitude[0]] * 3 + [ps.min_amplitude[1]] * 3)
    if ps.min_snr > 0:
        floors = np.maximum(floors, ps.min_snr * _noise_floors(template, mvp_window_s(cfg, template)))
    out = []
    for (f, src), x in zip(cands, X):
        amp = ps.scale * np.abs(x)
        out.append(CandidateLine(frequency_Hz=float(f), sources=src, amplitude=amp, phase_deg=sine_phase_deg(x)))
    lo, hi = ps.band_Hz
    for c in out:
        if c.frequency_Hz < lo:
            c.reason = f"below the platform's band (< {lo:g} Hz; its rigid-body modes reach about 24 Hz)"
        elif c.frequency_Hz > hi:
            c.reason = f"above the acquisition's limit (> {hi:g} Hz)"
        else:
            # a DOF far below the line's largest cannot be held to a few % of itself: the iteration's
            # errors are a fraction of the whole line (rad/s2 compared as m/s2 at LEVER_M)
            normalised = c.amplitude * np.array([1.0] * 3 + [LEVER_M] * 3)
            tiny = normalised < ps.min_relative * normalised.max()
            small = (c.amplitude < floors) | tiny
            if (c.amplitude < floors).all():
                c.reason = "too small: every DOF below its floor (" + ", ".join(
                    f"{DOF_NAMES[d]} {c.amplitude[d]:.2e} < {floors[d]:.1e}" for d in range(6)) + ")"
            else:
                c.zeroed = [DOF_NAMES[d] for d in range(6) if small[d]]
                c.target = np.where(small, 0.0, c.amplitude)
    eligible = [c for c in out if not c.reason]
    eligible.sort(key=lambda c: -float(np.max(c.target / floors)))
    for rank, c in enumerate(eligible):
        if rank < ps.max_lines:
            c.kept = True
        else:
            c.reason = (f"beyond the controller's {ps.max_lines} lines (largest DOF {np.max(c.target / floors):.3g} "
                        f"x its floor, below the kept ones)")
    for c in out:
        if not c.kept:
            c.target = None
    return Profile(config=cfg, run=result, window=rows, candidates=out, floors=floors,
                   residual_rms=np.sqrt(np.mean(resid ** 2, axis=0)),
                   signal_rms=np.sqrt(np.mean((a - a.mean(axis=0)) ** 2, axis=0)), template=template)


def scenario_lines(p: Profile) -> list[CandidateLine]:
    """The kept lines in scenario order: first the line whose Ax is largest against its floor (the
    reference of every relative phase, so the best measured one), then the others in ascending
    frequency. ScenarioError if no line has an Ax component."""
    kept = sorted(p.kept, key=lambda c: c.frequency_Hz)
    if not kept:
        raise ScenarioError(p.config.path, "profile", "at least one line within the band and above its floor "
                            "(see the reasons: python -m mvp basilisk profile prints them)")
    with_ax = [c for c in kept if c.target[0] > 0]
    first = max(with_ax, key=lambda c: c.target[0]) if with_ax else None
    if first is None:
        raise ScenarioError(p.config.path, "spacecraft.mount_point_m", "a profile with an Ax component on some line "
                            "(the MVP's relative phases refer to Ax of line 1)")
    return [first] + [c for c in kept if c is not first]


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write {v} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def to_toml(data: dict, comments: dict[str, list[str]] | None = None) -> str:
    """A small TOML writer for scenario files: scalars and arrays, tables, arrays of tables.
    ``comments`` maps a table name (``"line"`` for the i-th [[line]]: ``"line[i]"``) to comment lines."""
    comments = comments or {}
    out: list[str] = []

    def emit(prefix: str, table: dict) -> None:
        for k, v in table.items():
            if isinstance(v, dict) or (isinstance(v, list) and v and all(isinstance(x, dict) for x in v)):
                continue
            if isinstance(v, list) and v and all(isinstance(x, str) for x in v) and len(_toml_value(v)) > 100:
                out.append(f"{k} = [")
                out.extend(f"  {_toml_value(x)}," for x in v)
                out.append("]")
            else:
                out.append(f"{k} = {_toml_value(v)}")
        for k, v in table.items():
            name = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                out.append("")
                out.extend(f"# {c}" for c in comments.get(name, []))
                out.append(f"[{name}]")
                emit(name, v)
            elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                for i, item in enumerate(v):
                    out.append("")
                    out.extend(f"# {c}" for c in comments.get(f"{name}[{i + 1}]", []))
                    out.append(f"[[{name}]]")
                    emit(name, item)

    emit("", data)
    return "\n".join(out) + "\n"


def scenario_text(p: Profile, name: str) -> str:
    """The MVP scenario of profile ``p`` as TOML (the template's tables, the profile's lines)."""
    cfg, tpl = p.config, p.template
    data = tomllib.loads(tpl.path.read_text(encoding="utf-8"))
    lines = scenario_lines(p)
    dropped = [c for c in p.candidates if not c.kept]
    new: dict[str, Any] = {
        "name": name,
        "title": f"Basilisk profile of {cfg.name}: {cfg.title}"[:200],
        "source": (f"python -m mvp basilisk profile {cfg.path.name} (mvp.integration.basilisk): Basilisk "
                   f"spacecraft simulation, acceleration at the mounting point {list(cfg.spacecraft.mount_point_m)} m; "
                   f"template scenario {tpl.name}"),
        "assumptions": list(cfg.assumptions) + [
            f"Lines: the line spectrum of the mounting point's 6-DOF acceleration over {cfg.profile.window_s:g} s "
            f"of Basilisk (step {cfg.spacecraft.step_s:g} s), x {cfg.profile.scale:g}; phases are sine phases "
            f"with t from the start of the Basilisk window.",
            f"Plant, controller, timing and noise: those of the template scenario {tpl.name}"
            + (f", with a {cfg.profile.mvp_window_s:g} s measurement window." if cfg.profile.mvp_window_s else "."),
        ] + [f"Left out: {c.frequency_Hz:g} Hz ({', '.join(c.sources)}): {c.reason}." for c in dropped]
          + [f"{c.frequency_Hz:g} Hz: {', '.join(c.zeroed)} below the floor, target 0." for c in lines if c.zeroed],
    }
    for key in ("plant", "controller"):
        new[key] = data[key]
    if cfg.profile.mvp_window_s:
        new["controller"] = dict(new["controller"], window_s=float(cfg.profile.mvp_window_s))
    new["line"] = [{"frequency_Hz": float(c.frequency_Hz), "amplitude": [float(f"{a:.6g}") for a in c.target],
                    "phase_deg": [round(float(ph), 4) if c.target[d] > 0 else 0.0 for d, ph in enumerate(c.phase_deg)]}
                   for c in lines]
    sim = dict(data["simulation"])
    c = tpl.controller
    campaign = (c.initial_ramp_s + c.settle_s + (c.max_iterations + 1) * mvp_window_s(cfg, tpl)
                + c.max_iterations * (c.ramp_s + c.settle_s))
    sim["stop_time_s"] = float(max(float(sim.get("stop_time_s", 0.0)), round(campaign + 1.0, 6)))
    new["simulation"] = sim
    for key in ("noise", "rig"):
        if key in data:
            new[key] = data[key]
    comments = {f"line[{i + 1}]": [f"{c.frequency_Hz:g} Hz: {', '.join(c.sources)}"] for i, c in enumerate(lines)}
    header = (f"# Generated by `python -m mvp basilisk profile {cfg.path.name}` from the Basilisk spacecraft "
              f"simulation of {cfg.name};\n# edit the config, not this file. Format: mvp.scenario.\n")
    return header + to_toml(new, comments)


def write_scenario(p: Profile, path: Path) -> Path:
    """Write the scenario of ``p`` to ``path`` (its stem is the scenario's name) and check that it loads."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".toml.tmp")
    tmp.write_text(scenario_text(p, path.stem), encoding="utf-8")
    tmp.replace(path)
    scen.load(path)
    return path


def profile_table(p: Profile, record=None) -> str:
    """Per line and DOF: what Basilisk predicted (the target) and, given the campaign's last
    ``record``, what the MVP achieved (the master's true phasors)."""
    lines = scenario_lines(p)
    head = f"{'line':>4s} {'f (Hz)':>7s} {'dof':>4s} {'unit':>7s} {'Basilisk amp':>13s} {'phase':>8s}"
    if record is not None:
        head += f" {'MVP amp':>11s} {'phase':>8s} {'err %':>8s} {'err deg':>8s}"
    out = [head]
    for i, c in enumerate(lines):
        for d in range(6):
            row = (f"{i + 1:4d} {c.frequency_Hz:7g} {DOF_NAMES[d]:>4s} {DOF_UNITS[d]:>7s} {c.target[d]:13.4e} "
                   f"{(c.phase_deg[d] if c.target[d] > 0 else 0.0):8.2f}")
            if record is not None:
                amp, ph = record.true_amplitude[i, d], record.true_phase_deg[i, d]
                if c.target[d] > 0:
                    row += (f" {amp:11.4e} {ph:8.2f} {100 * (amp - c.target[d]) / c.target[d]:8.3f} "
                            f"{float(wrap_deg(ph - c.phase_deg[d])):8.3f}")
                else:
                    row += f" {amp:11.4e} {'':>8s} {'(target 0)':>17s}"
            out.append(row)
    left = [c for c in p.candidates if not c.kept]
    if left:
        out.append("left out:")
        out.extend(f"  {c.frequency_Hz:8g} Hz ({', '.join(c.sources)}): {c.reason}" for c in left)
    zeroed = [c for c in lines if c.zeroed]
    if zeroed:
        out.append("DOFs below their floor (target 0): " + "; ".join(
            f"{c.frequency_Hz:g} Hz: {', '.join(c.zeroed)}" for c in zeroed))
    out.append("floors: " + ", ".join(f"{DOF_NAMES[d]} {p.floors[d]:.2e}" for d in range(6)))
    return "\n".join(out)


def profile_summary(p: Profile, record=None, run_info: dict | None = None) -> dict:
    lines = scenario_lines(p)
    out = {"config": p.config.name, "title": p.config.title, "template": p.template.name,
           "window_s": p.config.profile.window_s, "step_s": p.config.spacecraft.step_s,
           "mount_point_m": list(p.config.spacecraft.mount_point_m), "scale": p.config.profile.scale,
           "basilisk_wall_time_s": p.run.wall_time_s, "floors": p.floors.tolist(),
           "residual_rms_over_signal_rms": (p.residual_rms / np.maximum(p.signal_rms, 1e-300)).tolist(),
           "harmonics": [dataclasses.asdict(hm) for hm in p.config.harmonics],
           "wheels": [dict(dataclasses.asdict(w), U_s=g.U_s, U_d=g.U_d, J_s=g.J_s)
                      for w, g in zip(p.config.wheels, p.run.wheels)],
           "candidates": [{"frequency_Hz": c.frequency_Hz, "sources": c.sources, "amplitude": c.amplitude.tolist(),
                           "phase_deg": c.phase_deg.tolist(), "kept": c.kept, "reason": c.reason,
                           "zeroed": c.zeroed} for c in p.candidates],
           "lines": [{"frequency_Hz": c.frequency_Hz, "target_amplitude": c.target.tolist(),
                      "target_phase_deg": c.phase_deg.tolist()} for c in lines]}
    if record is not None:
        ta = np.array([c.target for c in lines])
        tp = np.array([c.phase_deg for c in lines])
        ea, ep = record_errors(record, ta, tp, "true")
        out["mvp"] = {"iteration": record.iteration, "true_amplitude": record.true_amplitude.tolist(),
                      "true_phase_deg": record.true_phase_deg.tolist(), "max_amplitude_error_pct": max_abs(ea),
                      "max_phase_error_deg": max_abs(ep), **(run_info or {})}
    return out


