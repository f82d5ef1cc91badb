"""The rig side of the hardware adapter: the MVP6 protocol and the rig emulator.

The HardwareAdapter FMU (``fmus/HardwareAdapter.fmu``, C sources in
``fmus/adapter/``) has the plant FMU's interface, but its ``doStep`` sends the
leg forces to a rig over UDP and returns the samples the rig measured. The
wire protocol is ``fmus/adapter/PROTOCOL.md``. This package holds:

- :mod:`mvp.rig.protocol`: frame encode/decode (the C codec's twin);
- :mod:`mvp.rig.emulator`: the rig emulator, a plant FMU run through fmpy
  behind the protocol, in lockstep or real-time mode, with a watchdog;
- :mod:`mvp.rig.faults`: seeded latency, jitter, loss, duplication,
  reordering and corruption on the emulator's socket;
- :mod:`mvp.rig.plant`: the plant FMU stepped one sample at a time;
- :mod:`mvp.rig.process`: :func:`start_emulator` (``python -m mvp.rig`` as a
  subprocess) and :func:`emulator_for` (the master's hook for ``PLANT=rig``).

Use from a master::

    from mvp.rig import start_emulator, Faults

    with start_emulator("fmus/build/SimplifiedPlant.fmu", {"payloadMass": 10.0},
                        mode="lockstep", sample_period=1e-4) as rig:
        start_values = rig.adapter_parameters()   # rigAddress, rigPort, mode, samplePeriod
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
from .faults import Faults
from .process import (ADAPTER_PARAMETERS, RIG_SETTINGS_DEFAULTS, RigProcess, emulator_for, realtime_lead_samples,
                      rig_settings, start_emulator)

__all__ = ["ADAPTER_PARAMETERS", "Faults", "RIG_SETTINGS_DEFAULTS", "RigProcess", "emulator_for",
           "realtime_lead_samples", "rig_settings", "start_emulator"]
