"""The spacecraft in Basilisk: a rigid hub, reaction wheels and their harmonics.

**The spacecraft** (Basilisk 2.12, :func:`build`): a rigid hub (``spacecraft.Spacecraft``, mass,
inertia about its centre of mass and the centre of mass from the config, no gravity: a free
body) with reaction wheels from Basilisk's own wheel factory (``simIncludeRW.rwFactory``, e.g.
``Honeywell_HR16`` with 100 N m s: rotor 12 kg, static imbalance U_s = 4.8e-6 kg m, dynamic
imbalance U_d = 1.54e-6 kg m^2, J_s = 0.159 kg m^2), in ``JitterSimple`` mode at the speeds of
the config (``static_imbalance_kgm``, ``dynamic_imbalance_kgm2`` replace the factory's U_s, U_d),
optionally spun up by a constant motor torque. Basilisk's simple jitter model
gives the 1x line only: the force U_s Omega^2 (cos theta w2 + sin theta w3) at the wheel and the
torque U_d Omega^2 (cos theta w2 + sin theta w3) + r x F, with theta the wheel angle and w2, w3
the wheel's transverse axes (the convention this module's harmonics share: with h = 1 and the
factory's U_s, U_d they reproduce JitterSimple's hub motion to 1e-8, and ``tests/test_basilisk.py``
checks every line's phase to 1e-4 deg). Two wheel effects on the hub's rotation, a few 1e-4
relative, are Basilisk's and are kept: the wheels' momentum (gyroscopic) and their free spin axes
(the hub's inertia, which includes the wheels, acts less J_s gs gs').

**Higher harmonics** (:class:`WheelHarmonics`, a ``sysModel.SysModel`` writing a
``CmdForceBodyMsg`` and a ``CmdTorqueBodyMsg`` into an ``extForceTorque``): the empirical wheel
disturbance model of Masterson, Miller and Grogan ("Development and validation of reaction
wheel disturbance models: empirical model", J. Sound Vib. 249(3), 2002, 575-598; the model of
the HST wheels): discrete harmonics h_i of the wheel speed with amplitudes C_i Omega^2. Here,
per harmonic ``[[harmonic]]`` of the config, with Omega in rad/s:

- radial force C_i Omega^2 (cos phi w2 + sin phi w3) at the wheel, C_i = ``radial_force_kgm``;
- radial torque D_i Omega^2 (cos phi w2 + sin phi w3), D_i = ``radial_torque_kgm2``;
- axial force A_i Omega^2 sin(phi) along the spin axis, A_i = ``axial_force_kgm``;
- phi = h_i theta + ``phase_deg``; every force also acts with its moment r x F about B.

The radial terms are taken as whirling vectors, as the imbalance is; h_i need not be an integer.
The coefficients are the config's (each with a ``source`` string that says what kind of number
it is; ``scenarios/basilisk/*.toml`` use illustrative fractions of the HR16 fundamental, not
values fitted to an HR16, which Masterson et al. do not give: their fitted tables are for Ithaco
wheels). The module computes the load of each step [t_k, t_k+1] at the mid-step angle
theta_k + Omega dt / 2 and scales it by sinc(h Omega dt / 2), so that the step's impulse is that
of the continuous harmonic: the hub's sampled motion is then that of the continuous model.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from mvp.integration.basilisk.config import Config, Harmonic
from mvp.report import line_phasors, wrap_deg


def _bsk():
    """Basilisk's modules (imported on first use: about a second)."""
    from Basilisk.architecture import messaging, sysModel
    from Basilisk.simulation import extForceTorque, reactionWheelStateEffector, spacecraft
    from Basilisk.utilities import SimulationBaseClass, macros, simIncludeRW
    return dict(messaging=messaging, sysModel=sysModel, extForceTorque=extForceTorque,
                reactionWheelStateEffector=reactionWheelStateEffector, spacecraft=spacecraft,
                SimulationBaseClass=SimulationBaseClass, macros=macros, simIncludeRW=simIncludeRW)


def skew(a) -> np.ndarray:
    x, y, z = a
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def sinc_half(w_dt: float | np.ndarray) -> float | np.ndarray:
    """sin(x)/x at x = w_dt / 2 (1 at 0): the step average of a sinusoid over its amplitude."""
    x = np.asarray(w_dt, dtype=float) / 2.0
    return np.where(np.abs(x) < 1e-12, 1.0, np.sin(x) / np.where(np.abs(x) < 1e-12, 1.0, x))


