within MVP;
model VirtualPrototype "The 6-MVP rig as built: finite motion, actuators and amplifiers, compliant legs and joints, sensors, acquisition, scatter"
  // What it adds to SimplifiedPlant (it stands where the paper used ADAMS):
  //  - finite rotations: X-Y-Z fixed angles, R = Rz*Ry*Rx, angular velocity in {B};
  //  - leg lengths and directions from the current pose; each leg's spring and
  //    damper act along the current leg, about its unstressed length at q = 0;
  //  - the body's Newton-Euler equations about O with the current inertia
  //    R*I*R' and the gyroscopic and centripetal terms (eq. 4);
  //  - leg inertia (eq. 3) from the current leg directions and lengths, with the
  //    centripetal acceleration of the upper joints (last term of eq. 4); the
  //    legs' own velocity-product terms (from the rate of change of their
  //    effective mass) are neglected;
  //  - accelerometers that move with the platform, centripetal terms included: up to 12
  //    channels (nSensors in use, sensorPosition, sensorDirection as mounted), the rest read 0;
  //  - the rig's own dynamics (PrototypeEffects), each with one switch or scale:
  //    actuatorDynamics, legCompliance, jointBending, sensorEffects,
  //    acquisitionDynamics, manufacturingScatter (on by default) and baseCompliance
  //    (optional, off by default). All 0: the finite-motion model alone.
  extends PlatformParameters;
  input Real legForce[6](each unit = "N", each start = 0) "commanded actuator forces, positive extending";
  output Real platformAccel[6](unit = {"m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2"})
    "acceleration of O and angular acceleration, in {B}: x, y, z, rx, ry, rz";
  output Real sensorAccel[12](each unit = "m/s2")
    "accelerometer signals as acquired: channels 1..nSensors, the rest 0";
  output Real legLength[6](each unit = "m") "current leg lengths";
  output Real actuatorForce[6](each unit = "N") "forces the actuators apply";

  // ---- Switches and scales of the rig's effects (1: as built, 0: off) ------
  parameter Real actuatorDynamics = 1 "voice coils and current amplifiers (0: applied force = command)";
  parameter Real legCompliance = 1 "each leg's first axial mode (0: rigid legs)";
  parameter Real jointBending = 1 "factor on the flexure joints' bending stiffness (0: ideal joints)";
  parameter Real sensorEffects = 1
    "factor on the accelerometers' sensitivity, transverse and alignment errors; > 0 also their mounted resonance";
  parameter Real acquisitionDynamics = 1 "anti-alias filter and converter delay (0: none)";
  parameter Real manufacturingScatter = 1 "factor on the per-leg stiffness, damping and mass deviations";
  parameter Real prototypeSeed = 1 "seed of every drawn deviation (any real number)";
  parameter Real baseCompliance = 0 "the base as a seismic block on isolator mounts (0: rigid base, the default)";

  // ---- Voice-coil actuators and amplifiers (10-50 N class datasheets) -------
  parameter Real forceConstant(unit = "N/A") = 10 "nominal force constant Kf (= back-EMF constant, V.s/m)";
  parameter Real coilResistance(unit = "Ohm") = 4 "coil resistance";
  parameter Real coilInductance(unit = "H") = 2e-3 "coil inductance";
  parameter Real currentLoopBandwidth(unit = "Hz") = 2000 "closed current loop bandwidth of the amplifier";
  parameter Real backEmfScale = 1 "factor on the back-EMF";
  parameter Real forceConstantTolerance = 0.10 "half-width of the drawn per-actuator force-constant deviation";
  parameter Real forceConstantDeviation[6] = zeros(6) "given per-actuator force-constant deviations (relative)";

  // ---- Compliant legs and joints --------------------------------------------
  parameter Real legSeriesStiffness(unit = "N/m") = 1.6e7 "axial stiffness of the rod in series with the flexure";
  parameter Real legSeriesDampingRatio = 0.02 "damping ratio of the leg's axial mode";
  parameter Real flexureBendingStiffness(unit = "N.m/rad") = 36 "bending stiffness of one flexure joint";

  // ---- Manufacturing scatter (per leg, relative) ----------------------------
  parameter Real legStiffnessTolerance = 0.03 "half-width of the drawn deviation of k";
  parameter Real legDampingTolerance = 0.10 "half-width of the drawn deviation of c";
  parameter Real legMassTolerance = 0.01 "half-width of the drawn deviation of the legs' masses";
  parameter Real legStiffnessDeviation[6] = zeros(6) "given deviations of k";
  parameter Real legDampingDeviation[6] = zeros(6) "given deviations of c";
  parameter Real legMassDeviation[6] = zeros(6) "given deviations of the rod's and actuator's masses";

  // ---- Accelerometers (seismic IEPE, 1-10 V/g class) and acquisition --------
  parameter Real sensitivityTolerance = 0.01 "half-width of the drawn sensitivity error (after calibration)";
  parameter Real transverseSensitivity = 0.01 "half-width of each drawn across-axis component";
  parameter Real sensorMisalignment(unit = "deg") = 0.5 "half-width of each drawn tilt component";
  parameter Real sensorResonance(unit = "Hz") = 10000 "mounted resonance";
  parameter Real sensorResonanceDamping = 0.02 "damping ratio of the mounted resonance";
  parameter Real antiAliasFrequency(unit = "Hz") = 4000 "-3 dB of the 2-pole Butterworth anti-alias filter";
  parameter Real converterDelaySamples = 2 "converter delay in samples";
  parameter Real acquisitionSamplePeriod(unit = "s") = 1e-4 "the acquisition's sample period";

  // ---- Optional: the base as a seismic block on isolator mounts -------------
  parameter Real baseMass(unit = "kg") = 500 "seismic block";
  parameter Real baseInertia[3](each unit = "kg.m2") = {43, 43, 83} "about the block's centre of mass";
  parameter Real baseComDepth(unit = "m") = 0.1 "block's centre of mass below the {B} origin";
  parameter Real mountHorizontalFrequency(unit = "Hz") = 2 "isolator mounts, x, y, rz";
  parameter Real mountVerticalFrequency(unit = "Hz") = 2.5 "isolator mounts, z, rx, ry";
  parameter Real mountDampingRatio = 0.08 "isolator mounts";

  Real position[3](each start = 0, each fixed = true, each unit = "m") "displacement of O in {B}";
  Real angles[3](each start = 0, each fixed = true, each unit = "rad") "X-Y-Z fixed angles rx, ry, rz";
  Real velocity[3](each start = 0, each fixed = true, each unit = "m/s") "velocity of O in {B}";
  Real omega[3](each start = 0, each fixed = true, each unit = "rad/s") "angular velocity in {B}";
  PrototypeEffects.VoiceCoilActuators actuators(final on = actuatorDynamics, final forceConstant = forceConstant,
    final coilResistance = coilResistance, final coilInductance = coilInductance,
    final currentLoopBandwidth = currentLoopBandwidth, final backEmfScale = backEmfScale,
    final forceConstantDeviation = kfDeviation);
  PrototypeEffects.CompliantLegs legs(final on = legCompliance, final rodMass = rodMassPerLeg,
    final legStiffness = legStiffnessPerLeg, final legDamping = legDampingPerLeg,
    final seriesStiffness = legSeriesStiffness, final seriesDampingRatio = legSeriesDampingRatio);
  PrototypeEffects.SensorChain sensors(final sensorOn = (if sensorEffects > 0 then 1 else 0),
    final acquisitionOn = acquisitionDynamics, final resonanceFrequency = sensorResonance,
    final resonanceDamping = sensorResonanceDamping, final antiAliasFrequency = antiAliasFrequency,
    final delaySamples = converterDelaySamples, final samplePeriod = acquisitionSamplePeriod);
  PrototypeEffects.SeismicBase seismicBase(final on = baseCompliance, final mass = baseMass,
    final inertia = baseInertia, final comDepth = baseComDepth, final horizontalFrequency = mountHorizontalFrequency,
    final verticalFrequency = mountVerticalFrequency, final dampingRatio = mountDampingRatio);
