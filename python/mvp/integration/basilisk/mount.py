"""The MVP inside Basilisk, and the linear reference the coupled run is checked against.

**The MVP inside Basilisk** (:class:`MvpMount`, :func:`mount`): a SysModel that steps an FMU
through :class:`mvp.cosim.instance.Instance` at the Basilisk task rate, reads the hub's
``SCStatesMsg`` and writes the interface load on the hub as a ``CmdForceBodyMsg`` (force at B,
hub axes) and ``CmdTorqueBodyMsg`` (about B) into its own ``extForceTorque``. The hexapod's base
frame sits at ``mount_point_m`` with the hub's axes. Modes:

- ``passive`` / ``skyhook``: the plant FMU (simplified model) with the instrument as its
  payload. The plant models a fixed base; a moving base enters as the equivalent leg forces
  f_eq = -J^-T M S a_base (S moves the base acceleration [a_B; alpha] to the platform origin O,
  M is the plant's mass matrix from :mod:`mvp.model`), so the FMU integrates the relative
  motion q and its ``platformAccel`` is q''; the absolute acceleration is q'' + S a_base =
  M^-1 (-C q' - K q + J^T f_act), free of any direct feedthrough from the base. ``passive``:
  f_act = 0; ``skyhook``: f_act = -c_sky J v_abs (absolute-velocity feedback on the leg axes,
  v_abs integrated from the absolute acceleration through a 0.5 Hz high-pass).
- ``composite``: the closed-loop composite FMU (:mod:`mvp.integration.composite`) of an MVP
  scenario: the platform reproduces that scenario's environment and its legs push on the hub.
  The composite has no base input, so its platform moves as on a fixed base (the hub's recoil,
  the mount/hub mass ratio times the platform's motion, is not fed back: the controller's
  iteration would absorb it anyway).

The load on the hub is the reaction of the moving body's momentum rate, -S^T M a_abs (force at
B and moment about B), with the legs' effective mass treated as moving with the platform (it is
in M). Timing: at Basilisk tick t_k the hub has been integrated to t_k and its published
accelerations are the averages over [t_k-1, t_k]; the module steps the FMU over that same
interval with those accelerations held, then writes the load for [t_k, t_k+1], extrapolated to
mid-interval (1.5 L_k - 0.5 L_k-1). The coupling is explicit; its loop gain is the mass ratio
(about 2 % for an instrument on the hexapod on a 750 kg hub), so it is stable, and the coupled
run agrees with the monolithic linear model of hub + hexapod + instrument (:func:`linear_reference`,
solved exactly) to 3e-5 of each DOF's peak (``tests/test_basilisk.py``; without the coupling the
difference is 1e-1).
"""
from __future__ import annotations

import ctypes
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from mvp import model, paths
from mvp import scenario as scen
from mvp.contract import vector
from mvp.cosim.campaign import resolve_plant
from mvp.cosim.instance import Instance
from mvp.integration import composite
from mvp.integration.basilisk.config import Config, MountSpec, SpacecraftSpec
from mvp.integration.basilisk.spacecraft import SpacecraftRun, WheelGeometry, _bsk, run, skew
from mvp.scenario import DOF_NAMES, DOF_UNITS, ScenarioError


def mount_platform(spec: MountSpec):
    """(plant FMU path, its start values, the platform model with the same parameters)."""
    if spec.mode == "composite":
        sc = scen.load(spec.mvp_scenario)
        fmu = resolve_plant(sc.plant.fmu).fmu
        return fmu, {}, model.load_platform(fmu, **sc.plant.parameters)
    fmu = resolve_plant(spec.plant).fmu
    return fmu, scen.start_values(spec.payload), model.load_platform(fmu, **spec.payload)


def transport(r: np.ndarray) -> np.ndarray:
    """S (6x6): [a_O; alpha] = S [a_B; alpha] for the point O at r from B (rigid body, small motion)."""
    S = np.eye(6)
    S[:3, 3:] = -skew(r)
    return S