@dataclass(frozen=True)
class WheelGeometry:
    """A wheel as the harmonic model needs it (hub frame): spin axis, transverse axes at theta = 0, centre."""
    gs: np.ndarray
    w2: np.ndarray
    w3: np.ndarray
    r: np.ndarray
    U_s: float
    U_d: float
    J_s: float


def _wheel_class():
    sysModel = _bsk()["sysModel"]
    messaging = _bsk()["messaging"]

    class WheelHarmonics(sysModel.SysModel):
        """Wheel-speed harmonics beyond Basilisk's fundamental (the Masterson et al. model; see the module
        doc). In: the wheels' ``RWSpeedMsg`` (speeds and angles at t_k). Out: ``CmdForceBodyMsg``
        (force at B, hub frame) and ``CmdTorqueBodyMsg`` (about B) for the step [t_k, t_k+1]. Must run
        after the spacecraft in the task (lower priority)."""

        def __init__(self, wheels: list[WheelGeometry], harmonics: tuple[Harmonic, ...], step_s: float):
            super().__init__()
            self.ModelTag = "wheelHarmonics"
            self.rwSpeedInMsg = messaging.RWSpeedMsgReader()
            self.forceOutMsg = messaging.CmdForceBodyMsg()
            self.torqueOutMsg = messaging.CmdTorqueBodyMsg()
            self._force = messaging.CmdForceBodyMsgPayload()
            self._torque = messaging.CmdTorqueBodyMsgPayload()
            self.step_s = step_s
            # one column per (wheel, harmonic): the loads per Omega^2 of its cos and sin components
            idx, hs, phases, fc, fs, tc, ts = [], [], [], [], [], [], []
            for i, w in enumerate(wheels):
                rx = skew(w.r)
                for hm in harmonics:
                    f_cos = hm.radial_force_kgm * w.w2
                    f_sin = hm.radial_force_kgm * w.w3 + hm.axial_force_kgm * w.gs
                    idx.append(i)
                    hs.append(hm.h)
                    phases.append(math.radians(hm.phase_deg))
                    fc.append(f_cos)
                    fs.append(f_sin)
                    tc.append(hm.radial_torque_kgm2 * w.w2 + rx @ f_cos)
                    ts.append(hm.radial_torque_kgm2 * w.w3 + rx @ f_sin)
            self._idx, self._h, self._phase = np.array(idx, dtype=int), np.array(hs), np.array(phases)
            self._loads = np.vstack([np.array(fc).T, np.array(tc).T]) if idx else np.zeros((6, 0))   # 6 x n (cos)
            self._loads_s = np.vstack([np.array(fs).T, np.array(ts).T]) if idx else np.zeros((6, 0))  # 6 x n (sin)

        def Reset(self, CurrentSimNanos):
            self._write(np.zeros(6), CurrentSimNanos)

        def _write(self, load, t_ns):
            self._force.forceRequestBody = load[:3].tolist()
            self._torque.torqueRequestBody = load[3:].tolist()
            self.forceOutMsg.write(self._force, t_ns, self.moduleID)
            self.torqueOutMsg.write(self._torque, t_ns, self.moduleID)

        def loads(self, speeds: np.ndarray, thetas: np.ndarray) -> np.ndarray:
            """Force at B and torque about B (6,) held over the next step, from the wheels' speeds and
            angles at its start: mid-step phase, sinc-scaled amplitude (see the module doc)."""
            om, th, h = speeds[self._idx], thetas[self._idx], self._h
            x = (0.5 * self.step_s) * h * om
            safe = np.where(np.abs(x) > 1e-12, x, 1.0)
            gain = om * om * np.where(np.abs(x) > 1e-12, np.sin(safe) / safe, 1.0)
            phi = h * (th + (0.5 * self.step_s) * om) + self._phase
            return self._loads @ (np.cos(phi) * gain) + self._loads_s @ (np.sin(phi) * gain)

        def UpdateState(self, CurrentSimNanos):
            msg = self.rwSpeedInMsg()
            self._write(self.loads(np.asarray(msg.wheelSpeeds), np.asarray(msg.wheelThetas)), CurrentSimNanos)

    return WheelHarmonics


