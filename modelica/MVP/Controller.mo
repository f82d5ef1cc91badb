within MVP;
block Controller "Iterative frequency-response controller of the 6-MVP (paper Sec. 4.2, eq. 12), one sample per clock tick"
  // What a rig's real-time controller runs, as one fixed-sample block:
  //  - synthesises the six leg forces as a sum of up to 8 lines (sine convention
  //    A sin(w t + phi) <-> phasor A e^(j phi)), from an integer phase clock;
  //  - reconstructs the 6-DOF acceleration from 6 to 12 accelerometer channels by weighted
  //    least squares and checks every channel against the others (see "The accelerometers");
  //  - after a raised-cosine ramp and a settling time, measures every line's
  //    phasor over a window of whole periods (compensated sums);
  //  - converts the phasors to the paper's relative phase, compares them with
  //    the targets and updates the drive by eq. (12):
  //      F_0 = H A,   F_(j+1) = F_j - K_j H (A_j - A),
  //    with H(w) of eq. (11) computed from the controller's OWN model of the
  //    plant: it extends MVP.PlatformData (the plant's parameters, names and
  //    defaults, defined once) and evaluates J and M with MVP.Functions, so a
  //    scenario makes the model differ from the plant by the same names;
  //  - with modelUpdate = 1 (the default), corrects that model line by line
  //    before each update by a secant (Broyden) step, see "The model update";
  //  - stops at convergence, after maxIterations, or safely (ramp to zero) when
  //    the next drive level could exceed forceLimit or a measurement is not finite.
  //
  // The model update (modelUpdate). 0: the paper's law, eq. (12) with the
  // fixed model H computed at the configuration tick. 1 (default): after the
  // acquisition of F_j, j >= 1, every line i's model is corrected by Broyden's
  // secant update from the last step of the iteration,
  //   dF = F_j - F_(j-1),  dA = A_j - A_(j-1)  (6-DOF phasors of line i),
  //   H_i <- H_i + (dF - H_i dA) dA^H / (dA^H dA),
  // so that H_i dA = dF holds exactly for the step just observed, and then
  // F_(j+1) = F_j - K_j H_i e_j uses the corrected model. The phasors dA are
  // measured against the controller's own phase clock, the frame F lives in
  // (the relative-phase rotation is one scalar phase common to all lines,
  // which H commutes with). A line is updated only when
  // |dA| >= secantMinStep*|A_target,line| (Euclidean norms over the six DOF):
  // the update acts on the large early corrections and freezes once the
  // corrections are measurement-noise sized. The paper's law converges at the
  // rate |I - G H| of the model error (slow when the model's damping is set
  // to zero, as in trial1/trial2); the secant law removes most of that error
  // after one or two updates. secantUpdates[i] counts the updates of line i.
  //
  // The loop's transport delay (ioDelay, s, default 0). A rig applies a command
  // and measures its response some time after the controller computed it (in
  // the hardware adapter's real-time mode: commandLeadSamples samples, see
  // fmus/adapter/PROTOCOL.md); the plant then answers the controller as
  // G(w) e^(-j w ioDelay), a phase lag of 360 f ioDelay degrees that eq. (11)
  // lacks (at 100 Hz, 18 samples of 0.1 ms are 65 deg: eq. (12) with the
  // unrotated H diverges, since |1 - e^(-j 65 deg)| > 1). At the configuration
  // tick every line's model is therefore rotated, H_i <- H_i e^(+j w_i ioDelay)
  // (F_0 = H A then anticipates the delay; the secant update starts from the
  // rotated model). ioDelay must be >= 0 and below settleTime
  // (ControlFunctions.problemIoDelay otherwise): with a longer delay the window
  // would still see the previous drive level.
  //
  // The noise check (noiseWindows, default 0). Before the first drive the controller
  // measures noiseWindows back-to-back windows with the drive off (state 9): per line and
  // DOF the mean |phasor|^2 is the acquisition's floor E|n|^2 of one windowTime window
  // (output noiseAccel = its square root), and the mean 6-DOF acceleration its DC (dcAccel).
  // The floor gives every later window its 95 % intervals (ampCiPct, phaseCiDeg: Student's t
  // with 2 noiseWindows degrees of freedom times the noise of one phasor component; a
  // relative phase carries the reference's noise too; 0 without a noise check), the
  // identification its signal-to-noise ratio, the step control its allowance and the
  // finishing its test of "noise sized".
  //
  // The identification (identification = 1; it measures the floor first: with noiseWindows
  // below ControlFunctions.identificationNoiseWindows (4), that many; output checkWindows is
  // the count in use). After the noise check
  // and before F_0, six pattern levels are driven, all lines at once (lines of different
  // frequency are orthogonal over a window): pattern p of line i is the force the
  // controller's model asks for a response identLevel*|A_target,i| in DOF p alone,
  // F_ip = identLevel |A_target,i| H_model,i e_p (independent whatever the model; near
  // the rig, the responses are near a multiple of the identity, the best conditioned
  // case). Each pattern is ramped in (initialRampTime for the first, rampTime after),
  // settled and measured like a drive level (states 1-3, output identPattern = p); the
  // responses A_i (phase clock, so the loop's delay is in them) give H_i = F_i A_i^-1
  // through the real 12x12 form. Checks per line: SNR = RMS response norm of a pattern over
  // the RMS noise norm of a window (identSnr) >= identMinSnr, and the condition number
  // ||A_i||_F ||A_i^-1||_F (identCond) <= identMaxCond; else state 10 with identProblem
  // (1 SNR, 2 condition) and identLine, and the FMU logs the line, its frequency and the
  // numbers. F_0 = H A and every update then use the identified H (not rotated by ioDelay:
  // the measured responses hold the delay); the secant update still refines it.
  //
  // The guards (every drive-level window), on amplitude errors relative to the DOF's target,
  // or to a tenth of its line's largest target when that is more (a DOF with a tiny target is
  // not aborted for a tiny absolute error). warnErrPct: a line-DOF's |amplitude error|
  // beyond it counts a warning (output warnings; the FMU logs the line and DOF, worstIndex).
  // abortErrPct: beyond it the controller aborts (state 11, abortReason 1), in the
  // monitoring states too. Step control, with the error norm errorNormPct = 100 max over
  // lines of |A_i - A_target,i|/|A_target,i|: when an update leaves it above the best level's
  // by more than max(growthTolPct, 3 x the floor's norm), the next level goes back to the
  // best level with half the step the (updated) model asks for, F = F_best - K/2 H e_best;
  // if the error grows again after that, abort (abortReason 2); after stallIterations updates
  // without a new best while a line-DOF is beyond warnErrPct, abort (abortReason 3). An abort
  // ramps the drive to zero over rampTime like the other stops.
  //
  // Noise-aware finishing (with a noise check). A line is noise sized when its error
  // |e_i|^2 <= 4 sum_d E|n_id|^2 (1/W + 1/S_i): the window's own noise (W its length in
  // windowTime) plus the drive's, left by the S_i windows it was averaged from. A
  // noise-sized line's update then averages: gain K W/(S_i + W) (S_i grows by W per
  // noise-sized update, and is reset to W by one that is not), so the drive converges to
  // the mean of its corrections and the true error keeps falling instead of staying at the
  // noise of one window; when every line is noise sized the next window is twice as long
  // (windowFactor, up to windowMaxFactor). The secant update skips a step whose |dA|^2 is
  // below 50 E|n|^2 (the difference of two windows would teach the model the noise).
  //
  // The accelerometers (nSensors channels, 6..12; sensorPosition, sensorDirection: the
  // controller's calibration of the layout, shared names with the plant). S (12x6) is their
  // sensor matrix (MVP.Functions.sensorMatrix); the channels in use (k <= nSensors,
  // sensorEnabled[k] = 1, not excluded since) give the 6-DOF acceleration by weighted least
  // squares, x = (S'WS)^-1 S'W y with W = diag(sensorWeight) (output dofAccel). The phasors
  // are accumulated per channel and line; a window's 6-DOF phasors are the fit of the
  // channels' phasors, and the residual r_k = y_k - s_k x is what the other channels say
  // channel k should have read. With more than six channels, every window with the drive on
  // checks each channel whose redundancy 1 - h_kk (h = S (S'WS)^-1 S'W) exceeds 0.05:
  //   - its apparent error (output sensorErrPct) 100 |r_k|/((1 - h_kk)|y_k|), norms over the
  //     active lines: the relative error of channel k alone that explains its residual (a
  //     sensitivity error of 2 % shows as 2 %);
  //   - with a noise check, its score (output sensorScore) |r_k|^2/E|r_k|^2, the residual's
  //     power over the noise's, measured through the same fit in the noise check's windows
  //     (about 1 for a sound channel; 0 where no floor is known, a noise-free acquisition).
  // Of the checked channels the one with the largest normalised residual w_k |r_k|^2/(1 - h_kk)
  // is blamed (for one faulty channel among sound ones that is the faulty one, not the
  // neighbours the fit bent towards it, though a neighbour with a small signal may show the
  // larger apparent error), if its apparent error exceeds sensorTolPct (0.5 %: above the
  // 0.05-0.2 % the noise gives at trial2's level, below the 0.6-4 % of a 1 deg tilt and the 2 %
  // of a 2 % sensitivity error; a rig whose sensors are only good to 1 % sets its class) and,
  // where a floor is known, its score exceeds residualLimit^2 (16: a chi-square with 2 nLines
  // degrees of freedom exceeds 16 x its mean with probability below 1e-7 for one line, far
  // less for more). Then sensorWarnings counts up,
  // suspectChannel names it, the FMU logs it, and with sensorAction = 1 (the default), at a
  // drive level's window, it is excluded from that window's evaluation on, when more than six
  // channels remain, they determine the six DOF and they agree among themselves once it is
  // left out (no other channel inconsistent by the same two tests: one faulty channel, not a
  // set of sensors that disagree by their calibration, which excluding one by one would only
  // make worse); else it is only reported (status 1). One channel per window: the next window
  // checks the rest again. A sample beyond sensorRange or not
  // finite (saturated, a drop-out) excludes its channel at once; when the channels left do
  // not determine the six DOF (sensorProblem = 1), the next evaluation stops (state 7).
  // sensorStatus reports each channel: 0 in use, 1 inconsistent but kept, 2 excluded as
  // inconsistent, 3 excluded as saturated or not finite, 4 not in use. After an exclusion
  // the floors measured by the noise check are kept (excluding one of N channels raises the
  // 6-DOF noise by about sqrt(N/(N - 1))); the window evaluated at an exclusion makes no secant
  // update (its step would mix two fits), and the step control starts afresh from it (its error
  // becomes the best, growths and stalls count from there): errors measured with and without
  // a channel are not compared.
  //
  // The acquisition chain (acquisitionDelaySamples, acquisitionCutoff, acquisitionFilterOrder;
  // default none). Between the platform and the samples the controller reads lie the
  // acquisition's anti-alias filter and the converter's delay: a measured phasor is
  // C(j w) times the platform's, C(s) = e^(-s N samplePeriod) B(s/wc) with B the order-n
  // Butterworth low-pass at the cutoff (what a DAQ datasheet states). Left alone, the
  // controller would align the delayed measurement to the targets and the platform would lead
  // by the chain's phase (5.5 deg at 100 Hz relative to 40 Hz for a 4 kHz 2-pole filter and two
  // samples). So every window's 6-DOF phasors are multiplied by 1/C(j w_i) of their line
  // (ControlFunctions.chainInverse, at the configuration tick) before anything reads them: the
  // errors, the noise check, the identification and the update all see the platform's motion.
  // Unlike ioDelay (the command's latency, which rotates the model), the chain acts on the
  // measurement alone. With no chain stated the factor is exactly 1 + 0j.
  //
  // Parameter checks. At the configuration tick ControlFunctions.parameterProblem
  // returns 0 or the code of the first invalid parameter, one of the problem*
  // constants of ControlFunctions: that list is the one table of codes and
  // messages (each message starts with the parameter's name; the FMU's runtime
  // logs it and fmi2ExitInitializationMode fails, state 7). Among them:
  // settleTime must be > 0 s (problemSettleTime, 10: a settleTime of 0 is
  // blamed on settleTime, not on ioDelay), ioDelay >= 0 s and below settleTime
  // (problemIoDelay, 26), windowTime whole samples and whole periods of every
  // line (problemWindowTime, 4), forceLimit above the peak force of F_0
  // (problemForceLimit, 16).
  //
  // Non-finite measurements. A window with a NaN or infinite sample (a sensor
  // drop-out) gives non-finite phasors: its evaluation stops the controller
  // (state 7, ramp down to zero), and maxAmpErrPct and maxPhaseErrDeg report
  // NaN for that window, not the largest finite error (ControlFunctions.maxAbs
  // keeps a NaN, ControlFunctions.nonFiniteMark turns an infinity into NaN).
  //
  // Timing: the first tick (at the start time, run by the FMU at
  // fmi2ExitInitializationMode) only configures: it computes J, M and H, the
  // least-squares map of the channels in use, the phase clock and
  // parameterProblem, and outputs zero force. Every later tick reads
  // sensorAccel and writes legForce for the next sample period. A level F_j
  // is ramped in (initialRampTime for F_0, rampTime after), held settleTime,
  // measured over windowTime; the window is evaluated at the next tick (which
  // still drives F_j): acquisitions counts up and measAmp ... maxPhaseErrDeg
  // change at that tick; iteration counts up at the first tick of the ramp to
  // F_(j+1). In states 4 and 5 windows follow back to back (monitoring). With a noise check,
  // its windows come first (ticks 1 .. noiseWindows*N, evaluated back to back, the last at
  // the tick after), then the identification's six pattern levels if any (identPattern
  // counts up at the first tick of each ramp, like iteration), then F_0 (ramped over
  // rampTime after an identification). Only drive-level windows count as acquisitions and
  // change measAmp ... phaseCiDeg.
  // The phase tick saturates at 1e9 samples (a stop or a disable held for days).
  //
  // The enable input (enable, Real, start 1). While enable >= 0.5 it changes
  // nothing (the FMU's outputs are bit for bit those of the law above). The
  // input is read at every tick and acted on from the next one (the state is
  // computed from pre() values, so one sample of latency). When enable < 0.5
  // (or NaN) in any state but 6 and 7: the state becomes 8 (disabled), the drive
  // ramps from the value it had at the tick enable fell down to zero over
  // rampTime (raised cosine) and is then held at exactly zero; a window being
  // measured (or one that ended at that tick) is discarded, not evaluated; a
  // window evaluated at that tick still takes effect (the update to F_(j+1), or
  // a stop, which has priority over disabling). State 8 is not terminal: the
  // phase clock runs and the drive levels, the model and the iteration count
  // are kept. When enable returns to >= 0.5: state 1, a raised-cosine ramp from
  // the present drive up to the current level F_j (rampTime; initialRampTime if
  // j = 0), then settling and acquiring as after any ramp, so F_j is measured
  // again and the iteration goes on from there (from a converged or finished
  // state too: the new window decides again). A stop (6, 7) is never left.
  // Disabled at the start time, the controller configures and goes to 8.
  //
  // Stacking: line i, component c (DOF for accelerations, leg for forces) is
  // element k = (i - 1)*6 + c of the 48-vectors; line i, accelerometer channel k is element
  // (i - 1)*12 + k of the 96-vectors (see ControlFunctions).
  //
  // Exported through Rumoca's GALEC C target, which computes in single
  // precision: phases come from integer indices that wrap at a whole window
  // (never an accumulated float phase) and the phasor sums are compensated
  // (Kahan), so float costs far less than the errors being controlled.

  // ---- state codes (output `state`) ------------------------------------------
  constant Integer configured = 0 "configuration tick only (at the start time)";
  constant Integer ramping = 1 "raised-cosine ramp from the previous drive level to the current one";
  constant Integer settling = 2 "constant drive, waiting for transients to decay";
  constant Integer acquiring = 3 "measuring the phasors over one window";
  constant Integer converged = 4 "every error below the tolerances: drive held, monitoring continues";
  constant Integer finishedIterations = 5 "maxIterations updates done: drive held, monitoring continues";
  constant Integer stoppedForceLimit = 6 "the next drive would exceed forceLimit: ramped down to zero";
  constant Integer stoppedOther = 7 "a measurement was not finite (or parameters were invalid): ramped down to zero";
  constant Integer disabled = 8 "input enable < 0.5: drive ramped down to zero (rampTime) and held there; not terminal";
  constant Integer noiseCheck = 9 "drive off, measuring the acquisition's floor over noiseWindows windows before the first drive";
  constant Integer stoppedIdentification = 10 "identification failed (identProblem, identLine say why and where): ramped down to zero";
  constant Integer aborted = 11 "a guard tripped (abortReason: error beyond abortErrPct, growth after a step back, or a stall): ramped down to zero";

  // ---- timing -------------------------------------------------------------------
  parameter Real samplePeriod(unit = "s") = 1e-4 "sample period: every doStep advances whole samples";
  parameter Real settleTime(unit = "s") = 1.0 "constant drive after each ramp before measuring";
  parameter Real windowTime(unit = "s") = 0.2 "measurement window: whole samples and whole periods of every line";
  parameter Real rampTime(unit = "s") = 0.5 "raised-cosine ramp between drive levels (and down to zero on a stop)";
  parameter Real initialRampTime(unit = "s") = 1.0 "raised-cosine ramp from zero to F_0";

  // ---- lines and targets (paper Sec. 4.3, sim-table4, as defaults) -----------
  parameter Integer nLines = 2 "active lines, 1..8";
  parameter Real lineFreq[8](each unit = "Hz") = {50, 80, 0, 0, 0, 0, 0, 0} "line frequencies (active: 0 < f < Nyquist)";
  parameter Real targetAmp[48] = {0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.06, 0.05, 0.04, 0.03, 0.02, 0.01,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}
    "target amplitudes, k = (line-1)*6 + dof (m/s2 for x y z, rad/s2 for rx ry rz); targetAmp[1] > 0";
  parameter Real targetPhase[48](each unit = "deg") = {10, 20, 30, 40, 50, 60, 30, 20, 10, 40, 50, 60,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}
    "target phases, the paper's relative phase (Ax at line 1 is the reference)";

  // ---- the iteration --------------------------------------------------------------
  parameter Real gain = 1.0 "K_j of eq. (12), 0 < gain <= 2";
  parameter Real lineGain[8] = {1, 1, 1, 1, 1, 1, 1, 1} "per-line factor on gain, 0..2";
  parameter Integer maxIterations = 8 "updates of eq. (12) after F_0 (0: measure F_0 only)";
  parameter Real ampTolPct(unit = "%") = 0.1 "stop early when every |amplitude error| is below (0: never)";
  parameter Real phaseTolDeg(unit = "deg") = 0.02 "... and every |phase error| is below (0: never)";
  parameter Real forceLimit(unit = "N") = 50 "peak force per leg that the drive never exceeds";
  parameter Integer modelUpdate = 1
    "0: the paper's law (eq. 12 with the fixed model H); 1: secant (Broyden) update of each line's H before each update";
  parameter Real secantMinStep = 0.01
    "update line i's model only if |A_j - A_(j-1)| >= secantMinStep*|A_target| of the line (norms over the 6 DOF)";
  parameter Real ioDelay(unit = "s") = 0.0
    "known transport delay of the loop from drive to measurement (a rig's I/O latency), 0 <= ioDelay < settleTime: each line's model is rotated to H_i e^(+j w_i ioDelay)";

  parameter Real acquisitionDelaySamples = 0
    "the acquisition's converter delay in samples of samplePeriod (a datasheet's group delay; 0: none): measured phasors are rotated by e^(+j w N samplePeriod)";
  parameter Real acquisitionCutoff(unit = "Hz") = 0 "-3 dB frequency of the acquisition's Butterworth anti-alias filter (0: none), above every line";
  parameter Integer acquisitionFilterOrder = 0 "order of that filter, 0..8 (0: none)";

  // ---- noise check, identification, guards, finishing (see the header) -------------
  parameter Integer noiseWindows = 0
    "drive-off windows that measure the acquisition's floor before the first drive (0: none; with identification = 1 at least 4 are measured)";
  parameter Integer identification = 0
    "0: F_0 from the model's H; 1: identify H at the lines first (six pattern levels per line, all lines at once)";
  parameter Real identLevel = 0.5 "each identification pattern's predicted response, as a fraction of the line's target norm";
  parameter Real identMinSnr = 10 "stop (state 10) if a line's identification signal-to-noise ratio is below";
  parameter Real identMaxCond = 1000 "stop (state 10) if a line's measured response matrix has a condition number above";
  parameter Real warnErrPct(unit = "%") = 50 "warning (output warnings) when a line-DOF's |amplitude error| is beyond";
  parameter Real abortErrPct(unit = "%") = 100 "abort (state 11) when a line-DOF's |amplitude error| is beyond";
  parameter Real growthTolPct(unit = "%") = 0.5
    "the error norm may grow by max(growthTolPct, 3 x its noise) before the step control steps back";
  parameter Integer stallIterations = 3
    "abort (state 11) after this many updates without improvement while beyond warnErrPct";
  parameter Integer windowMaxFactor = 16
    "noise-limited finishing: the window doubles up to this many windowTime (1: never)";

  // ---- sensors --------------------------------------------------------------------
  // (nSensors, sensorPosition, sensorDirection: from MVP.PlatformData, the controller's calibration)
  parameter Real sensorEnabled[12] = fill(1.0, 12) "1: use channel k; 0: leave it out from the start (a channel known to be bad)";
  parameter Real sensorWeight[12] = fill(1.0, 12) "relative weight of each channel in the least squares (1/its noise variance)";
  parameter Real sensorRange(unit = "m/s2") = 1000 "a sample beyond it (or not finite) is saturated: the channel is excluded";
  parameter Real residualLimit = 4 "a channel is inconsistent when its residual exceeds residualLimit x its noise (with a noise check) ...";
  parameter Real sensorTolPct(unit = "%") = 0.5 "... and its apparent error exceeds sensorTolPct";
  parameter Integer sensorAction = 1 "on an inconsistent channel: 0 warn; 1 warn and exclude it (while the rest determine the six DOF)";

  // ---- the controller's model of the plant -------------------------------------
  // Every value of the platform (Tables 1-2, payload, massScale, inertiaScale,
  // legStiffness, legDamping, nSensors, sensorPosition, sensorDirection) comes from
  // MVP.PlatformData, with the plant's names and defaults, so a scenario can set
  // the controller's model apart from the plant by the same names. J, M and the
  // sensor matrix are computed with MVP.Functions, the plant's own formulas, at
  // the configuration tick (GALEC takes no function in a parameter binding).
  extends PlatformData;

  // ---- inputs and outputs ---------------------------------------------------------
  input Real sensorAccel[12](each unit = "m/s2") "the accelerometer signals (channels beyond nSensors ignored)";
  input Real enable(start = 1.0)
    "run (>= 0.5, the default) or disable (< 0.5, or NaN): ramp the drive to zero over rampTime and hold it there; back to >= 0.5: ramp up to the current level, then settle and measure";
  output Real legForce[6](each unit = "N", each start = 0) "actuator force of each leg, held over the next sample";
  output Integer state(start = configured) "state code: 0 configured, 1 ramping, 2 settling, 3 acquiring, 4 converged, 5 finished iterations, 6 stopped: force limit, 7 stopped: other, 8 disabled, 9 noise check, 10 stopped: identification failed, 11 aborted by a guard";
  output Integer iteration(start = 0) "index j of the drive level F_j being applied or ramped to (0: F_0 = H A)";
  output Integer acquisitions(start = 0) "evaluated measurement windows (counts up when new results are out)";
  output Integer parameterProblem(start = 0) "0, or the code of the first invalid parameter (see ControlFunctions.parameterProblem)";
  output Real dofAccel[6](each start = 0) "6-DOF acceleration reconstructed from the sensors (m/s2, rad/s2)";
  output Real measAmp[48](each start = 0) "measured amplitudes of the last window, stacked like targetAmp";
  output Real measPhase[48](each unit = "deg", each start = 0) "measured relative phases of the last window";
  output Real ampErrPct[48](each unit = "%", each start = 0) "amplitude errors of the last window, signed";
  output Real phaseErrDeg[48](each unit = "deg", each start = 0) "phase errors of the last window, signed, wrapped to [-180, 180)";
  output Real maxAmpErrPct(unit = "%", start = 0) "largest |ampErrPct| of the last window (NaN if a measurement was not finite)";
  output Real maxPhaseErrDeg(unit = "deg", start = 0) "largest |phaseErrDeg| of the last window (NaN if a measurement was not finite)";
  output Real secantUpdates[8](each start = 0) "secant updates applied to each line's model so far (modelUpdate = 1)";
  output Integer identPattern(start = 0) "identification pattern being applied or measured, 1..6; 0 otherwise";
  output Integer identProblem(start = 0) "0, or why the identification stopped: 1 signal-to-noise below identMinSnr, 2 condition number above identMaxCond";
  output Integer identLine(start = 0) "the line of identProblem (1-based)";
  output Real identSnr[8](each start = 0) "identification signal-to-noise ratio per line";
  output Real identCond[8](each start = 0) "condition number of each line's measured response matrix";
  output Real noiseAccel[48](each start = 0) "RMS noise of one window's phasor per line and DOF, sqrt(E|n|^2), from the noise check";
  output Real dcAccel[6](each start = 0) "mean 6-DOF acceleration over the noise check (m/s2, rad/s2)";
  output Real ampCiPct[48](each unit = "%", each start = 0) "95 % half-width of each amplitude error of the last window (0 without noiseWindows)";
  output Real phaseCiDeg[48](each unit = "deg", each start = 0) "95 % half-width of each phase error of the last window (0 without noiseWindows)";
  output Real errorNormPct(unit = "%", start = 0) "100 max over lines of |A_i - A_target,i|/|A_target,i| of the last window";
  output Integer warnings(start = 0) "evaluated windows with a line-DOF's |amplitude error| beyond warnErrPct";
  output Integer worstIndex(start = 1) "k = (line - 1)*6 + DOF of the largest |amplitude error| of the last window";
  output Integer abortReason(start = 0) "0, or why state 11: 1 error beyond abortErrPct, 2 growth after a step back, 3 stall";
  output Integer windowFactor(start = 1) "length of the next drive-level window, in windowTime";
  output Integer checkWindows(start = 0) "noise-check windows in use: noiseWindows, at least 4 with identification = 1";
  output Real sensorInUse[12](each start = 0) "1.0 for the channels the least squares uses now";
  output Real sensorStatus[12](each start = 0)
    "per channel: 0 in use, 1 inconsistent but kept, 2 excluded as inconsistent, 3 excluded as saturated or not finite, 4 not in use";
  output Real sensorErrPct[12](each unit = "%", each start = 0)
    "apparent error of each channel at the last window with the drive on: 100 |r_k|/((1 - h_kk)|y_k|) (0: unchecked)";
  output Real sensorScore[12](each start = 0)
    "residual power of each channel over the noise's at the last window with the drive on (0 without a noise check or redundancy)";
  output Integer sensorWarnings(start = 0) "windows in which a channel was found inconsistent";
  output Integer suspectChannel(start = 0) "the channel blamed at the last of those windows (0: none)";
  output Integer sensorProblem(start = 0) "0, or 1: the channels left in use do not determine the six DOF (the next evaluation stops, state 7)";

