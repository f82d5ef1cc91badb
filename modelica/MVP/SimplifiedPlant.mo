within MVP;
model SimplifiedPlant "Eq. (1) with J, M, K and C constant at q = 0 (eqs. 5-6): M q'' + C q' + K q = J' F"
  extends PlatformParameters;
  input Real legForce[6](each unit = "N", each start = 0) "actuator forces, positive extending";
  output Real platformAccel[6](unit = {"m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2"})
    "6-DOF acceleration of O in {B}: x, y, z, rx, ry, rz";
  output Real sensorAccel[12](each unit = "m/s2")
    "accelerometer signals: channels 1..nSensors, the rest 0";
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
  annotation(Documentation(info = "<html>
<p>The simplified plant of the paper, eq. (1): M q'' + C q' + K q = J' F, with J, M, K = k J'J and
C = c J'J constant at q = 0 (eqs. 2&ndash;6, from <b>PlatformParameters</b>). Linear; states q
(m, rad) and q' (m/s, rad/s), zero at the start. Exported as fmus/SimplifiedPlant.fmu.</p>
<h4>Interface</h4>
<table border=1 cellpadding=3>
<tr><th>variable</th><th>causality</th><th>unit</th><th>meaning</th></tr>
<tr><td>legForce[6]</td><td>input</td><td>N</td><td>actuator force of leg i, positive extending</td></tr>
<tr><td>platformAccel[6]</td><td>output</td><td>m/s2 (1..3), rad/s2 (4..6)</td><td>6-DOF acceleration of the {P} origin O, in {B}: x, y, z, rx, ry, rz</td></tr>
<tr><td>sensorAccel[12]</td><td>output</td><td>m/s2</td><td>the single-axis accelerometer signals,
sensorMatrix*platformAccel: channels 1..nSensors as mounted (sensorPosition, sensorDirection), the
rest exactly 0</td></tr>
</table>
<p>Parameters: those of <b>PlatformData</b> (payload, massScale, inertiaScale, legStiffness,
legDamping, nSensors, sensorPosition, sensorDirection, ...).</p>
</html>"));
end SimplifiedPlant;