protected
  final parameter Real baseLegJacobian[6, 6] = PrototypeEffects.baseJacobian(upperJoint, baseJoint, height)
    "leg length rates per base velocity, at rest";
  final parameter Real restLength[6](each unit = "m") = Functions.legLengths(upperJoint, baseJoint);
  // per-leg deviations: one quantity number each, so that their draws are independent
  final parameter Real kfDeviation[6] = PrototypeEffects.scatter(forceConstantDeviation, forceConstantTolerance,
    prototypeSeed, 1, 1);
  final parameter Real kDeviation[6] = PrototypeEffects.scatter(legStiffnessDeviation, legStiffnessTolerance,
    prototypeSeed, 2, manufacturingScatter);
  final parameter Real cDeviation[6] = PrototypeEffects.scatter(legDampingDeviation, legDampingTolerance,
    prototypeSeed, 3, manufacturingScatter);
  final parameter Real mDeviation[6] = PrototypeEffects.scatter(legMassDeviation, legMassTolerance,
    prototypeSeed, 4, manufacturingScatter);
  final parameter Real legStiffnessPerLeg[6](each unit = "N/m") = legStiffness*(ones(6) + kDeviation);
  final parameter Real legDampingPerLeg[6](each unit = "N.s/m") = legDamping*(ones(6) + cDeviation);
  final parameter Real rodMassPerLeg[6](each unit = "kg") = rodMass*(ones(6) + mDeviation);
  // with compliant legs the rod's axial mass is the leg mode's, not the platform's
  final parameter Real rodAxialShare = 1 - legCompliance;
  final parameter Real bendingMatrix[6, 6] = PrototypeEffects.flexureBendingMatrix(upperJoint, baseJoint,
    jointBending*flexureBendingStiffness);
  // each channel's own drawn errors (channels 1-6 as the six-channel prototype drew them); the
  // channels beyond nSensors have a zero axis (PlatformParameters.sensorDirectionInUse) and read 0
  final parameter Real sensorAxis[12, 3] = PrototypeEffects.sensorAxes(sensorDirectionInUse, sensitivityTolerance,
    transverseSensitivity, sensorMisalignment*pi/180, prototypeSeed, sensorEffects)
    "accelerometer axes as mounted, times their sensitivity, in {P} (rows beyond nSensors 0)";
  // channel i reads (R a_i)'(a + alpha x R p_i + omega x (omega x R p_i)), a_i its axis as mounted;
  // in {P}: a_i'(a_P + alpha_P x p_i) + (a_i'omega_P)(p_i'omega_P) - |omega_P|^2 a_i'p_i, with
  // a_P = R'a, ...: one rotation of the acceleration for all channels instead of two per channel
  final parameter Real sensedMatrix[12, 6] = Functions.sensorMatrix(sensorPosition, sensorAxis)
    "the axes as mounted: signals = sensedMatrix * [a_P; alpha_P] + centripetal terms";
  final parameter Real prototypeMassMatrix[6, 6] = Functions.bodyMassMatrix(bodyMass, {0, 0, bodyComHeight}, bodyInertia)
    + PrototypeEffects.legMassMatrixPerLeg(upperJoint, baseJoint, rodMass, actuatorMass, rodCentreDistance,
      actuatorCentreDistance, rodInertia, actuatorInertia, mDeviation, rodAxialShare) "M at q = 0, as built";
  Real R[3, 3] "rotation {P} -> {B}";
  Real arm[6, 3](each unit = "m") "upper joints relative to O, in {B}";
  Real base[6, 3](each unit = "m") "base joints relative to the current O, in {B}";
  Real J[6, 6] "Jacobian at the current pose";
  Real legRate[6](each unit = "m/s");
  Real com[3](each unit = "m") "body centre of mass relative to O, in {B}";
  Real inertiaCom[3, 3](each unit = "kg.m2") "body inertia about its centre of mass, in {B}";
  Real inertiaO[3, 3](each unit = "kg.m2") "body inertia about O, in {B}";
  Real massCurrent[6, 6] "mass matrix at the current pose";
  // The legs' inertia (eqs. 3-4) leg by leg as scalar equations (the generated C of a function
  // that sums 6x6 matrices over the legs copies them at every step of the sum). Leg i's effective
  // mass at its upper joint is mT_i (E - n n') + mA_i n n' (Functions.legEffectiveMass), so its
  // share of M, Jq' m_leg Jq with Jq = [E, -skew(r_i)], is mT_i Jq'Jq + (mA_i - mT_i) j_i j_i',
  // j_i = row i of J: summed, M_legs = [T E, -skew(w); skew(w), tr(Q) E - Q] + J' diag(mA - mT) J
  // with T = sum mT_i, w = sum mT_i r_i, Q = sum mT_i r_i r_i'.
  Real legTransverseMass[6](each unit = "kg") "mT_i, with the leg's mass deviation";
  Real legMassExcess[6](each unit = "kg") "mA_i - mT_i: axial (the rod's share) less transverse";
  Real weightedJacobian[6, 6] "row i of J times legMassExcess[i]";
  Real weightedArm[6, 3] "row i of arm times legTransverseMass[i] (kg.m)";
  Real armMoment[3, 3](each unit = "kg.m2") "Q = sum mT_i r_i r_i'";
  Real armCentre[3] "w = sum mT_i r_i (kg.m)";
  // the legs' centripetal term (the last of eq. 4, with the nominal leg masses and the rods moving
  // with the upper joints): sum_i Jq_i' v_i = sum_i [v_i; r_i x v_i], v_i = m_leg,i (omega x (omega x r_i))
  Real jointCentripetal[6, 3](each unit = "m/s2") "omega x (omega x r_i), in {B}";
  Real legCentripetalForce[6, 3](each unit = "N") "v_i";
  Real legCentripetalMoment[6, 3](each unit = "N.m") "r_i x v_i";
  Real velocityTerms[6] "gyroscopic, centripetal and leg centripetal terms";
  Real generalisedForce[6] "right-hand side of M(q)*accel = generalisedForce";
  Real accelFirst[6] "M0^-1 * generalisedForce";
  Real accelSecond[6] "after one refinement step";
  Real bodyAccel[6] "acceleration of O and angular acceleration, in {P}";
  Real bodyOmega[3](each unit = "rad/s") "angular velocity, in {P}";
  Real centripetal[12](each unit = "m/s2") "the centripetal part of each channel's reading";
  // M(q)*accel = f is solved by iterative refinement with the equilibrium
  // inverse: a <- a + M0^-1 (f - M(q) a). The error shrinks by |E - M0^-1 M(q)|
  // per step (about 1e-5 at micro-vibration levels, 1e-2 at millimetres), so
  // two steps leave at most 1e-6 relative; a general solver in the generated C
  // costs ten times more.
  final parameter Real massMatrixInverse[6, 6] = Functions.inverse(prototypeMassMatrix);
