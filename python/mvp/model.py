"""The 6-MVP's linear model in float64: J, M, K, C, H(w) and the sensor matrix.

The parameter values are not typed here: they are read from the
``modelDescription.xml`` of the exported plant FMU (``fmus/SimplifiedPlant.fmu``),
which Rumoca generated from ``modelica/MVP/PlatformParameters.mo``. The
formulas mirror ``modelica/MVP/Functions.mo`` (same names, same frames; see the
comments there for the derivation):

- generalised coordinates q = [x, y, z, rx, ry, rz] of the {P} origin O, in {B};
- ``jacobian`` J (6x6): leg length rates = J @ qdot (eq. 2);
- ``mass_matrix`` M (6x6, kg / kg m / kg m^2), ``stiffness_matrix`` K = k J'J,
  ``damping_matrix`` C = c J'J (eqs. 3, 5, 6);
- ``frf_force_per_accel(platform, f_hz)`` H (6x6 complex, N per m/s^2 or per
  rad/s^2): leg forces = H @ accelerations (eq. 11);
- ``sensor_matrix`` S (nSensors x 6): the signals of the accelerometer channels in use
  = S @ 6-DOF acceleration; ``sensor_to_dof`` its least-squares inverse (6 x nSensors), what
  turns the channels' signals into the six accelerations.

The accelerometer layout is Modelica's too (``PlatformData``: ``nSensors`` channels in use,
6..12, at ``sensorPosition[12, 3]`` with axes ``sensorDirection[12, 3]``, a direction's length
the channel's sensitivity relative to nominal); the rows beyond ``nSensors`` are not part of the
model.

Usage::

    p = load_platform(payloadMass=10.0)
    H = frf_force_per_accel(p, 60.0)
    q = load_platform(nSensors=12, **{"sensorDirection[2,3]": 1.05})   # 12 channels, one reading 5 % high
    dof = sensor_to_dof(q) @ signals[:q.n_sensors]
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from mvp.paths import source_fmu

#: parameters a scenario may set (the same names on the plant FMU and on the
#: controller FMU, for its own model)
SCENARIO_PARAMETERS = (
    "payloadMass", "payloadInertia", "payloadComHeight",
    "massScale", "inertiaScale", "legStiffness", "legDamping",
)


@lru_cache(maxsize=None)
def _read_start_values(fmu_path: str) -> dict[str, float]:
    """Start values of the independent parameters in an FMU's model description, by name.

    Calculated parameters (J, M, ... as Modelica computes them) have no start
    value; an instantiated FMU reports them (see the tests).
    """
    md = read_model_description(fmu_path)
    values = {}
    for v in md.modelVariables:
        if v.causality == "parameter" and v.start is not None:
            values[v.name] = float(v.start)
    return values


def parameter_defaults(fmu: str | Path | None = None) -> dict[str, float | np.ndarray]:
    """The platform's parameters as defined in Modelica, read from ``fmu``.

    Scalarised array entries (``payloadInertia[2]``, ``sensorPosition[3,1]``)
    are gathered back into numpy arrays under their base name; Integer parameters
    (``nSensors``) arrive as floats (:attr:`Platform.n_sensors` is the int).
    """
    flat = _read_start_values(str(fmu or source_fmu("SimplifiedPlant")))
    scalars: dict[str, float] = {}
    arrays: dict[str, dict[tuple[int, ...], float]] = {}
    for name, value in flat.items():
        if "[" in name:
            base, idx = name[:-1].split("[")
            arrays.setdefault(base, {})[tuple(int(i) - 1 for i in idx.split(","))] = value
        else:
            scalars[name] = value
    result: dict[str, float | np.ndarray] = dict(scalars)
    for base, entries in arrays.items():
        shape = tuple(max(ix[d] for ix in entries) + 1 for d in range(len(next(iter(entries)))))
        a = np.zeros(shape)
        for ix, value in entries.items():
            a[ix] = value
        result[base] = a
    return result


def skew(a: np.ndarray) -> np.ndarray:
    """3x3 matrix with skew(a) @ b == cross(a, b)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def joint_points(radius_m: float, pair_angle_rad: float, z_m: float) -> np.ndarray:
    """Joint points (6x3, m): pairs centred on 0, 120, 240 deg at -+pair_angle/2."""
    rows = []
    for k in range(3):
        for s in (-1, 1):
            az = 2 * np.pi * k / 3 + s * pair_angle_rad / 2
            rows.append([radius_m * np.cos(az), radius_m * np.sin(az), z_m])
    return np.array(rows)


