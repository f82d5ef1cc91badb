"""The emulated rig's physics: a plant FMU stepped one sample at a time.

Any FMI 2.0 Co-Simulation FMU with the plant interface of README.md works
(``legForce[1..6]`` in; ``sensorAccel[1..nSensors]``, ``platformAccel[1..6]``
out, ``nSensors`` its Integer parameter, 6..MAX_SENSORS; an FMU without one has
six). The rig's reading, as a SENSOR frame carries it, is the plant's
``nSensors`` accelerometers then ``platformAccel``: ``nSensors + 6`` channels.
Each session gets a fresh :class:`mvp.cosim.instance.Instance` (the project's
one FMU wrapper: its status checks and the FMU's own log messages in its
errors). The calls are the ones a master makes when it steps the plant
directly (the parameters as start values in initialisation, then per sample:
set ``legForce``, ``doStep(t0 + j*Ts, Ts)``, get the outputs), so a lockstep
session through the adapter reproduces a direct run bit for bit.
"""
from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from mvp.contract import LEG_FORCE, MAX_SENSORS, PLATFORM_ACCEL, SENSOR_ACCEL, start_values, vector
from mvp.cosim.instance import FMUError, Instance

__all__ = ["FORCE_NAMES", "READING_NAMES", "reading_names", "PlantError", "PlantFMU"]

FORCE_NAMES = vector(LEG_FORCE, 6)
#: the least accelerometers a plant has (an FMU without ``nSensors`` has this many)
MIN_SENSORS = 6


def reading_names(n_sensors: int) -> list[str]:
    """The ``n_sensors + 6`` channels of a reading (and of a SENSOR frame), in this order."""
    return vector(SENSOR_ACCEL, n_sensors) + vector(PLATFORM_ACCEL, 6)


#: the channels of a six-accelerometer plant's reading (the default ``nSensors``)
READING_NAMES = reading_names(MIN_SENSORS)


class PlantError(ValueError):
    """The plant FMU or its parameters cannot be used; ``option`` is the emulator option to blame
    (``--plant`` or ``--param``), the message says why in one line."""

    def __init__(self, option: str, message: str):
        super().__init__(" ".join(message.split()))     # one line, whatever the FMU logged
        self.option = option