equation
  R = Functions.rotationXYZ(angles);
  arm = Functions.rotateRows(R, upperJoint);
  base = PrototypeEffects.movedBaseJoints(baseJoint, height, seismicBase.displacement, position);
  // J (eq. 2: row i = [n_i', (r_i x n_i)'], n_i the unit vector of leg i from its base joint to its
  // upper joint) and the leg lengths, as scalar equations: the generated C of Functions.jacobian
  // and legLengths copies the whole result at every element it assigns, which cost more than the
  // rest of the mechanics
  for i in 1:6 loop
    legLength[i] = sqrt((arm[i, 1] - base[i, 1])*(arm[i, 1] - base[i, 1]) + (arm[i, 2] - base[i, 2])
      *(arm[i, 2] - base[i, 2]) + (arm[i, 3] - base[i, 3])*(arm[i, 3] - base[i, 3]));
    J[i, 1] = (arm[i, 1] - base[i, 1])*(1/legLength[i]);
    J[i, 2] = (arm[i, 2] - base[i, 2])*(1/legLength[i]);
    J[i, 3] = (arm[i, 3] - base[i, 3])*(1/legLength[i]);
    J[i, 4] = arm[i, 2]*J[i, 3] - arm[i, 3]*J[i, 2];
    J[i, 5] = arm[i, 3]*J[i, 1] - arm[i, 1]*J[i, 3];
    J[i, 6] = arm[i, 1]*J[i, 2] - arm[i, 2]*J[i, 1];
  end for;
  legRate = J*cat(1, velocity, omega) - baseLegJacobian*seismicBase.rate;
  // the legs push the block away from the platform (small base motion: the Jacobian at rest)
  seismicBase.force = -transpose(baseLegJacobian)*legs.legAxialForce;
  actuators.forceCommand = legForce;
  actuators.legRate = legs.rodRate;
  actuatorForce = actuators.force;
  legs.actuatorForce = actuators.force;
  legs.legExtension = legLength - restLength;
  legs.legRate = legRate;
  com = R*{0, 0, bodyComHeight};
  inertiaCom = R*bodyInertia*transpose(R);
  inertiaO = inertiaCom + bodyMass*transpose(Functions.skew(com))*Functions.skew(com);
  for i in 1:6 loop
    legTransverseMass[i] = (1 + mDeviation[i])*(rodMass*((legLength[i] - rodCentreDistance)/legLength[i])^2
      + actuatorMass*(actuatorCentreDistance/legLength[i])^2 + (rodInertia + actuatorInertia)/legLength[i]^2);
    legMassExcess[i] = rodAxialShare*(1 + mDeviation[i])*rodMass - legTransverseMass[i];
    for k in 1:6 loop
      weightedJacobian[i, k] = legMassExcess[i]*J[i, k];
    end for;
    for k in 1:3 loop
      weightedArm[i, k] = legTransverseMass[i]*arm[i, k];
    end for;
    jointCentripetal[i, :] = cross(omega, cross(omega, arm[i, :]));
    legCentripetalForce[i, :] = legTransverseMass[i]/(1 + mDeviation[i])*jointCentripetal[i, :]
      + (rodMass - legTransverseMass[i]/(1 + mDeviation[i]))*(J[i, 1]*jointCentripetal[i, 1]
      + J[i, 2]*jointCentripetal[i, 2] + J[i, 3]*jointCentripetal[i, 3])*{J[i, 1], J[i, 2], J[i, 3]};
    legCentripetalMoment[i, :] = cross(arm[i, :], legCentripetalForce[i, :]);
  end for;
  armMoment = transpose(weightedArm)*arm;
  armCentre = {sum(weightedArm[:, 1]), sum(weightedArm[:, 2]), sum(weightedArm[:, 3])};
  massCurrent = Functions.bodyMassMatrix(bodyMass, com, inertiaCom) + transpose(J)*weightedJacobian
    + [sum(legTransverseMass)*identity(3), -Functions.skew(armCentre); Functions.skew(armCentre),
      (armMoment[1, 1] + armMoment[2, 2] + armMoment[3, 3])*identity(3) - armMoment];
  velocityTerms = cat(1, bodyMass*cross(omega, cross(omega, com)), cross(omega, inertiaO*omega))
    + {sum(legCentripetalForce[:, 1]), sum(legCentripetalForce[:, 2]), sum(legCentripetalForce[:, 3]),
      sum(legCentripetalMoment[:, 1]), sum(legCentripetalMoment[:, 2]), sum(legCentripetalMoment[:, 3])};
  // the flexures' bending is linear in q at these amplitudes (micrometres, microradians)
  generalisedForce = transpose(J)*legs.legAxialForce - velocityTerms - bendingMatrix*cat(1, position, angles);
  accelFirst = massMatrixInverse*generalisedForce;
  accelSecond = accelFirst + massMatrixInverse*(generalisedForce - massCurrent*accelFirst);
  platformAccel = accelSecond + massMatrixInverse*(generalisedForce - massCurrent*accelSecond);
  der(position) = velocity;
  der(velocity) = {platformAccel[1], platformAccel[2], platformAccel[3]};
  der(omega) = {platformAccel[4], platformAccel[5], platformAccel[6]};
  der(angles) = Functions.anglesRate(angles, omega);
  // the accelerometers move with the platform (a channel with a zero axis reads 0)
  bodyAccel = cat(1, transpose(R)*{platformAccel[1], platformAccel[2], platformAccel[3]},
    transpose(R)*{platformAccel[4], platformAccel[5], platformAccel[6]});
  bodyOmega = transpose(R)*omega;
  for i in 1:12 loop
    centripetal[i] = (sensorAxis[i, 1]*bodyOmega[1] + sensorAxis[i, 2]*bodyOmega[2] + sensorAxis[i, 3]*bodyOmega[3])
      *(sensorPosition[i, 1]*bodyOmega[1] + sensorPosition[i, 2]*bodyOmega[2] + sensorPosition[i, 3]*bodyOmega[3])
      - (bodyOmega*bodyOmega)*(sensorAxis[i, 1]*sensorPosition[i, 1] + sensorAxis[i, 2]*sensorPosition[i, 2]
        + sensorAxis[i, 3]*sensorPosition[i, 3]);
  end for;
  sensors.u = sensedMatrix*bodyAccel + centripetal;
  sensorAccel = sensors.y;
  annotation(Documentation(info = "<html>
<p>The 6-MVP rig as built, where the paper used ADAMS. Its mechanics: finite rotations (X-Y-Z fixed
angles, R = Rz Ry Rx), leg lengths and directions from the current pose with each leg's spring and
damper along the current leg about its unstressed length, the body's Newton&ndash;Euler equations
about O with R I R' and the gyroscopic and centripetal terms, the legs' inertia (eq. 3) at the
current pose with the centripetal acceleration of the upper joints (eq. 4), and accelerometers that
move with the platform. The legs' own velocity-product terms are neglected (second order in the
leg's angular rate). Exported as fmus/VirtualPrototype.fmu.</p>
<p>And what a real rig has that eqs. (1)&ndash;(6) leave out (<b>PrototypeEffects</b>), each with
one switch or scale, all on (1) by default:</p>
<table border=1 cellpadding=3>
<tr><th>switch</th><th>effect</th><th>its parameters (defaults)</th></tr>
<tr><td>actuatorDynamics</td><td>voice coils behind PI current amplifiers (<b>VoiceCoilActuators</b>)</td>
<td>forceConstant 10 N/A, coilResistance 4 Ohm, coilInductance 2 mH, currentLoopBandwidth 2 kHz,
backEmfScale 1, forceConstantTolerance 0.10 (drawn) or forceConstantDeviation[6]</td></tr>
<tr><td>legCompliance</td><td>each leg's first axial mode (<b>CompliantLegs</b>)</td>
<td>legSeriesStiffness 1.6e7 N/m, legSeriesDampingRatio 0.02 (mode at about 790 Hz)</td></tr>
<tr><td>jointBending</td><td>factor on the flexure joints' bending stiffness (<b>flexureBendingMatrix</b>)</td>
<td>flexureBendingStiffness 36 N.m/rad per joint and axis</td></tr>
<tr><td>sensorEffects</td><td>factor on the accelerometers' errors (<b>sensorAxes</b>, each channel its
own draws); &gt; 0: their mounted resonance (<b>SensorChain</b>)</td><td>sensitivityTolerance 0.01,
transverseSensitivity 0.01, sensorMisalignment 0.5 deg (each drawn per component), sensorResonance
10 kHz, sensorResonanceDamping 0.02</td></tr>
<tr><td>acquisitionDynamics</td><td>anti-alias filter and converter delay (<b>SensorChain</b>)</td>
<td>antiAliasFrequency 4 kHz (2-pole Butterworth), converterDelaySamples 2, acquisitionSamplePeriod 100 us</td></tr>
<tr><td>baseCompliance</td><td>optional, default 0: the base as a seismic block on isolator mounts
(<b>SeismicBase</b>)</td><td>baseMass 500 kg, baseInertia {43, 43, 83} kg.m2, baseComDepth 0.1 m,
mountHorizontalFrequency 2 Hz, mountVerticalFrequency 2.5 Hz, mountDampingRatio 0.08</td></tr>
<tr><td>manufacturingScatter</td><td>factor on the per-leg deviations (<b>scatter</b>)</td>
<td>legStiffnessTolerance 0.03, legDampingTolerance 0.10, legMassTolerance 0.01 (drawn), or
legStiffnessDeviation[6], legDampingDeviation[6], legMassDeviation[6]</td></tr>
</table>
<p>Drawn deviations are uniform within &plusmn; their tolerance, reproducible from prototypeSeed,
each quantity from its own stream; given deviations add to them. The flexures' bending acts
linearly on q (micrometres and microradians). With every switch at 0 the prototype is the
finite-motion model alone, which agrees with <b>SimplifiedPlant</b> to parts in 1e9 at
micro-vibration amplitudes. The sources of the defaults are in each block's documentation.</p>
<h4>Interface</h4>
<table border=1 cellpadding=3>
<tr><th>variable</th><th>causality</th><th>unit</th><th>meaning</th></tr>
<tr><td>legForce[6]</td><td>input</td><td>N</td><td>commanded actuator force of leg i, positive extending</td></tr>
<tr><td>platformAccel[6]</td><td>output</td><td>m/s2 (1..3), rad/s2 (4..6)</td><td>6-DOF acceleration of the {P} origin O, in {B}: x, y, z, rx, ry, rz</td></tr>
<tr><td>sensorAccel[12]</td><td>output</td><td>m/s2</td><td>the single-axis accelerometer signals, as
acquired: channels 1..nSensors as mounted (sensorPosition, sensorDirection: a direction's length is
the channel's sensitivity, 0 a dead channel), the rest exactly 0</td></tr>
</table>
<p>Parameters: those of <b>PlatformData</b> (payload, massScale, inertiaScale, legStiffness,
legDamping, nSensors, sensorPosition, sensorDirection, ...) and the effects' above.</p>
<p>Additional outputs: legLength[6] (m), the current leg lengths; actuatorForce[6] (N), the forces
the actuators apply.</p>
</html>"));
end VirtualPrototype;
