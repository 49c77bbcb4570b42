// The rotation R_i^(i-1) = Rot(axis, q_i) of one revolute joint, with its products written out
// for coordinate axes (the seed's arm: z, x, x), where only four entries depend on q. For
// ceres::Jet scalars this halves the Jet products of the recursions; for doubles it saves the
// multiplications by constant zeros and ones. Any other unit axis uses the full matrix.
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace armopt::dynamics {

template <class S>
struct JointRotation {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  using Mat3 = Eigen::Matrix<S, 3, 3>;

  int kind = 3;   // 0, 1, 2: about +-x, +-y, +-z; 3: any other axis
  S c = S(1);     // cos q
  S s = S(0);     // sign(axis) * sin q for coordinate axes, sin q otherwise
  Mat3 R = Mat3::Identity();  // the full matrix: filled by set() only for kind 3 (see matrix())

  static int kindOf(const Eigen::Vector3d& k) {
    if (k.y() == 0.0 && k.z() == 0.0) return 0;
    if (k.x() == 0.0 && k.z() == 0.0) return 1;
    if (k.x() == 0.0 && k.y() == 0.0) return 2;
    return 3;
  }

  void set(const Eigen::Vector3d& k, const S& angle) {
    using std::cos;
    using std::sin;
    // Both first, from a local copy (`angle` could alias the members written below), so that
    // the compiler fuses them into one sincos call.
    const S q = angle;
    const S cq = cos(q), sn = sin(q);
    c = cq;
    kind = kindOf(k);
    switch (kind) {
      case 0:
        s = k.x() > 0 ? sn : S(-sn);
        return;
      case 1:
        s = k.y() > 0 ? sn : S(-sn);
        return;
      case 2:
        s = k.z() > 0 ? sn : S(-sn);
        return;
      default: {
        s = sn;
        const S t = S(1) - c;
        R(0, 0) = c + t * k.x() * k.x();
        R(1, 1) = c + t * k.y() * k.y();
        R(2, 2) = c + t * k.z() * k.z();
        const S xy = t * k.x() * k.y(), xz = t * k.x() * k.z(), yz = t * k.y() * k.z();
        const S sx = s * k.x(), sy = s * k.y(), sz = s * k.z();
        R(0, 1) = xy - sz;
        R(1, 0) = xy + sz;
        R(0, 2) = xz + sy;
        R(2, 0) = xz - sy;
        R(1, 2) = yz - sx;
        R(2, 1) = yz + sx;
      }
    }
  }

  // The full 3x3 matrix R_i^(i-1).
  Mat3 matrix() const {
    Mat3 M;
    switch (kind) {
      case 0: M << S(1), S(0), S(0), S(0), c, -s, S(0), s, c; return M;
      case 1: M << c, S(0), s, S(0), S(1), S(0), -s, S(0), c; return M;
      case 2: M << c, -s, S(0), s, c, S(0), S(0), S(0), S(1); return M;
      default: return R;
    }
  }

  // R v
  template <class V>
  Vec3 apply(const V& v) const {
    switch (kind) {
      case 0: return Vec3(S(v[0]), c * v[1] - s * v[2], s * v[1] + c * v[2]);
      case 1: return Vec3(c * v[0] + s * v[2], S(v[1]), c * v[2] - s * v[0]);
      case 2: return Vec3(c * v[0] - s * v[1], s * v[0] + c * v[1], S(v[2]));
      default:
        return Vec3(R(0, 0) * v[0] + R(0, 1) * v[1] + R(0, 2) * v[2], R(1, 0) * v[0] + R(1, 1) * v[1] + R(1, 2) * v[2],
                    R(2, 0) * v[0] + R(2, 1) * v[1] + R(2, 2) * v[2]);
    }
  }

  // R^T v
  template <class V>
  Vec3 applyT(const V& v) const {
    switch (kind) {
      case 0: return Vec3(S(v[0]), c * v[1] + s * v[2], c * v[2] - s * v[1]);
      case 1: return Vec3(c * v[0] - s * v[2], S(v[1]), s * v[0] + c * v[2]);
      case 2: return Vec3(c * v[0] + s * v[1], c * v[1] - s * v[0], S(v[2]));
      default:
        return Vec3(R(0, 0) * v[0] + R(1, 0) * v[1] + R(2, 0) * v[2], R(0, 1) * v[0] + R(1, 1) * v[1] + R(2, 1) * v[2],
                    R(0, 2) * v[0] + R(1, 2) * v[1] + R(2, 2) * v[2]);
    }
  }

  // A R, for composing world orientations R_i^0 = R_(i-1)^0 R_i^(i-1).
  Mat3 rightMultiply(const Mat3& A) const {
    Mat3 out;
    switch (kind) {
      case 0:
        out.col(0) = A.col(0);
        out.col(1) = c * A.col(1) + s * A.col(2);
        out.col(2) = c * A.col(2) - s * A.col(1);
        return out;
      case 1:
        out.col(0) = c * A.col(0) - s * A.col(2);
        out.col(1) = A.col(1);
        out.col(2) = s * A.col(0) + c * A.col(2);
        return out;
      case 2:
        out.col(0) = c * A.col(0) + s * A.col(1);
        out.col(1) = c * A.col(1) - s * A.col(0);
        out.col(2) = A.col(2);
        return out;
      default:
        out.noalias() = A * R;
        return out;
    }
  }
};

}  // namespace armopt::dynamics