class PlantFMU:
    """A plant FMU and its parameters; :meth:`start` instantiates a fresh plant for each session.

    The constructor checks the FMU and the parameters once (``validate``): it instantiates
    and initialises the plant with them and frees it again, so that a parameter the plant
    refuses fails here, with the plant's reason (:class:`PlantError`), not at the first session.
    """

    def __init__(self, fmu_path: str | Path, params: Mapping[str, float | Sequence[float]] | None = None,
                 tolerance: float | None = None, *, validate: bool = True):
        self.path = Path(fmu_path)
        self.params = start_values(params or {})
        self.tolerance = tolerance
        self.sample_period = 0.0
        self.start_time = 0.0
        self._instance: Instance | None = None
        #: the plant's accelerometers (its nSensors, known once it was initialised: validate(), start())
        self.n_sensors = MIN_SENSORS
        # preallocated buffers (numpy views on ctypes arrays): a sample costs three FMI calls, no allocation
        self._force = (ctypes.c_double * 6)()
        self._force_np = np.frombuffer(self._force, dtype=np.float64)
        self._n_force = ctypes.c_size_t(6)
        self._size_reading(MIN_SENSORS)
        self._step = ctypes.c_double(0.0)
        self._no_set_prior_state = ctypes.c_int(1)      # fmi2True: the step is accepted
        if validate:
            self.validate()

    @property
    def channels(self) -> int:
        """Channels of a reading: the plant's nSensors accelerometers, then platformAccel."""
        return self.n_sensors + 6

    def _size_reading(self, n_sensors: int) -> None:
        self.n_sensors = n_sensors
        self._reading = (ctypes.c_double * (n_sensors + 6))()
        self._reading_np = np.frombuffer(self._reading, dtype=np.float64)
        self._n_reading = ctypes.c_size_t(n_sensors + 6)

    # ---- instances -----------------------------------------------------------------

    def _open(self, start_time: float) -> Instance:
        """A new plant instance, initialised with the parameters at ``start_time``."""
        try:
            inst = Instance("rigPlant", self.path, start_time=start_time, tolerance=self.tolerance,
                            initialize=False)
        except FMUError as e:
            raise PlantError("--plant", str(e)) from None
        try:
            wrong = [f"no {n}" if not inst.has(n) else f"{n} is an {inst.vars[n].causality}"
                     for names, causality in ((FORCE_NAMES, "input"), (READING_NAMES, "output"))
                     for n in names if not inst.has(n) or inst.vars[n].causality != causality]
            if wrong:
                raise PlantError("--plant", self._interface_text(wrong))
            self._force_vr = inst.refs(FORCE_NAMES, "input")
            unknown = [n for n in self.params if n not in inst.vars or inst.vars[n].causality != "parameter"]
            if unknown:
                raise PlantError("--param", self._unknown_text(inst, unknown))
            try:
                inst.initialize(self.params)
            except FMUError as e:
                given = ", ".join(f"{n}={v:g}" for n, v in self.params.items())
                raise PlantError("--param", f"{self.path.name} refused its parameters ({given or 'none'}) "
                                 f"in initialisation: {e}") from None
            n_sensors = self._sensors_of(inst)
            wrong = [f"no {n}" if not inst.has(n) else f"{n} is an {inst.vars[n].causality}"
                     for n in reading_names(n_sensors) if not inst.has(n) or inst.vars[n].causality != "output"]
            if wrong:
                raise PlantError("--plant", self._interface_text(wrong, n_sensors))
            if n_sensors != self.n_sensors:
                self._size_reading(n_sensors)
            self._reading_vr = inst.refs(reading_names(n_sensors), "output")
        except BaseException:
            inst.close()
            raise
        return inst

    def _interface_text(self, wrong: list[str], n_sensors: int = MIN_SENSORS) -> str:
        return (f"{self.path.name} lacks the plant interface (inputs legForce[1..6], outputs "
                f"sensorAccel[1..{n_sensors}], platformAccel[1..6]): {', '.join(wrong[:6])}"
                f"{', ...' if len(wrong) > 6 else ''}")

    def _sensors_of(self, inst: Instance) -> int:
        """The initialised plant's nSensors (6 if it has no such parameter), checked: 6..MAX_SENSORS."""
        if not inst.has("nSensors"):
            return MIN_SENSORS
        v = inst.vars["nSensors"]
        n = inst.get_integers(["nSensors"])[0] if v.type in ("Integer", "Enumeration") else \
            inst.get_reals(["nSensors"])[0]
        if not (MIN_SENSORS <= n <= MAX_SENSORS and n == int(n)):
            raise PlantError("--param", f"{self.path.name}: nSensors = {n:g} is not a number of accelerometers "
                                        f"({MIN_SENSORS}..{MAX_SENSORS})")
        return int(n)

    def _unknown_text(self, inst: Instance, unknown: list[str]) -> str:
        hints = []
        for n in unknown:
            if f"{n}[1]" in inst.vars:
                size = sum(1 for v in inst.vars if v.startswith(f"{n}[") and "," not in v)
                hints.append(f"{n!r} is an array of {size}: give {n}=[a,b,...]")
            elif n in inst.vars:
                hints.append(f"{n!r} is not a parameter (its causality is {inst.vars[n].causality})")
            else:
                hints.append(f"no parameter {n!r}")
        return f"{self.path.name}: " + "; ".join(hints)

    def validate(self) -> None:
        """Instantiate and initialise the plant once with the parameters, then free it."""
        self._open(0.0).close()

    # ---- a session -----------------------------------------------------------------

    def start(self, sample_period: float, start_time: float = 0.0) -> np.ndarray:
        """Instantiate and initialise the plant at ``start_time`` (s) with zero leg forces.

        Returns the initial reading, shape (channels,): sensorAccel[1..nSensors] then platformAccel.
        Raises :class:`PlantError` if the plant cannot be started.
        """
        self.stop()
        self.sample_period, self.start_time = float(sample_period), float(start_time)
        self._step = ctypes.c_double(self.sample_period)
        self._instance = self._open(self.start_time)
        return self.reading()

    def reading(self, time_s: float | None = None) -> np.ndarray:
        """The reading's channels now, shape (channels,)."""
        inst = self._instance
        status = inst.get_real(inst.c, self._reading_vr, self._n_reading, self._reading)
        if status:
            inst.check(status, "fmi2GetReal", time_s)
        return self._reading_np.copy()

    def step(self, sample: int, force: np.ndarray) -> np.ndarray:
        """Hold ``force`` (N, shape (6,)) over sample ``sample``; the reading at its end, shape (channels,).

        Raises :class:`mvp.cosim.instance.FMUError` (with the plant's reason) if a call fails."""
        inst = self._instance
        self._force_np[:] = force
        t = self.start_time + sample * self.sample_period
        status = inst.set_real(inst.c, self._force_vr, self._n_force, self._force)
        if status:
            inst.check(status, "fmi2SetReal", t)
        status = inst.do_step(inst.c, ctypes.c_double(t), self._step, self._no_set_prior_state)
        if status:
            inst.check(status, "fmi2DoStep", t)
        return self.reading(t)

    def stop(self) -> None:
        """Terminate and free the current plant instance, if any (after an FMU error: free only)."""
        inst, self._instance = self._instance, None
        if inst is not None:
            inst.close()

    def close(self) -> None:
        """Free the plant, if a session left one."""
        self.stop()
