within MVP;
package Functions "Geometry, Jacobian and matrices of the platform at a given pose"
  // Written for the C code of Rumoca's fmi2 target, which takes whole-array
  // operations and element assignments but not array slices inside functions;
  // outputs are assigned whole before any element, and loop ranges do not
  // depend on an enclosing loop's variable from below (1:i-1): conditions do.
  // The controller's GALEC target also calls some of them: there, Real array
  // constructors take Real literals (0.0, not 0), an unqualified skew() means
  // the built-in operator (so: Functions.skew), and subscripts are loop
  // iterators or expressions of them.

  function skew "Skew-symmetric matrix: skew(a)*b = cross(a, b)"
    input Real a[3];
    output Real S[3, 3];
  algorithm
    S := {{0.0, -a[3], a[2]}, {a[3], 0.0, -a[1]}, {-a[2], a[1], 0.0}};
  end skew;

  function row3 "Row i of an n x 3 matrix"
    input Real A[:, 3];
    input Integer i;
    output Real r[3];
  algorithm
    r := {A[i, 1], A[i, 2], A[i, 3]};
  end row3;

  function jointPoints "Joint points in a plane z (m), one row per leg"
    // Pairs centred on 0, 120 and 240 deg; leg 2k-1 at -pairAngle/2, leg 2k at +pairAngle/2.
    input Real radius(unit = "m");
    input Real pairAngle(unit = "rad") "angle between the two joints of a pair";
    input Real z(unit = "m") "height of the joint plane";
    output Real P[6, 3];
  protected
    Real az;
  algorithm
    P := zeros(6, 3);
    for k in 1:3 loop
      for s in 1:2 loop
        az := 2*3.14159265358979323846*(k - 1)/3 + (2*s - 3)*pairAngle/2;
        P[2*(k - 1) + s, 1] := radius*cos(az);
        P[2*(k - 1) + s, 2] := radius*sin(az);
        P[2*(k - 1) + s, 3] := z;
      end for;
    end for;
  end jointPoints;

  function jacobian "Actuator Jacobian J (eq. 2): leg length rates = J*qdot"
    // Row i = [n_i', (r_i x n_i)'], r_i the upper joint relative to O in {B}
    // and n_i the unit vector of leg i from B_i to P_i.
    input Real r[6, 3] "upper joints relative to O, in {B} (m)";
    input Real b[6, 3] "base joints relative to O, in {B} (m)";
    output Real J[6, 6];
  protected
    Real l[3];
    Real n[3];
    Real m[3];
  algorithm
    J := zeros(6, 6);
    for i in 1:6 loop
      l := row3(r, i) - row3(b, i);
      n := l/sqrt(l*l);
      m := cross(row3(r, i), n);
      for j in 1:3 loop
        J[i, j] := n[j];
        J[i, j + 3] := m[j];
      end for;
    end for;
  end jacobian;

  function legEffectiveMass "3x3 effective mass of one leg at its upper joint"
    // Each leg swings about its base joint B_i. The rod (upper part) slides with
    // the upper joint; the actuator body (lower part) only rotates. With the upper
    // joint velocity v, axial part n n' v and transverse part (E - n n') v, the
    // leg's kinetic energy gives the effective mass at P_i
    //   m_leg = m_rod n n' + [m_rod ((L - r_rod)/L)^2 + m_act (r_act/L)^2
    //           + (I_rod + I_act)/L^2] (E - n n').
    input Real l[3](each unit = "m") "leg vector from base joint to upper joint";
    input Real rodMass(unit = "kg");
    input Real actuatorMass(unit = "kg");
    input Real rodCentreDistance(unit = "m") "rod centre to upper joint";
    input Real actuatorCentreDistance(unit = "m") "actuator centre to base joint";
    input Real rodInertia(unit = "kg.m2") "transverse principal moment of the rod";
    input Real actuatorInertia(unit = "kg.m2") "transverse principal moment of the actuator";
    output Real mLeg[3, 3](each unit = "kg");
  protected
    Real L;
    Real n[3];
    Real Nn[3, 3];
    Real mT;
  algorithm
    L := sqrt(l*l);
    n := l/L;
    Nn := {{n[1]*n[1], n[1]*n[2], n[1]*n[3]}, {n[2]*n[1], n[2]*n[2], n[2]*n[3]}, {n[3]*n[1], n[3]*n[2], n[3]*n[3]}};
    mT := rodMass*((L - rodCentreDistance)/L)^2 + actuatorMass*(actuatorCentreDistance/L)^2
      + (rodInertia + actuatorInertia)/L^2;
    mLeg := rodMass*Nn + mT*(identity(3) - Nn);
  end legEffectiveMass;

  function jointJacobian "Velocity of a point r (relative to O, in {B}) of the body: [E, -skew(r)]*qdot"
    input Real r[3];
    output Real Jq[3, 6];
  algorithm
    Jq := [identity(3), -Functions.skew(r)];
  end jointJacobian;

  function legMassMatrix "Generalised mass of the six legs (the sum in eq. 3)"
    input Real r[6, 3] "upper joints relative to O, in {B} (m)";
    input Real b[6, 3] "base joints relative to O, in {B} (m)";
    input Real rodMass(unit = "kg");
    input Real actuatorMass(unit = "kg");
    input Real rodCentreDistance(unit = "m");
    input Real actuatorCentreDistance(unit = "m");
    input Real rodInertia(unit = "kg.m2");
    input Real actuatorInertia(unit = "kg.m2");
    output Real M[6, 6];
  protected
    Real Jq[3, 6];
  algorithm
    M := zeros(6, 6);
    for i in 1:6 loop
      Jq := jointJacobian(row3(r, i));
      M := M + transpose(Jq)*legEffectiveMass(row3(r, i) - row3(b, i), rodMass, actuatorMass,
        rodCentreDistance, actuatorCentreDistance, rodInertia, actuatorInertia)*Jq;
    end for;
  end legMassMatrix;

  function legSpringMatrix "Generalised stiffness (or damping) of six identical axial legs: k*J'*J (eqs. 5-6)"
    input Real k "axial stiffness (N/m) or damping (N.s/m) of one leg";
    input Real J[6, 6] "actuator Jacobian";
    output Real K[6, 6];
  algorithm
    K := k*transpose(J)*J;
  end legSpringMatrix;

  function bodyMassMatrix "Rigid-body mass matrix of the upper body about O (first term of eq. 3)"
    input Real mass(unit = "kg");
    input Real com[3](each unit = "m") "centre of mass relative to O, in {B}";
    input Real inertiaAboutCom[3, 3](each unit = "kg.m2") "in {B}";
    output Real M[6, 6];
  protected
    Real S[3, 3];
  algorithm
    S := Functions.skew(com);
    M := [mass*identity(3), -mass*S; mass*S, inertiaAboutCom + mass*transpose(S)*S];
  end bodyMassMatrix;

  function bodyInertia "Inertia of platform + payload about their common centre of mass (axes of {P})"
    input Real platformMass(unit = "kg");
    input Real platformInertia[3](each unit = "kg.m2") "principal, about the platform's centre of mass";
    input Real platformComHeight(unit = "m");
    input Real payloadMass(unit = "kg");
    input Real payloadInertia[3](each unit = "kg.m2") "principal, about the payload's centre of mass";
    input Real payloadComHeight(unit = "m");
    output Real I[3, 3](each unit = "kg.m2");
  protected
    Real zc "common centre of mass above O";
    Real offsets "parallel-axis term about the horizontal axes";
  algorithm
    zc := (platformMass*platformComHeight + payloadMass*payloadComHeight)/(platformMass + payloadMass);
    offsets := platformMass*(platformComHeight - zc)^2 + payloadMass*(payloadComHeight - zc)^2;
    I := diagonal(platformInertia + payloadInertia + {offsets, offsets, 0.0});
  end bodyInertia;

  function sensorMatrix "Map from the 6-DOF acceleration of O to the accelerometer signals"
    // A single-axis accelerometer at p with sensitive axis d reads
    // d'(a + alpha x p) = [d', (p x d)'] [a; alpha] (centripetal terms are
    // second order at micro-vibration levels). d's length is the channel's
    // sensitivity relative to nominal.
    input Real position[:, 3](each unit = "m") "relative to O, in {P}";
    input Real direction[size(position, 1), 3] "sensitive axes, in {P}";
    output Real S[size(position, 1), 6];
  protected
    Real m[3];
  algorithm
    S := zeros(size(position, 1), 6);
    for i in 1:size(position, 1) loop
      m := cross(row3(position, i), row3(direction, i));
      for j in 1:3 loop
        S[i, j] := direction[i, j];
        S[i, j + 3] := m[j];
      end for;
    end for;
  end sensorMatrix;

  function channelRows "Rows 1..nSensors of an n x 3 matrix, the rest 0 (a channel not in use is a dead channel)"
    // For the fmi2 target (the plants): an element assignment in the else branch of an if,
    // as in channelMask, is rejected there ("tensor map"), and so is a product of function
    // results in a parameter binding; a plant masks its sensor directions with this instead.
    input Integer nSensors;
    input Real A[:, 3];
    output Real B[size(A, 1), 3];
  algorithm
    B := zeros(size(A, 1), 3);
    for k in 1:size(A, 1) loop
      if k <= nSensors then
        B[k, 1] := A[k, 1];
        B[k, 2] := A[k, 2];
        B[k, 3] := A[k, 3];
      end if;
    end for;
  end channelRows;

  function inverse "Inverse of a square matrix by Gauss-Jordan elimination with partial pivoting"
    input Real A[:, size(A, 1)];
    output Real X[size(A, 1), size(A, 1)];
  protected
    Integer n = size(A, 1);
    Real W[size(A, 1), size(A, 1)];
    Integer p;
    Real f;
    Real t;
  algorithm
    W := A;
    X := identity(n);
    for j in 1:n loop
      p := j;
      for i in j + 1:n loop
        if abs(W[i, j]) > abs(W[p, j]) then
          p := i;
        end if;
      end for;
      for k in 1:n loop
        t := W[j, k];
        W[j, k] := W[p, k];
        W[p, k] := t;
        t := X[j, k];
        X[j, k] := X[p, k];
        X[p, k] := t;
      end for;
      f := W[j, j];
      for k in 1:n loop
        W[j, k] := W[j, k]/f;
        X[j, k] := X[j, k]/f;
      end for;
      for i in 1:n loop
        if i <> j then
          f := W[i, j];
          for k in 1:n loop
            W[i, k] := W[i, k] - f*W[j, k];
            X[i, k] := X[i, k] - f*X[j, k];
          end for;
        end if;
      end for;
    end for;
  end inverse;

  function rotationXYZ "Rotation {P} -> {B} for X-Y-Z fixed angles: R = Rz(rz)*Ry(ry)*Rx(rx)"
    input Real angles[3](each unit = "rad");
    output Real R[3, 3];
  protected
    Real cx = cos(angles[1]);
    Real sx = sin(angles[1]);
    Real cy = cos(angles[2]);
    Real sy = sin(angles[2]);
    Real cz = cos(angles[3]);
    Real sz = sin(angles[3]);
  algorithm
    R := {{cz*cy, cz*sy*sx - sz*cx, cz*sy*cx + sz*sx},
          {sz*cy, sz*sy*sx + cz*cx, sz*sy*cx - cz*sx},
          {-sy, cy*sx, cy*cx}};
  end rotationXYZ;

  function anglesRate "Rates of the X-Y-Z fixed angles from the angular velocity in {B}"
    // omega = [cz*cy, -sz, 0; sz*cy, cz, 0; -sy, 0, 1] * d(angles)/dt, inverted
    // explicitly (singular only at ry = +-90 deg).
    input Real angles[3](each unit = "rad");
    input Real omega[3](each unit = "rad/s");
    output Real rate[3](each unit = "rad/s");
  protected
    Real cy = cos(angles[2]);
    Real sy = sin(angles[2]);
    Real cz = cos(angles[3]);
    Real sz = sin(angles[3]);
  algorithm
    rate[1] := (cz*omega[1] + sz*omega[2])/cy;
    rate[2] := -sz*omega[1] + cz*omega[2];
    rate[3] := omega[3] + sy*rate[1];
  end anglesRate;

  function rotateRows "Rows of A (n x 3) rotated by R: row i of the result = R*row i of A"
    input Real R[3, 3];
    input Real A[:, 3];
    output Real B[size(A, 1), 3];
  algorithm
    B := A*transpose(R);
  end rotateRows;

  function shiftRows "Rows of A (6 x 3) minus the vector d"
    input Real A[6, 3];
    input Real d[3];
    output Real B[6, 3];
  algorithm
    B := A;
    for i in 1:6 loop
      B[i, 1] := A[i, 1] - d[1];
      B[i, 2] := A[i, 2] - d[2];
      B[i, 3] := A[i, 3] - d[3];
    end for;
  end shiftRows;

  function legLengths "Distances between upper and base joints (m)"
    input Real r[6, 3] "upper joints relative to O, in {B}";
    input Real b[6, 3] "base joints relative to O, in {B}";
    output Real L[6](each unit = "m");
  protected
    Real l[3];
  algorithm
    L := zeros(6);
    for i in 1:6 loop
      l := row3(r, i) - row3(b, i);
      L[i] := sqrt(l*l);
    end for;
  end legLengths;

  annotation(Documentation(info = "<html>
<p>The platform's geometry and matrices at a given pose, shared by the plants and the
controller's own model: joint points, the actuator Jacobian J (eq. 2, leg length rates = J q'),
the rigid-body and leg mass matrices (eq. 3), K and C (eqs. 5&ndash;6), rotations for X-Y-Z
fixed angles, the accelerometer positions, directions and sensor matrix, and a 6x6 inverse
(Gauss&ndash;Jordan with partial pivoting). SI units throughout (m, rad, kg, kg.m2, N/m, N.s/m);
vectors and points in the frames each function names.</p>
<p>What is evaluated at every step of a plant is written as equations there instead (the
virtual prototype's J, leg lengths, leg mass matrix and the legs' centripetal terms of eq. 4):
the generated C of a function copies its whole result at every element it assigns.</p>
<p>Written for both Rumoca C targets: element loops instead of array slices, outputs assigned
whole before any element, Real literals in Real arrays, qualified calls (Functions.skew).</p>
</html>"));
end Functions;