protected
  // ---- the controller's model at q = 0 (as MVP.PlatformParameters, from parameters only) ----
  final parameter Real modelBodyMass(unit = "kg") = massScale*(platformMass + payloadMass) "moving body (platform + payload)";
  final parameter Real modelBodyComHeight(unit = "m") =
    (platformMass*platformComHeight + payloadMass*payloadComHeight)/(platformMass + payloadMass)
    "centre of mass of the moving body above O";
  final parameter Real modelParameters[9] = {payloadMass, payloadInertia[1], payloadInertia[2],
    payloadInertia[3], payloadComHeight, massScale, inertiaScale, legStiffness, legDamping};

  // Two rules of Rumoca's GALEC target shape the equations below. (1) Within one
  // tick, an Integer or Boolean may not depend on a Real that itself depends on
  // an Integer or Boolean of the same tick. (2) In the Integer/Boolean
  // equations, if-expressions and function calls may read only pre() values,
  // parameters and Reals computed from those (Rumoca evaluates them ahead of
  // the other Integer/Boolean equations); chains within a tick are plain
  // Boolean expressions. Hence a window that completes at one tick is evaluated
  // (eq. 12, stop rules) at the next, and the state of a tick is the successor
  // of the previous tick's state machine.

  // ---- configuration: computed at the first tick from parameters, then held ---------
  discrete Boolean isConfigured(start = false);
  Boolean configuring "this is the configuration tick";
  discrete Real Hre[48, 6](each start = 0) "Re H(w_i), stacked per line (N per m/s2, rad/s2)";
  discrete Real Him[48, 6](each start = 0) "Im H(w_i)";
  discrete Real modelJacobian[6, 6](each start = 0) "J at q = 0 (eq. 2) of the controller's model";
  discrete Real modelMass[6, 6](each start = 0) "M at q = 0 (eq. 3) of the controller's model";
  discrete Real modelSensors[12, 6](each start = 0) "S of the controller's layout: channel signals = S * 6-DOF acceleration";
  discrete Real initialUse[12](each start = 0) "1.0 for the channels in use at the start";
  discrete Real targetRe[48](each start = 0) "target phasors";
  discrete Real targetIm[48](each start = 0);
  discrete Real gainPerLine[48](each start = 0) "K_j of each line, stacked";
  discrete Integer windowSamples(start = 1);
  discrete Integer cycles[8](each start = 0) "periods of each line in one window";
  discrete Integer settleSamples(start = 1);
  discrete Integer rampSamples(start = 1);
  discrete Integer initialRampSamples(start = 1);

  // ---- the phase clock ----------------------------------------------------------------
  discrete Integer phaseIndex[8](each start = 0) "phase of line i = 2 pi phaseIndex[i]/windowSamples";
  Real sinPhase[8];
  Real cosPhase[8];

  // ---- the state machine ----------------------------------------------------------------
  discrete Integer tick(start = 0) "1-based sample index within the current phase";
  discrete Boolean phaseEnded(start = true) "this tick is the last of the current phase";
  discrete Boolean evaluating(start = false) "the window completed at the previous tick is evaluated now";
  discrete Integer decision(start = configured) "state after the evaluated window";
  discrete Boolean update(start = false) "apply eq. (12) and ramp to the next level";
  Boolean stopNow "ramp down to zero from this tick on";
  Boolean rampingDrive "the drive moves from the previous level to the current one";
  Boolean measuring;
  discrete Boolean windowDone(start = false) "this tick completed a measurement window";
  discrete Boolean enabledIn(start = true) "input enable >= 0.5 at this tick";
  Boolean disabling "enable < 0.5 at this tick: the next tick is disabled (or stopped)";
  Boolean enabling "enable >= 0.5 again in the disabled state: the next tick ramps back up";
  // Whether a held 48-vector or 48x6 changes at this tick: tested first, so that the ticks in
  // between (all but a few per window) take one branch per element, not the whole chain
  Boolean modelChanges "Hre/Him change: configuration, the identification's end or an update";
  Boolean levelChanges "currentRe/Im change: configuration, an identification step, an update or a stop";
  Boolean rampStartChanges "previousRe/Im change: a new ramp starts";

  // ---- drive levels (phasors of the leg forces, N) --------------------------------------
  discrete Real currentRe[48](each start = 0) "F_j, the level being ramped to or held";
  discrete Real currentIm[48](each start = 0);
  discrete Real previousRe[48](each start = 0) "the level the current ramp starts from";
  discrete Real previousIm[48](each start = 0);
  Real rampFactor;
  Real driveRe[48];
  Real driveIm[48];

  // ---- accelerometers ------------------------------------------------------------------
  discrete Real inUse[12](each start = 0) "1.0 for the channels in use";
  discrete Real hardFault[12](each start = 0) "1.0 for the channels excluded as saturated or not finite";
  discrete Real flagged[12](each start = 0) "1.0 for the channel blamed at the last window with the drive on";
  discrete Real sensorMap[6, 12](each start = 0) "(S'WS)^-1 S'W of the channels in use";
  discrete Real sensorsDetermined(start = 1) "1.0 while the channels in use determine the six DOF";
  discrete Real residualNoise[12](each start = 0) "sum over the noise-check windows of each channel's residual power";
  discrete Real blamedHeld(start = 0) "the channel blamed at the last window that blamed one";
  discrete Boolean sensorFlag(start = false) "this tick's evaluation blamed a channel";
  Real hardNow[12] "1.0 for a channel in use whose sample is saturated or not finite at this tick";
  Real signals[12] "sensorAccel of the channels in use, 0 for the others";
  Real evalMap[6, 12] "the map the evaluated window's phasors are fitted with (without a channel excluded now)";
  discrete Real chainRe[48](each start = 1) "Re 1/C(j w_i) of the acquisition chain, on every element of line i";
  discrete Real chainIm[48](each start = 0) "Im 1/C(j w_i)";
  Real fitRe[48] "6-DOF phasors of the evaluated window as the sensors read them (before the chain's compensation)";
  Real fitIm[48];
  Real chanRe[96] "channel phasors of the evaluated window, against the phase clock";
  Real chanIm[96];
  Real residualRe[96] "channel residuals of the evaluated window";
  Real residualIm[96];
  Real redundancy[12] "1 - h_kk of each channel checked, 0 for the others";
  Real residualPower[12];
  Real signalPower[12];
  Real newScore[12];
  Real newApparent[12];
  Real blamed "the channel blamed at this evaluation (0: none)";
  Real withoutMap[6, 12] "the fit without the blamed channel";
  Real withoutRe[96] "the residuals of that fit";
  Real withoutIm[96];
  Real withoutRedundancy[12];
  Real withoutPower[12];
  Real consistentWithout "1.0 if the other channels agree once the blamed one is left out";
  Real excluding "1.0 if the blamed channel is excluded at this evaluation";

  // ---- measurement (compensated sums over the window, per line and channel) -------------
  Real termSin[96];
  Real termCos[96];
  Real ySin[96];
  Real yCos[96];
  discrete Real sumSin[96](each start = 0);
  discrete Real sumCos[96](each start = 0);
  discrete Real compSin[96](each start = 0) "Kahan compensation of sumSin";
  discrete Real compCos[96](each start = 0);

  // ---- evaluation of the previous tick's completed window -----------------------------
  Real referenceAngle(unit = "rad") "phase of Ax at line 1 minus its target phase";
  Real relRe[48] "measured phasors in the relative-phase convention";
  Real relIm[48];
  Real newAmp[48];
  Real newPhase[48];
  Real newAmpErr[48];
  Real newPhaseErr[48];
  Real newMaxAmpErr;
  Real newMaxPhaseErr;
  Real nonFinite "number of measured phasor parts that are NaN or infinite";
  Real clockRe[48] "measured phasors against the phase clock (the frame of the drive levels)";
  Real clockIm[48];
  discrete Real lastLevelRe[48](each start = 0) "F_(j-1): the level before the current one";
  discrete Real lastLevelIm[48](each start = 0);
  discrete Real lastClockRe[48](each start = 0) "A_(j-1) against the phase clock";
  discrete Real lastClockIm[48](each start = 0);
  Real stepForceRe[48] "dF = F_j - F_(j-1)";
  Real stepForceIm[48];
  Real stepAccelRe[48] "dA = A_j - A_(j-1), against the phase clock";
  Real stepAccelIm[48];
  Real secantLine[8] "1: line i's model is updated at this evaluation, else 0";
  Real nextRe[48] "F_(j+1) of eq. (12)";
  Real nextIm[48];
  Real nextPeakForce(unit = "N") "peak-force bound of F_(j+1)";

  // ---- noise check and identification --------------------------------------------------
  discrete Integer noiseCount(start = 0) "noise-check windows evaluated";
  discrete Real noisePower[48](each start = 0) "sum over the noise-check windows of |phasor|^2";
  discrete Real dcSum[6](each start = 0) "sum of dofAccel over the noise check";
  Real noiseBase[48] "E|n|^2 of one windowTime window's phasor (mean over the noise check)";
  // (the pattern forces are scaleRows(H, identScale) of the configured model, column p = pattern
  // p: H is not updated before the identification ends, so they are formed where they are used,
  // not held per tick)
  discrete Real identScale[8](each start = 0) "identLevel |A_target,i| of each line: the patterns' scale";
  discrete Real respRe[48, 6](each start = 0) "the patterns' measured responses (phase clock), column p";
  discrete Real respIm[48, 6](each start = 0);
  Real newSnr[8];
  Real newCond[8];
  Real identRe[48] "F_0 = H A with the identified H = F A^-1";
  Real identIm[48];
  Real identPeakForce(unit = "N") "peak-force bound of that F_0";
  discrete Integer identCode(start = 0);
  discrete Integer identLineCode(start = 0);
  Boolean identStep "an identification window passed: ramp to the next pattern, or to F_0";
  Boolean levelEvaluation "the window evaluated now is a drive level's";
  discrete Boolean levelWindowDone(start = false) "this tick completed a drive level's window";

  // ---- guards and finishing ---------------------------------------------------------------
  Real guardErr[48](each unit = "%") "amplitude errors as the guards judge them";
  Real newGuardErr(unit = "%") "their largest magnitude";
  Real errRe[48] "A_j - A (relative phase)";
  Real errIm[48];
  Real newErrorNorm(unit = "%");
  Real windowNoise[48] "E|n|^2 of the evaluated window's phasor";
  Real noiseNorm(unit = "%") "errorNormPct of the floor of one windowTime window";
  Real limitedLine[8] "1.0 where the line's error is noise sized";
  Real newWeight[8];
  Real gainsNow[48] "this update's gain per element: K_i W/sum W";
  Real grewFlag "1.0 if this window's error norm grew beyond the best one's by more than the allowance";
  Real stallFlag "1.0 if no improvement for stallIterations updates while beyond warnErrPct";
  discrete Real bestNorm(start = 1e30);
  discrete Real bestLevelRe[48](each start = 0) "the drive level with the smallest error norm so far";
  discrete Real bestLevelIm[48](each start = 0);
  discrete Real bestErrRe[48](each start = 0) "its error";
  discrete Real bestErrIm[48](each start = 0);
  discrete Real growths(start = 0) "updates in a row that stepped back";
  discrete Real sinceBest(start = 0) "updates since the best level";
  discrete Real weight[8](each start = 0) "per line, summed length of the averaged noise-limited windows";
  discrete Integer nextFactor(start = 1);
  discrete Integer abortCode(start = 0);
  discrete Boolean warnNow(start = false);

