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
end MVP;