@dataclass
class SpacecraftRun:
    """What a Basilisk run logged, row k at t_k = k step_s (k = 0 .. n)."""
    time_s: np.ndarray
    accel_B: np.ndarray          # (n+1, 3) a_B, hub frame, average over [t_k-1, t_k] (row 0: 0)
    alpha: np.ndarray            # (n+1, 3) omegaDot_BN_B, average over [t_k-1, t_k]
    omega: np.ndarray            # (n+1, 3) hub angular rate, hub frame
    v_B: np.ndarray              # (n+1, 3) velocity of B, inertial frame
    wheel_speed: np.ndarray      # (n+1, n_wheels) rad/s
    wheel_theta: np.ndarray      # (n+1, n_wheels) rad
    wall_time_s: float
    wheels: list[WheelGeometry]
    mount: Any = None            # the MvpMount module, if any (its logs)

    def point_accel(self, r: np.ndarray) -> np.ndarray:
        """6-DOF acceleration of the hub point r (hub frame): [a_B + alpha x r, alpha], step averages."""
        lin = self.accel_B + np.cross(self.alpha, np.asarray(r, dtype=float))
        return np.hstack([lin, self.alpha])


def _external_loads(b: dict, sim, hub, source, tag: str, *, effector_priority: int, model_priority: int):
    """An ``extForceTorque`` on ``hub`` applying ``source``'s force and torque messages; both join
    the "dyn" task with the priorities given (Basilisk runs the higher number first)."""
    ext = b["extForceTorque"].ExtForceTorque()
    ext.ModelTag = tag
    ext.cmdForceBodyInMsg.subscribeTo(source.forceOutMsg)
    ext.cmdTorqueInMsg.subscribeTo(source.torqueOutMsg)
    hub.addDynamicEffector(ext)
    sim.AddModelToTask("dyn", ext, effector_priority)
    sim.AddModelToTask("dyn", source, model_priority)
    return ext


def build(cfg: Config, stop_time_s: float, mount_factory: Callable[[dict], Any] | None = None) -> dict:
    """The Basilisk simulation of ``cfg`` (hub, wheels, harmonics; the mount module made by
    ``mount_factory(parts)`` if given), initialised. Returns its parts by name."""
    b = _bsk()
    messaging, simIncludeRW = b["messaging"], b["simIncludeRW"]
    sc_spec = cfg.spacecraft
    sim = b["SimulationBaseClass"].SimBaseClass()
    sim.SetProgressBar(False)
    proc = sim.CreateNewProcess("dynamics")
    step_ns = int(round(sc_spec.step_s * 1e9))
    proc.addTask(sim.CreateNewTask("dyn", step_ns))
    hub = b["spacecraft"].Spacecraft()
    hub.ModelTag = "hub"
    hub.hub.mHub = sc_spec.hub_mass_kg
    hub.hub.IHubPntBc_B = [list(r) for r in sc_spec.hub_inertia_kgm2]
    hub.hub.r_BcB_B = [[x] for x in sc_spec.hub_com_m]
    factory = simIncludeRW.rwFactory()
    geometry = []
    for w in cfg.wheels:
        kwargs = dict(maxMomentum=w.max_momentum_Nms, Omega=float(w.speed_rpm), RWModel=messaging.JitterSimple,
                      rWB_B=list(w.position_m), label=w.label)
        if w.max_torque_Nm is not None:
            kwargs["u_max"] = float(w.max_torque_Nm)
        rw = factory.create(w.type, list(w.spin_axis), **kwargs)
        if w.static_imbalance_kgm is not None:
            rw.U_s = w.static_imbalance_kgm
        if w.dynamic_imbalance_kgm2 is not None:
            rw.U_d = w.dynamic_imbalance_kgm2
        geometry.append(WheelGeometry(gs=np.array([x[0] for x in rw.gsHat_B]), w2=np.array([x[0] for x in rw.w2Hat0_B]),
                                      w3=np.array([x[0] for x in rw.w3Hat0_B]), r=np.array(w.position_m),
                                      U_s=float(rw.U_s), U_d=float(rw.U_d), J_s=float(rw.Js)))
    wheels = b["reactionWheelStateEffector"].ReactionWheelStateEffector()
    factory.addToSpacecraft("wheels", wheels, hub)
    parts: dict[str, Any] = dict(sim=sim, hub=hub, wheels=wheels, factory=factory, geometry=geometry, keep=[])
    if any(w.motor_torque_Nm for w in cfg.wheels):
        cmd = messaging.ArrayMotorTorqueMsgPayload()
        cmd.motorTorque = [w.motor_torque_Nm for w in cfg.wheels]
        msg = messaging.ArrayMotorTorqueMsg().write(cmd)
        wheels.rwMotorCmdInMsg.subscribeTo(msg)
        parts["keep"].append(msg)
    # order within a tick (higher priority first): the external loads read the messages written at
    # the previous tick, the wheels and the hub integrate [t_k-1, t_k], then the Python modules
    # read the states at t_k and write the loads for [t_k, t_k+1], then the recorders
    sim.AddModelToTask("dyn", wheels, 20)
    sim.AddModelToTask("dyn", hub, 10)
    if cfg.harmonics:
        harmonics = _wheel_class()(geometry, cfg.harmonics, sc_spec.step_s)
        harmonics.rwSpeedInMsg.subscribeTo(wheels.rwSpeedOutMsg)
        ext = _external_loads(b, sim, hub, harmonics, "harmonicLoads", effector_priority=30, model_priority=5)
        parts.update(harmonics=harmonics, harmonic_loads=ext)
    if mount_factory is not None:
        module = mount_factory(parts)
        module.scStateInMsg.subscribeTo(hub.scStateOutMsg)
        ext = _external_loads(b, sim, hub, module, "mountLoads", effector_priority=31, model_priority=4)
        parts.update(mount=module, mount_loads=ext)
    parts["state_rec"] = hub.scStateOutMsg.recorder()
    parts["wheel_rec"] = wheels.rwSpeedOutMsg.recorder()
    sim.AddModelToTask("dyn", parts["state_rec"], 0)
    sim.AddModelToTask("dyn", parts["wheel_rec"], 0)
    sim.InitializeSimulation()
    sim.ConfigureStopTime(int(round(stop_time_s * 1e9)))
    return parts


