within MVP;
partial block PlatformData "The 6-MVP's parameter values (Tables 1-2), payload, model-error factors and accelerometer layout"
  // Every value of the platform is defined here, once: the plants extend it
  // through PlatformParameters, the controller extends it for its own model,
  // and the Python model (python/mvp/model.py) reads the values back from the
  // exported modelDescription.xml. Literal values only (no function calls), so
  // that Rumoca's GALEC target, which takes none in bindings, accepts it too.
  constant Real pi = 3.14159265358979323846;

  // ---- Table 1: structure -------------------------------------------------
  parameter Real upperRadius(unit = "m") = 0.120 "R_p, radius of the upper joint circle";
  parameter Real baseRadius(unit = "m") = 0.18 "R_b, radius of the base joint circle";
  parameter Real height(unit = "m") = 0.22 "H, height of the {P} origin above {B}";
  parameter Real upperPairAngle(unit = "deg") = 30 "phi, angle between the two upper joints of a pair";
  parameter Real basePairAngle(unit = "deg") = 90 "theta, angle between the two base joints of a pair";
  parameter Real rodCentreDistance(unit = "m") = 0.081431 "r_rci, upper leg (rod) centre to upper joint";
  parameter Real actuatorCentreDistance(unit = "m") = 0.072314 "r_tci, lower leg (actuator) centre to base joint";
  parameter Real platformComHeight(unit = "m") = 0.026789 "z_cm, centre of mass of the upper platform above O";
  parameter Real legStiffness(unit = "N/m") = 45221.5 "k, axial stiffness of a leg";
  parameter Real legDamping(unit = "N.s/m") = 300 "c, axial damping of a leg";

  // ---- Table 2: mass properties -------------------------------------------
  parameter Real platformMass(unit = "kg") = 6.778 "M, upper platform";
  parameter Real platformInertia[3](each unit = "kg.m2") = {4.111e-2, 4.111e-2, 8.484e-2}
    "Ixx, Iyy, Izz of the upper platform about its centre of mass";
  parameter Real rodMass(unit = "kg") = 0.651 "m_rci, upper leg (rod)";
  parameter Real actuatorMass(unit = "kg") = 2.263 "m_tci, lower leg (voice-coil actuator)";
  parameter Real rodInertia(unit = "kg.m2") = 2.105e-3 "I_r, transverse principal moment of the rod";
  parameter Real actuatorInertia(unit = "kg.m2") = 5.593e-3 "I_t, transverse principal moment of the actuator";

  // ---- Payload and model-error factors (varied by scenarios) ---------------
  parameter Real payloadMass(unit = "kg") = 0 "payload fixed to the upper platform";
  parameter Real payloadInertia[3](each unit = "kg.m2") = {0, 0, 0}
    "payload principal moments about its own centre of mass, axes of {P}";
  parameter Real payloadComHeight(unit = "m") = 0 "payload centre of mass above O";
  parameter Real massScale = 1 "factor on the moving body's mass (platform + payload)";
  parameter Real inertiaScale = 1 "factor on the moving body's inertia about its centre of mass";

  // ---- Accelerometers ------------------------------------------------------
  // Up to 12 single-axis channels; channels 1..nSensors are mounted, the rest read 0 and are
  // ignored. The default positions and directions are a ring of 0.10 m radius, 0.02 m above
  // O: one tangential (horizontal) and one vertical sensor at each azimuth. Channels 1-6 (at
  // 0, 120, 240 deg) are the built-in six-sensor layout; channels 7-12 (at 60, 180, 300 deg)
  // complete the recommended twelve-channel layout (nSensors = 12), which halves the noise
  // power on every DOF (README, "Accelerometers").
  parameter Integer nSensors = 6 "accelerometer channels in use, 6..12 (channels beyond it read 0 and are ignored)";
  parameter Real sensorPosition[12, 3](each unit = "m") = {{0.1, 0, 0.02}, {0.1, 0, 0.02},
    {-0.05, 0.08660254037844388, 0.02}, {-0.05, 0.08660254037844388, 0.02},
    {-0.05, -0.08660254037844384, 0.02}, {-0.05, -0.08660254037844384, 0.02},
    {0.05, 0.08660254037844387, 0.02}, {0.05, 0.08660254037844387, 0.02},
    {-0.1, 0, 0.02}, {-0.1, 0, 0.02},
    {0.05, -0.08660254037844387, 0.02}, {0.05, -0.08660254037844387, 0.02}}
    "accelerometer positions relative to O, in {P}";
  parameter Real sensorDirection[12, 3] = {{0, 1, 0}, {0, 0, 1},
    {-0.8660254037844387, -0.5, 0}, {0, 0, 1},
    {0.8660254037844384, -0.5, 0}, {0, 0, 1},
    {-0.8660254037844386, 0.5, 0}, {0, 0, 1},
    {0, -1, 0}, {0, 0, 1},
    {0.8660254037844386, 0.5, 0}, {0, 0, 1}}
    "sensitive axis of each channel in {P}, times its sensitivity relative to nominal (unit length: as calibrated; 0: a dead channel)";
  annotation(Documentation(info = "<html>
<p>The 6-MVP's parameter values, defined once: the structure of Table 1, the mass properties of
Table 2, the payload, the model-error factors and the accelerometer layout. Literal values only,
so that both Rumoca targets (fmi2 for the plants, GALEC for the controller) accept it.</p>
<p>Extended by <b>PlatformParameters</b> (and so by both plants) and by <b>Controller</b>, whose
model of the plant therefore has the plant's parameter names and defaults: a scenario makes the
controller's model differ from the plant by setting the same names to other values.</p>
<h4>Parameters a scenario varies</h4>
<table border=1 cellpadding=3>
<tr><th>name</th><th>unit</th><th>meaning</th></tr>
<tr><td>payloadMass</td><td>kg</td><td>payload fixed to the upper platform</td></tr>
<tr><td>payloadInertia[3]</td><td>kg.m2</td><td>principal moments about the payload's centre of mass, axes of {P}</td></tr>
<tr><td>payloadComHeight</td><td>m</td><td>payload centre of mass above O</td></tr>
<tr><td>massScale, inertiaScale</td><td>1</td><td>factors on the moving body's mass and on its inertia about its centre of mass</td></tr>
<tr><td>legStiffness</td><td>N/m</td><td>axial stiffness k of a leg</td></tr>
<tr><td>legDamping</td><td>N.s/m</td><td>axial damping c of a leg</td></tr>
</table>
<h4>Accelerometers</h4>
<p>nSensors (6..12) single-axis channels, channel k at sensorPosition[k, :] (m, from O in {P})
with its sensitive axis sensorDirection[k, :]: a unit vector for a calibrated sensor, its length
the sensitivity relative to nominal otherwise (0: a dead channel). Channels beyond nSensors read 0
and are ignored. Defaults: a ring of 0.10 m radius, 0.02 m above O, one tangential (horizontal) and
one vertical sensor per azimuth; channels 1&ndash;6 at 0, 120, 240 deg are the built-in
six-sensor layout, channels 7&ndash;12 at 60, 180, 300 deg complete the recommended
twelve-channel layout. In a plant these are the sensors as mounted; in the controller, the layout
it believes (its calibration).</p>
<p>A partial class: no inputs, outputs or equations.</p>
</html>"));
end PlatformData;
