within MVP;
package PrototypeEffects "What a real rig has and eqs. 1-6 leave out: actuators, compliant legs and joints, sensors, acquisition, scatter"
  // Each effect is one block or function here, composed into VirtualPrototype
  // with one switch or scale parameter. Written for Rumoca's fmi2 C target:
  // for-equations and element loops, no elementwise operators on arrays, and a
  // switched-off effect multiplies its derivatives by zero so that its states
  // stay at rest and add no stiffness to the FMU's integrator.

  function uniformDraws "Six reproducible draws in [-1, 1] from a seed and a quantity number"
    // A hash of (seed, quantity, leg), not a random generator: each quantity has
    // its own number, so adding a quantity leaves the others' draws unchanged.
    // The reference definition: scatter and sensorAxes write the same expression
    // out (Rumoca's fmi2 C target takes no call of it inside another function).
    input Real seed;
    input Real quantity "1, 2, ...: one per scattered quantity";
    output Real u[6];
  protected
    Real x;
  algorithm
    u := zeros(6);
    for i in 1:6 loop
      x := sin(12.9898*(seed + 1) + 78.233*i + 37.719*quantity)*43758.5453;
      u[i] := 2*(x - floor(x)) - 1;
    end for;
  end uniformDraws;

  function scatter "Per-leg relative deviations: explicit values plus a tolerance times a seeded draw, times a scale"
    // The draw is uniformDraws' hash, written out: Rumoca's fmi2 C target does not
    // take a call of an array function inside another function.
    input Real explicit[6] "given deviations (relative)";
    input Real tolerance "half-width of the uniform draw (relative)";
    input Real seed;
    input Real quantity;
    input Real scale "0: no deviation, 1: as given and drawn";
    output Real d[6];
  protected
    Real x;
  algorithm
    d := zeros(6);
    for i in 1:6 loop
      x := sin(12.9898*(seed + 1) + 78.233*i + 37.719*quantity)*43758.5453;
      d[i] := scale*(explicit[i] + tolerance*(2*(x - floor(x)) - 1));
    end for;
  end scatter;

  function legMassMatrixPerLeg "Generalised mass of six legs with per-leg masses and an axial share of the rod"
    // As Functions.legMassMatrix, with leg i's masses and inertias multiplied by
    // (1 + massDeviation[i]) and the rod's axial mass multiplied by rodAxialShare:
    // 1 when the rod moves axially with the upper joint (rigid legs), 0 when it is
    // a body of its own on the leg's axial compliance (CompliantLegs).
    input Real r[6, 3] "upper joints relative to O, in {B} (m)";
    input Real b[6, 3] "base joints relative to O, in {B} (m)";
    input Real rodMass(unit = "kg");
    input Real actuatorMass(unit = "kg");
    input Real rodCentreDistance(unit = "m");
    input Real actuatorCentreDistance(unit = "m");
    input Real rodInertia(unit = "kg.m2");
    input Real actuatorInertia(unit = "kg.m2");
    input Real massDeviation[6] "relative, per leg";
    input Real rodAxialShare;
    output Real M[6, 6];
  protected
    Real Jq[3, 6];
    Real l[3];
    Real n[3];
    Real L;
    Real f;
    Real Nn[3, 3];
    Real mT;
  algorithm
    M := zeros(6, 6);
    for i in 1:6 loop
      Jq := Functions.jointJacobian(Functions.row3(r, i));
      l := Functions.row3(r, i) - Functions.row3(b, i);
      L := sqrt(l*l);
      n := l/L;
      f := 1 + massDeviation[i];
      Nn := {{n[1]*n[1], n[1]*n[2], n[1]*n[3]}, {n[2]*n[1], n[2]*n[2], n[2]*n[3]}, {n[3]*n[1], n[3]*n[2], n[3]*n[3]}};
      mT := f*(rodMass*((L - rodCentreDistance)/L)^2 + actuatorMass*(actuatorCentreDistance/L)^2
        + (rodInertia + actuatorInertia)/L^2);
      M := M + transpose(Jq)*(rodAxialShare*f*rodMass*Nn + mT*(identity(3) - Nn))*Jq;
    end for;
  end legMassMatrixPerLeg;

  function flexureBendingMatrix "Generalised stiffness of the flexure joints' bending (small angles, at q = 0)"
    // Leg i swings by theta = n x dp / L (dp: displacement of its upper joint,
    // [E, -skew(r)] q). The base flexure bends by theta, the upper one by theta
    // minus the platform's rotation across the leg, (E - n n') [0, E] q. Each
    // bends with stiffness k about both axes across the leg (torsion is left out):
    // K = k sum_i (A_i' A_i + B_i' B_i), A_i = skew(n) [E, -skew(r)] / L, B_i = A_i - (E - n n') [0, E].
    input Real r[6, 3] "upper joints relative to O at q = 0 (m)";
    input Real b[6, 3] "base joints relative to O at q = 0 (m)";
    input Real k(unit = "N.m/rad") "bending stiffness of one joint about an axis across the leg";
    output Real K[6, 6];
  protected
    Real l[3];
    Real n[3];
    Real L;
    Real A[3, 6];
    Real B[3, 6];
    Real P[3, 6];
  algorithm
    K := zeros(6, 6);
    for i in 1:6 loop
      l := Functions.row3(r, i) - Functions.row3(b, i);
      L := sqrt(l*l);
      n := l/L;
      A := Functions.skew(n)*Functions.jointJacobian(Functions.row3(r, i))/L;
      P := [zeros(3, 3), identity(3) - {{n[1]*n[1], n[1]*n[2], n[1]*n[3]}, {n[2]*n[1], n[2]*n[2], n[2]*n[3]},
        {n[3]*n[1], n[3]*n[2], n[3]*n[3]}}];
      B := A - P;
      K := K + k*(transpose(A)*A + transpose(B)*B);
    end for;
  end flexureBendingMatrix;

  function sensorAxes "Accelerometer axes as mounted: sensitivity error, transverse sensitivity and misalignment"
    // Channel j reads g_j (d_j + |d_j| t_j)'a with d_j its nominal axis (its length the channel's
    // sensitivity relative to nominal), g_j = 1 + its sensitivity error and t_j (across d_j) the
    // sum of its transverse sensitivity and its mounting misalignment (a small tilt of the axis),
    // both relative to the channel's own sensitivity. Each component of each across-vector is a
    // seeded draw in [-1, 1] times its tolerance; scale multiplies every error (0: the nominal
    // axes). Channel j's draws depend on j alone, so channels 1-6 draw what the six-channel
    // prototype drew, and channels 7-12 draw their own. A zero d_j (a dead channel, or one
    // beyond nSensors) stays zero.
    input Real direction[:, 3] "nominal axes times their sensitivity, in {P}";
    input Real sensitivityTolerance "relative";
    input Real transverseSensitivity "ratio, per across-axis component";
    input Real misalignment(unit = "rad") "per across-axis component";
    input Real seed;
    input Real scale;
    output Real axis[size(direction, 1), 3] "sensed axis times sensitivity, in {P}";
  protected
    Real u1 "draws: sensitivity, transverse (2 components), misalignment (2 components)";
    Real u2;
    Real u3;
    Real u4;
    Real u5;
    Real x;
    Real d[3];
    Real e1[3];
    Real e2[3];
    Real a[3];
    Real g;
    Real t1;
    Real t2;
  algorithm
    axis := zeros(size(direction, 1), 3);
    for j in 1:size(direction, 1) loop
      d := Functions.row3(direction, j);
      // a dead channel: nothing to tilt (and no axis to build e1 from); its row stays 0
      if d*d > 0 then
        // uniformDraws' hash for quantities 11 to 15, written out (see scatter)
        x := sin(12.9898*(seed + 1) + 78.233*j + 37.719*11)*43758.5453;
        u1 := 2*(x - floor(x)) - 1;
        x := sin(12.9898*(seed + 1) + 78.233*j + 37.719*12)*43758.5453;
        u2 := 2*(x - floor(x)) - 1;
        x := sin(12.9898*(seed + 1) + 78.233*j + 37.719*13)*43758.5453;
        u3 := 2*(x - floor(x)) - 1;
        x := sin(12.9898*(seed + 1) + 78.233*j + 37.719*14)*43758.5453;
        u4 := 2*(x - floor(x)) - 1;
        x := sin(12.9898*(seed + 1) + 78.233*j + 37.719*15)*43758.5453;
        u5 := 2*(x - floor(x)) - 1;
        // e1 = d x h / |d x h| with a helper axis h = (0.6, 0, 0.8) that is neither
        // horizontal nor vertical, so never along the default layout's axes; for an axis
        // within 30 deg of h, h = (0, 1, 0) instead. e2 = d x e1 (length |d|)
        e1 := {d[2]*0.8, d[3]*0.6 - d[1]*0.8, -d[2]*0.6};
        g := e1[1]^2 + e1[2]^2 + e1[3]^2;
        if g < 0.25*(d*d) then
          e1 := {-d[3], 0.0, d[1]};
          g := e1[1]^2 + e1[2]^2 + e1[3]^2;
        end if;
        g := sqrt(g);
        e1 := {e1[1]/g, e1[2]/g, e1[3]/g};
        e2 := {d[2]*e1[3] - d[3]*e1[2], d[3]*e1[1] - d[1]*e1[3], d[1]*e1[2] - d[2]*e1[1]};
        g := 1 + scale*sensitivityTolerance*u1;
        // t1 along e1 times |d|, as t2 along e2: both across-errors scale with the sensitivity
        t1 := scale*(transverseSensitivity*u2 + misalignment*u4)*sqrt(d*d);
        t2 := scale*(transverseSensitivity*u3 + misalignment*u5);
        a := {g*(d[1] + t1*e1[1] + t2*e2[1]), g*(d[2] + t1*e1[2] + t2*e2[2]), g*(d[3] + t1*e1[3] + t2*e2[3])};
        // element by element: the fmi2 C target takes no a[c] with an inner loop's c here
        axis[j, 1] := a[1];
        axis[j, 2] := a[2];
        axis[j, 3] := a[3];
      end if;
    end for;
  end sensorAxes;

  function baseJacobian "Leg length rates from the base's motion at rest: row i = [n_i', (b_i x n_i)']"
    // b_i: base joint i relative to the {B} origin; n_i: leg i's unit vector from base to upper joint.
    // A base velocity [v, w] (of the {B} origin, in {B}) shortens leg i by row i times [v, w].
    input Real r[6, 3] "upper joints relative to O at q = 0 (m)";
    input Real b[6, 3] "base joints relative to O at q = 0 (m)";
    input Real height(unit = "m") "O above the {B} origin";
    output Real Jb[6, 6];
  protected
    Real l[3];
    Real n[3];
    Real p[3];
    Real m[3];
  algorithm
    Jb := zeros(6, 6);
    for i in 1:6 loop
      l := Functions.row3(r, i) - Functions.row3(b, i);
      n := l/sqrt(l*l);
      p := Functions.row3(b, i) + {0.0, 0.0, height};
      m := cross(p, n);
      Jb[i, 1] := n[1];
      Jb[i, 2] := n[2];
      Jb[i, 3] := n[3];
      Jb[i, 4] := m[1];
      Jb[i, 5] := m[2];
      Jb[i, 6] := m[3];
    end for;
  end baseJacobian;

  function movedBaseJoints "Base joints relative to the current O when the base has moved by qb (small)"
    input Real b[6, 3] "base joints relative to O at q = 0 (m)";
    input Real height(unit = "m") "O above the {B} origin";
    input Real qb[6] "base displacement of the {B} origin (m) and small rotation (rad)";
    input Real position[3](each unit = "m") "displacement of O";
    output Real moved[6, 3];
  protected
    Real p[3];
    Real d[3];
  algorithm
    moved := zeros(6, 3);
    for i in 1:6 loop
      p := Functions.row3(b, i) + {0.0, 0.0, height};
      d := {qb[1], qb[2], qb[3]} + cross({qb[4], qb[5], qb[6]}, p) - position;
      moved[i, 1] := b[i, 1] + d[1];
      moved[i, 2] := b[i, 2] + d[2];
      moved[i, 3] := b[i, 3] + d[3];
    end for;
  end movedBaseJoints;

  block SeismicBase "The base as a rigid seismic block on isolator mounts (optional: off by default)"
    // M_b qb'' = f - C_m qb' - K_m qb about the {B} origin, with the block's centre of mass
    // comDepth below it; K_m = diag(M_b) w^2 per axis (the mounts' uncoupled frequencies),
    // C_m = 2 z K_m / w. The state is in micrometres and microradians (absolute tolerance).
    parameter Real on = 0 "1: the block moves, 0: a rigid base";
    parameter Real mass(unit = "kg") = 500;
    parameter Real inertia[3](each unit = "kg.m2") = {43, 43, 83} "about its centre of mass";
    parameter Real comDepth(unit = "m") = 0.1 "centre of mass below the {B} origin";
    parameter Real horizontalFrequency(unit = "Hz") = 2 "mounts, x, y and rz";
    parameter Real verticalFrequency(unit = "Hz") = 2.5 "mounts, z, rx and ry";
    parameter Real dampingRatio = 0.08;
    input Real force[6] "generalised force on the block about the {B} origin (N, N.m)";
    output Real displacement[6] "of the {B} origin (m) and rotation (rad)";
    output Real rate[6] "(m/s, rad/s)";
    Real shift[6](each start = 0, each fixed = true) "displacement in um and urad";
    Real shiftRate[6](each start = 0, each fixed = true) "in um/s and urad/s";
  protected
    final parameter Real massMatrix[6, 6] = Functions.bodyMassMatrix(mass, {0, 0, -comDepth},
      diagonal(inertia));
    final parameter Real massInverse[6, 6] = Functions.inverse(massMatrix);
    final parameter Real w[6] = 2*3.14159265358979323846*{horizontalFrequency, horizontalFrequency,
      verticalFrequency, verticalFrequency, verticalFrequency, horizontalFrequency};
    final parameter Real stiffness[6, 6] = diagonal({massMatrix[1, 1]*w[1]^2, massMatrix[2, 2]*w[2]^2,
      massMatrix[3, 3]*w[3]^2, massMatrix[4, 4]*w[4]^2, massMatrix[5, 5]*w[5]^2, massMatrix[6, 6]*w[6]^2});
    final parameter Real damping[6, 6] = diagonal({2*dampingRatio*massMatrix[1, 1]*w[1],
      2*dampingRatio*massMatrix[2, 2]*w[2], 2*dampingRatio*massMatrix[3, 3]*w[3],
      2*dampingRatio*massMatrix[4, 4]*w[4], 2*dampingRatio*massMatrix[5, 5]*w[5],
      2*dampingRatio*massMatrix[6, 6]*w[6]});
    Real accel[6];
  equation
    accel = massInverse*(1e6*force - damping*shiftRate - stiffness*shift);
    for i in 1:6 loop
      der(shift[i]) = on*shiftRate[i];
      der(shiftRate[i]) = on*accel[i];
      displacement[i] = 1e-6*shift[i];
      rate[i] = 1e-6*shiftRate[i];
    end for;
    annotation(Documentation(info = "<html>
<p>The base as a rigid seismic block on isolator mounts: M<sub>b</sub> q<sub>b</sub>'' = f &minus;
C<sub>m</sub> q<sub>b</sub>' &minus; K<sub>m</sub> q<sub>b</sub> for the displacement and small
rotation of the {B} origin, the block's centre of mass comDepth below it, f the legs' reaction
about the {B} origin. The mounts are given by their uncoupled frequencies per axis,
K<sub>m</sub> = diag(M<sub>b</sub>) &omega;&sup2; and C<sub>m</sub> = 2&zeta; K<sub>m</sub>/&omega;.
Defaults: a 500 kg block (granite, 1 x 1 x 0.2 m: 43, 43, 83 kg.m2) on pneumatic isolators of
2 Hz horizontally and 2.5 Hz vertically, &zeta; = 0.08 (isolator datasheets: 1.5&ndash;3 Hz,
5&ndash;10 %). on = 0 (the default): a rigid base, as eqs. 1&ndash;6 and the paper assume; the
states stay at rest.</p>
<p>Interface: input force[6] (N, N.m: the legs' reaction about the {B} origin); outputs
displacement[6] (m, rad) and rate[6] (m/s, rad/s) of the {B} origin; states shift[6] and
shiftRate[6] in um and urad.</p>
</html>"));
  end SeismicBase;

  block VoiceCoilActuators "Six voice-coil actuators, each behind a current amplifier with a PI current loop"
    // Coil: L di/dt = v - R i - Ke x', force = Kf i (Ke = Kf in SI units).
    // Amplifier: v = Kp (i* - i) + integral of Ki (i* - i), i* = F*/Kf_nominal,
    // with Kp = 2 pi fc L and Ki = Kp R / L: the PI zero cancels the coil's pole,
    // so the closed current loop is 1/(1 + s/(2 pi fc)) and the back-EMF enters
    // as a disturbance the loop rejects below fc.
    parameter Real on = 1 "1: these dynamics, 0: force = command";
    parameter Real forceConstant(unit = "N/A") = 10 "Kf, nominal force constant";
    parameter Real coilResistance(unit = "Ohm") = 4 "R";
    parameter Real coilInductance(unit = "H") = 2e-3 "L";
    parameter Real currentLoopBandwidth(unit = "Hz") = 2000 "fc, closed current loop -3 dB";
    parameter Real backEmfScale = 1 "factor on the back-EMF (0: none)";
    parameter Real forceConstantDeviation[6] = zeros(6) "per actuator, relative";
    input Real forceCommand[6](each unit = "N") "commanded force";
    input Real legRate[6](each unit = "m/s") "extension rate of the coil in its magnet";
    output Real force[6](each unit = "N") "applied force";
    Real current[6](each start = 0, each fixed = true, each unit = "A") "coil current";
    Real integratorVoltage[6](each start = 0, each fixed = true, each unit = "V") "the PI's integral part";
  protected
    final parameter Real gain(unit = "Ohm") = 2*3.14159265358979323846*currentLoopBandwidth*coilInductance "Kp";
    Real currentError[6](each unit = "A");
  equation
    for i in 1:6 loop
      currentError[i] = forceCommand[i]/forceConstant - current[i];
      der(integratorVoltage[i]) = on*gain*coilResistance/coilInductance*currentError[i];
      der(current[i]) = on*(gain*currentError[i] + integratorVoltage[i] - coilResistance*current[i]
        - backEmfScale*forceConstant*(1 + forceConstantDeviation[i])*legRate[i])/coilInductance;
      force[i] = on*forceConstant*(1 + forceConstantDeviation[i])*current[i] + (1 - on)*forceCommand[i];
    end for;
    annotation(Documentation(info = "<html>
<p>Six voice-coil actuators, each driven by a current amplifier. The coil obeys
L di/dt = v &minus; R i &minus; K<sub>e</sub> x' (back-EMF from the leg's extension rate x',
K<sub>e</sub> = K<sub>f</sub> in SI units) and pushes with K<sub>f</sub> i. The amplifier is a PI
current loop, v = K<sub>p</sub> e + &int; K<sub>i</sub> e, e = F*/K<sub>f,nominal</sub> &minus; i,
with K<sub>p</sub> = 2&pi; f<sub>c</sub> L and K<sub>i</sub> = K<sub>p</sub> R/L: the PI's zero
cancels the coil's pole R/L, so the applied force follows the command through
(1 + K<sub>f,i</sub>/K<sub>f</sub>&minus;1) / (1 + s/(2&pi; f<sub>c</sub>)), and the back-EMF enters as a
disturbance s L K<sub>e</sub> x' / ((L s + R)(L s + K<sub>p</sub>)) that the loop rejects below
f<sub>c</sub>. Each actuator's force constant deviates by forceConstantDeviation[i].</p>
<p>Defaults, the 10&ndash;50 N voice-coil class (moving-coil linear actuators' datasheets):
K<sub>f</sub> = 10 N/A, R = 4 &Omega;, L = 2 mH; a linear current amplifier's small-signal
bandwidth of 2 kHz (the current loop of a few kHz is represented exactly by its closed-loop
first-order lag: its pole, 12.6e3 1/s, is integrable at the 100 us step).
on = 0: the applied force is the command and the states stay at rest.</p>
<p>Interface: inputs forceCommand[6] (N, the commanded leg forces) and legRate[6] (m/s, each coil's
velocity in its magnet, for the back-EMF); output force[6] (N, the applied forces); states current[6]
(A) and integratorVoltage[6] (V).</p>
</html>"));
  end VoiceCoilActuators;

  block CompliantLegs "Each leg's first axial mode: the moving rod and coil on the rod's and the flexure's axial stiffness"
    // The rod and coil (mass m_i) move axially by s_i; the actuator force and the
    // voice coil's centring spring and damper (k_i, c_i, the paper's k and c) act
    // between the base and the rod; the rod reaches the upper joint through its
    // own axial stiffness in series with the flexure's (k_s, damping ratio z_s):
    //   m_i s'' = F_i - k_i s - c_i s' - k_s (s - x) - c_s (s' - x'),
    // and the platform gets k_s (s - x) + c_s (s' - x'), x the leg's extension.
    // The rod's displacement is a state in micrometres so that the FMU's absolute
    // error tolerance (1e-6) is small against micro-vibration amplitudes.
    parameter Real on = 1 "1: the axial mode, 0: rigid legs (force = F - k x - c x')";
    parameter Real rodMass[6](each unit = "kg") = fill(0.651, 6) "moving mass per leg";
    parameter Real legStiffness[6](each unit = "N/m") = fill(45221.5, 6) "k_i";
    parameter Real legDamping[6](each unit = "N.s/m") = fill(300, 6) "c_i";
    parameter Real seriesStiffness(unit = "N/m") = 1.6e7 "k_s: rod in series with the flexure, axially";
    parameter Real seriesDampingRatio = 0.02 "z_s: structural damping of that mode";
    input Real actuatorForce[6](each unit = "N");
    input Real legExtension[6](each unit = "m") "leg length minus its rest length";
    input Real legRate[6](each unit = "m/s");
    output Real legAxialForce[6](each unit = "N") "on the upper joint, pushing the platform away from the base";
    output Real rodRate[6](each unit = "m/s") "axial velocity of the rod and coil";
    Real rodShift[6](each start = 0, each fixed = true, each unit = "um") "axial displacement of the rod and coil";
    Real rodVelocity[6](each start = 0, each fixed = true, each unit = "um/s");
  protected
    Real jointForce[6](each unit = "N");
  equation
    for i in 1:6 loop
      jointForce[i] = seriesStiffness*(1e-6*rodShift[i] - legExtension[i])
        + 2*seriesDampingRatio*sqrt(seriesStiffness*rodMass[i])*(1e-6*rodVelocity[i] - legRate[i]);
      der(rodShift[i]) = on*rodVelocity[i];
      der(rodVelocity[i]) = on*1e6*(actuatorForce[i] - legStiffness[i]*1e-6*rodShift[i]
        - legDamping[i]*1e-6*rodVelocity[i] - jointForce[i])/rodMass[i];
      legAxialForce[i] = on*jointForce[i]
        + (1 - on)*(actuatorForce[i] - legStiffness[i]*legExtension[i] - legDamping[i]*legRate[i]);
      rodRate[i] = on*1e-6*rodVelocity[i] + (1 - on)*legRate[i];
    end for;
    annotation(Documentation(info = "<html>
<p>Each leg's first axial mode. The moving rod and coil (mass m<sub>i</sub>, the leg's rodMass)
slide by s<sub>i</sub>; the actuator force F<sub>i</sub> and the voice coil's centring spring and
damper (k<sub>i</sub>, c<sub>i</sub>: the paper's leg stiffness and damping) act between the base
and the rod, which reaches the upper joint through the rod's axial stiffness in series with the
flexure's, k<sub>s</sub>, with structural damping ratio &zeta;<sub>s</sub>:
m<sub>i</sub> s'' = F<sub>i</sub> &minus; k<sub>i</sub> s &minus; c<sub>i</sub> s' &minus;
k<sub>s</sub>(s &minus; x) &minus; c<sub>s</sub>(s' &minus; x'), and the platform is pushed by
k<sub>s</sub>(s &minus; x) + c<sub>s</sub>(s' &minus; x'), x the leg's extension. With the upper
joint held the mode is at &radic;((k<sub>i</sub> + k<sub>s</sub>)/m<sub>i</sub>)/2&pi;.
The rod's axial mass then belongs to this body, not to the platform's mass matrix
(<b>legMassMatrixPerLeg</b> with rodAxialShare = 0).</p>
<p>Defaults: k<sub>s</sub> = 1.6e7 N/m, a steel rod of 8 mm diameter and 0.12 m (EA/L = 8.4e7 N/m,
textbook) in series with a notch-flexure joint's axial stiffness of 2e7 N/m (order of magnitude
of a 1 mm neck, 10 mm wide, titanium; Paros &amp; Weisbord's formulae): the mode at 790 Hz;
&zeta;<sub>s</sub> = 0.02 (bolted metal structures, textbook 1&ndash;2 %). The displacement is a
state in micrometres. on = 0: rigid legs, F<sub>i</sub> &minus; k<sub>i</sub> x &minus;
c<sub>i</sub> x'.</p>
<p>Interface: inputs actuatorForce[6] (N), legExtension[6] (m, leg length minus rest length) and
legRate[6] (m/s); outputs legAxialForce[6] (N, on the upper joint, pushing the platform away from
the base) and rodRate[6] (m/s, the coil's velocity, for the back-EMF); states rodShift[6] (um) and
rodVelocity[6] (um/s).</p>
</html>"));
  end CompliantLegs;

  block SensorChain "Twelve accelerometer channels: mounted resonance, anti-alias filter and converter delay"
    // Per channel: 2nd-order mounted resonance (fr, zr), 2-pole Butterworth
    // anti-alias low-pass (fa), and the converter's delay of N samples as a
    // 2nd-order Pade all-pass (1 - a s + b s^2)/(1 + a s + b s^2), a = T/2,
    // b = T^2/12, T = N*samplePeriod, realised as x - 2 a w' with b w'' + a w' + w = x.
    parameter Real sensorOn = 1 "1: mounted resonance, 0: none";
    parameter Real acquisitionOn = 1 "1: anti-alias filter and delay, 0: none";
    parameter Real resonanceFrequency(unit = "Hz") = 10000 "mounted resonance fr";
    parameter Real resonanceDamping = 0.02 "zr";
    parameter Real antiAliasFrequency(unit = "Hz") = 4000 "fa, -3 dB of the 2-pole Butterworth";
    parameter Real delaySamples = 2 "converter delay N, in samples (> 0, may be fractional)";
    parameter Real samplePeriod(unit = "s") = 1e-4;
    input Real u[12](each unit = "m/s2") "acceleration along each sensed axis";
    output Real y[12](each unit = "m/s2") "the acquired signals";
    Real sensed[12](each start = 0, each fixed = true, each unit = "m/s2") "the mounted resonance's output";
    Real sensedRate[12](each start = 0, each fixed = true, each unit = "m/s3");
    Real filtered[12](each start = 0, each fixed = true, each unit = "m/s2") "after the anti-alias filter";
    Real filteredRate[12](each start = 0, each fixed = true, each unit = "m/s3");
    Real pade[12](each start = 0, each fixed = true, each unit = "m/s2") "the delay's inner state w";
    Real padeRate[12](each start = 0, each fixed = true, each unit = "m/s3");
  protected
    final parameter Real wr = 2*3.14159265358979323846*resonanceFrequency;
    final parameter Real wa = 2*3.14159265358979323846*antiAliasFrequency;
    final parameter Real delayTime(unit = "s") = delaySamples*samplePeriod;
    final parameter Real padeA(unit = "s") = delayTime/2;
    final parameter Real padeB(unit = "s2") = delayTime^2/12;
    Real antiAliased[12](each unit = "m/s2") "output of the anti-alias stage";
    Real resonant[12](each unit = "m/s2") "output of the resonance stage";
  equation
    assert(delaySamples > 0, "converterDelaySamples must be > 0 (a sigma-delta converter always delays)");
    // The three stages are linear and commute, so the channel's transfer function
    // does not depend on their order; the anti-alias filter comes first here
    // because it turns the held steps of a co-simulation into a smooth signal,
    // which the lightly damped resonance then costs the integrator little.
    for i in 1:12 loop
      der(filtered[i]) = acquisitionOn*filteredRate[i];
      der(filteredRate[i]) = acquisitionOn*wa*(wa*(u[i] - filtered[i]) - 1.4142135623730951*filteredRate[i]);
      antiAliased[i] = acquisitionOn*filtered[i] + (1 - acquisitionOn)*u[i];
      der(sensed[i]) = sensorOn*sensedRate[i];
      der(sensedRate[i]) = sensorOn*wr*(wr*(antiAliased[i] - sensed[i]) - 2*resonanceDamping*sensedRate[i]);
      resonant[i] = sensorOn*sensed[i] + (1 - sensorOn)*antiAliased[i];
      der(pade[i]) = acquisitionOn*padeRate[i];
      der(padeRate[i]) = acquisitionOn*(resonant[i] - pade[i] - padeA*padeRate[i])/padeB;
      y[i] = resonant[i] - acquisitionOn*2*padeA*padeRate[i];
    end for;
    annotation(Documentation(info = "<html>
<p>Twelve accelerometer channels (the most a plant has: nSensors of them in use, the others'
inputs 0, so their states stay at rest) from the acceleration along each sensed axis to the
acquired signal: the accelerometer's mounted resonance (second order, f<sub>r</sub>, &zeta;<sub>r</sub>), the
acquisition's anti-alias filter (2-pole Butterworth, f<sub>a</sub>) and the converter's delay of N
samples as a second-order Pad&eacute; all-pass, (1 &minus; a s + b s&sup2;)/(1 + a s + b s&sup2;),
a = T/2, b = T&sup2;/12, T = N samplePeriod (phase error below 1e-6 rad up to 100 Hz for N = 2).</p>
<p>Defaults: f<sub>r</sub> = 10 kHz, &zeta;<sub>r</sub> = 0.02 (seismic IEPE accelerometers of
the 1&ndash;10 V/g class, whose noise floor of about 1 ug/&radic;Hz the master's noise model assumes:
datasheets give mounted resonances of 2.5 to over 10 kHz; a piezoelectric element's Q of 20&ndash;50);
f<sub>a</sub> = 4 kHz (a 2-pole input filter at 0.4 of the 10 kHz sample rate); N = 2 samples (a
low-latency sigma-delta converter: a sinc3 decimation filter delays by 3(R&minus;1)/2 modulator
samples, 1.5 output samples, plus the transfer of the sample). Wide-band linear-phase FIR
decimators delay by 30&ndash;40 samples instead: then set delaySamples and tell the controller
(ioDelay). sensorOn, acquisitionOn = 0: the stages pass their input through.</p>
<p>Interface: input u[12] (m/s2, the acceleration along each sensed axis); output y[12] (m/s2, the
acquired signals); states sensed, sensedRate, filtered, filteredRate, pade, padeRate [12] each.</p>
</html>"));
  end SensorChain;
  annotation(Documentation(info = "<html>
<p>The dynamics a real 6-MVP rig has and eqs. (1)&ndash;(6) leave out, each as its own block or
function, composed into <b>VirtualPrototype</b> with one switch or scale parameter per effect:</p>
<ul>
<li><b>VoiceCoilActuators</b>: force constant, coil resistance and inductance, back-EMF and a
current amplifier of finite bandwidth, with a per-actuator force-constant deviation;</li>
<li><b>CompliantLegs</b>: each leg's first axial mode (rod and coil on the rod's and the flexure's
axial stiffness); <b>flexureBendingMatrix</b>: the flexure joints' bending stiffness;</li>
<li><b>sensorAxes</b> and <b>SensorChain</b>: per-sensor sensitivity error, transverse
sensitivity, mounting misalignment, mounted resonance, the anti-alias filter and the converter
delay;</li>
<li><b>scatter</b>, <b>uniformDraws</b>, <b>legMassMatrixPerLeg</b>: per-leg stiffness, damping
and mass deviations, explicit or drawn from a seed;</li>
<li><b>SeismicBase</b>, <b>baseJacobian</b>, <b>movedBaseJoints</b>: optionally, the base as a
seismic block on isolator mounts (off by default: a rigid base).</li>
</ul>
<p>Every effect switched off, the blocks pass their inputs through and their states stay at rest.</p>
</html>"));
end PrototypeEffects;