def _mount_class():
    sysModel = _bsk()["sysModel"]
    messaging = _bsk()["messaging"]

    class MvpMount(sysModel.SysModel):
        """The MVP's FMUs as a hexapod mount on the Basilisk hub (see the module doc for the physics and
        the timing). In: the hub's ``SCStatesMsg``. Out: ``CmdForceBodyMsg`` (force at B, hub frame) and
        ``CmdTorqueBodyMsg`` (about B) for [t_k, t_k+1]. Logs, row k at t_k: ``base`` (the hub's [a_B;
        alpha], average over [t_k-1, t_k]), ``platform`` (the FMU's platformAccel), ``absolute`` (the
        platform at O), ``instrument`` (at the payload's centre of mass), ``hard`` (the hub's rigid
        motion at that same point: the instrument without the hexapod), ``load`` (on the hub)."""

        def __init__(self, cfg: Config, n_steps: int):
            super().__init__()
            spec = cfg.mount
            self.ModelTag = "mvpMount"
            self.mode = spec.mode
            self.scStateInMsg = messaging.SCStatesMsgReader()
            self.forceOutMsg = messaging.CmdForceBodyMsg()
            self.torqueOutMsg = messaging.CmdTorqueBodyMsg()
            self._force = messaging.CmdForceBodyMsgPayload()
            self._torque = messaging.CmdTorqueBodyMsgPayload()
            self.h = cfg.spacecraft.step_s
            fmu, start, self.platform = mount_platform(spec)
            if spec.mode == "composite":
                sc = scen.load(spec.mvp_scenario).with_overrides(noise=False)
                if abs(sc.simulation.step_s - self.h) > 1e-12:
                    raise ScenarioError(cfg.path, "spacecraft.step_s", f"the composite's step "
                                        f"{sc.simulation.step_s:g} s (the controller's sample period)", self.h)
                fmu = composite.build(sc, paths.BUILD_DIR / f"MVPClosedLoop-{sc.name}.fmu", spec.mounting_height_m)
            p = self.platform
            self.M = model.mass_matrix(p)
            J = model.jacobian(p)
            self.J = J
            r_mount = np.array(cfg.spacecraft.mount_point_m)
            self.r_O = r_mount + np.array([0.0, 0.0, p.height])     # the {P} origin O, from B, hub frame
            self.S = transport(self.r_O)
            self.f_eq = -np.linalg.solve(J.T, self.M @ self.S)       # leg forces per base acceleration
            self.hub_load = -self.S.T @ self.M                        # load on the hub per absolute acceleration
            zc = float(p.payloadComHeight)
            self.T_instr = transport(np.array([0.0, 0.0, zc]))          # O -> the payload's centre of mass
            self.S_hard = transport(self.r_O + np.array([0.0, 0.0, zc]))
            self._by_base = np.vstack([self.f_eq, self.S, self.S_hard])     # 18 x 6, one product per step
            self._by_abs = np.vstack([self.hub_load, self.T_instr])          # 12 x 6
            self._base = np.zeros(6)
            self.c_sky = spec.skyhook_damping_Ns_per_m if spec.mode == "skyhook" else 0.0
            self.inst = Instance("mount", fmu, start)
            names = vector("platformAccel", 6)
            self._out_vr = self.inst.refs(names, "output")
            self._out = np.zeros(6)
            self._ctypes = ctypes
            self._out_ptr = self._out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
            self._six = ctypes.c_size_t(6)
            if spec.mode != "composite":
                self._in_vr = self.inst.refs(vector("legForce", 6), "input")
                self._in = np.zeros(6)
                self._in_ptr = self._in.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
            self._t, self._h, self._one = ctypes.c_double(0.0), ctypes.c_double(self.h), ctypes.c_int(1)
            n = n_steps + 1
            self.log = {k: np.zeros((n, 6)) for k in ("base", "platform", "absolute", "instrument", "hard", "load")}
            self.k = 0
            self._load_prev = np.zeros(6)
            self._v_hp = np.zeros(6)              # skyhook: high-passed absolute velocity (generalised, at O)
            self._hp = math.exp(-2 * math.pi * 0.5 * self.h)
            self.update_wall_s = 0.0
            self.fmu_wall_s = 0.0
            self.steps = 0

        def close(self) -> None:
            self.inst.close()

        def Reset(self, CurrentSimNanos):
            self.k = 0
            self._write(np.zeros(6), CurrentSimNanos)

        def _write(self, load: np.ndarray, t_ns) -> None:
            self._force.forceRequestBody = load[:3].tolist()
            self._torque.torqueRequestBody = load[3:].tolist()
            self.forceOutMsg.write(self._force, t_ns, self.moduleID)
            self.torqueOutMsg.write(self._torque, t_ns, self.moduleID)

        def UpdateState(self, CurrentSimNanos):
            w0 = time.perf_counter()
            k = int(round(CurrentSimNanos * 1e-9 / self.h))
            if k == 0 or k >= len(self.log["base"]):
                self._write(np.zeros(6), CurrentSimNanos)
                return
            s = self.scStateInMsg()
            base = self._base
            base[:3] = s.nonConservativeAccelpntB_B                  # averages over [t_k-1, t_k]
            base[3:] = s.omegaDot_BN_B
            from_base = self._by_base @ base                          # f_eq, S a_base, the hard-mounted point
            inst = self.inst
            if self.mode != "composite":
                self._in[:] = from_base[:6]
                if self.c_sky:
                    self._in -= self.c_sky * (self.J @ self._v_hp)
                inst.check(inst.set_real(inst.c, self._in_vr, self._six, self._in_ptr), "fmi2SetReal")
            self._t.value = (k - 1) * self.h
            f0 = time.perf_counter()
            inst.check(inst.do_step(inst.c, self._t, self._h, self._one), "fmi2DoStep", (k - 1) * self.h)
            self.fmu_wall_s += time.perf_counter() - f0
            inst.check(inst.get_real(inst.c, self._out_vr, self._six, self._out_ptr), "fmi2GetReal")
            lg = self.log
            lg["platform"][k] = self._out
            absolute = lg["absolute"][k]
            absolute[:] = self._out if self.mode == "composite" else self._out + from_base[6:12]
            if self.c_sky:
                self._v_hp = self._hp * (self._v_hp + 0.5 * self.h * (lg["absolute"][k - 1] + absolute))
            from_abs = self._by_abs @ absolute
            load = from_abs[:6]
            lg["base"][k] = base
            lg["instrument"][k] = from_abs[6:]
            lg["hard"][k] = from_base[12:]
            lg["load"][k] = load
            self._write(1.5 * load - 0.5 * self._load_prev, CurrentSimNanos)   # at mid [t_k, t_k+1]
            self._load_prev = load
            self.steps += 1
            self.update_wall_s += time.perf_counter() - w0

    return MvpMount


