// Unit-quaternion helpers for motion processing; w x y z order (MuJoCo's), double.
#ifndef RGMT_COMMON_MOTION_QUAT_H_
#define RGMT_COMMON_MOTION_QUAT_H_

namespace rgmt::motion {

// res = q / |q|; q must not be zero.
void QuatNormalize(const double q[4], double res[4]);

// Spherical linear interpolation from a (t = 0) to b (t = 1) along the shorter arc; a and b
// unit. Near-parallel inputs fall back to normalised lerp. res may alias a or b.
void QuatSlerp(const double a[4], const double b[4], double t, double res[4]);

// The constant WORLD-frame angular velocity (rad/s) that turns a into b in dt seconds along
// the shorter arc: b = exp(omega dt) * a. dt > 0.
void QuatWorldAngularVelocity(const double a[4], const double b[4], double dt, double omega[3]);

// The rotation angle (rad, in [0, pi]) between unit quaternions a and b.
double QuatAngle(const double a[4], const double b[4]);

}  // namespace rgmt::motion

#endif  // RGMT_COMMON_MOTION_QUAT_H_