equation
  when sample(0, samplePeriod) then
    // ---- configuration (first tick) ----------------------------------------------
    isConfigured = true;
    configuring = not pre(isConfigured);
    // the model's J, M (eqs. 2-3) and the sensor map with the plant's formulas (MVP.Functions)
    modelJacobian = if not pre(isConfigured) then Functions.jacobian(
        Functions.jointPoints(upperRadius, upperPairAngle*pi/180.0, 0.0),
        Functions.jointPoints(baseRadius, basePairAngle*pi/180.0, -height))
      else pre(modelJacobian);
    modelMass = if not pre(isConfigured) then Functions.bodyMassMatrix(modelBodyMass, {0.0, 0.0, modelBodyComHeight},
        inertiaScale*Functions.bodyInertia(platformMass, platformInertia, platformComHeight, payloadMass,
          payloadInertia, payloadComHeight))
      + Functions.legMassMatrix(Functions.jointPoints(upperRadius, upperPairAngle*pi/180.0, 0.0),
        Functions.jointPoints(baseRadius, basePairAngle*pi/180.0, -height), rodMass, actuatorMass,
        rodCentreDistance, actuatorCentreDistance, rodInertia, actuatorInertia)
      else pre(modelMass);
    modelSensors = if not pre(isConfigured) then Functions.sensorMatrix(sensorPosition, sensorDirection)
      else pre(modelSensors);
    initialUse = if not pre(isConfigured) then ControlFunctions.initialChannels(nSensors, sensorEnabled)
      else pre(initialUse);
    parameterProblem = if not pre(isConfigured) then ControlFunctions.firstProblem(ControlFunctions.parameterProblem(
      ControlFunctions.TimingSettings(samplePeriod = samplePeriod, windowTime = windowTime, settleTime = settleTime,
        rampTime = rampTime, initialRampTime = initialRampTime),
      nLines, lineFreq, targetAmp, targetPhase, lineGain,
      ControlFunctions.IterationSettings(gain = gain, maxIterations = maxIterations, ampTolPct = ampTolPct,
        phaseTolDeg = phaseTolDeg, forceLimit = forceLimit, modelUpdate = modelUpdate, secantMinStep = secantMinStep,
        ioDelay = ioDelay),
      ControlFunctions.CheckSettings(noiseWindows = noiseWindows, identification = identification,
        identLevel = identLevel, identMinSnr = identMinSnr, identMaxCond = identMaxCond, warnErrPct = warnErrPct,
        abortErrPct = abortErrPct, growthTolPct = growthTolPct, stallIterations = stallIterations,
        windowMaxFactor = windowMaxFactor),
      ControlFunctions.SensorSettings(nSensors = nSensors, sensorRange = sensorRange, residualLimit = residualLimit,
        sensorTolPct = sensorTolPct, sensorAction = sensorAction),
      sensorEnabled, sensorWeight, modelParameters,
      ControlFunctions.normalCondition(Functions.sensorMatrix(sensorPosition, sensorDirection),
        ControlFunctions.initialChannels(nSensors, sensorEnabled) .* sensorWeight),
      ControlFunctions.initialPeakForce(modelJacobian, modelMass, legStiffness, legDamping, lineFreq, nLines,
        targetAmp, targetPhase),
      ControlFunctions.identificationPeakForce(modelJacobian, modelMass, legStiffness, legDamping, lineFreq, nLines,
        targetAmp, targetPhase, identLevel)),
      ControlFunctions.acquisitionProblem(acquisitionDelaySamples, acquisitionCutoff, acquisitionFilterOrder, lineFreq,
        nLines))
      else pre(parameterProblem);
    // the acquisition chain's inverse response at every line (exactly 1 + 0j without a chain)
    chainRe = if configuring then ControlFunctions.chainInverse(lineFreq, samplePeriod, acquisitionDelaySamples,
      acquisitionCutoff, acquisitionFilterOrder, 1) else pre(chainRe);
    chainIm = if configuring then ControlFunctions.chainInverse(lineFreq, samplePeriod, acquisitionDelaySamples,
      acquisitionCutoff, acquisitionFilterOrder, 2) else pre(chainIm);
    // eq. (11), rotated by the loop's known transport delay: H_i e^(+j w_i ioDelay)
    Hre = if not modelChanges then pre(Hre)
      elseif configuring then ControlFunctions.delayed(ControlFunctions.forcePerAccel(modelJacobian, modelMass,
      legStiffness, legDamping, lineFreq, nLines, 1), ControlFunctions.forcePerAccel(modelJacobian, modelMass,
      legStiffness, legDamping, lineFreq, nLines, 2), lineFreq, ioDelay, 1)
      elseif identStep and identPattern == 6 then ControlFunctions.identifiedPart(
        ControlFunctions.scaleRows(pre(Hre), pre(identScale)), ControlFunctions.scaleRows(pre(Him), pre(identScale)),
        respRe, respIm, nLines, 1)
      else ControlFunctions.secant(pre(Hre), pre(Him), stepForceRe, stepForceIm, stepAccelRe,
        stepAccelIm, secantLine, 1);
    Him = if not modelChanges then pre(Him)
      elseif configuring then ControlFunctions.delayed(ControlFunctions.forcePerAccel(modelJacobian, modelMass,
      legStiffness, legDamping, lineFreq, nLines, 1), ControlFunctions.forcePerAccel(modelJacobian, modelMass,
      legStiffness, legDamping, lineFreq, nLines, 2), lineFreq, ioDelay, 2)
      elseif identStep and identPattern == 6 then ControlFunctions.identifiedPart(
        ControlFunctions.scaleRows(pre(Hre), pre(identScale)), ControlFunctions.scaleRows(pre(Him), pre(identScale)),
        respRe, respIm, nLines, 2)
      else ControlFunctions.secant(pre(Hre), pre(Him), stepForceRe, stepForceIm, stepAccelRe,
        stepAccelIm, secantLine, 2);
    // the identification patterns: the model's force for identLevel |A_target,i| in DOF p alone
    identScale = if configuring then identLevel*ControlFunctions.lineNorms(targetRe, targetIm) else pre(identScale);
    targetRe = if configuring then ControlFunctions.target(targetAmp, targetPhase, nLines, 1) else pre(targetRe);
    targetIm = if configuring then ControlFunctions.target(targetAmp, targetPhase, nLines, 2) else pre(targetIm);
    gainPerLine = if configuring then gain*ControlFunctions.perLine(lineGain) else pre(gainPerLine);
    windowSamples = if not pre(isConfigured) then max(1, ControlFunctions.roundToInteger(windowTime/samplePeriod))
      else pre(windowSamples);
    cycles = if not pre(isConfigured) then ControlFunctions.cyclesPerWindow(lineFreq, windowTime, nLines)
      else pre(cycles);
    settleSamples = if not pre(isConfigured) then max(1, ControlFunctions.roundToInteger(settleTime/samplePeriod))
      else pre(settleSamples);
    rampSamples = if not pre(isConfigured) then max(1, ControlFunctions.roundToInteger(rampTime/samplePeriod))
      else pre(rampSamples);
    initialRampSamples = if not pre(isConfigured)
      then max(1, ControlFunctions.roundToInteger(initialRampTime/samplePeriod)) else pre(initialRampSamples);

    // ---- phase clock: exact integer phases, wrapped at a whole window --------------
    phaseIndex = if not pre(isConfigured) then pre(phaseIndex)
      else ControlFunctions.advancePhase(pre(phaseIndex), pre(cycles), pre(windowSamples));
    sinPhase = ControlFunctions.phaseWave(phaseIndex, windowSamples, 1);
    cosPhase = ControlFunctions.phaseWave(phaseIndex, windowSamples, 2);

    // ---- evaluation of the window completed at the previous tick (pre() values only) ----
    // x(t) = A sin(phi_t + phi) over whole periods: sum x sin(phi_t) = N/2 A cos(phi),
    // sum x cos(phi_t) = N/2 A sin(phi). The relative phase (paper Sec. 4.3) rotates
    // every phasor by -(phase of Ax at line 1 - its target phase).
    // The channels' phasors (a drive level's window lasts windowFactor windows of windowTime),
    // fitted to the 6-DOF phasors with the map in use, or without the channel excluded now.
    // Everything from here to the state machine is read at evaluation ticks only (pre(windowDone)):
    // each is written `if pre(windowDone) then ... else 0`, since an if-expression's branch is
    // evaluated only when taken, so the ticks in between (all but one per window) skip the fits,
    // residuals, errors and checks.
    chanRe = if pre(windowDone) then (2.0/(pre(windowSamples)*pre(windowFactor)))*pre(sumSin) else zeros(96);
    chanIm = if pre(windowDone) then (2.0/(pre(windowSamples)*pre(windowFactor)))*pre(sumCos) else zeros(96);
    fitRe = if pre(windowDone) then ControlFunctions.dofPhasors(evalMap, chanRe) else zeros(48);
    fitIm = if pre(windowDone) then ControlFunctions.dofPhasors(evalMap, chanIm) else zeros(48);
    // the platform's phasors: the sensors' times 1/C(j w_i) of the acquisition chain
    clockRe = if pre(windowDone) then pre(chainRe) .* fitRe - pre(chainIm) .* fitIm else zeros(48);
    clockIm = if pre(windowDone) then pre(chainRe) .* fitIm + pre(chainIm) .* fitRe else zeros(48);
    referenceAngle = if pre(windowDone) then atan2(clockIm[1], clockRe[1]) - targetPhase[1]*pi/180 else 0.0;
    relRe = if pre(windowDone) then clockRe*cos(referenceAngle) + clockIm*sin(referenceAngle) else zeros(48);
    relIm = if pre(windowDone) then clockIm*cos(referenceAngle) - clockRe*sin(referenceAngle) else zeros(48);
    newAmp = if pre(windowDone) then ControlFunctions.magnitudes(relRe, relIm) else zeros(48);
    newPhase = if pre(windowDone) then ControlFunctions.phasesDeg(relRe, relIm) else zeros(48);
    newAmpErr = if pre(windowDone) then ControlFunctions.amplitudeErrorsPct(newAmp, targetAmp, nLines) else zeros(48);
    newPhaseErr = if pre(windowDone) then ControlFunctions.phaseErrorsDeg(newPhase, targetPhase, targetAmp, nLines)
      else zeros(48);
    // NaN maxima when a measured phasor is not finite (the window then stops the
    // controller, state 7, through nonFinite): the mark is 0.0 or NaN
    newMaxAmpErr = if pre(windowDone) then ControlFunctions.maxAbs(newAmpErr) + ControlFunctions.nonFiniteMark(relRe, relIm)
      else 0.0;
    newMaxPhaseErr = if pre(windowDone) then ControlFunctions.maxAbs(newPhaseErr)
      + ControlFunctions.nonFiniteMark(relRe, relIm) else 0.0;
    nonFinite = if pre(windowDone) then ControlFunctions.nonFiniteCount(relRe) + ControlFunctions.nonFiniteCount(relIm)
      else 0.0;
    // the secant (Broyden) update of every line's model (modelUpdate = 1): the step
    // F_(j-1) -> F_j and its measurements against the phase clock, per line
    // H_i + (dF - H_i dA) dA^H/(dA^H dA) where |dA| >= secantMinStep |A_target|.
    // The updated model is formed where it is read, at evaluation ticks only: by Hre/Him when
    // `update` applies it, by ControlFunctions.secantApply in eq. (12) (a held 48x6 pair would cost
    // its conditionals and copies at every tick).
    stepForceRe = if pre(windowDone) then pre(currentRe) - pre(lastLevelRe) else zeros(48);
    stepForceIm = if pre(windowDone) then pre(currentIm) - pre(lastLevelIm) else zeros(48);
    stepAccelRe = if pre(windowDone) then clockRe - pre(lastClockRe) else zeros(48);
    stepAccelIm = if pre(windowDone) then clockIm - pre(lastClockIm) else zeros(48);
    // (not across an exclusion: A_(j-1) was fitted with the channel that has just left)
    secantLine = if pre(windowDone) and modelUpdate == 1 and pre(iteration) >= 1 and excluding < 0.5
      then ControlFunctions.secantApplies(stepAccelRe, stepAccelIm, pre(targetRe), pre(targetIm), secantMinStep,
        noiseBase)
      else zeros(8);
    // ---- the noise check (drive off): the floor per line and DOF, and the DC ---------------
    noisePower = if configuring then zeros(48) elseif pre(windowDone) and pre(state) == noiseCheck
      then pre(noisePower) + clockRe .* clockRe + clockIm .* clockIm else pre(noisePower);
    noiseCount = if not pre(isConfigured) then 0 elseif pre(windowDone) and pre(state) == noiseCheck
      then pre(noiseCount) + 1 else pre(noiseCount);
    checkWindows = if not pre(isConfigured) then ControlFunctions.noiseWindowsInUse(noiseWindows, identification)
      else pre(checkWindows);
    // (pre(): a Real that decisions read may not depend on an Integer of the same tick)
    noiseBase = if pre(windowDone) then pre(noisePower)/max(1, pre(checkWindows)) else zeros(48);
    dcSum = if configuring then zeros(6) elseif state == noiseCheck then pre(dcSum) + dofAccel else pre(dcSum);
    dcAccel = dcSum/max(1, pre(checkWindows)*windowSamples);
    // (changes with noisePower only: held in between)
    noiseAccel = if configuring or pre(windowDone) and pre(state) == noiseCheck
      then sqrt(noisePower/max(1, pre(checkWindows))) else pre(noiseAccel);

    // ---- the identification: responses of the six patterns, then H_i = F_i A_i^-1 ----------
    // (at an evaluation tick identPattern is still the pattern measured: it counts up at
    // the first tick of the next ramp, like iteration)
    // (respRe reads `not pre(isConfigured)`, not `configuring`: the SNR and the condition that the
    // Integer decisions read may depend on pre() values only, GALEC rule 1)
    respRe = if not pre(isConfigured) then zeros(48, 6) elseif pre(windowDone) and pre(identPattern) > 0
      then ControlFunctions.storeColumn(pre(respRe), clockRe, pre(identPattern)) else pre(respRe);
    respIm = if not pre(isConfigured) then zeros(48, 6) elseif pre(windowDone) and pre(identPattern) > 0
      then ControlFunctions.storeColumn(pre(respIm), clockIm, pre(identPattern)) else pre(respIm);
    newSnr = if pre(windowDone) and pre(identPattern) == 6 then ControlFunctions.identificationSnr(respRe,
      respIm, noiseBase, nLines) else pre(identSnr);
    newCond = if pre(windowDone) and pre(identPattern) == 6 then ControlFunctions.identificationCond(respRe,
      respIm, nLines) else pre(identCond);
    // F_0 with H_i = F_i A_i^-1, F_i the patterns scaleRows(H, identScale) of the configured model
    // (formed where it is read, here and by Hre/Him at that tick: not held as a 96x6 at every tick)
    identRe = if pre(windowDone) and pre(identPattern) == 6 then ControlFunctions.identifiedApply(
      ControlFunctions.scaleRows(pre(Hre), pre(identScale)), ControlFunctions.scaleRows(pre(Him), pre(identScale)),
      respRe, respIm, nLines, pre(targetRe), pre(targetIm), 1) else pre(currentRe);
    identIm = if pre(windowDone) and pre(identPattern) == 6 then ControlFunctions.identifiedApply(
      ControlFunctions.scaleRows(pre(Hre), pre(identScale)), ControlFunctions.scaleRows(pre(Him), pre(identScale)),
      respRe, respIm, nLines, pre(targetRe), pre(targetIm), 2) else pre(currentIm);
    identPeakForce = if pre(windowDone) and pre(identPattern) == 6 then ControlFunctions.peakForceBound(identRe, identIm)
      else 0.0;
    identSnr = if configuring then zeros(8) else newSnr;
    identCond = if configuring then zeros(8) else newCond;
    identCode = if pre(windowDone) and pre(identPattern) == 6
      then ControlFunctions.identificationProblem(newSnr, newCond, identMinSnr, identMaxCond, nLines) else pre(identCode);
    identLineCode = if pre(windowDone) and pre(identPattern) == 6
      then ControlFunctions.identificationLine(newSnr, newCond, identMinSnr, identMaxCond, nLines) else pre(identLineCode);

    // ---- guards and noise-aware finishing (drive-level windows) ----------------------------
    // the guards judge a DOF whose target is below a tenth of its line's largest by that tenth
    guardErr = if pre(windowDone) then ControlFunctions.guardErrorsPct(newAmp, targetAmp, nLines, upperRadius)
      else zeros(48);
    newGuardErr = if pre(windowDone) then ControlFunctions.maxAbs(guardErr) else 0.0;
    errRe = if pre(windowDone) then relRe - pre(targetRe) else zeros(48);
    errIm = if pre(windowDone) then relIm - pre(targetIm) else zeros(48);
    newErrorNorm = if pre(windowDone) then ControlFunctions.errorNormPct(errRe, errIm, pre(targetRe), pre(targetIm))
      else 0.0;
    windowNoise = if pre(windowDone) then noiseBase/pre(windowFactor) else zeros(48);
    noiseNorm = if pre(windowDone) then ControlFunctions.errorNormPct(sqrt(noiseBase), zeros(48), pre(targetRe),
      pre(targetIm)) else 0.0;
    limitedLine = if pre(windowDone) then ControlFunctions.noiseLimited(errRe, errIm, noiseBase, pre(windowFactor),
      pre(weight)) else zeros(8);
    newWeight = if pre(windowDone) then ControlFunctions.averageWeight(pre(weight), limitedLine, pre(windowFactor))
      else ones(8);
    gainsNow = if pre(windowDone) then pre(gainPerLine) .* ControlFunctions.perLine(pre(windowFactor) ./ newWeight)
      else zeros(48);
    // (an exclusion changes what is measured: the error norms before it are not compared with
    // the ones after, and the level measured now becomes the best)
    grewFlag = if pre(windowDone) and pre(iteration) >= 1 and excluding < 0.5
      and newErrorNorm > pre(bestNorm) + max(growthTolPct, 3.0*noiseNorm) then 1.0 else 0.0;
    stallFlag = if pre(sinceBest) + 1 >= stallIterations and not newErrorNorm < pre(bestNorm) and excluding < 0.5
      and newGuardErr > warnErrPct then 1.0 else 0.0;
    // eq. (12): F_(j+1) = F_j - K_j H (A_j - A), H the (secant-updated) model; evaluation ticks
    // only. After a growth (grewFlag): back to the best level with half the step the model asks.
    nextRe = if pre(windowDone) then (1.0 - grewFlag)*(pre(currentRe) - gainsNow .* ControlFunctions.secantApply(
        pre(Hre), pre(Him), stepForceRe, stepForceIm, stepAccelRe, stepAccelIm, secantLine, errRe, errIm, 1))
      + grewFlag*(pre(bestLevelRe) - 0.5*gainsNow .* ControlFunctions.secantApply(pre(Hre), pre(Him), stepForceRe,
        stepForceIm, stepAccelRe, stepAccelIm, secantLine, pre(bestErrRe), pre(bestErrIm), 1)) else pre(currentRe);
    nextIm = if pre(windowDone) then (1.0 - grewFlag)*(pre(currentIm) - gainsNow .* ControlFunctions.secantApply(
        pre(Hre), pre(Him), stepForceRe, stepForceIm, stepAccelRe, stepAccelIm, secantLine, errRe, errIm, 2))
      + grewFlag*(pre(bestLevelIm) - 0.5*gainsNow .* ControlFunctions.secantApply(pre(Hre), pre(Him), stepForceRe,
        stepForceIm, stepAccelRe, stepAccelIm, secantLine, pre(bestErrRe), pre(bestErrIm), 2)) else pre(currentIm);
    nextPeakForce = if pre(windowDone) then ControlFunctions.peakForceBound(nextRe, nextIm) else 0.0;

    // ---- state machine (state codes: the constants above) --------------------------------
    state = if not pre(isConfigured) then configured else ControlFunctions.successor(pre(state),
      pre(parameterProblem), pre(evaluating), pre(decision), pre(phaseEnded), pre(enabledIn),
      pre(noiseCount) < pre(checkWindows));
    iteration = if not pre(isConfigured) then 0 elseif pre(update) then pre(iteration) + 1 else pre(iteration);
    identPattern = if not pre(isConfigured) then identification elseif pre(identStep)
      then (if pre(identPattern) < 6 then pre(identPattern) + 1 else 0) else pre(identPattern);
    // saturated (a phase held for days, e.g. disabled or stopped, never wraps the counter)
    tick = if pre(phaseEnded) then 1 elseif pre(tick) >= 1000000000 then pre(tick) else pre(tick) + 1;
    // the enable input (read at this tick, acted on from the next: the state is pre()-based)
    enabledIn = enable >= 0.5;
    disabling = not enabledIn and state <> configured and state <> stoppedForceLimit and state <> stoppedOther
      and state <> stoppedIdentification and state <> aborted and state <> disabled;
    enabling = enabledIn and state == disabled;
    evaluating = pre(windowDone);
    // at an evaluation tick the state is still the one the window was measured in: pre(state)
    decision = ControlFunctions.decide(pre(state), pre(identPattern), nonFinite < 0.5 and pre(sensorsDetermined) > 0.5,
      pre(noiseCount) + 1 >= pre(checkWindows),
      ControlFunctions.identificationProblem(newSnr, newCond, identMinSnr, identMaxCond, nLines) == 0,
      identPeakForce <= forceLimit,
      newGuardErr > abortErrPct,
      newMaxAmpErr < ampTolPct and newMaxPhaseErr < phaseTolDeg,
      pre(iteration) >= maxIterations, grewFlag > 0.5 and pre(growths) >= 1, stallFlag > 0.5,
      nextPeakForce <= forceLimit);
    rampingDrive = state == ramping or state == stoppedForceLimit or state == stoppedOther
      or state == stoppedIdentification or state == aborted or state == disabled;
    measuring = state == acquiring or state == converged or state == finishedIterations or state == noiseCheck;
    // a window that ends while enable < 0.5 is discarded (never evaluated); a drive level's
    // window lasts windowFactor windows (1 for the noise check and the identification)
    windowDone = measuring and tick >= windowSamples*windowFactor and enabledIn;
    levelWindowDone = windowDone and identPattern == 0 and state <> noiseCheck;
    levelEvaluation = evaluating and identPattern == 0 and state <> noiseCheck;
    identStep = evaluating and state == acquiring and identPattern > 0 and decision == ramping;
    update = evaluating and state == acquiring and identPattern == 0 and decision == ramping;
    stopNow = evaluating and (decision == stoppedOther or decision == stoppedForceLimit
      or decision == stoppedIdentification or decision == aborted);
    modelChanges = configuring or (identStep and identPattern == 6) or update;
    levelChanges = configuring or identStep or update or stopNow;
    rampStartChanges = configuring or disabling or enabling or update or identStep or stopNow
      or (phaseEnded and rampingDrive);
    phaseEnded = configuring
      or (state == ramping and iteration == 0 and identPattern == identification and tick >= initialRampSamples)
      or ((state == ramping and not (iteration == 0 and identPattern == identification)
           or state == stoppedForceLimit or state == stoppedOther or state == stoppedIdentification
           or state == aborted) and tick >= rampSamples)
      or (state == settling and tick >= settleSamples)
      or windowDone
      or (evaluating and decision <> state)
      or disabling or enabling;
    acquisitions = if pre(levelWindowDone) then pre(acquisitions) + 1 else pre(acquisitions);
    // the guards' reports (one tick after the evaluation, from pre() values)
    warnNow = pre(levelWindowDone) and newGuardErr > warnErrPct;
    warnings = if pre(warnNow) then pre(warnings) + 1 else pre(warnings);
    worstIndex = if pre(levelWindowDone) then ControlFunctions.argMaxAbs(guardErr) else pre(worstIndex);
    abortCode = if pre(levelWindowDone) then ControlFunctions.abortCode(newGuardErr > abortErrPct,
      grewFlag > 0.5 and pre(growths) >= 1, stallFlag > 0.5) else pre(abortCode);
    abortReason = if pre(evaluating) and pre(decision) == aborted and pre(abortReason) == 0 then pre(abortCode)
      else pre(abortReason);
    identProblem = if pre(evaluating) and pre(decision) == stoppedIdentification then pre(identCode)
      else pre(identProblem);
    identLine = if pre(evaluating) and pre(decision) == stoppedIdentification then pre(identLineCode)
      else pre(identLine);
    nextFactor = if pre(levelWindowDone) then ControlFunctions.nextWindowFactor(pre(windowFactor), limitedLine, nLines,
      windowMaxFactor) else pre(nextFactor);
    windowFactor = if not pre(isConfigured) then 1 elseif pre(update) then pre(nextFactor) else pre(windowFactor);
    // the step control's memory, at updates
    bestNorm = if configuring then 1e30 elseif update and (newErrorNorm < pre(bestNorm) or excluding > 0.5)
      then newErrorNorm else pre(bestNorm);
    bestLevelRe = if not (configuring or update) then pre(bestLevelRe) elseif configuring then zeros(48)
      elseif newErrorNorm < pre(bestNorm) or excluding > 0.5 then pre(currentRe) else pre(bestLevelRe);
    bestLevelIm = if not (configuring or update) then pre(bestLevelIm) elseif configuring then zeros(48)
      elseif newErrorNorm < pre(bestNorm) or excluding > 0.5 then pre(currentIm) else pre(bestLevelIm);
    bestErrRe = if not (configuring or update) then pre(bestErrRe) elseif configuring then zeros(48)
      elseif newErrorNorm < pre(bestNorm) or excluding > 0.5 then errRe else pre(bestErrRe);
    bestErrIm = if not (configuring or update) then pre(bestErrIm) elseif configuring then zeros(48)
      elseif newErrorNorm < pre(bestNorm) or excluding > 0.5 then errIm else pre(bestErrIm);
    growths = if configuring then 0.0 elseif update then grewFlag*(pre(growths) + 1.0) else pre(growths);
    sinceBest = if configuring then 0.0 elseif update then (if newErrorNorm < pre(bestNorm) or excluding > 0.5
      then 0.0 else pre(sinceBest) + 1.0) else pre(sinceBest);
    weight = if configuring then zeros(8) elseif update then newWeight else pre(weight);

    // ---- drive: raised-cosine ramp from the previous level to the current one -------
    rampFactor = if rampingDrive then ControlFunctions.raisedCosine(tick,
      if state == ramping and iteration == 0 and identPattern == identification then initialRampSamples
      else rampSamples) else 1.0;
    // disabled: from the drive at the tick enable fell (previousRe/Im) down to zero, then zero
    // the noise check: drive off
    driveRe = if state == disabled then pre(previousRe) - rampFactor*pre(previousRe)
      elseif state == noiseCheck then zeros(48)
      else pre(previousRe) + rampFactor*(pre(currentRe) - pre(previousRe));
    driveIm = if state == disabled then pre(previousIm) - rampFactor*pre(previousIm)
      elseif state == noiseCheck then zeros(48)
      else pre(previousIm) + rampFactor*(pre(currentIm) - pre(previousIm));
    legForce = ControlFunctions.synthesize(driveRe, driveIm, sinPhase, cosPhase);
    // the first level: F_0 = H A, or with identification = 1 pattern 1; after pattern p < 6
    // pattern p + 1, after pattern 6 F_0 with the identified H. (A blend, not an
    // if-expression on the parameter: Rumoca's GALEC target folds such a branch with the
    // parameter's default value.)
    currentRe = if not levelChanges then pre(currentRe)
      elseif configuring then (if parameterProblem <> 0 then zeros(48)
        else identification*ControlFunctions.column(ControlFunctions.scaleRows(Hre, identScale), 1)
          + (1 - identification)*ControlFunctions.apply(Hre, Him, targetRe, targetIm, 1))
      elseif identStep then (if identPattern < 6 then ControlFunctions.column(ControlFunctions.scaleRows(pre(Hre),
          pre(identScale)), identPattern + 1)
        else identRe)
      elseif update then nextRe else zeros(48);
    currentIm = if not levelChanges then pre(currentIm)
      elseif configuring then (if parameterProblem <> 0 then zeros(48)
        else identification*ControlFunctions.column(ControlFunctions.scaleRows(Him, identScale), 1)
          + (1 - identification)*ControlFunctions.apply(Hre, Him, targetRe, targetIm, 2))
      elseif identStep then (if identPattern < 6 then ControlFunctions.column(ControlFunctions.scaleRows(pre(Him),
          pre(identScale)), identPattern + 1)
        else identIm)
      elseif update then nextIm else zeros(48);
    // disabling/enabling: the next ramp (down to zero, or back up to F_j) starts from this tick's drive
    // (a stop during the noise check ramps down from the drive it had: zero)
    previousRe = if not rampStartChanges then pre(previousRe) elseif configuring then zeros(48)
      elseif disabling or enabling then driveRe elseif stopNow and state == noiseCheck then zeros(48)
      else pre(currentRe);
    previousIm = if not rampStartChanges then pre(previousIm) elseif configuring then zeros(48)
      elseif disabling or enabling then driveIm elseif stopNow and state == noiseCheck then zeros(48)
      else pre(currentIm);
    // the step of the iteration the next secant update will use: F_j and A_j (phase clock)
    lastLevelRe = if configuring then zeros(48) elseif update then pre(currentRe) else pre(lastLevelRe);
    lastLevelIm = if configuring then zeros(48) elseif update then pre(currentIm) else pre(lastLevelIm);
    lastClockRe = if configuring then zeros(48) elseif update then clockRe else pre(lastClockRe);
    lastClockIm = if configuring then zeros(48) elseif update then clockIm else pre(lastClockIm);
    secantUpdates = if configuring then zeros(8) elseif update then pre(secantUpdates) + secantLine
      else pre(secantUpdates);

    // ---- accelerometers: the channels in use, their fit, the checks (see the header) --------
    // (the Reals that decisions read depend on pre() values only: GALEC rule 1)
    hardNow = if not pre(isConfigured) then zeros(12)
      else pre(inUse) .* (ones(12) - ControlFunctions.inRange(sensorAccel, sensorRange));
    hardFault = if not pre(isConfigured) then zeros(12) else pre(hardFault) + hardNow;
    residualRe = if pre(windowDone) then ControlFunctions.residuals(modelSensors, pre(sensorMap), chanRe)
      else zeros(96);
    residualIm = if pre(windowDone) then ControlFunctions.residuals(modelSensors, pre(sensorMap), chanIm)
      else zeros(96);
    redundancy = if pre(windowDone) then ControlFunctions.redundancy(modelSensors, pre(sensorMap), pre(inUse))
      else zeros(12);
    residualPower = if pre(windowDone) then ControlFunctions.channelPower(residualRe, residualIm, nLines) else zeros(12);
    signalPower = if pre(windowDone) then ControlFunctions.channelPower(chanRe, chanIm, nLines) else zeros(12);
    residualNoise = if not pre(isConfigured) then zeros(12) elseif pre(windowDone) and pre(state) == noiseCheck
      then pre(residualNoise) + residualPower else pre(residualNoise);
    newScore = if pre(windowDone) then ControlFunctions.sensorScores(residualPower,
      pre(residualNoise)/(max(1, pre(checkWindows))*pre(windowFactor)), redundancy) else zeros(12);
    newApparent = if pre(windowDone) then ControlFunctions.apparentErrorsPct(residualPower, signalPower, redundancy)
      else zeros(12);
    blamed = if pre(windowDone) and pre(state) <> noiseCheck then ControlFunctions.suspectChannel(newScore,
      newApparent, residualPower, redundancy, sensorWeight, residualLimit, sensorTolPct) else 0.0;
    // One faulty channel, or channels that disagree among themselves (a calibration problem)?
    // The blamed channel is excluded only if the others agree once it is left out.
    withoutMap = if blamed > 0.5 then ControlFunctions.leastSquaresMap(modelSensors,
      ControlFunctions.dropChannel(pre(inUse), blamed) .* sensorWeight) else pre(sensorMap);
    withoutRe = if blamed > 0.5 then ControlFunctions.residuals(modelSensors, withoutMap, chanRe) else zeros(96);
    withoutIm = if blamed > 0.5 then ControlFunctions.residuals(modelSensors, withoutMap, chanIm) else zeros(96);
    withoutRedundancy = if blamed > 0.5 then ControlFunctions.redundancy(modelSensors, withoutMap,
      ControlFunctions.dropChannel(pre(inUse), blamed)) else zeros(12);
    withoutPower = if blamed > 0.5 then ControlFunctions.channelPower(withoutRe, withoutIm, nLines) else zeros(12);
    consistentWithout = if blamed > 0.5 then ControlFunctions.consistent(ControlFunctions.sensorScores(withoutPower,
      pre(residualNoise)/(max(1, pre(checkWindows))*pre(windowFactor)), withoutRedundancy),
      ControlFunctions.apparentErrorsPct(withoutPower, signalPower, withoutRedundancy), withoutRedundancy,
      residualLimit, sensorTolPct) else 1.0;
    // (sensorAction as a factor, not in the condition: see the blend rule at currentRe)
    // (the condition number in a branch of its own: a call in a condition is evaluated at every tick)
    excluding = sensorAction*(if pre(windowDone) and pre(identPattern) == 0 and pre(state) <> noiseCheck
      and blamed > 0.5 and ControlFunctions.sumOf12(pre(inUse)) > 6.5 and consistentWithout > 0.5
      then (if ControlFunctions.normalCondition(modelSensors, ControlFunctions.dropChannel(pre(inUse), blamed)
        .* sensorWeight) < 1.0e7 then 1.0 else 0.0) else 0.0);
    evalMap = if excluding > 0.5 then withoutMap else pre(sensorMap);
    inUse = if not pre(isConfigured) then initialUse
      else ControlFunctions.dropChannel(pre(inUse) .* (ones(12) - hardNow), excluding*blamed);
    sensorsDetermined = if not pre(isConfigured) then 1.0
      elseif ControlFunctions.changed(inUse, pre(inUse)) then
        (if ControlFunctions.normalCondition(modelSensors, inUse .* sensorWeight) < 1.0e7 then 1.0 else 0.0)
      else pre(sensorsDetermined);
    sensorMap = if not pre(isConfigured) then ControlFunctions.leastSquaresMap(modelSensors, initialUse .* sensorWeight)
      elseif ControlFunctions.changed(inUse, pre(inUse)) and sensorsDetermined > 0.5
      then ControlFunctions.leastSquaresMap(modelSensors, inUse .* sensorWeight) else pre(sensorMap);
    flagged = if not pre(isConfigured) then zeros(12) elseif pre(windowDone) and pre(state) <> noiseCheck
      then ones(12) - ControlFunctions.dropChannel(ones(12), blamed) else pre(flagged);
    blamedHeld = if blamed > 0.5 then blamed else pre(blamedHeld);
    sensorFlag = blamed > 0.5;
    sensorWarnings = if pre(sensorFlag) then pre(sensorWarnings) + 1 else pre(sensorWarnings);
    suspectChannel = if pre(sensorFlag) then ControlFunctions.roundToInteger(pre(blamedHeld)) else pre(suspectChannel);
    sensorProblem = if not pre(isConfigured) then 0 elseif pre(sensorsDetermined) < 0.5 then 1 else pre(sensorProblem);
    sensorInUse = inUse;
    sensorStatus = ControlFunctions.sensorStatus(initialUse, inUse, hardFault, flagged);
    sensorErrPct = if pre(windowDone) and pre(state) <> noiseCheck then newApparent else pre(sensorErrPct);
    sensorScore = if pre(windowDone) and pre(state) <> noiseCheck then newScore else pre(sensorScore);

    // ---- measurement: 6-DOF acceleration and compensated (Kahan) phasor sums per channel ----
    signals = ControlFunctions.maskedSignals(sensorAccel, inUse);
    dofAccel = sensorMap*signals;
    termSin = ControlFunctions.channelProducts(sinPhase, signals);
    termCos = ControlFunctions.channelProducts(cosPhase, signals);
    ySin = termSin - (if tick == 1 then zeros(96) else pre(compSin));
    yCos = termCos - (if tick == 1 then zeros(96) else pre(compCos));
    sumSin = (if tick == 1 then zeros(96) else pre(sumSin)) + ySin;
    sumCos = (if tick == 1 then zeros(96) else pre(sumCos)) + yCos;
    compSin = (sumSin - (if tick == 1 then zeros(96) else pre(sumSin))) - ySin;
    compCos = (sumCos - (if tick == 1 then zeros(96) else pre(sumCos))) - yCos;

    // ---- reported results of the last evaluated window ---------------------------------
    measAmp = if levelEvaluation then newAmp else pre(measAmp);
    measPhase = if levelEvaluation then newPhase else pre(measPhase);
    ampErrPct = if levelEvaluation then newAmpErr else pre(ampErrPct);
    phaseErrDeg = if levelEvaluation then newPhaseErr else pre(phaseErrDeg);
    maxAmpErrPct = if levelEvaluation then newMaxAmpErr else pre(maxAmpErrPct);
    maxPhaseErrDeg = if levelEvaluation then newMaxPhaseErr else pre(maxPhaseErrDeg);
    errorNormPct = if levelEvaluation then newErrorNorm else pre(errorNormPct);
    ampCiPct = if levelEvaluation then ControlFunctions.amplitudeCiPct(windowNoise, targetAmp, nLines, pre(checkWindows))
      else pre(ampCiPct);
    phaseCiDeg = if levelEvaluation then ControlFunctions.phaseCiDeg(windowNoise, relRe, relIm, targetAmp, nLines,
      pre(checkWindows)) else pre(phaseCiDeg);
  end when;
  annotation(Documentation(info = "<html>
<p>The iterative frequency-response controller of the 6-MVP (paper Sec. 4.2, eq. 12) as one
fixed-sample block: each tick of samplePeriod (100 us by default; a doStep of the FMU is one or more
whole samples) it synthesises the six leg forces as a sum of up to 8 lines from an integer phase
clock, reconstructs the 6-DOF acceleration from the six accelerometers, measures each line's
phasor over a window of whole periods after a raised-cosine ramp and a settling time, and updates
the drive: F_0 = H A, F_(j+1) = F_j - K_j H (A_j - A), with H(w) of eq. (11) from the controller's
own model of the plant (the parameters of <b>PlatformData</b>), by default corrected line by line by
a secant (Broyden) step (modelUpdate = 1). Optionally it first measures the acquisition's noise
floor with the drive off (noiseWindows) and identifies H at the lines from six drive patterns
(identification = 1). Guards warn and abort on errors beyond limits, step back when an update
makes the error grow, and abort if it grows again; once the errors are noise sized the updates
average and the windows lengthen. It stops at convergence, after maxIterations, or safely
(ramp to zero) on the force limit, a non-finite measurement, a failed identification or a guard.
With more than six accelerometer channels it checks each against the others at every window and
names, and by default excludes, a channel that disagrees beyond its noise and sensorTolPct. Exported through Rumoca's GALEC C
target (single precision) as fmus/Controller.fmu. The comments at the top of Controller.mo describe
the law, the timing, the enable input and the delay compensation in full.</p>
<h4>Interface</h4>
<table border=1 cellpadding=3>
<tr><th>variable</th><th>causality</th><th>unit</th><th>meaning</th></tr>
<tr><td>sensorAccel[12]</td><td>input</td><td>m/s2</td><td>the accelerometer signals, channels 1..nSensors (the rest ignored)</td></tr>
<tr><td>enable</td><td>input</td><td>1</td><td>&ge; 0.5 (start 1): run; &lt; 0.5 or NaN: ramp the drive to zero and hold (state 8)</td></tr>
<tr><td>legForce[6]</td><td>output</td><td>N</td><td>actuator force of each leg, held over the next sample</td></tr>
<tr><td>state</td><td>output</td><td>code</td><td>0 configured, 1 ramping, 2 settling, 3 acquiring, 4 converged, 5 finished iterations, 6 stopped: force limit, 7 stopped: non-finite measurement or invalid parameters, 8 disabled, 9 noise check, 10 stopped: identification failed, 11 aborted by a guard</td></tr>
<tr><td>iteration</td><td>output</td><td>count</td><td>index j of the drive level F_j being applied</td></tr>
<tr><td>acquisitions</td><td>output</td><td>count</td><td>evaluated measurement windows</td></tr>
<tr><td>parameterProblem</td><td>output</td><td>code</td><td>0, or the code of the first invalid parameter (the problem* constants of ControlFunctions; the FMU's log gives the text)</td></tr>
<tr><td>dofAccel[6]</td><td>output</td><td>m/s2, rad/s2</td><td>6-DOF acceleration, the weighted least-squares fit of the channels in use</td></tr>
<tr><td>measAmp[48], measPhase[48]</td><td>output</td><td>m/s2 or rad/s2, deg</td><td>measured amplitudes and relative phases of the last window, k = (line - 1)*6 + DOF</td></tr>
<tr><td>ampErrPct[48], phaseErrDeg[48]</td><td>output</td><td>%, deg</td><td>signed errors of the last window</td></tr>
<tr><td>maxAmpErrPct, maxPhaseErrDeg</td><td>output</td><td>%, deg</td><td>largest absolute errors of the last window; NaN when a measurement was not finite</td></tr>
<tr><td>secantUpdates[8]</td><td>output</td><td>count</td><td>secant updates applied to each line's model</td></tr>
<tr><td>identPattern, identProblem, identLine</td><td>output</td><td>code</td><td>the identification's pattern (1..6, 0 otherwise); why it stopped (1 SNR, 2 condition) and where</td></tr>
<tr><td>identSnr[8], identCond[8]</td><td>output</td><td>1</td><td>identification signal-to-noise ratio and condition number per line</td></tr>
<tr><td>checkWindows</td><td>output</td><td>count</td><td>noise-check windows in use: noiseWindows, at least 4 with identification = 1</td></tr>
<tr><td>noiseAccel[48], dcAccel[6]</td><td>output</td><td>m/s2, rad/s2</td><td>the noise check's floor (RMS of one window's phasor) per line and DOF, and its mean acceleration</td></tr>
<tr><td>ampCiPct[48], phaseCiDeg[48]</td><td>output</td><td>%, deg</td><td>95 % half-widths of the last window's errors (0 without a noise check)</td></tr>
<tr><td>sensorInUse[12], sensorStatus[12]</td><td>output</td><td>1, code</td><td>the channels in use; per channel 0 in use, 1 inconsistent but kept, 2 excluded as inconsistent, 3 excluded as saturated or not finite, 4 not in use</td></tr>
<tr><td>sensorErrPct[12], sensorScore[12]</td><td>output</td><td>%, 1</td><td>each channel's apparent error and residual power over the noise's, at the last window with the drive on</td></tr>
<tr><td>sensorWarnings, suspectChannel, sensorProblem</td><td>output</td><td>count, index, code</td><td>windows that found a channel inconsistent, the channel blamed last, 1 when the channels left do not determine the six DOF</td></tr>
<tr><td>errorNormPct, warnings, worstIndex, abortReason, windowFactor</td><td>output</td><td>%, count, index, code, 1</td><td>the guards' error norm, warning count, worst line-DOF, why state 11 (1 limit, 2 growth, 3 stall), next window length</td></tr>
</table>
<h4>Parameters</h4>
<p>Timing (s): samplePeriod, settleTime (&gt; 0), windowTime (whole samples and whole periods of
every line), rampTime, initialRampTime. Lines: nLines (1..8), lineFreq[8] (Hz), targetAmp[48]
(m/s2, rad/s2), targetPhase[48] (deg, the paper's relative phase). Iteration: gain, lineGain[8],
maxIterations, ampTolPct (%), phaseTolDeg (deg), forceLimit (N), modelUpdate, secantMinStep,
ioDelay (s, 0 &le; ioDelay &lt; settleTime). Noise check and identification: noiseWindows,
identification (0/1), identLevel, identMinSnr, identMaxCond. Guards and finishing: warnErrPct,
abortErrPct (%), growthTolPct (%), stallIterations, windowMaxFactor. Accelerometers: nSensors,
sensorPosition[12, 3] (m), sensorDirection[12, 3] (the calibration, from <b>PlatformData</b>),
sensorEnabled[12], sensorWeight[12], sensorRange (m/s2), residualLimit, sensorTolPct (%),
sensorAction (0 warn, 1 exclude). The controller's model of the plant: every parameter of
<b>PlatformData</b>. An invalid value stops the FMU at initialization with parameterProblem and a
log message naming the parameter.</p>
</html>"));
end Controller;
