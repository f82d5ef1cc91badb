within MVP;
block SweepController "Closed-loop swept-sine controller of the 6-MVP: a logarithmic or linear sweep with a 6-DOF profile, one sample per clock tick"
  // What a rig's real-time controller runs for a swept sine, as one fixed-sample block with the
  // plant-facing interface of MVP.Controller (sensorAccel in, legForce out, enable, state):
  //  - the sweep's frequency from the tick count, f_k = startFreq exp(ln2 sweepRateOct/60 k T)
  //    (or startFreq + sweepRateHz k T), never by repeated multiplication (single precision
  //    would lose the rate), and a phase accumulator theta += 2 pi f_k T wrapped at 2 pi;
  //  - the drive Im{F e^(j theta)} = Re F sin(theta) + Im F cos(theta) per leg (the sine
  //    convention of MVP.Controller: A sin(theta + phi) <-> A e^(j phi));
  //  - the tracking filter: the 6-DOF acceleration reconstructed from the channels in use (least
  //    squares, as MVP.Controller) is fitted, over each block (whole periods of the drive, from a
  //    wrap of theta to the first wrap at least blockTime later), by Re sin(theta) + Im cos(theta)
  //    in least squares (SweepFunctions.fit). Over whole periods that is the demodulation by
  //    e^(-j theta) averaged; the 2x2 normal equations make it exact for a steady sine whatever
  //    fraction of a sample the block's end leaves, so the 2f image is nulled at every frequency;
  //  - per block, the drive of the next block at its centre frequency f:
  //      F(f) = H(f) A_target(f) + c,
  //    H = force per acceleration interpolated from a table (tableFreq, hinvRe, hinvIm: filled
  //    by the master from the pretest FRF or from the controller's model), A_target the
  //    profile (breakpoints, amplitude log-log, phase linear in log f); and the correction,
  //    from the block's error e = A_block - A_target(f_block),
  //      c <- c - g H(f_block) e,
  //    g = correctionGain with updateLaw = 1 (the model step: g = 1 removes the whole error
  //    the model sees), g = alpha with updateLaw = 0 (the proportional law alpha pinv(H) e of
  //    Rattlesnake-type controllers, alpha = 0.15);
  //  - warning and abort bands per DOF on the block's amplitude error (%) and phase error (deg,
  //    relative to Ax) while sweeping; beyond an abort band, the force limit or a non-finite
  //    phasor, the drive ramps to zero over rampTime at the frequency reached, then the state
  //    is the stop's (11 aborted, 6 force limit, 7 not finite);
  //  - ramps at both ends: the drive rises over initialRampTime at startFreq, is held there for
  //    settleTime (the correction works at startFreq), the sweep runs to stopFreq, the drive
  //    falls over rampTime at stopFreq; then state 4 (completed, no warning) or 5 (completed,
  //    with warnings). The master ends the run there.
  //  - enable < 0.5 (or NaN): the drive ramps to zero over rampTime and the sweep's clock
  //    stops (state 8, a hold); back at >= 0.5 the drive rises over initialRampTime and the
  //    sweep goes on from the frequency where it stopped.
  //
  // The GALEC rules (see MVP.Controller) are met by keeping the whole state machine in Reals
  // (flags 1.0 / 0.0 from SweepFunctions): no Real depends on an Integer or Boolean of the same
  // tick, and the Integer outputs are the last step, rounded from those Reals. The block
  // computes in single precision: the tick count is exact below 2^24 (1677 s at 0.1 ms; a sweep
  // may last 1500 s), the frequency is formed anew at every tick, the phase is wrapped at 2 pi.
  //
  // Stacking: see SweepFunctions. Timing: the first tick (at the start time, run by the FMU at
  // fmi2ExitInitializationMode) only configures (parameter checks, the sensor map, the drive at
  // startFreq); every later tick reads sensorAccel and writes legForce for the next sample.

  // ---- state codes (output `state`; the same codes as MVP.Controller's) -----------------
  constant Integer configured = 0 "configuration tick only (at the start time)";
  constant Integer ramping = 1 "raised-cosine ramp of the drive, up at the start or after a hold, down at the end or on a stop";
  constant Integer settling = 2 "drive held at startFreq for settleTime, the correction working, before the sweep";
  constant Integer sweeping = 3 "the sweep from startFreq to stopFreq";
  constant Integer completed = 4 "the sweep completed and the drive ramped to zero, no block beyond a warning band";
  constant Integer completedWithWarnings = 5 "the sweep completed and the drive ramped to zero, some blocks beyond a warning band";
  constant Integer stoppedForceLimit = 6 "the next drive would exceed forceLimit: ramped down to zero";
  constant Integer stoppedOther = 7 "a measured phasor was not finite: ramped down to zero";
  constant Integer disabled = 8 "input enable < 0.5: drive ramped to zero, the sweep held; not terminal";
  constant Integer aborted = 11 "a block beyond an abort band (abortReason, worstIndex say which): ramped down to zero";

  // ---- timing and the sweep -------------------------------------------------------
  parameter Real samplePeriod(unit = "s") = 1e-4 "sample period: every doStep advances whole samples";
  parameter Real startFreq(unit = "Hz") = 10 "the sweep's first frequency";
  parameter Real stopFreq(unit = "Hz") = 200 "the sweep's last frequency";
  parameter Real sweepRateOct = 2 "logarithmic sweep rate, octaves per minute (0: linear at sweepRateHz)";
  parameter Real sweepRateHz = 0 "linear sweep rate, Hz/s (with sweepRateOct = 0)";
  parameter Real initialRampTime(unit = "s") = 1.0 "raised-cosine ramp of the drive up at startFreq (and after a hold)";
  parameter Real settleTime(unit = "s") = 1.0 "drive held at startFreq before the sweep starts";
  parameter Real rampTime(unit = "s") = 0.5 "raised-cosine ramp of the drive down at the end, on a stop or a hold";
  parameter Real blockTime(unit = "s") = 0.05 "the tracking filter's block: whole periods of the drive lasting at least this";

  // ---- the profile ------------------------------------------------------------------
  parameter Integer nBreakpoints = 1 "breakpoints of the profile in use, 1..16";
  parameter Real bpFreq[16](each unit = "Hz") = {10, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0} "breakpoint frequencies, increasing";
  parameter Real bpAmp[96] = cat(1, fill(0.05, 6), zeros(90))
    "target amplitudes, k = (breakpoint - 1)*6 + DOF (m/s2 for x y z, rad/s2 for rx ry rz, peak)";
  parameter Real bpPhase[96](each unit = "deg") = zeros(96) "target sine phases relative to Ax, same stacking";

  // ---- H = force per acceleration, the table --------------------------------------------
  parameter Integer nTable = 2 "points of the table in use, 2..64";
  parameter Real tableFreq[64](each unit = "Hz") = cat(1, {1, 1000}, zeros(62)) "table frequencies, increasing";
  parameter Real hinvRe[2304] = zeros(2304) "Re H at the table's points, k = (point - 1)*36 + (leg - 1)*6 + DOF (N per m/s2 or rad/s2)";
  parameter Real hinvIm[2304] = zeros(2304) "Im H, same stacking";
  parameter Real ioDelay(unit = "s") = 0.0 "known transport delay of the loop from drive to measurement: H is rotated by e^(+j 2 pi f ioDelay)";

  // ---- the law and the bands ----------------------------------------------------------
  parameter Integer updateLaw = 1 "1: model step, c <- c - correctionGain H e per block; 0: proportional, c <- c - alpha H e";
  parameter Real correctionGain = 1.0 "gain of the model step, 0 < g <= 2";
  parameter Real alpha = 0.15 "gain of the proportional law, 0 < alpha <= 2";
  parameter Real warnAmpPct[6](each unit = "%") = fill(3.0, 6) "per DOF: a block's |amplitude error| beyond it counts a warning";
  parameter Real warnPhaseDeg[6](each unit = "deg") = fill(2.0, 6) "per DOF: a block's |phase error| beyond it counts a warning";
  parameter Real abortAmpPct[6](each unit = "%") = fill(20.0, 6) "per DOF: a block's |amplitude error| beyond it aborts the sweep";
  parameter Real abortPhaseDeg[6](each unit = "deg") = fill(15.0, 6) "per DOF: a block's |phase error| beyond it aborts the sweep";
  parameter Real forceLimit(unit = "N") = 50 "peak force per leg that the drive never exceeds";

  // ---- sensors (nSensors, sensorPosition, sensorDirection: from MVP.PlatformData) --------------
  parameter Real sensorEnabled[12] = fill(1.0, 12) "1: use channel k; 0: leave it out";
  parameter Real sensorWeight[12] = fill(1.0, 12) "relative weight of each channel in the least squares";
  extends PlatformData;

  // ---- inputs and outputs ---------------------------------------------------------------------
  input Real sensorAccel[12](each unit = "m/s2") "the accelerometer signals (channels beyond nSensors ignored)";
  input Real enable(start = 1.0) "run (>= 0.5, the default) or hold (< 0.5, or NaN): ramp the drive to zero and stop the sweep's clock";
  output Real legForce[6](each unit = "N", each start = 0) "actuator force of each leg, held over the next sample";
  output Integer state(start = configured) "state code: 0 configured, 1 ramping, 2 settling at startFreq, 3 sweeping, 4 completed, 5 completed with warnings, 6 stopped: force limit, 7 stopped: not finite, 8 disabled (held), 11 aborted";
  output Integer iteration(start = 0) "0 (the sweep has no iterations; the interface of MVP.Controller)";
  output Integer acquisitions(start = 0) "0 (the blocks are counted by blocks; the interface of MVP.Controller)";
  output Integer parameterProblem(start = 0) "0, or the code of the first invalid parameter (SweepFunctions.parameterProblem)";
  output Integer blocks(start = 0) "blocks of the tracking filter completed";
  output Integer warnings(start = 0) "evaluated blocks beyond a warning band while sweeping";
  output Integer abortReason(start = 0) "0, or why the drive stopped: 1 amplitude beyond its abort band, 2 phase beyond its abort band, 3 force limit, 4 a phasor not finite";
  output Integer worstIndex(start = 1) "the DOF (1..6) of abortReason 1 or 2, else of the last block's largest |amplitude error|";
  output Real sweepFreq(unit = "Hz", start = 0) "the drive's frequency at this tick";
  output Real sweepPhase(unit = "rad", start = 0) "the drive's phase theta at this tick, 0 .. 2 pi";
  output Real sweepBlock(start = 0) "the tracking filter's block this tick's sample is fitted in, 0 (the configuration tick's), 1, 2, ...: a Real, so that a master reads the sweep's clock with legForce in one fmi2GetReal";
  output Real blockJudged(start = 0) "1.0 at the last tick of a block evaluated against the bands (the drive fully up over the whole block, the sweep running), else 0.0";
  output Real blockFreq(unit = "Hz", start = 0) "centre frequency of the last evaluated block";
  output Real dofAccel[6](each start = 0) "6-DOF acceleration reconstructed from the sensors (m/s2, rad/s2)";
  output Real measAmp[6](each start = 0) "amplitudes of the last evaluated block";
  output Real measPhase[6](each unit = "deg", each start = 0) "relative phases of the last evaluated block";
  output Real ampErrPct[6](each unit = "%", each start = 0) "amplitude errors of the last evaluated block, signed";
  output Real phaseErrDeg[6](each unit = "deg", each start = 0) "phase errors of the last evaluated block, signed, wrapped to [-180, 180)";
  output Real maxAmpErrPct(unit = "%", start = 0) "largest |ampErrPct| of the last evaluated block (NaN if not finite)";
  output Real maxPhaseErrDeg(unit = "deg", start = 0) "largest |phaseErrDeg| of the last evaluated block (NaN if not finite)";
  output Real ampCiPct[6](each unit = "%", each start = 0) "0 (no noise check; the interface of MVP.Controller)";
  output Real phaseCiDeg[6](each unit = "deg", each start = 0) "0 (no noise check; the interface of MVP.Controller)";
  output Real sensorInUse[12](each start = 0) "1.0 for the channels the least squares uses";

