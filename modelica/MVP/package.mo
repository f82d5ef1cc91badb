within;
package MVP "Six-degree-of-freedom micro-vibration platform (6-MVP): plant models and controller"
  // Frames (paper Sec. 3):
  //   {B} base frame at the centre of the six base joints, z up.
  //   {P} body frame fixed to the upper platform at the centre of the six upper
  //       joints; at equilibrium it sits at (0, 0, height) in {B}, axes parallel.
  //   Generalised coordinates q = [x, y, z, rx, ry, rz]: the displacement of the
  //   {P} origin O and the X-Y-Z fixed angles of the platform, both in {B}.
  //   Accelerations are reported for O, in {B}: m/s^2 and rad/s^2.
  // Gravity is not modelled: the suspension unloads the payload and the legs'
  // springs hold the platform at q = 0; forces are deviations from that state.
  annotation(Documentation(info = "<html>
<p><b>MVP</b>: the six-degree-of-freedom micro-vibration platform (6-MVP, a Gough&ndash;Stewart
platform; Zhu et al., <i>Iterative feedback control based on frequency response model for a
six-degree-of-freedom micro-vibration platform</i>): its plant models and its iterative
frequency-response controller, each exported as an FMI 2.0 Co-Simulation FMU (fmus/).</p>
<h4>Contents</h4>
<ul>
<li><b>PlatformData</b>: every parameter value (Tables 1&ndash;2, payload, model-error factors,
accelerometer layout), defined once; <b>PlatformParameters</b> adds J, M, K, C at q = 0 (eqs. 2&ndash;6).</li>
<li><b>SimplifiedPlant</b>: eq. (1) with constant matrices; <b>VirtualPrototype</b>: the rig as
built, finite motion (where the paper used ADAMS) and the rig's own dynamics; both with up to 12
accelerometer channels (nSensors in use).</li>
<li><b>PrototypeEffects</b>: what a real rig has and eqs. 1&ndash;6 leave out (actuators and
amplifiers, compliant legs and flexure joints, accelerometers and acquisition, manufacturing scatter,
an optional seismic base), each a block or function that VirtualPrototype composes with one switch.</li>
<li><b>Controller</b>: the iterative controller of eq. (12), one sample per clock tick;
<b>ControlFunctions</b>: its functions.</li>
<li><b>MountingLoads</b>: force and moment at the payload's mounting surface;
<b>InstrumentOnIsolator</b>: an instrument on a six-axis isolator, for the spacecraft-level example.</li>
<li><b>Functions</b>: geometry, Jacobian and matrices of the platform at a pose.</li>
<li><b>Examples</b>: small models that use the above.</li>
</ul>
<h4>Frames and units</h4>
<p>{B}: base frame at the centre of the six base joints, z up. {P}: body frame fixed to the upper
platform at the centre of the six upper joints, at (0, 0, height) in {B} at equilibrium, axes
parallel. Generalised coordinates q = [x, y, z, rx, ry, rz]: the displacement of the {P} origin O
(m) and the X-Y-Z fixed angles (rad), both in {B}. Accelerations are those of O in {B}: m/s2 for
x, y, z and rad/s2 for rx, ry, rz, always in this DOF order. Forces in N, lengths in m, masses in
kg, inertias in kg.m2. Gravity is not modelled: the suspension unloads the payload and the leg
springs hold the platform at q = 0; forces are deviations from that state.</p>
<p>Arrays are scalarised in the FMUs as name[i] (1-based).</p>
</html>"));
end MVP;