@dataclass(frozen=True)
class Platform:
    """Parameter values of one platform (plant or controller model), SI units."""
    values: dict = field(repr=False)

    def __getattr__(self, name):
        try:
            return self.values[name]
        except KeyError:
            raise AttributeError(name) from None

    # ---- geometry -----------------------------------------------------------
    @property
    def upper_joints(self) -> np.ndarray:
        """Upper joints relative to O, in {P} (6x3, m)."""
        return joint_points(self.upperRadius, np.radians(self.upperPairAngle), 0.0)

    @property
    def base_joints(self) -> np.ndarray:
        """Base joints relative to O at equilibrium, in {B} (6x3, m)."""
        return joint_points(self.baseRadius, np.radians(self.basePairAngle), -self.height)

    @property
    def n_sensors(self) -> int:
        """Accelerometer channels in use (``nSensors``, 6..12)."""
        return int(round(float(self.nSensors)))

    @property
    def sensor_positions(self) -> np.ndarray:
        """The channels in use relative to O, in {P} (nSensors x 3, m): ``sensorPosition[:nSensors]``."""
        return np.asarray(self.sensorPosition, float)[:self.n_sensors]

    @property
    def sensor_directions(self) -> np.ndarray:
        """Sensitive axes of the channels in use, in {P} (nSensors x 3), each times its sensitivity
        relative to nominal (unit length: as calibrated; 0: a dead channel)."""
        return np.asarray(self.sensorDirection, float)[:self.n_sensors]

    @property
    def leg_vectors(self) -> np.ndarray:
        """Leg vectors from base to upper joint at q = 0 (6x3, m)."""
        return self.upper_joints - self.base_joints

    # ---- the moving body ------------------------------------------------------
    @property
    def body_mass(self) -> float:
        """Platform + payload (kg), times massScale."""
        return self.massScale * (self.platformMass + self.payloadMass)

    @property
    def body_com_height(self) -> float:
        """Centre of mass of platform + payload above O (m)."""
        m_p, m_l = self.platformMass, self.payloadMass
        return (m_p * self.platformComHeight + m_l * self.payloadComHeight) / (m_p + m_l)

    @property
    def body_inertia(self) -> np.ndarray:
        """Inertia of platform + payload about its centre of mass (3x3, kg m^2), times inertiaScale."""
        zc = self.body_com_height
        offsets = (self.platformMass * (self.platformComHeight - zc) ** 2
                   + self.payloadMass * (self.payloadComHeight - zc) ** 2)
        return self.inertiaScale * (np.diag(self.platformInertia + self.payloadInertia)
                                    + np.diag([1.0, 1.0, 0.0]) * offsets)


def jacobian(p: Platform) -> np.ndarray:
    """J at q = 0 (6x6): row i = [n_i, r_i x n_i] (eq. 2)."""
    r = p.upper_joints
    n = p.leg_vectors / np.linalg.norm(p.leg_vectors, axis=1, keepdims=True)
    return np.hstack([n, np.cross(r, n)])


def leg_effective_mass(p: Platform, leg_vector: np.ndarray) -> np.ndarray:
    """3x3 effective mass (kg) of one leg at its upper joint (see Functions.legMassMatrix)."""
    length = np.linalg.norm(leg_vector)
    n = leg_vector / length
    axial = np.outer(n, n)
    transverse_mass = (p.rodMass * ((length - p.rodCentreDistance) / length) ** 2
                       + p.actuatorMass * (p.actuatorCentreDistance / length) ** 2
                       + (p.rodInertia + p.actuatorInertia) / length ** 2)
    return p.rodMass * axial + transverse_mass * (np.eye(3) - axial)


def mass_matrix(p: Platform) -> np.ndarray:
    """M at q = 0 (6x6): rigid body about O plus the six legs (eq. 3)."""
    S = skew(np.array([0.0, 0.0, p.body_com_height]))
    m = p.body_mass
    M = np.block([[m * np.eye(3), -m * S], [m * S, p.body_inertia + m * S.T @ S]])
    for r, leg in zip(p.upper_joints, p.leg_vectors):
        Jq = np.hstack([np.eye(3), -skew(r)])
        M += Jq.T @ leg_effective_mass(p, leg) @ Jq
    return M


def stiffness_matrix(p: Platform) -> np.ndarray:
    """K = k J'J (eq. 5), N/m and N m/rad."""
    J = jacobian(p)
    return p.legStiffness * J.T @ J


def damping_matrix(p: Platform) -> np.ndarray:
    """C = c J'J (eq. 6)."""
    J = jacobian(p)
    return p.legDamping * J.T @ J


def sensor_matrix(p: Platform) -> np.ndarray:
    """S (nSensors x 6): the signals (m/s^2) of the channels in use = S @ [a_O; alpha]; row k =
    [d_k, p_k x d_k] (Functions.sensorMatrix: the plants' sensorMatrix, rows 1..nSensors)."""
    d = p.sensor_directions
    return np.hstack([d, np.cross(p.sensor_positions, d)])


def sensor_to_dof(p: Platform) -> np.ndarray:
    """The least-squares reconstruction (6 x nSensors): [a_O; alpha] = sensor_to_dof(p) @ signals of
    the channels in use, the pseudo-inverse (S'S)^-1 S' of :func:`sensor_matrix` (with six channels
    its inverse, computed as such so that six-channel numbers stay what they were). Raises
    ``numpy.linalg.LinAlgError`` when the layout does not determine the six DOF."""
    S = sensor_matrix(p)
    if np.linalg.matrix_rank(S) < 6:
        raise np.linalg.LinAlgError(f"the {len(S)} accelerometer channels in use do not determine the six DOF "
                                    f"(sensor matrix of rank {np.linalg.matrix_rank(S)})")
    return np.linalg.inv(S) if len(S) == 6 else np.linalg.pinv(S)