@dataclass
class MountRun:
    config: Config
    run: SpacecraftRun
    log: dict[str, np.ndarray]
    cost: dict[str, float]


def mount(cfg: Config, stop_time_s: float | None = None, *, baseline_wall_s: float | None = None) -> MountRun:
    """Run the spacecraft of ``cfg`` with the MVP mount module; the instrument's motion on the hexapod and
    without it (the hub's rigid motion at the same point). ``cost``: wall time per step of the whole
    Basilisk run, of the mount module (FMU included) and of the FMU's doStep."""
    if cfg.mount is None:
        raise ScenarioError(cfg.path, "kind", '"mount" for the MVP inside Basilisk', cfg.kind)
    stop = stop_time_s or cfg.mount.stop_time_s
    n = int(round(stop / cfg.spacecraft.step_s))
    cls = _mount_class()
    holder = {}

    def factory(parts):
        holder["m"] = cls(cfg, n)
        return holder["m"]

    result = run(cfg, stop, factory)
    m = holder["m"]
    steps = max(m.steps, 1)
    cost = {"steps": n, "basilisk_wall_s": result.wall_time_s, "per_step_us": 1e6 * result.wall_time_s / n,
            "mount_module_per_step_us": 1e6 * m.update_wall_s / steps, "fmu_do_step_per_step_us": 1e6 * m.fmu_wall_s / steps}
    if baseline_wall_s is not None:
        cost["without_mount_per_step_us"] = 1e6 * baseline_wall_s / n
    return MountRun(cfg, result, m.log, cost)


# ---------------------------------------------------------------------------
# the linear reference: hub + hexapod + instrument as one linear system


def wheel_phasors(cfg: Config, geometry: list[WheelGeometry]) -> list[tuple[float, np.ndarray]]:
    """The wheels' loads at constant speed (theta = Omega t) as (frequency, phasor (6,) of [force at B;
    torque about B]) with load(t) = Re(phasor e^{j w t}): Basilisk's JitterSimple 1x line and the
    harmonics of the Masterson et al. model, continuous in time."""
    out: list[tuple[float, np.ndarray]] = []
    for w, g in zip(cfg.wheels, geometry):
        om = w.speed_rpm * math.pi / 30.0
        for h, C, D, A, ph in [(1.0, g.U_s, g.U_d, 0.0, 0.0)] + [
                (hm.h, hm.radial_force_kgm, hm.radial_torque_kgm2, hm.axial_force_kgm, math.radians(hm.phase_deg))
                for hm in cfg.harmonics]:
            if om == 0:
                continue
            rot = np.exp(1j * ph) * (g.w2 - 1j * g.w3)            # cos(phi) w2 + sin(phi) w3
            force = om ** 2 * (C * rot + A * np.exp(1j * ph) * (-1j) * g.gs)
            torque = om ** 2 * D * rot + np.cross(g.r, force)
            f = h * om / (2 * math.pi)
            if f < 0:                                              # a wheel spinning backwards
                f, force, torque = -f, np.conj(force), np.conj(torque)
            out.append((f, np.concatenate([force, torque])))
    return out


