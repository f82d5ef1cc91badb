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
  // fails (python/mvp/controller_export.py copies these lines into the FMU).
  constant Integer problemSamplePeriod = 1 "samplePeriod: must be > 0 s and < 1 s";
  constant Integer problemNLines = 2 "nLines: must be 1..8";
  constant Integer problemLineFreq = 3 "lineFreq: every active line must be finite, above 0 Hz, below the Nyquist frequency 0.5/samplePeriod, and distinct";
  constant Integer problemWindowTime = 4 "windowTime: must be a whole number of samples and of periods of every active line";
  constant Integer problemTargetAmp = 5 "targetAmp: must be finite and >= 0, and targetAmp[1] (Ax at line 1, the phase reference) > 0";
  constant Integer problemTargetPhase = 6 "targetPhase: must be finite";
  constant Integer problemSensorToDof = 7 "sensorToDof: must be finite and non-singular (condition number below 1e5)";
  constant Integer problemGain = 8 "gain: must be > 0 and <= 2";
  constant Integer problemLineGain = 9 "lineGain: must be 0..2";
  constant Integer problemSettleTime = 10 "settleTime: must be >= 0 s";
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

  function parameterProblem "First invalid controller parameter: 0 if none, else one of the problem* codes"
    input Real samplePeriod;
    input Integer nLines;
    input Real lineFreq[8];
    input Real windowTime;
    input Real targetAmp[48];
    input Real targetPhase[48];
    input Real sensorToDof[36];
    input Real gain;
    input Real lineGain[8];
    input Real settleTime;
    input Real rampTime;
    input Real initialRampTime;
    input Integer maxIterations;
    input Real ampTolPct;
    input Real phaseTolDeg;
    input Real forceLimit;
    input Real initialPeakForce(unit = "N") "peak leg force of F_0 (see initialPeakForce)";
    input Real modelParameters[9] "payloadMass, payloadInertia[1..3], payloadComHeight, massScale, inertiaScale, legStiffness, legDamping";
    output Integer code;
  protected
    Real samples;
    Real periods;
    Boolean bad;
    Real kappa;
  algorithm
    code := 0;
    bad := false;
    samples := 0.0;
    periods := 0.0;
    kappa := 0.0;
    if not (samplePeriod > 0.0 and samplePeriod < 1.0) then
      code := ControlFunctions.problemSamplePeriod;
    elseif nLines < 1 or nLines > 8 then
      code := ControlFunctions.problemNLines;
    else
      for i in 1:8 loop
        if i <= nLines then
          if not (lineFreq[i] > 0.0 and lineFreq[i] < 0.5/samplePeriod) then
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
        samples := windowTime/samplePeriod;
        if not (windowTime > 0.0 and windowTime < 1.0e4) then
          bad := true;
        elseif abs(samples - floor(samples + 0.5)) > 1.0e-3 + 1.0e-5*samples then
          bad := true;
        end if;
        for i in 1:8 loop
          if i <= nLines then
            periods := lineFreq[i]*windowTime;
            if abs(periods - floor(periods + 0.5)) > 1.0e-3 + 1.0e-5*periods then
              bad := true;
            end if;
          end if;
        end for;
        kappa := ControlFunctions.conditionNumber(ControlFunctions.rowMajor(sensorToDof));
        if bad then
          code := ControlFunctions.problemWindowTime;
        elseif not (targetAmp[1] > 0.0 and ControlFunctions.allWithinLines(targetAmp, 0.0, 1.0e6, nLines)) then
          code := ControlFunctions.problemTargetAmp;
        elseif not ControlFunctions.allWithinLines(targetPhase, -1.0e6, 1.0e6, nLines) then
          code := ControlFunctions.problemTargetPhase;
        elseif not (kappa >= 1.0 and kappa < 1.0e5) then
          code := ControlFunctions.problemSensorToDof;
        elseif not (gain > 0.0 and gain <= 2.0) then
          code := ControlFunctions.problemGain;
        elseif not ControlFunctions.allWithin8(lineGain, 0.0, 2.0) then
          code := ControlFunctions.problemLineGain;
        elseif not (settleTime >= 0.0 and settleTime < 1.0e4) then
          code := ControlFunctions.problemSettleTime;
        elseif not (rampTime >= 0.999*samplePeriod and rampTime < 1.0e4) then
          code := ControlFunctions.problemRampTime;
        elseif not (initialRampTime >= 0.999*samplePeriod and initialRampTime < 1.0e4) then
          code := ControlFunctions.problemInitialRampTime;
        elseif maxIterations < 0 then
          code := ControlFunctions.problemMaxIterations;
        elseif not (ampTolPct >= 0.0 and ampTolPct < 1.0e6) then
          code := ControlFunctions.problemAmpTolPct;
        elseif not (phaseTolDeg >= 0.0 and phaseTolDeg < 1.0e6) then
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
        elseif not (forceLimit > 0.0 and forceLimit < 1.0e9 and initialPeakForce <= forceLimit) then
          code := ControlFunctions.problemForceLimit;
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

  function solve "X = A^-1 B by Gauss-Jordan elimination with partial pivoting"
    // Rows are swapped by looping over the candidates (subscripts must be loop
    // iterators in GALEC). A singular A yields non-finite elements.
    input Real A[6, 6];
    input Real B[6, 6];
    output Real X[6, 6];
  protected
    Real W[6, 6];
    Integer p;
    Real big;
    Real t;
    Real f;
  algorithm
    W := A;
    X := B;
    for j in 1:6 loop
      p := j;
      big := abs(W[j, j]);
      for i in 1:6 loop
        if i > j and abs(W[i, j]) > big then
          p := i;
          big := abs(W[i, j]);
        end if;
      end for;
      for i in 1:6 loop
        if i == p and i <> j then
          for c in 1:6 loop
            t := W[j, c];
            W[j, c] := W[i, c];
            W[i, c] := t;
            t := X[j, c];
            X[j, c] := X[i, c];
            X[i, c] := t;
          end for;
        end if;
      end for;
      f := 1.0/W[j, j];
      for c in 1:6 loop
        W[j, c] := W[j, c]*f;
        X[j, c] := X[j, c]*f;
      end for;
      for i in 1:6 loop
        if i <> j then
          f := W[i, j];
          for c in 1:6 loop
            W[i, c] := W[i, c] - f*W[j, c];
            X[i, c] := X[i, c] - f*X[j, c];
          end for;
        end if;
      end for;
    end for;
  end solve;

  function identity6 "6x6 identity matrix"
    output Real E[6, 6];
  algorithm
    for i in 1:6 loop
      for j in 1:6 loop
        E[i, j] := if i == j then 1.0 else 0.0;
      end for;
    end for;
  end identity6;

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
    kappa := ControlFunctions.norm1(A)*ControlFunctions.norm1(ControlFunctions.solve(A, ControlFunctions.identity6()));
  end conditionNumber;

  function rowMajor "6x6 matrix from its 36 elements in row-major order"
    input Real v[36];
    output Real A[6, 6];
  algorithm
    for i in 1:6 loop
      for j in 1:6 loop
        A[i, j] := v[(i - 1)*6 + j];
      end for;
    end for;
  end rowMajor;

  // ---- the model H(w) of eq. (11), per line ---------------------------------
  // From parameters only, with MVP.Functions (the plant's own formulas):
  // geometry[5] = {upperRadius, upperPairAngle (deg), baseRadius, basePairAngle (deg), height};
  // mass[12] = {platformMass, platformInertia[1..3], platformComHeight, payloadMass,
  //   payloadInertia[1..3], payloadComHeight, massScale, inertiaScale} (twelve);
  //   legProperties[6] = {rodMass, actuatorMass, rodCentreDistance,
  //   actuatorCentreDistance, rodInertia, actuatorInertia}.

  function modelJacobian "J at q = 0 (eq. 2) from the joint geometry"
    input Real geometry[5];
    output Real J[6, 6];
  algorithm
    J := Functions.jacobian(
      Functions.jointPoints(geometry[1], geometry[2]*3.14159265358979323846/180.0, 0.0),
      Functions.jointPoints(geometry[3], geometry[4]*3.14159265358979323846/180.0, -geometry[5]));
  end modelJacobian;

  function modelMassMatrix "M at q = 0 (eq. 3): the moving body (as MVP.PlatformParameters) and the six legs"
    // The formulas of Functions.bodyMassMatrix, .bodyInertia and .legMassMatrix,
    // written out here because the GALEC target cannot take those three as they
    // stand (an Integer literal in a Real array constructor; the unqualified
    // name skew, which is Modelica's built-in). Functions.legEffectiveMass,
    // .jointPoints and .row3 are used as they are.
    input Real geometry[5];
    input Real mass[12] "platformMass, platformInertia[3], platformComHeight, payloadMass, payloadInertia[3], payloadComHeight, massScale, inertiaScale";
    input Real legProperties[6];
    output Real M[6, 6];
  protected
    Real P[6, 3] "upper joints";
    Real B[6, 3] "base joints";
    Real m "body mass";
    Real zc "body centre of mass above O";
    Real offsets "parallel-axis term about the horizontal axes";
    Real I[3, 3] "body inertia about its centre of mass";
    Real S[3, 3];
    Real Jq[3, 6];
  algorithm
    P := Functions.jointPoints(geometry[1], geometry[2]*3.14159265358979323846/180.0, 0.0);
    B := Functions.jointPoints(geometry[3], geometry[4]*3.14159265358979323846/180.0, -geometry[5]);
    m := mass[11]*(mass[1] + mass[6]);
    zc := (mass[1]*mass[5] + mass[6]*mass[10])/(mass[1] + mass[6]);
    offsets := mass[1]*(mass[5] - zc)^2 + mass[6]*(mass[10] - zc)^2;
    I := mass[12]*diagonal({mass[2] + mass[7] + offsets, mass[3] + mass[8] + offsets, mass[4] + mass[9]});
    S := ControlFunctions.skew3({0.0, 0.0, zc});
    M := [m*identity(3), -m*S; m*S, I + m*transpose(S)*S];
    for i in 1:6 loop
      Jq := [identity(3), -ControlFunctions.skew3(Functions.row3(P, i))];
      M := M + transpose(Jq)*Functions.legEffectiveMass(Functions.row3(P, i) - Functions.row3(B, i),
        legProperties[1], legProperties[2], legProperties[3], legProperties[4], legProperties[5],
        legProperties[6])*Jq;
    end for;
  end modelMassMatrix;

  function skew3 "Skew-symmetric matrix: skew3(a)*b = cross(a, b)"
    input Real a[3];
    output Real S[3, 3];
  algorithm
    S := {{0.0, -a[3], a[2]}, {a[3], 0.0, -a[1]}, {-a[2], a[1], 0.0}};
  end skew3;

  function forcePerAccelRe "Re H(w_i) for every line, stacked 48x6 (N per m/s2 or rad/s2)"
    // With K = k J'J and C = c J'J (eqs. 5-6), eq. (11) becomes
    //   H(w) = (J')^-1 M - k/w^2 J - j c/w J,
    // so only (J')^-1 M needs a solve. Lines beyond nLines get zeros.
    input Real J[6, 6];
    input Real M[6, 6];
    input Real legStiffness(unit = "N/m");
    input Real lineFreq[8](each unit = "Hz");
    input Integer nLines;
    output Real Hre[48, 6];
  protected
    Real X[6, 6];
    Real w;
  algorithm
    X := ControlFunctions.solve(transpose(J), M);
    for i in 1:8 loop
      w := 2.0*3.14159265358979323846*lineFreq[i];
      for l in 1:6 loop
        for d in 1:6 loop
          Hre[(i - 1)*6 + l, d] := if i <= nLines then X[l, d] - legStiffness/(w*w)*J[l, d] else 0.0;
        end for;
      end for;
    end for;
  end forcePerAccelRe;

  function forcePerAccelIm "Im H(w_i) for every line, stacked 48x6: -c/w J"
    input Real J[6, 6];
    input Real legDamping(unit = "N.s/m");
    input Real lineFreq[8](each unit = "Hz");
    input Integer nLines;
    output Real Him[48, 6];
  protected
    Real w;
  algorithm
    for i in 1:8 loop
      w := 2.0*3.14159265358979323846*lineFreq[i];
      for l in 1:6 loop
        for d in 1:6 loop
          Him[(i - 1)*6 + l, d] := if i <= nLines then -legDamping/w*J[l, d] else 0.0;
        end for;
      end for;
    end for;
  end forcePerAccelIm;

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
    Hre := ControlFunctions.forcePerAccelRe(J, M, legStiffness, lineFreq, nLines);
    Him := ControlFunctions.forcePerAccelIm(J, legDamping, lineFreq, nLines);
    aRe := ControlFunctions.targetRe(targetAmp, targetPhase, nLines);
    aIm := ControlFunctions.targetIm(targetAmp, targetPhase, nLines);
    bound := ControlFunctions.peakForceBound(ControlFunctions.applyRe(Hre, Him, aRe, aIm),
      ControlFunctions.applyIm(Hre, Him, aRe, aIm));
  end initialPeakForce;

  function applyRe "Real part of the per-line product H_i z_i (48 = 8 lines x 6)"
    input Real Hre[48, 6];
    input Real Him[48, 6];
    input Real zRe[48];
    input Real zIm[48];
    output Real yRe[48];
  protected
    Real s;
  algorithm
    for i in 1:8 loop
      for l in 1:6 loop
        s := 0.0;
        for d in 1:6 loop
          s := s + Hre[(i - 1)*6 + l, d]*zRe[(i - 1)*6 + d] - Him[(i - 1)*6 + l, d]*zIm[(i - 1)*6 + d];
        end for;
        yRe[(i - 1)*6 + l] := s;
      end for;
    end for;
  end applyRe;

  function applyIm "Imaginary part of the per-line product H_i z_i"
    input Real Hre[48, 6];
    input Real Him[48, 6];
    input Real zRe[48];
    input Real zIm[48];
    output Real yIm[48];
  protected
    Real s;
  algorithm
    for i in 1:8 loop
      for l in 1:6 loop
        s := 0.0;
        for d in 1:6 loop
          s := s + Hre[(i - 1)*6 + l, d]*zIm[(i - 1)*6 + d] + Him[(i - 1)*6 + l, d]*zRe[(i - 1)*6 + d];
        end for;
        yIm[(i - 1)*6 + l] := s;
      end for;
    end for;
  end applyIm;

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

  function sinOfPhase "sin(2 pi p/windowSamples) per line"
    input Integer p[8];
    input Integer windowSamples;
    output Real s[8];
  algorithm
    for i in 1:8 loop
      s[i] := sin(2.0*3.14159265358979323846*p[i]/windowSamples);
    end for;
  end sinOfPhase;

  function cosOfPhase "cos(2 pi p/windowSamples) per line"
    input Integer p[8];
    input Integer windowSamples;
    output Real c[8];
  algorithm
    for i in 1:8 loop
      c[i] := cos(2.0*3.14159265358979323846*p[i]/windowSamples);
    end for;
  end cosOfPhase;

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

  function targetRe "Re of the target phasors A sin(wt + phi) <-> A e^(j phi): A cos(phi)"
    input Real amp[48];
    input Real phaseDeg[48];
    input Integer nLines;
    output Real re[48];
  algorithm
    for k in 1:48 loop
      re[k] := if k <= 6*nLines then amp[k]*cos(phaseDeg[k]*3.14159265358979323846/180.0) else 0.0;
    end for;
  end targetRe;

  function targetIm "Im of the target phasors: A sin(phi)"
    input Real amp[48];
    input Real phaseDeg[48];
    input Integer nLines;
    output Real im[48];
  algorithm
    for k in 1:48 loop
      im[k] := if k <= 6*nLines then amp[k]*sin(phaseDeg[k]*3.14159265358979323846/180.0) else 0.0;
    end for;
  end targetIm;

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

  function maxAbs "max |x[k]|"
    input Real x[48];
    output Real m;
  algorithm
    m := 0.0;
    for k in 1:48 loop
      m := max(m, abs(x[k]));
    end for;
  end maxAbs;

  // ---- the state machine's successor and decision functions ------------------------------

  function successor "State of this tick from the previous tick's state machine (MVP.Controller state codes)"
    input Integer previousState;
    input Integer parameterProblem;
    input Boolean evaluated "the previous tick evaluated a window";
    input Integer decision "the previous tick's decision (if evaluated)";
    input Boolean phaseEnded "the previous tick ended its phase";
    output Integer state;
  algorithm
    if previousState == 0 then
      state := if parameterProblem <> 0 then 7 else 1;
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
    input Integer state "3 acquiring, 4 converged, 5 finished (monitoring)";
    input Boolean valid "every measured phasor is finite";
    input Boolean withinTolerance;
    input Boolean lastIteration "maxIterations updates are done";
    input Boolean nextWithinLimit "F_(j+1) stays below forceLimit";
    output Integer decision;
  algorithm
    if not valid then
      decision := 7;
    elseif state <> 3 then
      decision := state;
    elseif withinTolerance then
      decision := 4;
    elseif lastIteration then
      decision := 5;
    elseif not nextWithinLimit then
      decision := 6;
    else
      decision := 1;
    end if;
  end decide;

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
end ControlFunctions;