def frf_force_per_accel(p: Platform, f_hz: float) -> np.ndarray:
    """H(w) of eq. (11), 6x6 complex: leg force phasors = H @ acceleration phasors."""
    w = 2 * np.pi * f_hz
    J = jacobian(p)
    dynamic_stiffness = -mass_matrix(p) * w**2 + 1j * w * damping_matrix(p) + stiffness_matrix(p)
    return -np.linalg.solve(J.T, dynamic_stiffness) / w**2


def frf_accel_per_force(p: Platform, f_hz: float) -> np.ndarray:
    """H(w)^-1: acceleration phasors of O per leg-force phasor (6x6 complex)."""
    return np.linalg.inv(frf_force_per_accel(p, f_hz))


def modal_frequencies_hz(p: Platform) -> np.ndarray:
    """Undamped natural frequencies sqrt(eig(K, M)) / 2 pi, ascending (Hz)."""
    from scipy.linalg import eigh
    w2 = eigh(stiffness_matrix(p), mass_matrix(p), eigvals_only=True)
    return np.sqrt(w2) / (2 * np.pi)


def state_space(p: Platform):
    """Continuous state space of eq. (1) as a python-control ``StateSpace``.

    States [q, qdot] (12); inputs the six leg forces (N); outputs the six
    platform accelerations followed by the signals of the nSensors accelerometer
    channels in use (the plant FMU's ``sensorAccel[1..nSensors]``).
    """
    import control
    M_inv = np.linalg.inv(mass_matrix(p))
    K, C, J = stiffness_matrix(p), damping_matrix(p), jacobian(p)
    accel_state = np.hstack([-M_inv @ K, -M_inv @ C])
    accel_input = M_inv @ J.T
    S = sensor_matrix(p)
    A = np.block([[np.zeros((6, 6)), np.eye(6)], [accel_state]])
    B = np.vstack([np.zeros((6, 6)), accel_input])
    Cout = np.vstack([accel_state, S @ accel_state])
    D = np.vstack([accel_input, S @ accel_input])
    return control.ss(A, B, Cout, D)


def controller_sensor_map(fmu: str | Path | None, controller_values: dict) -> np.ndarray:
    """The controller's least-squares map (:func:`sensor_to_dof`, 6 x the channels in use) for the
    layout its start values give (``nSensors``, ``sensorPosition[..]``, ``sensorDirection[..]``:
    the channel count and calibration a scenario gives the controller), over ``fmu``'s defaults."""
    layout = {k: v for k, v in controller_values.items()
              if k == "nSensors" or k.startswith(("sensorPosition[", "sensorDirection["))}
    return sensor_to_dof(load_platform(fmu, **layout))


def load_platform(fmu: str | Path | None = None, **overrides) -> Platform:
    """The platform as defined in Modelica, with scenario ``overrides`` (SI units).

    ``overrides`` take the FMU parameter names (``payloadMass=10.0``,
    ``payloadInertia=[0.1, 0.1, 0.2]``, ``massScale=1.05``, ``nSensors=12``,
    ``sensorDirection=<12 x 3>``, ...), whole arrays in the FMU's shape or single
    scalarised elements as the FMU names them (``**{"sensorDirection[2,3]": 1.05}``).
    """
    values = parameter_defaults(fmu)
    for name, value in overrides.items():
        base, index = (name[:-1].split("[", 1) if name.endswith("]") and "[" in name else (name, None))
        if base not in values:
            raise KeyError(f"unknown platform parameter {name!r}; known: {sorted(values)}")
        if index is not None:
            current = values[base]
            try:
                ix = tuple(int(i) - 1 for i in index.split(","))
                if np.ndim(current) != len(ix) or not all(0 <= i < n for i, n in zip(ix, np.shape(current))):
                    raise ValueError
            except ValueError:
                raise KeyError(f"{name!r}: {base} has the shape {np.shape(current)} (1-based elements)") from None
            values[base] = current = np.array(current, dtype=float)     # a copy: a caller's array stays as it was
            current[ix] = float(value)
        elif np.ndim(value) or np.ndim(values[name]):
            array = np.asarray(value, dtype=float)
            if array.shape != np.shape(values[name]):
                raise ValueError(f"{name}: expected the shape {np.shape(values[name])}, got {array.shape}")
            values[name] = array
        else:
            values[name] = float(value)
    n = values.get("nSensors")
    if n is not None and not (float(n).is_integer() and 6 <= n <= len(values["sensorPosition"])):
        raise ValueError(f"nSensors must be an integer 6..{len(values['sensorPosition'])}, got {n}")
    return Platform(values)