def run(cfg: Config, stop_time_s: float, mount_factory: Callable[[dict], Any] | None = None) -> SpacecraftRun:
    """Build and run ``cfg`` from 0 to ``stop_time_s``; returns the logs."""
    parts = build(cfg, stop_time_s, mount_factory)
    wall0 = time.perf_counter()
    parts["sim"].ExecuteSimulation()
    wall = time.perf_counter() - wall0
    st, wr = parts["state_rec"], parts["wheel_rec"]
    n_w = len(cfg.wheels)
    out = SpacecraftRun(time_s=st.times() * 1e-9, accel_B=np.array(st.nonConservativeAccelpntB_B),
                        alpha=np.array(st.omegaDot_BN_B), omega=np.array(st.omega_BN_B), v_B=np.array(st.v_BN_N),
                        wheel_speed=np.array(wr.wheelSpeeds)[:, :n_w], wheel_theta=np.array(wr.wheelThetas)[:, :n_w],
                        wall_time_s=wall, wheels=parts["geometry"], mount=parts.get("mount"))
    if parts.get("mount") is not None:
        parts["mount"].close()
    return out


def instantaneous_phasors(time_s: np.ndarray, step_average: np.ndarray, freq_Hz: np.ndarray,
                          step_s: float) -> np.ndarray:
    """Phasors (n_lines, channels) of the instantaneous signal whose averages over [t_k-1, t_k] are
    ``step_average`` (rows at t_k): line phasors divided by sinc(w dt/2) e^{-j w dt/2}."""
    w_dt = 2 * np.pi * np.asarray(freq_Hz) * step_s
    hold = sinc_half(w_dt) * np.exp(-0.5j * w_dt)
    return line_phasors(time_s, step_average, freq_Hz) / hold[:, None]


def sine_phase_deg(phasor: np.ndarray) -> np.ndarray:
    """Sine phase (deg, in (-180, 180]) of x = Re(X e^{j w t}) = |X| sin(w t + phase)."""
    return wrap_deg(np.degrees(np.angle(phasor)) + 90.0)


