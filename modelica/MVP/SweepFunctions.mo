within MVP;
package SweepFunctions "Functions of MVP.SweepController: the sweep's frequency, the profile, the FRF table, the tracking fit, the checks"
  // Stacking: breakpoint b, DOF d is element (b - 1)*6 + d of bpAmp and bpPhase; table point i,
  // leg l, DOF d is element (i - 1)*36 + (l - 1)*6 + d of hinvRe and hinvIm (H = force per
  // acceleration, row l a leg force, column d a DOF). Everything returns Reals (flags 1.0 / 0.0)
  // so that the block's state machine stays within the GALEC rules (see SweepController).

  constant Integer maxBreakpoints = 16 "capacity of the profile's breakpoint table";
  constant Integer maxTable = 64 "capacity of the FRF table";
  constant Real twoPi = 6.28318530717958647692;

  // ---- parameter problems: code, then 'name: what is required' (the FMU's log) -------------
  constant Integer problemSamplePeriod = 1 "samplePeriod: must be > 0 s and < 1 s";
  constant Integer problemFrequencies = 2 "startFreq, stopFreq: must satisfy 0 < startFreq < stopFreq < the Nyquist frequency 0.5/samplePeriod";
  constant Integer problemRate = 3 "sweepRateOct, sweepRateHz: exactly one must be > 0 (oct/min for a logarithmic sweep, Hz/s for a linear one), and the sweep must last less than 1500 s";
  constant Integer problemRamps = 4 "initialRampTime, rampTime, settleTime, blockTime: the ramps at least one samplePeriod, settleTime >= 0 s, blockTime 0..10 s";
  constant Integer problemBreakpoints = 5 "nBreakpoints, bpFreq, bpAmp, bpPhase: 1..16 breakpoints, frequencies increasing and spanning startFreq..stopFreq (one breakpoint: a flat profile), amplitudes finite and >= 0 (a DOF > 0 at every breakpoint or 0 at every one), Ax > 0";
  constant Integer problemTable = 6 "nTable, tableFreq, hinvRe, hinvIm: 2..64 points, frequencies increasing and spanning startFreq..stopFreq, every entry finite";
  constant Integer problemBands = 7 "warnAmpPct, warnPhaseDeg, abortAmpPct, abortPhaseDeg: every band > 0 and each abort band >= its warning band";
  constant Integer problemLaw = 8 "updateLaw, correctionGain, alpha: updateLaw 0 (proportional, alpha) or 1 (model step, correctionGain), both gains in (0, 2]";
  constant Integer problemForceLimit = 9 "forceLimit: must be > 0 N and above the peak leg force of the drive at startFreq";
  constant Integer problemSensors = 10 "nSensors, sensorEnabled, sensorWeight, sensorPosition, sensorDirection: 6..12 channels, the channels in use must determine the six DOF";
  constant Integer problemIoDelay = 11 "ioDelay: must be >= 0 s and below 0.1 s";

  function flag "1.0 if x > 0, else 0.0 (NaN: 0.0)"
    input Real x;
    output Real y;
  algorithm
    y := if x > 0.0 then 1.0 else 0.0;
  end flag;

  function enabledValue "1.0 if enable >= 0.5, else 0.0 (NaN: 0.0)"
    input Real enable;
    output Real y;
  algorithm
    y := if enable >= 0.5 then 1.0 else 0.0;
  end enabledValue;

  function lawWeight "1.0 for updateLaw 1 (model step), 0.0 otherwise"
    input Integer updateLaw;
    output Real y;
  algorithm
    y := if updateLaw == 1 then 1.0 else 0.0;
  end lawWeight;

  function toInteger "Nearest integer of x (x >= 0)"
    input Real x;
    output Integer k;
  algorithm
    k := integer(floor(x + 0.5));
  end toInteger;

  function sweepTicks "Ticks the sweep from startFreq to stopFreq lasts: logarithmic at rateOct oct/min, else linear at rateHz Hz/s"
    input Real startFreq;
    input Real stopFreq;
    input Real rateOct;
    input Real rateHz;
    input Real samplePeriod;
    output Real n;
  protected
    Real duration;
  algorithm
    if rateOct > 0.0 then
      duration := 60.0*log(stopFreq/startFreq)/(log(2.0)*rateOct);
    elseif rateHz > 0.0 then
      duration := (stopFreq - startFreq)/rateHz;
    else
      duration := 0.0;
    end if;
    n := floor(duration/samplePeriod + 0.5);
  end sweepTicks;

  function frequency "The sweep's frequency after k ticks: startFreq exp(ln2 rateOct/60 k samplePeriod) or startFreq + rateHz k samplePeriod, at most stopFreq"
    // computed from the tick count at every tick, never by repeated multiplication (which would
    // lose the rate in single precision)
    input Real k;
    input Real startFreq;
    input Real stopFreq;
    input Real rateOct;
    input Real rateHz;
    input Real samplePeriod;
    output Real f(unit = "Hz");
  algorithm
    if rateOct > 0.0 then
      f := startFreq*exp(0.69314718055994530942*rateOct/60.0*(k*samplePeriod));
    else
      f := startFreq + rateHz*(k*samplePeriod);
    end if;
    f := min(f, stopFreq);
  end frequency;

  function wrapFlag "1.0 when the phase theta + dtheta reaches 2 pi (a period of the drive ends at this tick)"
    input Real theta;
    input Real dtheta;
    output Real y;
  algorithm
    y := if theta + dtheta >= twoPi then 1.0 else 0.0;
  end wrapFlag;

  function raisedCosine "(1 - cos(pi p))/2 of the ramp's progress p in 0..1"
    input Real p;
    output Real r;
  algorithm
    r := 0.5 - 0.5*cos(3.14159265358979323846*p);
  end raisedCosine;

  function profile "Part of the profile at f (1: Re, 2: Im of the target phasor, 3: amplitude, 4: phase in deg): amplitude log-log, phase linear in log f between breakpoints, the end values outside"
    input Real f(unit = "Hz");
    input Integer nBreakpoints;
    input Real bpFreq[16];
    input Real bpAmp[96];
    input Real bpPhase[96];
    input Integer part;
    output Real z[6];
  protected
    Integer b;
    Real t;
    Real amp;
    Real phase;
  algorithm
    b := 1;
    amp := 0.0;
    phase := 0.0;
    for i in 1:15 loop
      if i < nBreakpoints - 1 and f >= bpFreq[i + 1] then
        b := i + 1;
      end if;
    end for;
    if nBreakpoints < 2 then
      t := 0.0;
    else
      t := (log(f) - log(bpFreq[b]))/(log(bpFreq[b + 1]) - log(bpFreq[b]));
      t := max(0.0, min(1.0, t));
    end if;
    for d in 1:6 loop
      if nBreakpoints < 2 then
        amp := bpAmp[d];
        phase := bpPhase[d];
      else
        phase := (1.0 - t)*bpPhase[(b - 1)*6 + d] + t*bpPhase[b*6 + d];
        if bpAmp[(b - 1)*6 + d] > 0.0 and bpAmp[b*6 + d] > 0.0 then
          amp := exp((1.0 - t)*log(bpAmp[(b - 1)*6 + d]) + t*log(bpAmp[b*6 + d]));
        else
          amp := 0.0;
        end if;
      end if;
      if part == 1 then
        z[d] := amp*cos(phase*3.14159265358979323846/180.0);
      elseif part == 2 then
        z[d] := amp*sin(phase*3.14159265358979323846/180.0);
      elseif part == 3 then
        z[d] := amp;
      else
        z[d] := phase;
      end if;
    end for;
  end profile;

  function forcePerAccel "Part (1: Re, 2: Im) of H(f) e^(+j 2 pi f ioDelay), 36 row-major (leg, DOF), interpolated from the table: f^2 H linear in f between points (smooth where H has its modes' structure: f^2 H of a mass-spring-damper is a quadratic in f), the end values outside"
    input Real f(unit = "Hz");
    input Integer nTable;
    input Real tableFreq[64];
    input Real hinvRe[2304];
    input Real hinvIm[2304];
    input Real ioDelay(unit = "s");
    input Integer part;
    output Real H[36];
  protected
    Integer i;
    Real t;
    Real fc;
    Real wa;
    Real wb;
    Real re;
    Real im;
    Real c;
    Real s;
  algorithm
    i := 1;
    re := 0.0;
    im := 0.0;
    for k in 1:63 loop
      if k < nTable - 1 and f >= tableFreq[k + 1] then
        i := k + 1;
      end if;
    end for;
    fc := max(tableFreq[1], min(tableFreq[max(nTable, 2)], f));
    t := (fc - tableFreq[i])/(tableFreq[i + 1] - tableFreq[i]);
    t := max(0.0, min(1.0, t));
    wa := (1.0 - t)*tableFreq[i]*tableFreq[i]/(fc*fc);
    wb := t*tableFreq[i + 1]*tableFreq[i + 1]/(fc*fc);
    c := cos(twoPi*f*ioDelay);
    s := sin(twoPi*f*ioDelay);
    for k in 1:36 loop
      re := wa*hinvRe[(i - 1)*36 + k] + wb*hinvRe[i*36 + k];
      im := wa*hinvIm[(i - 1)*36 + k] + wb*hinvIm[i*36 + k];
      H[k] := if part == 1 then re*c - im*s else re*s + im*c;
    end for;
  end forcePerAccel;

  function apply "Part (1: Re, 2: Im) of H z (H 36 row-major 6x6, z a complex 6-vector)"
    input Real Hre[36];
    input Real Him[36];
    input Real zRe[6];
    input Real zIm[6];
    input Integer part;
    output Real y[6];
  protected
    Real re;
    Real im;
  algorithm
    re := 0.0;
    im := 0.0;
    for l in 1:6 loop
      re := 0.0;
      im := 0.0;
      for d in 1:6 loop
        re := re + Hre[(l - 1)*6 + d]*zRe[d] - Him[(l - 1)*6 + d]*zIm[d];
        im := im + Hre[(l - 1)*6 + d]*zIm[d] + Him[(l - 1)*6 + d]*zRe[d];
      end for;
      y[l] := if part == 1 then re else im;
    end for;
  end apply;

  function drive "Part (1: Re, 2: Im) of the drive H(f) A_target(f) + correction at f"
    input Real f(unit = "Hz");
    input Integer nTable;
    input Real tableFreq[64];
    input Real hinvRe[2304];
    input Real hinvIm[2304];
    input Real ioDelay(unit = "s");
    input Integer nBreakpoints;
    input Real bpFreq[16];
    input Real bpAmp[96];
    input Real bpPhase[96];
    input Real corrRe[6];
    input Real corrIm[6];
    input Integer part;
    output Real F[6];
  protected
    Real Hre[36];
    Real Him[36];
    Real tRe[6];
    Real tIm[6];
  algorithm
    Hre := forcePerAccel(f, nTable, tableFreq, hinvRe, hinvIm, ioDelay, 1);
    Him := forcePerAccel(f, nTable, tableFreq, hinvRe, hinvIm, ioDelay, 2);
    tRe := profile(f, nBreakpoints, bpFreq, bpAmp, bpPhase, 1);
    tIm := profile(f, nBreakpoints, bpFreq, bpAmp, bpPhase, 2);
    F := apply(Hre, Him, tRe, tIm, part) + (if part == 1 then corrRe else corrIm);
  end drive;

  function correction "Part (1: Re, 2: Im) of the correction after a block: c - g H(f) (A - A_target(f)), or c where the block is not evaluated (use = 0) or its phasors are not finite"
    input Real f(unit = "Hz");
    input Integer nTable;
    input Real tableFreq[64];
    input Real hinvRe[2304];
    input Real hinvIm[2304];
    input Real ioDelay(unit = "s");
    input Real errRe[6];
    input Real errIm[6];
    input Real gain;
    input Real use;
    input Real corrRe[6];
    input Real corrIm[6];
    input Integer part;
    output Real c[6];
  protected
    Real Hre[36];
    Real Him[36];
    Real step[6];
    Real finite;
  algorithm
    Hre := zeros(36);
    Him := zeros(36);
    step := zeros(6);
    c := if part == 1 then corrRe else corrIm;
    finite := 1.0;
    for d in 1:6 loop
      if not (abs(errRe[d]) < 1e30 and abs(errIm[d]) < 1e30) then
        finite := 0.0;
      end if;
    end for;
    if use > 0.5 and finite > 0.5 then
      Hre := forcePerAccel(f, nTable, tableFreq, hinvRe, hinvIm, ioDelay, 1);
      Him := forcePerAccel(f, nTable, tableFreq, hinvRe, hinvIm, ioDelay, 2);
      step := apply(Hre, Him, errRe, errIm, part);
      c := c - gain*step;
    end if;
  end correction;

  function fit "Part (1: Re, 2: Im) of the least-squares phasors a = Re sin(theta) + Im cos(theta) over a block: exact for a steady sine whatever the block's length"
    input Real sss;
    input Real scc;
    input Real ssc;
    input Real sas[6];
    input Real sac[6];
    input Integer part;
    output Real z[6];
  protected
    Real det;
  algorithm
    det := 0.0;
    det := sss*scc - ssc*ssc;
    for d in 1:6 loop
      z[d] := if part == 1 then (scc*sas[d] - ssc*sac[d])/det else (sss*sac[d] - ssc*sas[d])/det;
    end for;
  end fit;

  function peak "Largest |F_l| over the legs (N): the peak force of a drive"
    input Real Fre[6];
    input Real Fim[6];
    output Real p;
  algorithm
    p := 0.0;
    for l in 1:6 loop
      p := max(p, sqrt(Fre[l]*Fre[l] + Fim[l]*Fim[l]));
    end for;
  end peak;

  function errors "Part of a block's errors against the target at f (1: amplitude %, 2: phase deg relative to Ax, wrapped to [-180, 180), 3: measured relative phase deg): 0 where a DOF's target is 0"
    input Real re[6];
    input Real im[6];
    input Real amp[6];
    input Real phaseDeg[6];
    input Integer part;
    output Real e[6];
  protected
    Real reference;
    Real phase;
    Real d360;
  algorithm
    phase := 0.0;
    d360 := 0.0;
    reference := atan2(im[1], re[1])*180.0/3.14159265358979323846 - phaseDeg[1];
    for d in 1:6 loop
      phase := atan2(im[d], re[d])*180.0/3.14159265358979323846 - reference;
      d360 := phase - phaseDeg[d] + 180.0;
      d360 := d360 - 360.0*floor(d360/360.0) - 180.0;
      if part == 1 then
        e[d] := if amp[d] > 0.0 then 100.0*(sqrt(re[d]*re[d] + im[d]*im[d])/amp[d] - 1.0) else 0.0;
      elseif part == 2 then
        e[d] := if amp[d] > 0.0 then d360 else 0.0;
      else
        e[d] := d360 + phaseDeg[d];
      end if;
    end for;
  end errors;

  function beyond "Per block: 0, or the first DOF (1..6) whose |amplitude error| exceeds its band (part 1), or whose |phase error| does (part 2); NaN counts as beyond"
    input Real e[6];
    input Real band[6];
    output Real k;
  algorithm
    k := 0.0;
    for d in 6:-1:1 loop
      if not (abs(e[d]) <= band[d]) then
        k := d;
      end if;
    end for;
  end beyond;

  function largest "The DOF (1..6) of the largest |x[d]|"
    input Real x[6];
    output Real k;
  protected
    Real m;
  algorithm
    k := 1.0;
    m := abs(x[1]);
    for d in 1:6 loop
      if abs(x[d]) > m then
        k := d;
        m := abs(x[d]);
      end if;
    end for;
  end largest;

  function maxAbs "max |x[d]|; NaN if any x[d] is NaN"
    input Real x[6];
    output Real m;
  algorithm
    m := 0.0;
    for d in 1:6 loop
      if not (abs(x[d]) <= m) then
        m := abs(x[d]) + 0.0*x[d];
      end if;
    end for;
  end maxAbs;

  function magnitudes "|re + j im| elementwise (6)"
    input Real re[6];
    input Real im[6];
    output Real a[6];
  algorithm
    for d in 1:6 loop
      a[d] := sqrt(re[d]*re[d] + im[d]*im[d]);
    end for;
  end magnitudes;

  function dofAcceleration "The 6-DOF acceleration R y of the channels in use"
    input Real R[6, 12];
    input Real y[12];
    input Real inUse[12];
    output Real a[6];
  algorithm
    for d in 1:6 loop
      a[d] := 0.0;
      for k in 1:12 loop
        if inUse[k] > 0.5 then
          a[d] := a[d] + R[d, k]*y[k];
        end if;
      end for;
    end for;
  end dofAcceleration;

  function increasing "True if x[1..n] is finite and strictly increasing"
    input Real x[:];
    input Integer n;
    output Boolean ok;
  algorithm
    ok := n >= 1 and n <= size(x, 1);
    for i in 1:size(x, 1) loop
      if i <= n and not (abs(x[i]) < 1e30) then
        ok := false;
      end if;
      if i > 1 and i <= n and not (x[i] > x[i - 1]) then
        ok := false;
      end if;
    end for;
  end increasing;

  function breakpointsValid "The profile's table as problemBreakpoints requires"
    input Integer nBreakpoints;
    input Real bpFreq[16];
    input Real bpAmp[96];
    input Real bpPhase[96];
    input Real startFreq;
    input Real stopFreq;
    output Boolean ok;
  protected
    Integer positive;
  algorithm
    positive := 0;
    ok := nBreakpoints >= 1 and nBreakpoints <= 16 and increasing(bpFreq, nBreakpoints) and bpFreq[1] > 0.0;
    if ok and nBreakpoints > 1 then
      ok := bpFreq[1] <= startFreq*(1.0 + 1e-6) and bpFreq[nBreakpoints] >= stopFreq*(1.0 - 1e-6);
    end if;
    for d in 1:6 loop
      positive := 0;
      for b in 1:16 loop
        if b <= nBreakpoints then
          if not (bpAmp[(b - 1)*6 + d] >= 0.0 and bpAmp[(b - 1)*6 + d] < 1e30 and abs(bpPhase[(b - 1)*6 + d]) < 1e30) then
            ok := false;
          end if;
          if bpAmp[(b - 1)*6 + d] > 0.0 then
            positive := positive + 1;
          end if;
        end if;
      end for;
      if positive <> 0 and positive <> min(max(nBreakpoints, 1), 16) then
        ok := false;
      end if;
      if d == 1 and positive == 0 then
        ok := false;
      end if;
    end for;
  end breakpointsValid;

  function tableValid "The FRF table as problemTable requires"
    input Integer nTable;
    input Real tableFreq[64];
    input Real hinvRe[2304];
    input Real hinvIm[2304];
    input Real startFreq;
    input Real stopFreq;
    output Boolean ok;
  algorithm
    ok := nTable >= 2 and nTable <= 64 and increasing(tableFreq, nTable) and tableFreq[1] > 0.0;
    if ok then
      ok := tableFreq[1] <= startFreq*(1.0 + 1e-6) and tableFreq[nTable] >= stopFreq*(1.0 - 1e-6);
    end if;
    for k in 1:2304 loop
      if k <= 36*nTable and not (abs(hinvRe[k]) < 1e30 and abs(hinvIm[k]) < 1e30) then
        ok := false;
      end if;
    end for;
  end tableValid;

  function bandsValid "The warning and abort bands as problemBands requires"
    input Real warnAmp[6];
    input Real warnPhase[6];
    input Real abortAmp[6];
    input Real abortPhase[6];
    output Boolean ok;
  algorithm
    ok := true;
    for d in 1:6 loop
      if not (warnAmp[d] > 0.0 and warnPhase[d] > 0.0 and abortAmp[d] >= warnAmp[d] and abortPhase[d] >= warnPhase[d]
          and abortAmp[d] < 1e30 and abortPhase[d] < 1e30) then
        ok := false;
      end if;
    end for;
  end bandsValid;

  function parameterProblem "First invalid parameter of the sweep controller: 0 if none, else one of the problem* codes"
    input Real samplePeriod;
    input Real startFreq;
    input Real stopFreq;
    input Real rateOct;
    input Real rateHz;
    input Real initialRampTime;
    input Real rampTime;
    input Real settleTime;
    input Real blockTime;
    input Integer nBreakpoints;
    input Real bpFreq[16];
    input Real bpAmp[96];
    input Real bpPhase[96];
    input Integer nTable;
    input Real tableFreq[64];
    input Real hinvRe[2304];
    input Real hinvIm[2304];
    input Real warnAmp[6];
    input Real warnPhase[6];
    input Real abortAmp[6];
    input Real abortPhase[6];
    input Integer updateLaw;
    input Real correctionGain;
    input Real alpha;
    input Real forceLimit;
    input Real ioDelay;
    input Integer nSensors;
    input Real sensorEnabled[12];
    input Real sensorWeight[12];
    input Real sensorCondition "condition number of the weighted S'S of the channels in use";
    output Integer code;
  protected
    Real Fre[6];
    Real Fim[6];
    Real duration;
  algorithm
    code := 0;
    Fre := zeros(6);
    Fim := zeros(6);
    duration := sweepTicks(startFreq, stopFreq, rateOct, rateHz, max(samplePeriod, 1e-9))*max(samplePeriod, 1e-9);
    if not (samplePeriod > 0.0 and samplePeriod < 1.0) then
      code := problemSamplePeriod;
    elseif not (startFreq > 0.0 and stopFreq > startFreq and stopFreq < 0.5/samplePeriod) then
      code := problemFrequencies;
    elseif not ((rateOct > 0.0 and rateHz == 0.0 or rateOct == 0.0 and rateHz > 0.0) and duration < 1500.0) then
      code := problemRate;
    elseif not (initialRampTime >= samplePeriod and rampTime >= samplePeriod and settleTime >= 0.0 and blockTime >= 0.0
        and blockTime <= 10.0) then
      code := problemRamps;
    elseif not breakpointsValid(nBreakpoints, bpFreq, bpAmp, bpPhase, startFreq, stopFreq) then
      code := problemBreakpoints;
    elseif not tableValid(nTable, tableFreq, hinvRe, hinvIm, startFreq, stopFreq) then
      code := problemTable;
    elseif not bandsValid(warnAmp, warnPhase, abortAmp, abortPhase) then
      code := problemBands;
    elseif not ((updateLaw == 0 or updateLaw == 1) and correctionGain > 0.0 and correctionGain <= 2.0 and alpha > 0.0
        and alpha <= 2.0) then
      code := problemLaw;
    elseif not (nSensors >= 6 and nSensors <= 12 and ControlFunctions.zeroOrOne(sensorEnabled, nSensors)
        and ControlFunctions.allWithin12(sensorWeight, 1e-30, 1e30) and sensorCondition < 1e7) then
      code := problemSensors;
    elseif not (ioDelay >= 0.0 and ioDelay < 0.1) then
      code := problemIoDelay;
    else
      Fre := drive(startFreq, nTable, tableFreq, hinvRe, hinvIm, ioDelay, nBreakpoints, bpFreq, bpAmp, bpPhase,
        zeros(6), zeros(6), 1);
      Fim := drive(startFreq, nTable, tableFreq, hinvRe, hinvIm, ioDelay, nBreakpoints, bpFreq, bpAmp, bpPhase,
        zeros(6), zeros(6), 2);
      if not (forceLimit > 0.0 and peak(Fre, Fim) < forceLimit) then
        code := problemForceLimit;
      end if;
    end if;
  end parameterProblem;
  annotation(Documentation(info = "<html><p>The functions of <b>SweepController</b>: the sweep's duration and
its frequency from the tick count, the phase's wrap, the raised-cosine ramp, the profile between
breakpoints (amplitude log-log, phase linear in log frequency), H interpolated from the table
(f^2 H linear in f) and rotated by the loop delay, the drive H A_target + c and its correction
c - g H e, the tracking filter's least-squares fit of a block, the errors against the profile, the
bands, and the parameter checks (the problem* constants: code and the FMU's log text). Every result
is a Real, flags as 1.0 / 0.0, so the block's state machine meets the GALEC rules.</p></html>"));
end SweepFunctions;
