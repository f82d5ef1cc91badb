within MVP;
partial model PlatformParameters "The 6-MVP's parameters, sensor geometry and its matrices at q = 0 (eqs. 2-6)"
  extends PlatformData;

  // ---- Derived: the moving body and the matrices at q = 0 (eqs. 2-6) -------
  final parameter Real bodyMass(unit = "kg") = massScale*(platformMass + payloadMass);
  final parameter Real bodyComHeight(unit = "m") =
    (platformMass*platformComHeight + payloadMass*payloadComHeight)/(platformMass + payloadMass);
  final parameter Real bodyInertia[3, 3](each unit = "kg.m2") = inertiaScale*Functions.bodyInertia(platformMass,
    platformInertia, platformComHeight, payloadMass, payloadInertia, payloadComHeight)
    "about the body's centre of mass, axes of {P}";
  final parameter Real upperJoint[6, 3](each unit = "m") = Functions.jointPoints(upperRadius, upperPairAngle*pi/180, 0)
    "upper joints relative to O, in {P}";
  final parameter Real baseJoint[6, 3](each unit = "m") = Functions.jointPoints(baseRadius, basePairAngle*pi/180, -height)
    "base joints relative to O at equilibrium, in {B}";
  final parameter Real jacobian[6, 6] = Functions.jacobian(upperJoint, baseJoint) "J at q = 0 (eq. 2)";
  final parameter Real massMatrix[6, 6] = Functions.bodyMassMatrix(bodyMass, {0, 0, bodyComHeight}, bodyInertia)
    + Functions.legMassMatrix(upperJoint, baseJoint, rodMass, actuatorMass, rodCentreDistance,
      actuatorCentreDistance, rodInertia, actuatorInertia) "M at q = 0 (eq. 3)";
  final parameter Real stiffnessMatrix[6, 6] = Functions.legSpringMatrix(legStiffness, jacobian) "K (eq. 5)";
  final parameter Real dampingMatrix[6, 6] = Functions.legSpringMatrix(legDamping, jacobian) "C (eq. 6)";
  // ---- Accelerometers: the channels in use (a channel beyond nSensors is a dead one) --------
  final parameter Real sensorDirectionInUse[12, 3] = Functions.channelRows(nSensors, sensorDirection)
    "sensorDirection with the rows beyond nSensors 0";
  final parameter Real sensorMatrix[12, 6] = Functions.sensorMatrix(sensorPosition, sensorDirectionInUse)
    "accelerometer signals = sensorMatrix * 6-DOF acceleration of O (rows beyond nSensors 0)";
equation
  assert(platformMass + payloadMass > 0 and payloadMass >= 0, "payloadMass must be >= 0 kg");
  assert(massScale > 0, "massScale must be > 0");
  assert(inertiaScale > 0, "inertiaScale must be > 0");
  assert(min(payloadInertia) >= 0, "payloadInertia must be >= 0 kg.m2");
  assert(legStiffness > 0, "legStiffness must be > 0 N/m");
  assert(legDamping >= 0, "legDamping must be >= 0 N.s/m");
  assert(nSensors >= 6 and nSensors <= 12, "nSensors must be 6..12");
  annotation(Documentation(info = "<html>
<p>The parameters of <b>PlatformData</b> plus the accelerometer geometry and the platform's
matrices at q = 0, computed with <b>Functions</b>: the joint points, the Jacobian J (eq. 2), the
mass matrix M (eq. 3, moving body and legs), K = k J'J and C = c J'J (eqs. 5&ndash;6) and the
sensor matrix sensorMatrix[12, 6] (accelerometer signals = sensorMatrix * 6-DOF acceleration of O):
row k = [d_k', (p_k x d_k)'] of channel k for k &le; nSensors, 0 beyond it
(sensorDirectionInUse: the directions with the rows beyond nSensors 0, so that a channel not in
use is a dead one).</p>
<p>Initialization fails, with a message naming the parameter, when payloadMass &lt; 0,
massScale &le; 0, inertiaScale &le; 0, an element of payloadInertia &lt; 0, legStiffness &le; 0,
legDamping &lt; 0, or nSensors outside 6..12.</p>
<p>A partial class: the plants (SimplifiedPlant, VirtualPrototype) extend it and add the
interface.</p>
</html>"));
end PlatformParameters;
