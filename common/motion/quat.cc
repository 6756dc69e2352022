#include "common/motion/quat.h"

#include <algorithm>
#include <cmath>

namespace rgmt::motion {

void QuatNormalize(const double q[4], double res[4]) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (int k = 0; k < 4; ++k) res[k] = q[k] / n;
}

void QuatSlerp(const double a[4], const double b[4], double t, double res[4]) {
  double bb[4] = {b[0], b[1], b[2], b[3]};
  double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  // shorter arc: q and -q are the same rotation
  if (dot < 0) {
    for (double& v : bb) v = -v;
    dot = -dot;
  }
  double wa;
  double wb;
  if (dot > 0.9999995) {
    wa = 1 - t;
    wb = t;
  } else {
    const double theta = std::acos(std::min(dot, 1.0));
    const double s = std::sin(theta);
    wa = std::sin((1 - t) * theta) / s;
    wb = std::sin(t * theta) / s;
  }
  double out[4];
  for (int k = 0; k < 4; ++k) out[k] = wa * a[k] + wb * bb[k];
  QuatNormalize(out, res);
}

void QuatWorldAngularVelocity(const double a[4], const double b[4], double dt, double omega[3]) {
  // d = b * conj(a), the world-frame rotation taking a to b
  const double aw = a[0], ax = -a[1], ay = -a[2], az = -a[3];
  double dw = b[0] * aw - b[1] * ax - b[2] * ay - b[3] * az;
  double dx = b[0] * ax + b[1] * aw + b[2] * az - b[3] * ay;
  double dy = b[0] * ay - b[1] * az + b[2] * aw + b[3] * ax;
  double dz = b[0] * az + b[1] * ay - b[2] * ax + b[3] * aw;
  if (dw < 0) {
    dw = -dw;
    dx = -dx;
    dy = -dy;
    dz = -dz;
  }
  const double s = std::sqrt(dx * dx + dy * dy + dz * dz);
  // omega = axis * angle / dt with angle = 2 atan2(s, w); small angles: 2 / w per unit
  const double scale = s < 1e-12 ? 2.0 / std::max(dw, 1e-300) : 2.0 * std::atan2(s, dw) / s;
  omega[0] = dx * scale / dt;
  omega[1] = dy * scale / dt;
  omega[2] = dz * scale / dt;
}

double QuatAngle(const double a[4], const double b[4]) {
  const double dot = std::abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]);
  return 2.0 * std::acos(std::min(dot, 1.0));
}

}  // namespace rgmt::motion