protected
  discrete Real configuredFlag(start = 0) "0.0 at the configuration tick, 1.0 after";
  Real first "1.0 at the configuration tick";
  discrete Real sensorMap[6, 12](each start = 0) "(S'WS)^-1 S'W of the channels in use";
  discrete Real lawGain(start = 0) "g of the law in use";
  discrete Real totalTicks(start = 0) "ticks the sweep lasts";
  discrete Real upTicks(start = 1) "ticks of the ramp up";
  discrete Real downStep(start = 0) "ramp count per tick going down";
  discrete Real settleTicks(start = 0);
  Real enabledNow;
  Real goal "1.0: the drive should be up";
  discrete Real rampCount(start = 0) "the ramp's progress in ticks of the ramp up, 0 (drive off) .. upTicks (drive up): whole numbers going up, so the sweep starts at an exact tick";
  Real progress "the ramp's progress, 0 .. 1";
  Real rampFactor;
  discrete Real settled(start = 0) "ticks held at full drive before the sweep";
  Real advancing "1.0: the sweep's clock advances at this tick";
  discrete Real sweepTick(start = 0) "ticks of the sweep done";
  Real dtheta;
  discrete Real wrap(start = 0) "1.0: a period of the drive ends at this tick";
  discrete Real blockEnd(start = 0) "1.0: a block ends at this tick (a period's end, the block at least blockTime long)";
  discrete Real blockTicks(start = 0) "ticks of the block so far, this one included";
  discrete Real minBlockTicks(start = 1);
  discrete Real theta(start = 0);
  Real s;
  Real c;
  Real fresh "1.0 at the first tick of a block";
  discrete Real blockStart(start = 0) "frequency at the block's first tick";
  discrete Real blockFull(start = 0) "1.0 while every tick of the block had the drive fully up and no stop";
  discrete Real sss(start = 0);
  discrete Real scc(start = 0);
  discrete Real ssc(start = 0);
  discrete Real sas[6](each start = 0);
  discrete Real sac[6](each start = 0);
  Real fitRe[6];
  Real fitIm[6];
  Real fBlock "centre frequency of the block ending now";
  Real fNext "centre frequency of the next block";
  Real targetRe[6];
  Real targetIm[6];
  Real targetAmp[6];
  Real targetPhase[6];
  Real newAmpErr[6];
  Real newPhaseErr[6];
  Real evaluate "1.0: the block ending now is evaluated (full drive, no stop)";
  Real guard "1.0: ... and the sweep is running, so the bands apply";
  Real finiteBlock;
  Real ampBeyondWarn;
  Real phaseBeyondWarn;
  Real ampBeyondAbort;
  Real phaseBeyondAbort;
  discrete Real corrRe[6](each start = 0) "the correction c of the drive (N)";
  discrete Real corrIm[6](each start = 0);
  Real candRe[6] "the next block's drive";
  Real candIm[6];
  Real overLimit;
  discrete Real driveRe[6](each start = 0) "F of the block being driven";
  discrete Real driveIm[6](each start = 0);
  discrete Real stopCode(start = 0) "0, or the state to end in once the drive is down";
  discrete Real reasonCode(start = 0);
  discrete Real worstCode(start = 1);
  discrete Real warnCount(start = 0);
  discrete Real blockCount(start = 0);
  discrete Real freq(start = 0);
  Real stateCode;

