"""The rig side of the hardware adapter: starting the rig emulator, its settings and faults.

The HardwareAdapter FMU (``fmus/HardwareAdapter.fmu``, C sources in
``fmus/adapter/``) has the plant FMU's interface, but its ``doStep`` sends the
leg forces to a rig over UDP and returns the samples the rig measured. The
wire protocol is ``fmus/adapter/PROTOCOL.md``; its one codec is the C one
(``fmus/adapter/frame.c``). The rig emulator is the C program
``fmus/build/mvp-rig-emulator`` (``fmus/rig/rig_emulator.c``: a plant FMU behind
the protocol, lockstep and real time, watchdog, seeded fault injection). This
package holds:

- :mod:`mvp.rig.process`: :func:`start_emulator` (``python -m mvp.rig`` as a
  subprocess) and :func:`emulator_for` (the master's hook for ``PLANT=rig``);
- :mod:`mvp.rig.__main__`: ``python -m mvp rig``, which checks the options and
  the plant's interface, binds the socket and execs the C emulator;
- :mod:`mvp.rig.plant`: the plant FMU's interface as its model description
  states it (names, value references, the parameters it has);
- :mod:`mvp.rig.faults`: :class:`Faults`, the injected faults' settings
  (latency, jitter, loss, duplication, reordering, corruption, seed);
- :mod:`mvp.rig.adapter_interface`: the HardwareAdapter FMU's variables, as
  data (the exporter writes the FMU from them);
- :mod:`mvp.rig.settings`: a scenario's ``[rig]`` keys and defaults (no imports);
- :mod:`mvp.rig.errors`: :class:`RigError`, what :func:`start_emulator` raises
  when the emulator refuses its options (its own one-line reason).

The emulator stops by itself (ramping the drive down, saying FAREWELL and
writing its counters) on SIGTERM, SIGINT or SIGHUP, and when the process that
started it is gone (even killed by SIGKILL): it watches its parent.

Use from a master::

    from mvp.rig import start_emulator, Faults

    with start_emulator("fmus/build/SimplifiedPlant.fmu", {"payloadMass": 10.0},
                        mode="lockstep", sample_period=1e-4) as rig:
        start_values = rig.adapter_parameters()   # rigAddress, rigPort, mode, samplePeriod, nSensors
        ...  # instantiate fmus/build/HardwareAdapter.fmu with them, step it as the plant
        print(rig.stats())                        # the rig's counters (also after the block)

or, for a scenario, ``with emulator_for(scenario) as start_values: ...``, which
reads the scenario's optional ``[rig]`` table (:data:`RIG_SETTINGS_DEFAULTS`:
plant, mode, faults, real-time factor, command lead) and prints a summary of
the rig's counters at the end.

Rules that keep a lockstep run bit-identical to stepping the plant directly:
the plant's physical parameters (``payloadMass``, ...) go to the emulator, not
to the adapter (on a real rig they are the hardware); communication points are
``t0 + k*h`` with ``h`` a whole multiple of ``samplePeriod`` (the emulator
steps its plant at ``j*Ts`` from 0).

Real-time mode (``mode="realtime"``): the rig keeps its own clock, scaled by
``realtime_factor``; the adapter stamps its commands ``commandLeadSamples``
ahead (:func:`realtime_lead_samples` covers the round trip), which is a loop
delay of that many samples for whatever controller closes the loop.

The adapter's counters are FMU outputs (Integer): ``framesSent``,
``framesReceived``, ``framesLost``, ``framesLate``, ``framesDuplicated``,
``framesReordered``, ``framesRejected``, ``samplesMissed``,
``retransmissions``, ``forceLimitHits``, ``rigStatus``; its parameters are
listed in :data:`ADAPTER_PARAMETERS`.
"""
# The names below are loaded on first use (PEP 562), so that importing a light
# submodule (mvp.rig.settings from the scenario loader, mvp.rig.adapter_interface
# from the exporter) does not load the process machinery with it.
_EXPORTS = {
    "ADAPTER_PARAMETERS": "mvp.rig.adapter_interface",
    "Faults": "mvp.rig.faults",
    "RIG_SETTINGS_DEFAULTS": "mvp.rig.settings",
    "RigError": "mvp.rig.errors",
    "RigProcess": "mvp.rig.process",
    "emulator_for": "mvp.rig.process",
    "realtime_lead_samples": "mvp.rig.process",
    "rig_settings": "mvp.rig.settings",
    "start_emulator": "mvp.rig.process",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mvp.rig' has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
