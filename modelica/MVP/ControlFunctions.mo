within MVP;
package ControlFunctions "Functions of the iterative frequency-response controller (MVP.Controller)"
  // Stacking convention used throughout: up to 8 lines, 6 components per line,
  // element k = (line - 1)*6 + c of a 48-vector, c a DOF (x y z rx ry rz) for
  // accelerations or a leg (1..6) for forces. A 48x6 "line matrix" stacks one
  // 6x6 block per line: rows (line - 1)*6 + 1 .. line*6.
  //
  // Every function here is written for Rumoca's GALEC (embedded C) target,
  // which generates single-precision C: array subscripts are loop iterators
  // (or expressions of them), Real literals are written as Reals (0.0, not 0),
  // and calls to other functions are qualified.

  // ---- parameter checks (called once, at the configuration tick) -------------

  // Codes of parameterProblem. The description of each constant starts with the
  // parameter's name: the FMU's runtime logs it when fmi2ExitInitializationMode
  // fails (python/mvp/fmu/controller_export.py copies these lines into the FMU).
  constant Integer problemSamplePeriod = 1 "samplePeriod: must be > 0 s and < 1 s";
  constant Integer problemNLines = 2 "nLines: must be 1..8";
  constant Integer problemLineFreq = 3 "lineFreq: every active line must be finite, above 0 Hz, below the Nyquist frequency 0.5/samplePeriod, and distinct";
  constant Integer problemWindowTime = 4 "windowTime: must be a whole number of samples and of periods of every active line";
  constant Integer problemTargetAmp = 5 "targetAmp: must be finite and >= 0, and targetAmp[1] (Ax at line 1, the phase reference) > 0";
  constant Integer problemTargetPhase = 6 "targetPhase: must be finite";
  constant Integer problemSensorLayout = 7 "sensorPosition, sensorDirection: the channels in use (1..nSensors with sensorEnabled 1) must determine the six DOF (finite, condition number of the weighted S'S below 1e7)";
  constant Integer problemGain = 8 "gain: must be > 0 and <= 2";
  constant Integer problemLineGain = 9 "lineGain: must be 0..2";
  constant Integer problemSettleTime = 10 "settleTime: must be > 0 s (the drive settles before every window)";
  constant Integer problemRampTime = 11 "rampTime: must be at least one samplePeriod";
  constant Integer problemInitialRampTime = 12 "initialRampTime: must be at least one samplePeriod";
  constant Integer problemMaxIterations = 13 "maxIterations: must be >= 0";
  constant Integer problemAmpTolPct = 14 "ampTolPct: must be >= 0";
  constant Integer problemPhaseTolDeg = 15 "phaseTolDeg: must be >= 0";
  constant Integer problemForceLimit = 16 "forceLimit: must be > 0 N and above the peak leg force of F_0 = H A";
  constant Integer problemPayloadMass = 17 "payloadMass: must be >= 0 kg";
  constant Integer problemPayloadInertia = 18 "payloadInertia: must be >= 0 kg.m2";
  constant Integer problemPayloadComHeight = 19 "payloadComHeight: must be finite";
  constant Integer problemMassScale = 20 "massScale: must be > 0";
  constant Integer problemInertiaScale = 21 "inertiaScale: must be > 0";
  constant Integer problemLegStiffness = 22 "legStiffness: must be > 0 N/m";
  constant Integer problemLegDamping = 23 "legDamping: must be >= 0 N.s/m";
  constant Integer problemModelUpdate = 24 "modelUpdate: must be 0 (the paper's law) or 1 (secant update)";
  constant Integer problemSecantMinStep = 25 "secantMinStep: must be finite and >= 0";
  constant Integer problemIoDelay = 26 "ioDelay: must be >= 0 s and below settleTime (a longer delay would measure the previous drive level)";
  constant Integer problemNoiseWindows = 27 "noiseWindows: must be 0..1000";
  constant Integer identificationNoiseWindows = 4 "noise-check windows the identification measures at least (its SNR needs the floor)";
  constant Integer problemIdentification = 28 "identification: must be 0 (the model's H) or 1 (identify H at the lines before F_0)";
  constant Integer problemIdentLevel = 29 "identLevel: must be > 0 and <= 2, and the identification patterns must stay below forceLimit";
  constant Integer problemIdentMinSnr = 30 "identMinSnr: must be finite and >= 0";
  constant Integer problemIdentMaxCond = 31 "identMaxCond: must be >= 1";
  constant Integer problemWarnErrPct = 32 "warnErrPct: must be > 0 %";
  constant Integer problemAbortErrPct = 33 "abortErrPct: must be >= warnErrPct";
  constant Integer problemGrowthTolPct = 34 "growthTolPct: must be finite and >= 0 %";
  constant Integer problemStallIterations = 35 "stallIterations: must be >= 1";
  constant Integer problemWindowMaxFactor = 36 "windowMaxFactor: must be 1..64 (the longest window, in windowTime)";
  constant Integer problemNSensors = 37 "nSensors: must be 6..12";
  constant Integer problemSensorEnabled = 38 "sensorEnabled: every element must be 0 or 1, and at least six channels in use";
  constant Integer problemSensorWeight = 39 "sensorWeight: every element must be finite and > 0";
  constant Integer problemSensorRange = 40 "sensorRange: must be > 0 m/s2 (a channel reading beyond it is saturated)";
  constant Integer problemResidualLimit = 41 "residualLimit: must be finite and >= 0";
  constant Integer problemSensorTolPct = 42 "sensorTolPct: must be finite and >= 0 %";
  constant Integer problemSensorAction = 43 "sensorAction: must be 0 (warn) or 1 (warn and exclude the channel)";
  constant Integer problemAcquisition = 44 "acquisitionDelaySamples, acquisitionCutoff, acquisitionFilterOrder: the delay must be 0..1000 samples, the cutoff 0 (no filter) or above every active line, the order 0..8";

  record TimingSettings "The controller's timing parameters (s), as parameterProblem checks them"
    Real samplePeriod;
    Real windowTime;
    Real settleTime;
    Real rampTime;
    Real initialRampTime;
    annotation(Documentation(info = "<html><p>The controller's timing parameters, in s, as <b>parameterProblem</b> receives them: the sample period, the measurement window, the settling time and the two ramps. MVP.Controller builds the record from its parameters of the same names.</p></html>"));
  end TimingSettings;

  record IterationSettings "The iteration's parameters"
    Real gain;
    Integer maxIterations;
    Real ampTolPct;
    Real phaseTolDeg;
    Real forceLimit(unit = "N");
    Integer modelUpdate;
    Real secantMinStep;
    Real ioDelay(unit = "s");
    annotation(Documentation(info = "<html><p>The iteration's parameters as <b>parameterProblem</b> receives them: the gain of eq. (12), the iteration count and early-stop tolerances, the force limit, the update law, the secant's smallest step and the known loop delay.</p></html>"));
  end IterationSettings;

  record CheckSettings "The noise check's, the identification's and the guards' parameters"
    Integer noiseWindows;
    Integer identification;
    Real identLevel;
    Real identMinSnr;
    Real identMaxCond;
    Real warnErrPct;
    Real abortErrPct;
    Real growthTolPct;
    Integer stallIterations;
    Integer windowMaxFactor;
    annotation(Documentation(info = "<html><p>The noise check's, the identification's and the guards' parameters as <b>parameterProblem</b> receives them: the drive-off windows, the identification's level and limits on its signal-to-noise ratio and conditioning, the warning and abort limits, the growth tolerance, the stall count and the longest window.</p></html>"));
  end CheckSettings;

  record SensorSettings "The accelerometers' scalar parameters"
    Integer nSensors;
    Real sensorRange;
    Real residualLimit;
    Real sensorTolPct;
    Integer sensorAction;
    annotation(Documentation(info = "<html><p>The accelerometers' scalar parameters as <b>parameterProblem</b> receives them: the channels in use, the saturation range, and the consistency check's limits and action.</p></html>"));
  end SensorSettings;

  function parameterProblem "First invalid controller parameter: 0 if none, else one of the problem* codes"
    // The scalar parameters come grouped by kind in records (MVP.Controller builds them in the
    // call), the arrays as they are.
    input TimingSettings timing;
    input Integer nLines;
    input Real lineFreq[8];
    input Real targetAmp[48];
    input Real targetPhase[48];
    input Real lineGain[8];
    input IterationSettings iteration;
    input CheckSettings checks;
    input SensorSettings sensors;
    input Real sensorEnabled[12];
    input Real sensorWeight[12];
    input Real modelParameters[9] "payloadMass, payloadInertia[1..3], payloadComHeight, massScale, inertiaScale, legStiffness, legDamping";
    input Real sensorCond "condition number of the weighted S'S of the channels in use (see normalCondition)";
    input Real initialPeakForce(unit = "N") "peak leg force of F_0 (see initialPeakForce)";
    input Real identPeakForce(unit = "N") "peak leg force of the identification patterns (see identificationPeakForce)";
    output Integer code;
  protected
    Real samples;
    Real periods;
    Boolean bad;
    Real kappa;
    Real highest "highest active line frequency";
  algorithm
    code := 0;
    bad := false;
    samples := 0.0;
    periods := 0.0;
    kappa := 0.0;
    highest := 0.0;
    if not (timing.samplePeriod > 0.0 and timing.samplePeriod < 1.0) then
      code := ControlFunctions.problemSamplePeriod;
    elseif nLines < 1 or nLines > 8 then
      code := ControlFunctions.problemNLines;
    else
      for i in 1:8 loop
        if i <= nLines then
          if not (lineFreq[i] > 0.0 and lineFreq[i] < 0.5/timing.samplePeriod) then
            bad := true;
          end if;
          for j in 1:8 loop
            if j < i and abs(lineFreq[j] - lineFreq[i]) < 1.0e-6*lineFreq[i] then
              bad := true;
            end if;
          end for;
        end if;
      end for;
      if bad then
        code := ControlFunctions.problemLineFreq;
      else
        // whole samples and whole periods, to a tolerance that float32 resolves
        samples := timing.windowTime/timing.samplePeriod;
        if not (timing.windowTime > 0.0 and timing.windowTime < 1.0e4) then
          bad := true;
        elseif abs(samples - floor(samples + 0.5)) > 1.0e-3 + 1.0e-5*samples then
          bad := true;
        end if;
        for i in 1:8 loop
          if i <= nLines then
            periods := lineFreq[i]*timing.windowTime;
            if abs(periods - floor(periods + 0.5)) > 1.0e-3 + 1.0e-5*periods then
              bad := true;
            end if;
          end if;
        end for;
        kappa := sensorCond;
        for i in 1:8 loop
          if i <= nLines then
            highest := max(highest, lineFreq[i]);
          end if;
        end for;
        if bad then
          code := ControlFunctions.problemWindowTime;
        elseif not (targetAmp[1] > 0.0 and ControlFunctions.allWithinLines(targetAmp, 0.0, 1.0e6, nLines)) then
          code := ControlFunctions.problemTargetAmp;
        elseif not ControlFunctions.allWithinLines(targetPhase, -1.0e6, 1.0e6, nLines) then
          code := ControlFunctions.problemTargetPhase;
        elseif sensors.nSensors < 6 or sensors.nSensors > 12 then
          code := ControlFunctions.problemNSensors;
        elseif not ControlFunctions.zeroOrOne(sensorEnabled, sensors.nSensors) then
          code := ControlFunctions.problemSensorEnabled;
        elseif not ControlFunctions.allWithin12(sensorWeight, 1.0e-30, 1.0e30) then
          code := ControlFunctions.problemSensorWeight;
        elseif not (kappa >= 1.0 and kappa < 1.0e7) then
          code := ControlFunctions.problemSensorLayout;
        elseif not (iteration.gain > 0.0 and iteration.gain <= 2.0) then
          code := ControlFunctions.problemGain;
        elseif not ControlFunctions.allWithin8(lineGain, 0.0, 2.0) then
          code := ControlFunctions.problemLineGain;
        elseif not (timing.settleTime > 0.0 and timing.settleTime < 1.0e4) then
          code := ControlFunctions.problemSettleTime;
        elseif not (timing.rampTime >= 0.999*timing.samplePeriod and timing.rampTime < 1.0e4) then
          code := ControlFunctions.problemRampTime;
        elseif not (timing.initialRampTime >= 0.999*timing.samplePeriod and timing.initialRampTime < 1.0e4) then
          code := ControlFunctions.problemInitialRampTime;
        elseif iteration.maxIterations < 0 then
          code := ControlFunctions.problemMaxIterations;
        elseif not (iteration.ampTolPct >= 0.0 and iteration.ampTolPct < 1.0e6) then
          code := ControlFunctions.problemAmpTolPct;
        elseif not (iteration.phaseTolDeg >= 0.0 and iteration.phaseTolDeg < 1.0e6) then
          code := ControlFunctions.problemPhaseTolDeg;
        elseif not (modelParameters[1] >= 0.0 and modelParameters[1] < 1.0e6) then
          code := ControlFunctions.problemPayloadMass;
        elseif not (modelParameters[2] >= 0.0 and modelParameters[3] >= 0.0 and modelParameters[4] >= 0.0
            and modelParameters[2] + modelParameters[3] + modelParameters[4] < 1.0e6) then
          code := ControlFunctions.problemPayloadInertia;
        elseif not (abs(modelParameters[5]) < 1.0e3) then
          code := ControlFunctions.problemPayloadComHeight;
        elseif not (modelParameters[6] > 0.0 and modelParameters[6] < 1.0e3) then
          code := ControlFunctions.problemMassScale;
        elseif not (modelParameters[7] > 0.0 and modelParameters[7] < 1.0e3) then
          code := ControlFunctions.problemInertiaScale;
        elseif not (modelParameters[8] > 0.0 and modelParameters[8] < 1.0e12) then
          code := ControlFunctions.problemLegStiffness;
        elseif not (modelParameters[9] >= 0.0 and modelParameters[9] < 1.0e12) then
          code := ControlFunctions.problemLegDamping;
        elseif not (iteration.forceLimit > 0.0 and iteration.forceLimit < 1.0e9 and initialPeakForce <= iteration.forceLimit) then
          code := ControlFunctions.problemForceLimit;
        elseif not (iteration.modelUpdate == 0 or iteration.modelUpdate == 1) then
          code := ControlFunctions.problemModelUpdate;
        elseif not (iteration.secantMinStep >= 0.0 and iteration.secantMinStep < 1.0e6) then
          code := ControlFunctions.problemSecantMinStep;
        elseif not (iteration.ioDelay >= 0.0 and iteration.ioDelay < timing.settleTime) then
          code := ControlFunctions.problemIoDelay;
        elseif checks.noiseWindows < 0 or checks.noiseWindows > 1000 then
          code := ControlFunctions.problemNoiseWindows;
        elseif not (checks.identification == 0 or checks.identification == 1) then
          code := ControlFunctions.problemIdentification;
        elseif not (checks.identLevel > 0.0 and checks.identLevel <= 2.0 and (checks.identification == 0 or identPeakForce <= iteration.forceLimit)) then
          code := ControlFunctions.problemIdentLevel;
        elseif not (checks.identMinSnr >= 0.0 and checks.identMinSnr < 1.0e30) then
          code := ControlFunctions.problemIdentMinSnr;
        elseif not (checks.identMaxCond >= 1.0) then
          code := ControlFunctions.problemIdentMaxCond;
        elseif not (checks.warnErrPct > 0.0 and checks.warnErrPct < 1.0e30) then
          code := ControlFunctions.problemWarnErrPct;
        elseif not (checks.abortErrPct >= checks.warnErrPct) then
          code := ControlFunctions.problemAbortErrPct;
        elseif not (checks.growthTolPct >= 0.0 and checks.growthTolPct < 1.0e30) then
          code := ControlFunctions.problemGrowthTolPct;
        elseif checks.stallIterations < 1 then
          code := ControlFunctions.problemStallIterations;
        elseif checks.windowMaxFactor < 1 or checks.windowMaxFactor > 64 then
          code := ControlFunctions.problemWindowMaxFactor;
        elseif not (sensors.sensorRange > 0.0 and sensors.sensorRange < 1.0e30) then
          code := ControlFunctions.problemSensorRange;
        elseif not (sensors.residualLimit >= 0.0 and sensors.residualLimit < 1.0e15) then
          code := ControlFunctions.problemResidualLimit;
        elseif not (sensors.sensorTolPct >= 0.0 and sensors.sensorTolPct < 1.0e30) then
          code := ControlFunctions.problemSensorTolPct;
        elseif not (sensors.sensorAction == 0 or sensors.sensorAction == 1) then
          code := ControlFunctions.problemSensorAction;
        end if;
      end if;
    end if;
  end parameterProblem;

  function allWithinLines "True if lower <= x[k] <= upper (so x[k] is not NaN) for every element of the first nLines lines"
    input Real x[48];
    input Real lower;
    input Real upper;
    input Integer nLines;
    output Boolean ok;
  algorithm
    ok := true;
    for k in 1:48 loop
      if k <= 6*nLines and not (x[k] >= lower and x[k] <= upper) then
        ok := false;
      end if;
    end for;
  end allWithinLines;

  function allWithin8 "True if lower <= x[i] <= upper (so x[i] is not NaN) for every i"
    input Real x[8];
    input Real lower;
    input Real upper;
    output Boolean ok;
  algorithm
    ok := true;
    for i in 1:8 loop
      if not (x[i] >= lower and x[i] <= upper) then
        ok := false;
      end if;
    end for;
  end allWithin8;

  function nonFiniteCount "Number of elements that are NaN or infinite (a Real, for the GALEC rules)"
    input Real x[48];
    output Real n;
  algorithm
    n := 0.0;
    for k in 1:48 loop
      if not (abs(x[k]) < 1.0e30) then
        n := n + 1.0;
      end if;
    end for;
  end nonFiniteCount;

  // ---- linear algebra (6x6) -------------------------------------------------

  function norm1 "Maximum absolute column sum"
    input Real A[6, 6];
    output Real n;
  protected
    Real s;
  algorithm
    n := 0.0;
    for j in 1:6 loop
      s := 0.0;
      for i in 1:6 loop
        s := s + abs(A[i, j]);
      end for;
      if s > n then
        n := s;
      end if;
    end for;
  end norm1;

  function conditionNumber "1-norm condition number ||A|| ||A^-1||: huge or NaN for a singular A"
    input Real A[6, 6];
    output Real kappa;
  algorithm
    kappa := ControlFunctions.norm1(A)*ControlFunctions.norm1(Functions.inverse(A));
  end conditionNumber;

  // ---- accelerometers: least squares, residuals, faults ---------------------------------
  // Channel k of line i is element (i - 1)*12 + k of a 96-vector. S (12x6) is the controller's
  // sensor matrix (MVP.Functions.sensorMatrix of its sensorPosition, sensorDirection); a
  // channel in use has weight w_k > 0, one not in use 0. The 6-DOF acceleration is the
  // weighted least-squares fit x = (S'WS)^-1 S'W y; the residual r = y - S x of a channel
  // is what the other channels say it should have read.

  function zeroOrOne "True if every x[k] of the first n is 0 or 1 and at least six are 1"
    input Real x[12];
    input Integer n;
    output Boolean ok;
  protected
    Real used;
  algorithm
    ok := true;
    used := 0.0;
    for k in 1:12 loop
      if k <= n then
        if not (x[k] == 0.0 or x[k] == 1.0) then
          ok := false;
        end if;
        used := used + x[k];
      end if;
    end for;
    if used < 5.5 then
      ok := false;
    end if;
  end zeroOrOne;

  function allWithin12 "True if lower <= x[k] <= upper (so x[k] is not NaN) for every k"
    input Real x[12];
    input Real lower;
    input Real upper;
    output Boolean ok;
  algorithm
    ok := true;
    for k in 1:12 loop
      if not (x[k] >= lower and x[k] <= upper) then
        ok := false;
      end if;
    end for;
  end allWithin12;

  function initialChannels "1.0 for the channels in use at the start: k <= nSensors and sensorEnabled[k] = 1"
    input Integer nSensors;
    input Real sensorEnabled[12];
    output Real inUse[12];
  algorithm
    for k in 1:12 loop
      if k <= nSensors and sensorEnabled[k] > 0.5 then
        inUse[k] := 1.0;
      else
        inUse[k] := 0.0;
      end if;
    end for;
  end initialChannels;

  function normalMatrix "S'WS of the weighted channels (W = diag(weight))"
    input Real S[12, 6];
    input Real weight[12];
    output Real N[6, 6];
  algorithm
    N := zeros(6, 6);
    for a in 1:6 loop
      for b in 1:6 loop
        for k in 1:12 loop
          N[a, b] := N[a, b] + S[k, a]*weight[k]*S[k, b];
        end for;
      end for;
    end for;
  end normalMatrix;

  function normalCondition "1-norm condition number of S'WS: huge or NaN when the channels do not determine the six DOF"
    input Real S[12, 6];
    input Real weight[12];
    output Real kappa;
  algorithm
    kappa := ControlFunctions.conditionNumber(ControlFunctions.normalMatrix(S, weight));
  end normalCondition;

  function leastSquaresMap "R = (S'WS)^-1 S'W (6x12): the 6-DOF acceleration of the weighted channels"
    input Real S[12, 6];
    input Real weight[12];
    output Real R[6, 12];
  protected
    Real Ninv[6, 6];
  algorithm
    Ninv := Functions.inverse(ControlFunctions.normalMatrix(S, weight));
    R := zeros(6, 12);
    for a in 1:6 loop
      for k in 1:12 loop
        for b in 1:6 loop
          R[a, k] := R[a, k] + Ninv[a, b]*S[k, b]*weight[k];
        end for;
      end for;
    end for;
  end leastSquaresMap;

  function inRange "1.0 where |y[k]| <= range (so y[k] is finite), 0.0 where saturated or not finite"
    input Real y[12];
    input Real range;
    output Real ok[12];
  algorithm
    for k in 1:12 loop
      if abs(y[k]) <= range then
        ok[k] := 1.0;
      else
        ok[k] := 0.0;
      end if;
    end for;
  end inRange;

  function maskedSignals "y[k] where inUse[k] = 1, else exactly 0 (a NaN of an excluded channel never enters a sum)"
    input Real y[12];
    input Real inUse[12];
    output Real x[12];
  algorithm
    for k in 1:12 loop
      if inUse[k] > 0.5 then
        x[k] := y[k];
      else
        x[k] := 0.0;
      end if;
    end for;
  end maskedSignals;

  function changed "True if a and b differ anywhere"
    input Real a[12];
    input Real b[12];
    output Boolean differ;
  algorithm
    differ := false;
    for k in 1:12 loop
      if a[k] <> b[k] then
        differ := true;
      end if;
    end for;
  end changed;

  function channelProducts "x[k]*w[i] for every line i and channel k, stacked 96"
    input Real w[8];
    input Real x[12];
    output Real y[96];
  algorithm
    for i in 1:8 loop
      for k in 1:12 loop
        y[(i - 1)*12 + k] := w[i]*x[k];
      end for;
    end for;
  end channelProducts;

  function dofPhasors "Per line, R times the channel phasors: the 6-DOF phasors (48 from 96)"
    input Real R[6, 12];
    input Real y[96];
    output Real x[48];
  algorithm
    x := zeros(48);
    for i in 1:8 loop
      for d in 1:6 loop
        for k in 1:12 loop
          x[(i - 1)*6 + d] := x[(i - 1)*6 + d] + R[d, k]*y[(i - 1)*12 + k];
        end for;
      end for;
    end for;
  end dofPhasors;

  function residuals "Per line, y - S x: each channel's phasor minus what the 6-DOF fit says it reads (96)"
    input Real S[12, 6];
    input Real R[6, 12];
    input Real y[96];
    output Real r[96];
  protected
    Real x[48];
  algorithm
    x := ControlFunctions.dofPhasors(R, y);
    for i in 1:8 loop
      for k in 1:12 loop
        r[(i - 1)*12 + k] := y[(i - 1)*12 + k];
        for d in 1:6 loop
          r[(i - 1)*12 + k] := r[(i - 1)*12 + k] - S[k, d]*x[(i - 1)*6 + d];
        end for;
      end for;
    end for;
  end residuals;

  function redundancy "Per channel 1 - h_kk, h = S R the fit's hat matrix: the share of a channel's own error its residual shows (0: unchecked)"
    input Real S[12, 6];
    input Real R[6, 12];
    input Real inUse[12];
    output Real q[12];
  algorithm
    for k in 1:12 loop
      q[k] := 1.0;
      for d in 1:6 loop
        q[k] := q[k] - S[k, d]*R[d, k];
      end for;
      if not (inUse[k] > 0.5 and q[k] > 0.05) then
        q[k] := 0.0;
      end if;
    end for;
  end redundancy;

  function channelPower "Per channel the sum over the active lines of |re + j im|^2"
    input Real re[96];
    input Real im[96];
    input Integer nLines;
    output Real p[12];
  algorithm
    p := zeros(12);
    for i in 1:8 loop
      if i <= nLines then
        for k in 1:12 loop
          p[k] := p[k] + re[(i - 1)*12 + k]*re[(i - 1)*12 + k] + im[(i - 1)*12 + k]*im[(i - 1)*12 + k];
        end for;
      end if;
    end for;
  end channelPower;

  function sensorScores "Per channel, the residual's power over what the noise explains (about 1 for a sound channel; 0 without a noise floor or redundancy)"
    input Real residualPower[12];
    input Real noisePower[12] "E|r|^2 of the noise over the active lines, for this window's length";
    input Real q[12] "redundancy";
    output Real score[12];
  algorithm
    for k in 1:12 loop
      if q[k] > 0.0 and noisePower[k] > 0.0 then
        score[k] := residualPower[k]/noisePower[k];
      else
        score[k] := 0.0;
      end if;
    end for;
  end sensorScores;

  function apparentErrorsPct "Per channel 100 |r_k|/((1 - h_kk)|y_k|): the relative error of the channel alone that explains its residual (0: unchecked)"
    input Real residualPower[12];
    input Real signalPower[12];
    input Real q[12] "redundancy";
    output Real e[12](each unit = "%");
  algorithm
    for k in 1:12 loop
      if q[k] > 0.0 and signalPower[k] > 0.0 then
        e[k] := 100.0*sqrt(residualPower[k]/signalPower[k])/q[k];
      else
        e[k] := 0.0;
      end if;
    end for;
  end apparentErrorsPct;

  function suspectChannel "The inconsistent channel (a Real 1..12), or 0: the checked channel with the largest normalised residual, if its apparent error is beyond tolPct and its score (where a noise floor is known) beyond limit^2"
    // The normalised residual w_k |r_k|^2/(1 - h_kk) (w_k the channel's weight, 1/its noise
    // variance) of one faulty channel among sound ones is the largest (|h_jk|^2 <= (1 - h_jj)
    // (1 - h_kk) for a projection), so the blame goes to the channel, not to the neighbours the
    // fit bent towards it; a neighbour with a small signal may show the larger apparent error,
    // which is why the blame is chosen first and the thresholds applied to it alone. A score of
    // 0 means no floor is known for the channel (no noise check, or a noise-free acquisition):
    // the apparent error alone decides.
    input Real score[12];
    input Real apparentPct[12];
    input Real residualPower[12];
    input Real q[12];
    input Real weight[12];
    input Real limit;
    input Real tolPct;
    output Real k;
  protected
    Real best;
    Real metric;
    Real worst;
    Real worstApparent;
    Real worstScore;
  algorithm
    worst := 0.0;
    best := -1.0;
    worstApparent := 0.0;
    worstScore := 0.0;
    for j in 1:12 loop
      if q[j] > 0.0 then
        metric := weight[j]*residualPower[j]/q[j];
        if metric > best then
          best := metric;
          worst := 1.0*j;
          worstApparent := apparentPct[j];
          worstScore := score[j];
        end if;
      end if;
    end for;
    if worst > 0.5 and worstApparent > tolPct and (worstScore <= 0.0 or worstScore > limit*limit) then
      k := worst;
    else
      k := 0.0;
    end if;
  end suspectChannel;

  function consistent "1.0 if no checked channel is inconsistent (apparent error beyond tolPct and, where a floor is known, score beyond limit^2), else 0.0"
    input Real score[12];
    input Real apparentPct[12];
    input Real q[12];
    input Real limit;
    input Real tolPct;
    output Real ok;
  algorithm
    ok := 1.0;
    for j in 1:12 loop
      if q[j] > 0.0 and apparentPct[j] > tolPct and (score[j] <= 0.0 or score[j] > limit*limit) then
        ok := 0.0;
      end if;
    end for;
  end consistent;

  function dropChannel "inUse with channel k (a Real 1..12; 0: none) set to 0"
    input Real inUse[12];
    input Real k;
    output Real out[12];
  algorithm
    for j in 1:12 loop
      if abs(1.0*j - k) < 0.5 then
        out[j] := 0.0;
      else
        out[j] := inUse[j];
      end if;
    end for;
  end dropChannel;

  function sumOf12 "Sum of the elements"
    input Real x[12];
    output Real s;
  algorithm
    s := 0.0;
    for k in 1:12 loop
      s := s + x[k];
    end for;
  end sumOf12;

  function sensorStatus "Per channel: 0 in use, 1 in use but inconsistent at the last check, 2 excluded as inconsistent, 3 excluded as saturated or not finite, 4 not in use (beyond nSensors or sensorEnabled 0)"
    input Real startUse[12] "channels in use at the start";
    input Real inUse[12];
    input Real hardFault[12];
    input Real flagged[12];
    output Real status[12];
  algorithm
    for k in 1:12 loop
      if startUse[k] < 0.5 then
        status[k] := 4.0;
      elseif hardFault[k] > 0.5 then
        status[k] := 3.0;
      elseif inUse[k] < 0.5 then
        status[k] := 2.0;
      elseif flagged[k] > 0.5 then
        status[k] := 1.0;
      else
        status[k] := 0.0;
      end if;
    end for;
  end sensorStatus;

  // ---- the model H(w) of eq. (11), per line ---------------------------------
  // J and M come from MVP.Functions (the plant's own formulas), evaluated by
  // MVP.Controller at its configuration tick.

  function forcePerAccel "Part (1: Re, 2: Im) of H(w_i) for every line, stacked 48x6 (N per m/s2 or rad/s2)"
    // With K = k J'J and C = c J'J (eqs. 5-6), eq. (11) becomes
    //   H(w) = (J')^-1 M - k/w^2 J - j c/w J,
    // so only (J')^-1 M needs a solve. Lines beyond nLines get zeros.
    input Real J[6, 6];
    input Real M[6, 6];
    input Real legStiffness(unit = "N/m");
    input Real legDamping(unit = "N.s/m");
    input Real lineFreq[8](each unit = "Hz");
    input Integer nLines;
    input Integer part "1: the real part, 2: the imaginary part";
    output Real H[48, 6];
  protected
    Real X[6, 6];
    Real w;
  algorithm
    X := Functions.inverse(transpose(J))*M;
    for i in 1:8 loop
      w := 2.0*3.14159265358979323846*lineFreq[i];
      for l in 1:6 loop
        for d in 1:6 loop
          H[(i - 1)*6 + l, d] := if i > nLines then 0.0 elseif part == 1 then X[l, d] - legStiffness/(w*w)*J[l, d]
            else -legDamping/w*J[l, d];
        end for;
      end for;
    end for;
  end forcePerAccel;

  function delayed "Part (1: Re, 2: Im) of every line's H_i e^(+j w_i ioDelay), stacked 48x6: the model of a loop delayed by ioDelay"
    // A plant seen through a transport delay tau responds G(w) e^(-j w tau), so
    // the force per acceleration of the loop is H(w) e^(+j w tau).
    input Real Hre[48, 6];
    input Real Him[48, 6];
    input Real lineFreq[8](each unit = "Hz");
    input Real ioDelay(unit = "s");
    input Integer part "1: the real part, 2: the imaginary part";
    output Real G[48, 6];
  protected
    Real a;
  algorithm
    for i in 1:8 loop
      a := 2.0*3.14159265358979323846*lineFreq[i]*ioDelay;
      for l in 1:6 loop
        for d in 1:6 loop
          G[(i - 1)*6 + l, d] := if part == 1 then Hre[(i - 1)*6 + l, d]*cos(a) - Him[(i - 1)*6 + l, d]*sin(a)
            else Hre[(i - 1)*6 + l, d]*sin(a) + Him[(i - 1)*6 + l, d]*cos(a);
        end for;
      end for;
    end for;
  end delayed;

  function initialPeakForce "Peak-force bound (N) of the first drive level F_0 = H A"
    input Real J[6, 6];
    input Real M[6, 6];
    input Real legStiffness(unit = "N/m");
    input Real legDamping(unit = "N.s/m");
    input Real lineFreq[8](each unit = "Hz");
    input Integer nLines;
    input Real targetAmp[48];
    input Real targetPhase[48](each unit = "deg");
    output Real bound(unit = "N");
  protected
    Real Hre[48, 6];
    Real Him[48, 6];
    Real aRe[48];
    Real aIm[48];
  algorithm
    Hre := ControlFunctions.forcePerAccel(J, M, legStiffness, legDamping, lineFreq, nLines, 1);
    Him := ControlFunctions.forcePerAccel(J, M, legStiffness, legDamping, lineFreq, nLines, 2);
    aRe := ControlFunctions.target(targetAmp, targetPhase, nLines, 1);
    aIm := ControlFunctions.target(targetAmp, targetPhase, nLines, 2);
    bound := ControlFunctions.peakForceBound(ControlFunctions.apply(Hre, Him, aRe, aIm, 1),
      ControlFunctions.apply(Hre, Him, aRe, aIm, 2));
  end initialPeakForce;

  function apply "Part (1: Re, 2: Im) of the per-line product H_i z_i (48 = 8 lines x 6)"
    input Real Hre[48, 6];
    input Real Him[48, 6];
    input Real zRe[48];
    input Real zIm[48];
    input Integer part "1: the real part, 2: the imaginary part";
    output Real y[48];
  protected
    Real sRe;
    Real sIm;
  algorithm
    for i in 1:8 loop
      for l in 1:6 loop
        sRe := 0.0;
        sIm := 0.0;
        for d in 1:6 loop
          sRe := sRe + Hre[(i - 1)*6 + l, d]*zRe[(i - 1)*6 + d] - Him[(i - 1)*6 + l, d]*zIm[(i - 1)*6 + d];
          sIm := sIm + Hre[(i - 1)*6 + l, d]*zIm[(i - 1)*6 + d] + Him[(i - 1)*6 + l, d]*zRe[(i - 1)*6 + d];
        end for;
        y[(i - 1)*6 + l] := if part == 1 then sRe else sIm;
      end for;
    end for;
  end apply;

  // ---- the acquisition chain: what lies between the platform and the measured samples ----

  function acquisitionProblem "0, or problemAcquisition when the stated acquisition chain is not one the compensation can undo"
    input Real delaySamples;
    input Real cutoff(unit = "Hz");
    input Integer order;
    input Real lineFreq[8](each unit = "Hz");
    input Integer nLines;
    output Integer code;
  algorithm
    code := 0;
    if not (delaySamples >= 0.0 and delaySamples <= 1000.0) or order < 0 or order > 8
        or not (cutoff >= 0.0 and cutoff < 1.0e9) then
      code := ControlFunctions.problemAcquisition;
    elseif cutoff > 0.0 and order > 0 then
      for i in 1:8 loop
        if i <= nLines and lineFreq[i] >= cutoff then
          code := ControlFunctions.problemAcquisition;
        end if;
      end for;
    end if;
  end acquisitionProblem;

  function firstProblem "a if it is a problem (not 0), else b"
    input Integer a;
    input Integer b;
    output Integer code;
  algorithm
    code := if a <> 0 then a else b;
  end firstProblem;

  function chainInverse "Per line, part (1: Re, 2: Im) of 1/C(j w_i) on every element of the line (48): C the converter delay times the Butterworth anti-alias filter"
    // A measured phasor is C(j w) times the platform's; multiplying it by 1/C gives the
    // platform's back. C(s) = e^(-s N T) B(s/wc), the order-n Butterworth B(z) = 1/prod_k (z - p_k)
    // with p_k = e^(j pi (2k + n - 1)/(2n)) (unit gain at DC, -3 dB at wc), so
    // 1/C(j w) = e^(+j w N T) prod_k (j w/wc - p_k). No filter (order or cutoff 0) and no
    // delay give exactly 1 + 0j: the measurement is then bit for bit the uncompensated one.
    // (The filter's factors are blended in with on = 0 or 1: GALEC rejected an if-statement
    // around them.)
    input Real lineFreq[8](each unit = "Hz");
    input Real samplePeriod(unit = "s");
    input Real delaySamples;
    input Real cutoff(unit = "Hz");
    input Integer order;
    input Integer part "1: the real part, 2: the imaginary part";
    output Real y[48];
  protected
    Real re;
    Real im;
    Real sr;
    Real si;
    Real t;
    Real a;
    Real kk;
    Real on;
  algorithm
    for i in 1:8 loop
      a := 2.0*3.14159265358979323846*lineFreq[i]*delaySamples*samplePeriod;
      re := cos(a);
      im := sin(a);
      kk := 0.0;
      for k in 1:8 loop
        kk := kk + 1.0;
        a := 3.14159265358979323846*(2.0*kk + order - 1.0)/(2.0*max(order, 1));
        sr := -cos(a);
        si := lineFreq[i]/max(cutoff, 1.0) - sin(a);
        on := if kk <= order and cutoff > 0.0 then 1.0 else 0.0;
        t := re*sr - im*si;
        im := on*(re*si + im*sr) + (1.0 - on)*im;
        re := on*t + (1.0 - on)*re;
      end for;
      for c in 1:6 loop
        y[(i - 1)*6 + c] := if part == 1 then re else im;
      end for;
    end for;
  end chainInverse;

  function perLine "The 48-vector holding v[i] for every component of line i"
    input Real v[8];
    output Real y[48];
  algorithm
    for i in 1:8 loop
      for c in 1:6 loop
        y[(i - 1)*6 + c] := v[i];
      end for;
    end for;
  end perLine;

  // ---- the secant (Broyden) update of the model, per line -------------------
  // Whole-matrix form over the stacked 48-vectors, with Q = lineSpread() (48x8,
  // Q[k, i] = 1 where element k belongs to line i) and P = lineStack() (48x6,
  // one identity block per line): Q*(Q'*x) puts each line's sum of x on every
  // element of the line, Q*Q' is the block-diagonal mask, and
  // D = Q*(Q'*(diagonal(dA)*P)) repeats line i's dA' on each of its six rows
  // (lineRows), so diagonal(s .* r)*D is the stacked per-line outer product
  // r_i dA_i' / n_i. Real and imaginary parts are split: with r = dF - H dA,
  //   r conj(dA)' = (rRe dARe' + rIm dAIm') + j (rIm dARe' - rRe dAIm').
  // GALEC fuses a chain of products in one assignment into nested loops
  // without temporaries (Q*(Q'*(diagonal(x)*P)) in one expression costs
  // 48*6*48*8*48 multiplications per element): every product that feeds
  // another is assigned to its own variable first. These functions run at
  // evaluation ticks only.

  function lineRows "D[48, 6]: row (i - 1)*6 + l holds line i's x[(i - 1)*6 + 1 .. i*6], for every l"
    input Real x[48];
    output Real D[48, 6];
  protected
    Real Q[48, 8];
    Real P[48, 6];
    Real X[48, 6] "diagonal(x)*P";
    Real S[8, 6] "Q'*X: line i's x as row i";
  algorithm
    Q := ControlFunctions.lineSpread();
    P := ControlFunctions.lineStack();
    X := diagonal(x)*P;
    S := transpose(Q)*X;
    D := Q*S;
  end lineRows;

  function lineSpread "Q[48, 8]: 1 where stacked element k belongs to line i, else 0"
    output Real Q[48, 8];
  algorithm
    for k in 1:48 loop
      for i in 1:8 loop
        Q[k, i] := if k > (i - 1)*6 and k <= i*6 then 1.0 else 0.0;
      end for;
    end for;
  end lineSpread;

  function lineStack "P[48, 6]: one 6x6 identity block per line (P[(i - 1)*6 + c, c] = 1)"
    output Real P[48, 6];
  algorithm
    for i in 1:8 loop
      for l in 1:6 loop
        for c in 1:6 loop
          P[(i - 1)*6 + l, c] := if l == c then 1.0 else 0.0;
        end for;
      end for;
    end for;
  end lineStack;

  function secantApplies "Per line: 1.0 if |dA| >= minStep*|A_target|, |dA|^2 >= 50 E|n|^2 and |dA|, |A_target| > 0 (norms over the 6 DOF), else 0.0"
    // A line without targets (inactive, or all zero) is never updated. noisePower is the
    // floor of one windowTime window (0 without a noise check): a step dA is the difference
    // of two windows, whose noise has E|dn|^2 <= 2 E|n|^2; a step below 5 times that RMS
    // would teach the model the noise (the secant's relative error is |dn|/|dA|).
    input Real dARe[48];
    input Real dAIm[48];
    input Real targetRe[48];
    input Real targetIm[48];
    input Real minStep;
    input Real noisePower[48];
    output Real w[8];
  protected
    Real Q[48, 8];
    Real n[8];
    Real t[8];
    Real f[8];
  algorithm
    Q := ControlFunctions.lineSpread();
    n := transpose(Q)*(dARe .* dARe + dAIm .* dAIm);
    t := transpose(Q)*(targetRe .* targetRe + targetIm .* targetIm);
    f := transpose(Q)*noisePower;
    for i in 1:8 loop
      w[i] := if t[i] > 0.0 and n[i] > 0.0 and n[i] >= minStep*minStep*t[i] and n[i] >= 50.0*f[i] then 1.0 else 0.0;
    end for;
  end secantApplies;

  function secant "Part (1: Re, 2: Im) of every line's H + w (dF - H dA) dA^H/(dA^H dA), stacked 48x6"
    input Real Hre[48, 6];
    input Real Him[48, 6];
    input Real dFRe[48];
    input Real dFIm[48];
    input Real dARe[48];
    input Real dAIm[48];
    input Real w[8] "1.0: update the line, 0.0: keep it";
    input Integer part "1: the real part, 2: the imaginary part";
    output Real G[48, 6];
  protected
    Real rRe[48];
    Real rIm[48];
    Real s[48];
    Real sRe[48] "s .* rRe";
    Real sIm[48];
    Real DRe[48, 6] "lineRows(dARe)";
    Real DIm[48, 6];
  algorithm
    rRe := dFRe - ControlFunctions.apply(Hre, Him, dARe, dAIm, 1);
    rIm := dFIm - ControlFunctions.apply(Hre, Him, dARe, dAIm, 2);
    s := ControlFunctions.secantScale(dARe, dAIm, w);
    sRe := s .* rRe;
    sIm := s .* rIm;
    DRe := ControlFunctions.lineRows(dARe);
    DIm := ControlFunctions.lineRows(dAIm);
    // Re: Hre + sRe dARe' + sIm dAIm';  Im: Him + sIm dARe' - sRe dAIm'. (The part is chosen by
    // element, not by an if around the matrix expressions, which GALEC fuses differently.)
    for k in 1:48 loop
      for d in 1:6 loop
        G[k, d] := if part == 1 then Hre[k, d] + sRe[k]*DRe[k, d] + sIm[k]*DIm[k, d]
          else Him[k, d] + sIm[k]*DRe[k, d] - sRe[k]*DIm[k, d];
      end for;
    end for;
  end secant;
  function secantApply "Part (1: Re, 2: Im) of the per-line product G_i z_i, G the secant-updated model (secant)"
    // For eq. (12) and its step back at an evaluation tick: the updated model is formed here, where
    // it is used, instead of being a 48x6 pair of the block, which GALEC would write (as a zero, one
    // conditional per element) and copy at every tick.
    input Real Hre[48, 6];
    input Real Him[48, 6];
    input Real dFRe[48];
    input Real dFIm[48];
    input Real dARe[48];
    input Real dAIm[48];
    input Real w[8] "1.0: update the line, 0.0: keep it";
    input Real zRe[48];
    input Real zIm[48];
    input Integer part "1: the real part, 2: the imaginary part";
    output Real y[48];
  protected
    Real Gre[48, 6];
    Real Gim[48, 6];
  algorithm
    Gre := ControlFunctions.secant(Hre, Him, dFRe, dFIm, dARe, dAIm, w, 1);
    Gim := ControlFunctions.secant(Hre, Him, dFRe, dFIm, dARe, dAIm, w, 2);
    y := ControlFunctions.apply(Gre, Gim, zRe, zIm, part);
  end secantApply;

  function secantScale "w_i/(dA_i^H dA_i) on every element of line i (0 where w_i = 0)"
    // Q*w is 1 on the lines to update; there dA^H dA > 0 (secantApplies), elsewhere
    // the denominator is at least 1 and the numerator 0: no division by zero.
    input Real dARe[48];
    input Real dAIm[48];
    input Real w[8];
    output Real s[48];
  protected
    Real Q[48, 8];
    Real spread[48];
    Real lineSums[8];
  algorithm
    Q := ControlFunctions.lineSpread();
    spread := Q*w;
    lineSums := transpose(Q)*(dARe .* dARe + dAIm .* dAIm);
    s := spread ./ (Q*lineSums + (ones(48) - spread));
  end secantScale;

  // ---- timing and the phase clock -----------------------------------------

  function roundToInteger "Nearest integer of x (x >= 0)"
    input Real x;
    output Integer k;
  algorithm
    k := integer(floor(x + 0.5));
  end roundToInteger;

  function cyclesPerWindow "Whole periods of each active line in the window (0 for unused lines)"
    input Real lineFreq[8](each unit = "Hz");
    input Real windowTime(unit = "s");
    input Integer nLines;
    output Integer cycles[8];
  algorithm
    for i in 1:8 loop
      cycles[i] := if i <= nLines then integer(floor(lineFreq[i]*windowTime + 0.5)) else 0;
    end for;
  end cyclesPerWindow;

  function advancePhase "Phase indices one sample later: p + cycles, wrapped to 0 .. windowSamples - 1"
    // Line i completes cycles[i] periods in windowSamples samples, so its phase
    // at a sample is 2 pi p/windowSamples with p an exact integer: no phase is
    // ever accumulated in floating point.
    input Integer p[8];
    input Integer cycles[8];
    input Integer windowSamples;
    output Integer q[8];
  algorithm
    for i in 1:8 loop
      q[i] := p[i] + cycles[i];
      if q[i] >= windowSamples then
        q[i] := q[i] - windowSamples;
      end if;
    end for;
  end advancePhase;

  function phaseWave "Part (1: sin, 2: cos) of 2 pi p/windowSamples per line"
    input Integer p[8];
    input Integer windowSamples;
    input Integer part "1: sin, 2: cos";
    output Real s[8];
  algorithm
    for i in 1:8 loop
      s[i] := if part == 1 then sin(2.0*3.14159265358979323846*p[i]/windowSamples)
        else cos(2.0*3.14159265358979323846*p[i]/windowSamples);
    end for;
  end phaseWave;

  function raisedCosine "Ramp factor after n of nTotal samples: (1 - cos(pi n/nTotal))/2, 0 -> 1"
    input Integer n;
    input Integer nTotal;
    output Real r;
  algorithm
    r := if n >= nTotal then 1.0 else 0.5 - 0.5*cos(3.14159265358979323846*n/nTotal);
  end raisedCosine;

  // ---- drive synthesis and phasor measurement ---------------------------------

  function synthesize "Leg forces sum_i Re(F_il) sin(phi_i) + Im(F_il) cos(phi_i) (sine convention)"
    input Real Fre[48](each unit = "N");
    input Real Fim[48](each unit = "N");
    input Real sinPhase[8];
    input Real cosPhase[8];
    output Real force[6](each unit = "N");
  protected
    Real s;
  algorithm
    for l in 1:6 loop
      s := 0.0;
      for i in 1:8 loop
        s := s + Fre[(i - 1)*6 + l]*sinPhase[i] + Fim[(i - 1)*6 + l]*cosPhase[i];
      end for;
      force[l] := s;
    end for;
  end synthesize;

  function lineProducts "x[d]*w[i] for every line i and DOF d, stacked 48"
    input Real w[8];
    input Real x[6];
    output Real y[48];
  algorithm
    for i in 1:8 loop
      for d in 1:6 loop
        y[(i - 1)*6 + d] := w[i]*x[d];
      end for;
    end for;
  end lineProducts;

  function magnitudes "|re + j im| elementwise"
    input Real re[48];
    input Real im[48];
    output Real a[48];
  algorithm
    for k in 1:48 loop
      a[k] := sqrt(re[k]*re[k] + im[k]*im[k]);
    end for;
  end magnitudes;

  function phasesDeg "arg(re + j im) elementwise, degrees in (-180, 180]"
    input Real re[48];
    input Real im[48];
    output Real phi[48](each unit = "deg");
  algorithm
    for k in 1:48 loop
      phi[k] := atan2(im[k], re[k])*180.0/3.14159265358979323846;
    end for;
  end phasesDeg;

  function target "Part (1: Re, 2: Im) of the target phasors A sin(wt + phi) <-> A e^(j phi): A cos(phi), A sin(phi)"
    input Real amp[48];
    input Real phaseDeg[48];
    input Integer nLines;
    input Integer part "1: the real part, 2: the imaginary part";
    output Real z[48];
  algorithm
    for k in 1:48 loop
      z[k] := if k > 6*nLines then 0.0 elseif part == 1 then amp[k]*cos(phaseDeg[k]*3.14159265358979323846/180.0)
        else amp[k]*sin(phaseDeg[k]*3.14159265358979323846/180.0);
    end for;
  end target;

  function amplitudeErrorsPct "100 (measured - target)/target; for a zero target, 100 measured/(largest target of its line)"
    input Real measAmp[48];
    input Real targetAmp[48];
    input Integer nLines;
    output Real err[48];
  protected
    Real lineMax;
  algorithm
    for i in 1:8 loop
      lineMax := 0.0;
      for d in 1:6 loop
        lineMax := max(lineMax, targetAmp[(i - 1)*6 + d]);
      end for;
      for d in 1:6 loop
        if i > nLines then
          err[(i - 1)*6 + d] := 0.0;
        elseif targetAmp[(i - 1)*6 + d] > 0.0 then
          err[(i - 1)*6 + d] := 100.0*(measAmp[(i - 1)*6 + d] - targetAmp[(i - 1)*6 + d])/targetAmp[(i - 1)*6 + d];
        else
          err[(i - 1)*6 + d] := 100.0*measAmp[(i - 1)*6 + d]/lineMax;
        end if;
      end for;
    end for;
  end amplitudeErrorsPct;

  function phaseErrorsDeg "measured - target phase wrapped to [-180, 180) deg; 0 where the target amplitude is 0"
    input Real measPhase[48](each unit = "deg");
    input Real targetPhase[48](each unit = "deg");
    input Real targetAmp[48];
    input Integer nLines;
    output Real err[48](each unit = "deg");
  protected
    Real d;
  algorithm
    for k in 1:48 loop
      d := measPhase[k] - targetPhase[k];
      err[k] := if k <= 6*nLines and targetAmp[k] > 0.0 then d - 360.0*floor((d + 180.0)/360.0) else 0.0;
    end for;
  end phaseErrorsDeg;

  function maxAbs "max |x[k]|; NaN if any x[k] is NaN"
    // Not max(m, abs(x[k])): GALEC's max selects by a comparison, which is false
    // for NaN, so a NaN is dropped by the next element. Here m >= 0.0 is false
    // once m is NaN, and not (abs(x[k]) <= m) is true for a NaN element.
    input Real x[48];
    output Real m;
  algorithm
    m := 0.0;
    for k in 1:48 loop
      if m >= 0.0 and not (abs(x[k]) <= m) then
        m := abs(x[k]);
      end if;
    end for;
  end maxAbs;

  function nonFiniteMark "0.0 if every element of re and im is finite, NaN otherwise: added to a result, it makes that result NaN"
    // x - x is exactly 0.0 for a finite x and NaN for NaN or an infinity (no
    // division by zero, no NaN literal, which Modelica has not).
    input Real re[48];
    input Real im[48];
    output Real mark;
  algorithm
    mark := 0.0;
    for k in 1:48 loop
      mark := mark + (re[k] - re[k]) + (im[k] - im[k]);
    end for;
  end nonFiniteMark;

  // ---- identification, noise check, guards and finishing ---------------------------------
  // The identification (identification = 1) measures six pattern levels per line at once:
  // pattern p of line i is the force the model asks for a response identLevel |A_target,i|
  // in DOF p alone, F_ip = identLevel |A_target,i| H_model,i e_p; with A_i the six measured
  // responses (columns, phase-clock frame) and F_i the six patterns, H_i = F_i A_i^-1.
  // Stacked like H: M[(i - 1)*6 + c, p] is component c of line i in pattern p. Complex
  // 6x6 inverses go through the real 12x12 form [[Re, -Im], [Im, Re]].

  function noiseWindowsInUse "Noise-check windows: noiseWindows, at least identificationNoiseWindows with identification = 1"
    input Integer noiseWindows;
    input Integer identification;
    output Integer n;
  algorithm
    n := if identification == 1 then max(noiseWindows, ControlFunctions.identificationNoiseWindows) else noiseWindows;
  end noiseWindowsInUse;

  function lineNorms "Euclidean norm of each line's six components"
    input Real re[48];
    input Real im[48];
    output Real n[8];
  protected
    Real s;
  algorithm
    for i in 1:8 loop
      s := 0.0;
      for c in 1:6 loop
        s := s + re[(i - 1)*6 + c]*re[(i - 1)*6 + c] + im[(i - 1)*6 + c]*im[(i - 1)*6 + c];
      end for;
      n[i] := sqrt(s);
    end for;
  end lineNorms;

  function scaleRows "M with every row of line i multiplied by v[i]"
    input Real M[48, 6];
    input Real v[8];
    output Real S[48, 6];
  algorithm
    for i in 1:8 loop
      for c in 1:6 loop
        for p in 1:6 loop
          S[(i - 1)*6 + c, p] := v[i]*M[(i - 1)*6 + c, p];
        end for;
      end for;
    end for;
  end scaleRows;

  function column "Column p of a stacked 48x6 matrix (a drive level of pattern p)"
    input Real M[48, 6];
    input Integer p;
    output Real v[48];
  algorithm
    for k in 1:48 loop
      v[k] := M[k, max(1, min(6, p))];
    end for;
  end column;

  function storeColumn "M with column p replaced by v"
    input Real M[48, 6];
    input Real v[48];
    input Integer p;
    output Real S[48, 6];
  algorithm
    for k in 1:48 loop
      for q in 1:6 loop
        S[k, q] := if q == p then v[k] else M[k, q];
      end for;
    end for;
  end storeColumn;

  function identificationPeakForce "Largest peak-force bound (N) of the six identification patterns"
    input Real J[6, 6];
    input Real M[6, 6];
    input Real legStiffness(unit = "N/m");
    input Real legDamping(unit = "N.s/m");
    input Real lineFreq[8](each unit = "Hz");
    input Integer nLines;
    input Real targetAmp[48];
    input Real targetPhase[48](each unit = "deg");
    input Real identLevel;
    output Real bound(unit = "N");
  protected
    Real Hre[48, 6];
    Real Him[48, 6];
    Real level[8];
    Real s;
  algorithm
    Hre := ControlFunctions.forcePerAccel(J, M, legStiffness, legDamping, lineFreq, nLines, 1);
    Him := ControlFunctions.forcePerAccel(J, M, legStiffness, legDamping, lineFreq, nLines, 2);
    level := identLevel*ControlFunctions.lineNorms(ControlFunctions.target(targetAmp, targetPhase, nLines, 1),
      ControlFunctions.target(targetAmp, targetPhase, nLines, 2));
    bound := 0.0;
    for p in 1:6 loop
      for l in 1:6 loop
        s := 0.0;
        for i in 1:8 loop
          s := s + level[i]*sqrt(Hre[(i - 1)*6 + l, p]*Hre[(i - 1)*6 + l, p] + Him[(i - 1)*6 + l, p]*Him[(i - 1)*6 + l, p]);
        end for;
        bound := max(bound, s);
      end for;
    end for;
  end identificationPeakForce;

  function realForm "The real 12x12 form [[Re, -Im], [Im, Re]] of line i's 6x6 block"
    input Real Mre[48, 6];
    input Real Mim[48, 6];
    input Integer i;
    output Real R[12, 12];
  algorithm
    for r in 1:6 loop
      for c in 1:6 loop
        R[r, c] := Mre[(i - 1)*6 + r, c];
        R[r, c + 6] := -Mim[(i - 1)*6 + r, c];
        R[r + 6, c] := Mim[(i - 1)*6 + r, c];
        R[r + 6, c + 6] := Mre[(i - 1)*6 + r, c];
      end for;
    end for;
  end realForm;

  function identified "Every active line's H_i = F_i A_i^-1 (inactive lines: 0), stacked 96x6: Re in rows 1..48, Im in rows 49..96 (see rows)"
    // Both parts from one inversion of A_i's real 12x12 form X: A^-1 = X[1:6, 1:6] + j X[7:12, 1:6],
    // Re(F A^-1) = Fre Xre - Fim Xim, Im(F A^-1) = Fre Xim + Fim Xre.
    input Real Fre[48, 6];
    input Real Fim[48, 6];
    input Real Are[48, 6];
    input Real Aim[48, 6];
    input Integer nLines;
    output Real H[96, 6];
  protected
    Real X[12, 12];
    Real sRe;
    Real sIm;
  algorithm
    H := zeros(96, 6);
    for i in 1:8 loop
      if i <= nLines then
        X := Functions.inverse(ControlFunctions.realForm(Are, Aim, i));
        for r in 1:6 loop
          for c in 1:6 loop
            sRe := 0.0;
            sIm := 0.0;
            for m in 1:6 loop
              sRe := sRe + Fre[(i - 1)*6 + r, m]*X[m, c] - Fim[(i - 1)*6 + r, m]*X[m + 6, c];
              sIm := sIm + Fre[(i - 1)*6 + r, m]*X[m + 6, c] + Fim[(i - 1)*6 + r, m]*X[m, c];
            end for;
            H[(i - 1)*6 + r, c] := sRe;
            H[48 + (i - 1)*6 + r, c] := sIm;
          end for;
        end for;
      end if;
    end for;
  end identified;
  function identifiedPart "Part (1: Re, 2: Im) of the identified model H_i = F_i A_i^-1 of every active line (identified)"
    input Real Fre[48, 6];
    input Real Fim[48, 6];
    input Real Are[48, 6];
    input Real Aim[48, 6];
    input Integer nLines;
    input Integer part "1: the real part, 2: the imaginary part";
    output Real P[48, 6];
  protected
    Real H[96, 6];
  algorithm
    H := ControlFunctions.identified(Fre, Fim, Are, Aim, nLines);
    P := ControlFunctions.rows(H, part);
  end identifiedPart;
  function identifiedApply "Part (1: Re, 2: Im) of H z per line, H = F A^-1 the identified model (identified)"
    input Real Fre[48, 6];
    input Real Fim[48, 6];
    input Real Are[48, 6];
    input Real Aim[48, 6];
    input Integer nLines;
    input Real zRe[48];
    input Real zIm[48];
    input Integer part "1: the real part, 2: the imaginary part";
    output Real y[48];
  protected
    Real H[96, 6];
  algorithm
    H := ControlFunctions.identified(Fre, Fim, Are, Aim, nLines);
    y := ControlFunctions.apply(ControlFunctions.rows(H, 1), ControlFunctions.rows(H, 2), zRe, zIm, part);
  end identifiedApply;

  function rows "Part (1: rows 1..48, the Re; 2: rows 49..96, the Im) of a stacked 96x6 matrix"
    input Real M[96, 6];
    input Integer part;
    output Real P[48, 6];
  algorithm
    for k in 1:48 loop
      for c in 1:6 loop
        P[k, c] := if part == 1 then M[k, c] else M[48 + k, c];
      end for;
    end for;
  end rows;

  function identificationCond "Per active line: ||A_i||_F ||A_i^-1||_F of the measured responses (0 for inactive lines)"
    // (its own inversion: holding the inverse for it from identified's would cost a 12x12 block per
    // line stored at every tick of the controller, for one evaluation per campaign)
    input Real Are[48, 6];
    input Real Aim[48, 6];
    input Integer nLines;
    output Real kappa[8];
  protected
    Real R[12, 12];
    Real X[12, 12];
    Real a;
    Real b;
  algorithm
    kappa := zeros(8);
    for i in 1:8 loop
      if i <= nLines then
        R := ControlFunctions.realForm(Are, Aim, i);
        X := Functions.inverse(R);
        a := 0.0;
        b := 0.0;
        for r in 1:12 loop
          for c in 1:12 loop
            a := a + R[r, c]*R[r, c];
            b := b + X[r, c]*X[r, c];
          end for;
        end for;
        // the real form doubles both squared norms
        kappa[i] := sqrt(a*b)/2.0;
      end if;
    end for;
  end identificationCond;

  function identificationSnr "Per active line: RMS response norm of a pattern over the RMS noise norm of a window"
    input Real Are[48, 6];
    input Real Aim[48, 6];
    input Real noisePower[48] "E|n|^2 of one window's phasor, per line and DOF";
    input Integer nLines;
    output Real snr[8];
  protected
    Real signal;
    Real noise;
  algorithm
    snr := zeros(8);
    for i in 1:8 loop
      if i <= nLines then
        signal := 0.0;
        noise := 0.0;
        for c in 1:6 loop
          noise := noise + noisePower[(i - 1)*6 + c];
          for p in 1:6 loop
            signal := signal + Are[(i - 1)*6 + c, p]*Are[(i - 1)*6 + c, p] + Aim[(i - 1)*6 + c, p]*Aim[(i - 1)*6 + c, p];
          end for;
        end for;
        snr[i] := sqrt((signal/6.0)/max(noise, 1.0e-30));
      end if;
    end for;
  end identificationSnr;

  function identificationProblem "0 if every active line passes, 1: a line's SNR is below minSnr, 2: its condition number above maxCond"
    input Real snr[8];
    input Real kappa[8];
    input Real minSnr;
    input Real maxCond;
    input Integer nLines;
    output Integer code;
  algorithm
    code := 0;
    for i in 1:8 loop
      if code == 0 and i <= nLines then
        if not (snr[i] >= minSnr) then
          code := 1;
        elseif not (kappa[i] <= maxCond) then
          code := 2;
        end if;
      end if;
    end for;
  end identificationProblem;

  function identificationLine "The first active line that fails the identification's checks (0: none)"
    input Real snr[8];
    input Real kappa[8];
    input Real minSnr;
    input Real maxCond;
    input Integer nLines;
    output Integer line;
  algorithm
    line := 0;
    for i in 1:8 loop
      if line == 0 and i <= nLines then
        if not (snr[i] >= minSnr and kappa[i] <= maxCond) then
          line := i;
        end if;
      end if;
    end for;
  end identificationLine;

  function errorNormPct "100 max over lines of |A_i - A_target,i|/|A_target,i| (norms over the six DOF; lines without target skipped)"
    input Real errRe[48];
    input Real errIm[48];
    input Real targetRe[48];
    input Real targetIm[48];
    output Real e(unit = "%");
  protected
    Real ne[8];
    Real nt[8];
  algorithm
    ne := ControlFunctions.lineNorms(errRe, errIm);
    nt := ControlFunctions.lineNorms(targetRe, targetIm);
    e := 0.0;
    for i in 1:8 loop
      if nt[i] > 0.0 then
        e := max(e, 100.0*ne[i]/nt[i]);
      end if;
    end for;
  end errorNormPct;

  function noiseLimited "Per line 1.0 if the error is noise sized, |e_i|^2 <= 4 sum_d E|n_id|^2 (1/window + 1/max(1, weight_i)) (and noise was measured), else 0.0"
    // The error of a window `window` long holds that window's noise (E|n|^2/window, noisePower
    // being the floor of one windowTime window) and the drive's own, left by the measurements
    // it was averaged from (E|n|^2/S, S = weight, at least one window); twice the RMS of that
    // sum is exceeded by pure noise with a probability below 1e-5.
    input Real errRe[48];
    input Real errIm[48];
    input Real noisePower[48];
    input Real window;
    input Real weight[8];
    output Real limited[8];
  protected
    Real e;
    Real n;
  algorithm
    for i in 1:8 loop
      e := 0.0;
      n := 0.0;
      for c in 1:6 loop
        e := e + errRe[(i - 1)*6 + c]*errRe[(i - 1)*6 + c] + errIm[(i - 1)*6 + c]*errIm[(i - 1)*6 + c];
        n := n + noisePower[(i - 1)*6 + c];
      end for;
      limited[i] := if n > 0.0 and e <= 4.0*n*(1.0/window + 1.0/max(weight[i], 1.0)) then 1.0 else 0.0;
    end for;
  end noiseLimited;

  function averageWeight "Per line: summed window length of the noise-limited windows being averaged"
    input Real previous[8];
    input Real limited[8];
    input Real window "this window's length, in windowTime";
    output Real weight[8];
  algorithm
    for i in 1:8 loop
      weight[i] := if limited[i] > 0.5 then previous[i] + window else window;
    end for;
  end averageWeight;

  function nextWindowFactor "The next window's length in windowTime: doubled (up to maxFactor) when every active line is noise limited, else kept"
    input Integer window;
    input Real limited[8];
    input Integer nLines;
    input Integer maxFactor;
    output Integer next;
  protected
    Boolean all;
  algorithm
    all := true;
    for i in 1:8 loop
      if i <= nLines and limited[i] < 0.5 then
        all := false;
      end if;
    end for;
    next := if all then min(2*window, maxFactor) else window;
  end nextWindowFactor;

  function tQuantile975 "Student's t 97.5 % quantile for dof degrees of freedom (Cornish-Fisher series)"
    input Real dof;
    output Real t;
  protected
    Real z;
  algorithm
    z := 1.959964;
    t := z + (z*z*z + z)/(4.0*dof) + (5.0*z*z*z*z*z + 16.0*z*z*z + 3.0*z)/(96.0*dof*dof)
      + (3.0*z*z*z*z*z*z*z + 19.0*z*z*z*z*z + 17.0*z*z*z - 15.0*z)/(384.0*dof*dof*dof);
  end tQuantile975;

  function amplitudeCiPct "95 % half-width of each amplitude error (%): t sigma/target, sigma^2 = E|n|^2/2 per component"
    input Real noisePower[48] "E|n|^2 of this window's phasor";
    input Real targetAmp[48];
    input Integer nLines;
    input Integer noiseWindows "the floor's windows: 2 noiseWindows degrees of freedom";
    output Real ci[48](each unit = "%");
  protected
    Real t;
    Real lineMax;
  algorithm
    t := ControlFunctions.tQuantile975(2.0*max(1, noiseWindows));
    for i in 1:8 loop
      lineMax := 0.0;
      for c in 1:6 loop
        lineMax := max(lineMax, targetAmp[(i - 1)*6 + c]);
      end for;
      for c in 1:6 loop
        ci[(i - 1)*6 + c] := if i > nLines or lineMax <= 0.0 or noiseWindows < 1 then 0.0
          else 100.0*t*sqrt(noisePower[(i - 1)*6 + c]/2.0)/(if targetAmp[(i - 1)*6 + c] > 0.0
            then targetAmp[(i - 1)*6 + c] else lineMax);
      end for;
    end for;
  end amplitudeCiPct;

  function phaseCiDeg "95 % half-width of each relative phase error (deg), the reference's (Ax, line 1) noise included"
    input Real noisePower[48];
    input Real re[48] "measured phasors";
    input Real im[48];
    input Real targetAmp[48];
    input Integer nLines;
    input Integer noiseWindows;
    output Real ci[48](each unit = "deg");
  protected
    Real t;
    Real refVar;
    Real v;
  algorithm
    t := ControlFunctions.tQuantile975(2.0*max(1, noiseWindows));
    refVar := (noisePower[1]/2.0)/max(re[1]*re[1] + im[1]*im[1], 1.0e-30);
    for k in 1:48 loop
      v := (noisePower[k]/2.0)/max(re[k]*re[k] + im[k]*im[k], 1.0e-30) + refVar;
      ci[k] := if k == 1 or k > 6*nLines or targetAmp[k] <= 0.0 or noiseWindows < 1 then 0.0
        else t*sqrt(v)*180.0/3.14159265358979323846;
    end for;
  end phaseCiDeg;

  function guardErrorsPct "100 (measured - target)/max(target, a tenth of the line's largest target in the DOF's own unit): the guards' amplitude errors"
    // Translations (m/s2) and rotations (rad/s2) are compared within their own group: a
    // rotation's size in m/s2 depends on a length. A line whose targets of one group are all
    // zero judges that group against the other's largest converted at the upper joint circle
    // (alpha R_p is the translation a rotation alpha gives there).
    input Real amp[48];
    input Real targetAmp[48];
    input Integer nLines;
    input Real upperRadius(unit = "m") "R_p: converts between the two groups";
    output Real e[48](each unit = "%");
  protected
    Real maxTranslation;
    Real maxRotation;
    Real reference;
  algorithm
    for i in 1:8 loop
      maxTranslation := 0.0;
      maxRotation := 0.0;
      for c in 1:3 loop
        maxTranslation := max(maxTranslation, targetAmp[(i - 1)*6 + c]);
        maxRotation := max(maxRotation, targetAmp[(i - 1)*6 + c + 3]);
      end for;
      for c in 1:6 loop
        reference := if c <= 3 then (if maxTranslation > 0.0 then maxTranslation else maxRotation*upperRadius)
          else (if maxRotation > 0.0 then maxRotation else maxTranslation/upperRadius);
        e[(i - 1)*6 + c] := if i > nLines or reference <= 0.0 then 0.0
          else 100.0*(amp[(i - 1)*6 + c] - targetAmp[(i - 1)*6 + c])/max(targetAmp[(i - 1)*6 + c], 0.1*reference);
      end for;
    end for;
  end guardErrorsPct;

  function argMaxAbs "Index k of the largest |x[k]| (1 if all are zero or NaN)"
    input Real x[48];
    output Integer k;
  protected
    Real m;
  algorithm
    k := 1;
    m := -1.0;
    for j in 1:48 loop
      if abs(x[j]) > m then
        m := abs(x[j]);
        k := j;
      end if;
    end for;
  end argMaxAbs;

  // ---- the state machine's successor and decision functions ------------------------------

  function isStop "True for the terminal stop states 6, 7, 10 and 11 (ramped down to zero, never left)"
    input Integer state;
    output Boolean stop;
  algorithm
    stop := state == 6 or state == 7 or state == 10 or state == 11;
  end isStop;

  function successor "State of this tick from the previous tick's state machine (MVP.Controller state codes)"
    input Integer previousState;
    input Integer parameterProblem;
    input Boolean evaluated "the previous tick evaluated a window";
    input Integer decision "the previous tick's decision (if evaluated)";
    input Boolean phaseEnded "the previous tick ended its phase";
    input Boolean enabled "the previous tick's input enable was >= 0.5";
    input Boolean noiseCheckDue "the noise check has windows left to measure";
    output Integer state;
  algorithm
    if previousState == 0 then
      state := if parameterProblem <> 0 then 7 elseif not enabled then 8 elseif noiseCheckDue then 9 else 1;
    elseif not enabled and not ControlFunctions.isStop(previousState)
        and not (evaluated and ControlFunctions.isStop(decision)) then
      state := 8;
    elseif previousState == 8 then
      state := if noiseCheckDue then 9 else 1;
    elseif evaluated then
      state := decision;
    elseif not phaseEnded then
      state := previousState;
    elseif previousState == 1 then
      state := 2;
    elseif previousState == 2 then
      state := 3;
    else
      state := previousState;
    end if;
  end successor;

  function decide "State after an evaluated window (MVP.Controller state codes)"
    input Integer state "3 acquiring, 4 converged, 5 finished (monitoring), 9 noise check";
    input Integer pattern "identification pattern measured (1..6), 0 for a drive level";
    input Boolean valid "every measured phasor is finite";
    input Boolean noiseDone "this was the last window of the noise check";
    input Boolean identified "after pattern 6: every line's SNR and condition number pass";
    input Boolean identWithinLimit "the identified F_0 stays below forceLimit";
    input Boolean overAbortLimit "a line-DOF's |amplitude error| is beyond abortErrPct";
    input Boolean withinTolerance;
    input Boolean lastIteration "maxIterations updates are done";
    input Boolean grewAgain "the error grew again after a step back";
    input Boolean stalled "no improvement for stallIterations updates while beyond warnErrPct";
    input Boolean nextWithinLimit "F_(j+1) stays below forceLimit";
    output Integer decision;
  algorithm
    if not valid then
      decision := 7;
    elseif state == 9 then
      decision := if noiseDone then 1 else 9;
    elseif pattern > 0 then
      decision := if pattern < 6 then 1 elseif not identified then 10 elseif not identWithinLimit then 6 else 1;
    elseif overAbortLimit then
      decision := 11;
    elseif state <> 3 then
      decision := state;
    elseif withinTolerance then
      decision := 4;
    elseif lastIteration then
      decision := 5;
    elseif grewAgain or stalled then
      decision := 11;
    elseif not nextWithinLimit then
      decision := 6;
    else
      decision := 1;
    end if;
  end decide;

  function abortCode "Why a drive-level window aborts (output abortReason): 1 limit, 2 growth, 3 stall, else 0"
    input Boolean overAbortLimit;
    input Boolean grewAgain;
    input Boolean stalled;
    output Integer code;
  algorithm
    code := if overAbortLimit then 1 elseif grewAgain then 2 elseif stalled then 3 else 0;
  end abortCode;

  function peakForceBound "Largest sum over lines of |F_il| over the legs: a bound on the peak leg force (N)"
    // |sum_i |F_il| sin(w_i t + arg F_il)| <= sum_i |F_il|; between two levels,
    // a ramp (1 - r) F_a + r F_b stays below the larger of the two bounds.
    input Real Fre[48](each unit = "N");
    input Real Fim[48](each unit = "N");
    output Real bound(unit = "N");
  protected
    Real s;
  algorithm
    bound := 0.0;
    for l in 1:6 loop
      s := 0.0;
      for i in 1:8 loop
        s := s + sqrt(Fre[(i - 1)*6 + l]*Fre[(i - 1)*6 + l] + Fim[(i - 1)*6 + l]*Fim[(i - 1)*6 + l]);
      end for;
      bound := max(bound, s);
    end for;
  end peakForceBound;
  annotation(Documentation(info = "<html>
<p>The functions of <b>Controller</b>: parameter checks (the parameterProblem codes, whose texts the
FMU logs), the model H(w) of eq. (11) per line and its rotation by the loop delay, the secant
(Broyden) model update, the phase clock, drive synthesis, phasor measurement, errors and the state
machine's successor and decision functions. Up to 8 lines of 6 components are stacked in
48-vectors, element (line - 1)*6 + c. Written for Rumoca's GALEC target (single-precision C).</p>
</html>"));
end ControlFunctions;
