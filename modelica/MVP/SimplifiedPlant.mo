within MVP;
model SimplifiedPlant "Eq. (1) with J, M, K and C constant at q = 0 (eqs. 5-6): M q'' + C q' + K q = J' F"
  extends PlatformParameters;
  input Real legForce[6](each unit = "N", each start = 0) "actuator forces, positive extending";
  output Real platformAccel[6](unit = {"m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2"})
    "6-DOF acceleration of O in {B}: x, y, z, rx, ry, rz";
  output Real sensorAccel[6](each unit = "m/s2") "accelerometer signals";
  Real q[6](each start = 0, each fixed = true) "displacement of O (m) and X-Y-Z fixed angles (rad)";
  Real qd[6](each start = 0, each fixed = true) "velocity (m/s, rad/s)";
protected
  // rumoca's FMI export needs the accelerations in explicit form: a = M^-1 (...)
  final parameter Real massMatrixInverse[6, 6] = Functions.inverse(massMatrix);
equation
  der(q) = qd;
  platformAccel = massMatrixInverse*(transpose(jacobian)*legForce - dampingMatrix*qd - stiffnessMatrix*q);
  der(qd) = platformAccel;
  sensorAccel = sensorMatrix*platformAccel;
end SimplifiedPlant;