def hub_mass_matrix(spec: SpacecraftSpec, geometry: list[WheelGeometry] | None = None) -> np.ndarray:
    """6x6 mass matrix of the rigid hub about B (generalised coordinates: B's displacement, rotation).
    With ``geometry``: Basilisk's hub inertia includes the wheels, and a wheel whose motor torque is
    given does not follow the hub about its spin axis, so J_s gs gs' is taken off (measured: the hub's
    angular response then agrees to 1e-7)."""
    m, c = spec.hub_mass_kg, np.array(spec.hub_com_m)
    C = skew(c)
    inertia = np.array(spec.hub_inertia_kgm2) - sum((g.J_s * np.outer(g.gs, g.gs) for g in geometry or []),
                                                    np.zeros((3, 3)))
    return np.block([[m * np.eye(3), -m * C], [m * C, inertia + m * C.T @ C]])


def linear_reference(cfg: Config, geometry: list[WheelGeometry], t: np.ndarray,
                     coupled: bool = True) -> dict[str, np.ndarray]:
    """The coupled system as one linear model, solved exactly from rest at the samples ``t`` (uniform):
    hub (6 DOF about B, :func:`hub_mass_matrix`, the wheels' momentum h as the gyroscopic term
    -skew(h) omega), the hexapod's relative motion q (M, K, C of :mod:`mvp.model`, base motion through
    S), passive legs; forced by :func:`wheel_phasors` (steady state per line plus the free response
    e^{At} that starts it from rest). Returns ``hub`` ([a_B; alpha]), ``absolute`` (platform at O),
    ``instrument`` (payload centre of mass), as :class:`MvpMount` logs them. ``coupled=False``: the
    hexapod's reaction on the hub left out (the hub moves as if alone), for comparison."""
    _, _, p = mount_platform(cfg.mount)
    M, K, C = model.mass_matrix(p), model.stiffness_matrix(p), model.damping_matrix(p)
    r_O = np.array(cfg.spacecraft.mount_point_m) + np.array([0.0, 0.0, p.height])
    S = transport(r_O)
    Mh = hub_mass_matrix(cfg.spacecraft, geometry)
    Msys = (np.block([[Mh + S.T @ M @ S, S.T @ M], [M @ S, M]]) if coupled
            else np.block([[Mh, np.zeros((6, 6))], [M @ S, M]]))
    Csys, Ksys = np.zeros((12, 12)), np.zeros((12, 12))
    Csys[6:, 6:], Ksys[6:, 6:] = C, K
    hw = sum((g.J_s * w.speed_rpm * math.pi / 30.0 * g.gs for w, g in zip(cfg.wheels, geometry)), np.zeros(3))
    Csys[3:6, 3:6] = -skew(hw)
    Minv = np.linalg.inv(Msys)
    A = np.block([[np.zeros((12, 12)), np.eye(12)], [-Minv @ Ksys, -Minv @ Csys]])
    B = np.vstack([np.zeros((12, 6)), Minv[:, :6]])
    t = np.asarray(t, dtype=float)
    x_p = np.zeros((len(t), 24))
    dx_p = np.zeros((len(t), 24), dtype=complex)
    x0_p = np.zeros(24)
    for f, load in wheel_phasors(cfg, geometry):
        w = 2 * math.pi * f
        X = np.linalg.solve(1j * w * np.eye(24) - A, B @ load)
        e = np.exp(1j * w * t)[:, None]
        x_p += np.real(X[None, :] * e)
        dx_p += 1j * w * X[None, :] * e
        x0_p += np.real(X)
    # free response from x(0) = 0: e^{A t_k} (0 - x_p(0)), by powers of e^{A dt}
    step = expm(A * (t[1] - t[0]))
    free = np.zeros((len(t), 24))
    z = -x0_p
    for k in range(len(t)):
        free[k] = z
        z = step @ z
    acc = (np.real(dx_p) + free @ A.T)[:, 12:]          # d/dt of the velocities
    hub, q_dd = acc[:, :6], acc[:, 6:]
    absolute = hub @ S.T + q_dd
    zc = float(p.payloadComHeight)
    return {"hub": hub, "absolute": absolute, "instrument": absolute @ transport(np.array([0.0, 0.0, zc])).T}


def mount_summary(r: MountRun) -> dict:
    lg, h = r.log, r.config.spacecraft.step_s
    n = len(lg["instrument"])
    last = slice(max(1, n - int(round(1.0 / h))), n)       # the last second
    out = {"config": r.config.name, "title": r.config.title, "mode": r.config.mount.mode,
           "simulated_s": float(r.run.time_s[-1]), "cost": r.cost,
           "wheel_speed_rpm_start_end": [[float(s[0] * 30 / math.pi), float(s[-1] * 30 / math.pi)]
                                        for s in r.run.wheel_speed.T],
           "rms_last_second": {"with_hexapod": np.sqrt(np.mean(lg["instrument"][last] ** 2, axis=0)).tolist(),
                               "without_hexapod": np.sqrt(np.mean(lg["hard"][last] ** 2, axis=0)).tolist()},
           "units": list(DOF_UNITS), "dofs": list(DOF_NAMES)}
    return out