equation
  when sample(0, samplePeriod) then
    // ---- configuration (first tick) --------------------------------------------------------
    configuredFlag = 1.0;
    first = 1.0 - pre(configuredFlag);
    parameterProblem = if pre(configuredFlag) < 0.5 then SweepFunctions.parameterProblem(samplePeriod, startFreq,
      stopFreq, sweepRateOct, sweepRateHz, initialRampTime, rampTime, settleTime, blockTime, nBreakpoints, bpFreq, bpAmp,
      bpPhase, nTable, tableFreq, hinvRe, hinvIm, warnAmpPct, warnPhaseDeg, abortAmpPct, abortPhaseDeg, updateLaw,
      correctionGain, alpha, forceLimit, ioDelay, nSensors, sensorEnabled, sensorWeight,
      ControlFunctions.normalCondition(Functions.sensorMatrix(sensorPosition, sensorDirection),
        ControlFunctions.initialChannels(nSensors, sensorEnabled) .* sensorWeight))
      else pre(parameterProblem);
    sensorInUse = if first > 0.5 then ControlFunctions.initialChannels(nSensors, sensorEnabled) else pre(sensorInUse);
    sensorMap = if first > 0.5 then ControlFunctions.leastSquaresMap(Functions.sensorMatrix(sensorPosition,
      sensorDirection), ControlFunctions.initialChannels(nSensors, sensorEnabled) .* sensorWeight)
      else pre(sensorMap);
    lawGain = if first > 0.5 then SweepFunctions.lawWeight(updateLaw)*correctionGain
      + (1.0 - SweepFunctions.lawWeight(updateLaw))*alpha else pre(lawGain);
    totalTicks = if first > 0.5 then SweepFunctions.sweepTicks(startFreq, stopFreq, sweepRateOct, sweepRateHz,
      samplePeriod) else pre(totalTicks);
    upTicks = if first > 0.5 then max(1.0, floor(initialRampTime/samplePeriod + 0.5)) else pre(upTicks);
    downStep = if first > 0.5 then upTicks/max(1.0, floor(rampTime/samplePeriod + 0.5)) else pre(downStep);
    settleTicks = if first > 0.5 then floor(settleTime/samplePeriod + 0.5) else pre(settleTicks);
    minBlockTicks = if first > 0.5 then max(1.0, floor(blockTime/samplePeriod + 0.5)) else pre(minBlockTicks);

    // ---- the drive's level: up while enabled and not stopping ------------------------------------
    enabledNow = SweepFunctions.enabledValue(enable);
    goal = (1.0 - first)*enabledNow*(1.0 - SweepFunctions.flag(pre(stopCode)));
    rampCount = if goal > 0.5 then min(upTicks, pre(rampCount) + 1.0) else max(0.0, pre(rampCount) - downStep);
    progress = rampCount/upTicks;
    rampFactor = SweepFunctions.raisedCosine(progress);
    settled = if goal > 0.5 and pre(rampCount) >= upTicks then min(settleTicks, pre(settled) + 1.0) else pre(settled);

    // ---- the sweep's clock, frequency and phase ------------------------------------------------
    advancing = if goal > 0.5 and pre(rampCount) >= upTicks and pre(settled) >= settleTicks then 1.0 else 0.0;
    sweepTick = min(totalTicks, pre(sweepTick) + advancing);
    freq = if first > 0.5 then startFreq else SweepFunctions.frequency(sweepTick, startFreq, stopFreq, sweepRateOct,
      sweepRateHz, samplePeriod);
    dtheta = if first > 0.5 then 0.0 else SweepFunctions.twoPi*freq*samplePeriod;
    wrap = SweepFunctions.wrapFlag(pre(theta), dtheta);
    theta = pre(theta) + dtheta - SweepFunctions.twoPi*wrap;
    s = sin(theta);
    c = cos(theta);
    sweepFreq = freq;
    sweepPhase = theta;

    // ---- the tracking fit over the block (a period of the drive) ----------------------------------
    dofAccel = SweepFunctions.dofAcceleration(sensorMap, sensorAccel, sensorInUse);
    fresh = if first > 0.5 or pre(blockEnd) > 0.5 then 1.0 else 0.0;
    blockTicks = (1.0 - fresh)*pre(blockTicks) + 1.0;
    blockEnd = if wrap > 0.5 and blockTicks >= minBlockTicks then 1.0 else 0.0;
    blockStart = if fresh > 0.5 then freq else pre(blockStart);
    blockFull = (if fresh > 0.5 then 1.0 else pre(blockFull))*(if rampCount >= upTicks and pre(rampCount) >= upTicks
      then 1.0 else 0.0)*(1.0 - SweepFunctions.flag(pre(stopCode)));
    sss = (1.0 - fresh)*pre(sss) + s*s;
    scc = (1.0 - fresh)*pre(scc) + c*c;
    ssc = (1.0 - fresh)*pre(ssc) + s*c;
    sas = (1.0 - fresh)*pre(sas) + dofAccel*s;
    sac = (1.0 - fresh)*pre(sac) + dofAccel*c;
    fitRe = if blockEnd > 0.5 then SweepFunctions.fit(sss, scc, ssc, sas, sac, 1) else zeros(6);
    fitIm = if blockEnd > 0.5 then SweepFunctions.fit(sss, scc, ssc, sas, sac, 2) else zeros(6);
    fBlock = 0.5*(blockStart + freq);
    fNext = min(stopFreq, max(startFreq, freq + 0.5*(freq - blockStart)));
    targetRe = SweepFunctions.profile(fBlock, nBreakpoints, bpFreq, bpAmp, bpPhase, 1);
    targetIm = SweepFunctions.profile(fBlock, nBreakpoints, bpFreq, bpAmp, bpPhase, 2);
    targetAmp = SweepFunctions.profile(fBlock, nBreakpoints, bpFreq, bpAmp, bpPhase, 3);
    targetPhase = SweepFunctions.profile(fBlock, nBreakpoints, bpFreq, bpAmp, bpPhase, 4);
    newAmpErr = SweepFunctions.errors(fitRe, fitIm, targetAmp, targetPhase, 1);
    newPhaseErr = SweepFunctions.errors(fitRe, fitIm, targetAmp, targetPhase, 2);

    // ---- the block's evaluation: bands, the correction, the next drive -------------------------
    evaluate = blockEnd*blockFull;
    guard = evaluate*(if pre(settled) >= settleTicks and sweepTick > 0.0 then 1.0 else 0.0);
    finiteBlock = if abs(SweepFunctions.maxAbs(fitRe) + SweepFunctions.maxAbs(fitIm)) < 1e30 then 1.0 else 0.0;
    ampBeyondWarn = SweepFunctions.beyond(newAmpErr, warnAmpPct);
    phaseBeyondWarn = SweepFunctions.beyond(newPhaseErr, warnPhaseDeg);
    ampBeyondAbort = SweepFunctions.beyond(newAmpErr, abortAmpPct);
    phaseBeyondAbort = SweepFunctions.beyond(newPhaseErr, abortPhaseDeg);
    corrRe = if first > 0.5 then zeros(6) else SweepFunctions.correction(fBlock, nTable, tableFreq, hinvRe, hinvIm,
      ioDelay, fitRe - targetRe, fitIm - targetIm, lawGain, evaluate*finiteBlock, pre(corrRe), pre(corrIm), 1);
    corrIm = if first > 0.5 then zeros(6) else SweepFunctions.correction(fBlock, nTable, tableFreq, hinvRe, hinvIm,
      ioDelay, fitRe - targetRe, fitIm - targetIm, lawGain, evaluate*finiteBlock, pre(corrRe), pre(corrIm), 2);
    candRe = SweepFunctions.drive(if first > 0.5 then startFreq else fNext, nTable, tableFreq, hinvRe, hinvIm, ioDelay,
      nBreakpoints, bpFreq, bpAmp, bpPhase, corrRe, corrIm, 1);
    candIm = SweepFunctions.drive(if first > 0.5 then startFreq else fNext, nTable, tableFreq, hinvRe, hinvIm, ioDelay,
      nBreakpoints, bpFreq, bpAmp, bpPhase, corrRe, corrIm, 2);
    overLimit = if SweepFunctions.peak(candRe, candIm) >= forceLimit then 1.0 else 0.0;
    driveRe = if first > 0.5 or blockEnd > 0.5 and overLimit < 0.5 and pre(stopCode) < 0.5 then candRe else pre(driveRe);
    driveIm = if first > 0.5 or blockEnd > 0.5 and overLimit < 0.5 and pre(stopCode) < 0.5 then candIm else pre(driveIm);
    legForce = rampFactor*(pre(driveRe)*s + pre(driveIm)*c);

    // ---- stops, counters, outputs ------------------------------------------------------------------
    stopCode = if pre(stopCode) > 0.5 or first > 0.5 then pre(stopCode)
      elseif evaluate > 0.5 and finiteBlock < 0.5 then stoppedOther
      elseif guard > 0.5 and ampBeyondAbort + phaseBeyondAbort > 0.5 then aborted
      elseif blockEnd > 0.5 and overLimit > 0.5 then stoppedForceLimit
      elseif sweepTick >= totalTicks then (if pre(warnCount) > 0.5 then completedWithWarnings else completed)
      else 0.0;
    reasonCode = if pre(stopCode) > 0.5 or first > 0.5 then pre(reasonCode)
      elseif evaluate > 0.5 and finiteBlock < 0.5 then 4.0
      elseif guard > 0.5 and ampBeyondAbort > 0.5 then 1.0
      elseif guard > 0.5 and phaseBeyondAbort > 0.5 then 2.0
      elseif blockEnd > 0.5 and overLimit > 0.5 then 3.0
      else 0.0;
    worstCode = if pre(stopCode) > 0.5 or first > 0.5 then pre(worstCode)
      elseif guard > 0.5 and ampBeyondAbort > 0.5 then ampBeyondAbort
      elseif guard > 0.5 and phaseBeyondAbort > 0.5 then phaseBeyondAbort
      elseif evaluate > 0.5 then SweepFunctions.largest(newAmpErr)
      else pre(worstCode);
    warnCount = pre(warnCount) + (if guard > 0.5 and ampBeyondWarn + phaseBeyondWarn > 0.5 then 1.0 else 0.0);
    blockCount = pre(blockCount) + blockEnd;
    sweepBlock = pre(blockCount);
    blockJudged = guard;
    blockFreq = if evaluate > 0.5 then fBlock else pre(blockFreq);
    measAmp = if evaluate > 0.5 then SweepFunctions.magnitudes(fitRe, fitIm) else pre(measAmp);
    measPhase = if evaluate > 0.5 then SweepFunctions.errors(fitRe, fitIm, targetAmp, targetPhase, 3) else pre(measPhase);
    ampErrPct = if evaluate > 0.5 then newAmpErr else pre(ampErrPct);
    phaseErrDeg = if evaluate > 0.5 then newPhaseErr else pre(phaseErrDeg);
    maxAmpErrPct = if evaluate > 0.5 then SweepFunctions.maxAbs(newAmpErr) else pre(maxAmpErrPct);
    maxPhaseErrDeg = if evaluate > 0.5 then SweepFunctions.maxAbs(newPhaseErr) else pre(maxPhaseErrDeg);
    ampCiPct = zeros(6);
    phaseCiDeg = zeros(6);
    stateCode = if first > 0.5 then configured
      elseif stopCode > 0.5 and rampCount <= 0.0 then stopCode
      elseif stopCode > 0.5 then ramping
      elseif enabledNow < 0.5 then disabled
      elseif rampCount < upTicks then ramping
      elseif settled < settleTicks then settling
      else sweeping;
    state = SweepFunctions.toInteger(stateCode);
    iteration = 0;
    acquisitions = 0;
    blocks = SweepFunctions.toInteger(blockCount);
    warnings = SweepFunctions.toInteger(warnCount);
    abortReason = SweepFunctions.toInteger(reasonCode);
    worstIndex = SweepFunctions.toInteger(worstCode);
  end when;
  annotation(Documentation(info = "<html>
<p>The closed-loop swept-sine controller of the 6-MVP as one fixed-sample block with the plant-facing
interface of <b>Controller</b>: it ramps the drive up at startFreq, holds it there for settleTime,
sweeps logarithmically (sweepRateOct, oct/min) or linearly (sweepRateHz, Hz/s) to stopFreq and ramps
the drive down. Each tick forms the frequency from the tick count and accumulates the phase; each
block (whole periods lasting at least blockTime) fits the 6-DOF acceleration by Re sin + Im cos in
least squares (the tracking filter), compares it with the profile (breakpoints, amplitude log-log,
phase linear in log frequency) and forms the next block's drive F = H(f) A_target(f) + c, with H
interpolated from a table the master fills (the pretest FRF's inverse, or the controller's model)
and the correction c updated by c - g H e (updateLaw 1: g = correctionGain; 0: g = alpha). Blocks
beyond a DOF's warning band count warnings, beyond its abort band the sweep aborts (ramp down,
state 11). Exported through Rumoca's GALEC C target (single precision) as fmus/SweepController.fmu;
the comments at the top of SweepController.mo and python/mvp/cosim/SWEPT_SINE.md describe it in full.</p>
<h4>Interface</h4>
<table border=1 cellpadding=3>
<tr><th>variable</th><th>causality</th><th>unit</th><th>meaning</th></tr>
<tr><td>sensorAccel[12]</td><td>input</td><td>m/s2</td><td>the accelerometer signals, channels 1..nSensors</td></tr>
<tr><td>enable</td><td>input</td><td>1</td><td>&ge; 0.5 (start 1): run; &lt; 0.5 or NaN: ramp the drive to zero and hold the sweep (state 8)</td></tr>
<tr><td>legForce[6]</td><td>output</td><td>N</td><td>actuator force of each leg, held over the next sample</td></tr>
<tr><td>state</td><td>output</td><td>code</td><td>0 configured, 1 ramping, 2 settling at startFreq, 3 sweeping, 4 completed, 5 completed with warnings, 6 stopped: force limit, 7 stopped: not finite, 8 disabled, 11 aborted</td></tr>
<tr><td>iteration, acquisitions</td><td>output</td><td>count</td><td>0 (the interface of Controller)</td></tr>
<tr><td>parameterProblem</td><td>output</td><td>code</td><td>0, or the first invalid parameter (SweepFunctions.parameterProblem)</td></tr>
<tr><td>blocks, warnings</td><td>output</td><td>count</td><td>blocks completed; blocks beyond a warning band while sweeping</td></tr>
<tr><td>abortReason, worstIndex</td><td>output</td><td>code</td><td>why the drive stopped (1 amplitude, 2 phase, 3 force limit, 4 not finite) and the DOF</td></tr>
<tr><td>sweepFreq, sweepPhase</td><td>output</td><td>Hz, rad</td><td>the drive's frequency and phase at this tick</td></tr>
<tr><td>sweepBlock, blockJudged</td><td>output</td><td>count, 1</td><td>the block this tick's sample is fitted in (from 0); 1.0 at the last tick of a block judged against the bands (the master logs these four with legForce and analyses the blocks the FMU judged)</td></tr>
<tr><td>blockFreq</td><td>output</td><td>Hz</td><td>centre frequency of the last evaluated block</td></tr>
<tr><td>dofAccel[6]</td><td>output</td><td>m/s2, rad/s2</td><td>the reconstructed 6-DOF acceleration</td></tr>
<tr><td>measAmp[6], measPhase[6], ampErrPct[6], phaseErrDeg[6], maxAmpErrPct, maxPhaseErrDeg</td><td>output</td><td>-, deg, %</td><td>the last evaluated block: amplitudes, relative phases, errors and their largest magnitudes</td></tr>
<tr><td>ampCiPct[6], phaseCiDeg[6], sensorInUse[12]</td><td>output</td><td>%, deg, 1</td><td>0 (no noise check) and the channels in use (the interface of Controller)</td></tr>
</table>
</html>"));
end SweepController;
