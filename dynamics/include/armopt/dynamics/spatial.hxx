// Small spatial-algebra helpers shared by ABA and RNEA. Spatial vectors are [angular; linear];
// a link-to-parent transform is (R = R_i^(i-1), p = o_i^(i-1)).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "armopt/dynamics/rotation.hpp"

namespace armopt::dynamics::spatial {

template <class S>
using Vec3 = Eigen::Matrix<S, 3, 1>;
template <class S>
using Vec6 = Eigen::Matrix<S, 6, 1>;
template <class S>
using Mat3 = Eigen::Matrix<S, 3, 3>;
template <class S>
using Mat6 = Eigen::Matrix<S, 6, 6>;

// 3x3 products and cross products written out: for double they compile to the same code as
// Eigen's fixed-size products; for ceres::Jet they avoid the temporaries of Eigen's generic
// product path, which made a Jet RNEA three times slower.
template <class S, class V>
inline Vec3<S> rotate(const Mat3<S>& R, const V& v) {
  return Vec3<S>(R(0, 0) * v[0] + R(0, 1) * v[1] + R(0, 2) * v[2], R(1, 0) * v[0] + R(1, 1) * v[1] + R(1, 2) * v[2],
                 R(2, 0) * v[0] + R(2, 1) * v[1] + R(2, 2) * v[2]);
}
template <class S, class V>
inline Vec3<S> rotateBack(const Mat3<S>& R, const V& v) {  // R^T v
  return Vec3<S>(R(0, 0) * v[0] + R(1, 0) * v[1] + R(2, 0) * v[2], R(0, 1) * v[0] + R(1, 1) * v[1] + R(2, 1) * v[2],
                 R(0, 2) * v[0] + R(1, 2) * v[1] + R(2, 2) * v[2]);
}
template <class S, class A, class B>
inline Vec3<S> cross(const A& a, const B& b) {
  return Vec3<S>(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]);
}

// Motion vector of the parent (at the parent's origin, parent coordinates) expressed at the
// child's origin in child coordinates: [R^T w; R^T (v + w x p)].
template <class S>
inline Vec6<S> motionToChild(const Mat3<S>& R, const Vec3<S>& p, const Vec6<S>& m) {
  Vec6<S> out;
  const Vec3<S> w = m.template head<3>();
  out.template head<3>() = rotateBack<S>(R, w);
  out.template tail<3>() = rotateBack<S>(R, Vec3<S>(m.template tail<3>() + cross<S>(w, p)));
  return out;
}

// The same two transforms with a joint rotation (products specialised by axis).
template <class S>
inline Vec6<S> motionToChild(const JointRotation<S>& R, const Vec3<S>& p, const Vec6<S>& m) {
  Vec6<S> out;
  const Vec3<S> w = m.template head<3>();
  out.template head<3>() = R.applyT(w);
  out.template tail<3>() = R.applyT(Vec3<S>(m.template tail<3>() + cross<S>(w, p)));
  return out;
}
template <class S>
inline Vec6<S> forceToParent(const JointRotation<S>& R, const Vec3<S>& p, const Vec6<S>& f) {
  Vec6<S> out;
  const Vec3<S> fp = R.apply(f.template tail<3>());
  out.template head<3>() = R.apply(f.template head<3>()) + cross<S>(p, fp);
  out.template tail<3>() = fp;
  return out;
}

// Force vector of the child (about the child's origin, child coordinates) expressed about the
// parent's origin in parent coordinates: [R n + p x (R f); R f].
template <class S>
inline Vec6<S> forceToParent(const Mat3<S>& R, const Vec3<S>& p, const Vec6<S>& f) {
  Vec6<S> out;
  const Vec3<S> fp = rotate<S>(R, f.template tail<3>());
  out.template head<3>() = rotate<S>(R, f.template head<3>()) + cross<S>(p, fp);
  out.template tail<3>() = fp;
  return out;
}

template <class S>
inline Mat3<S> skew(const Vec3<S>& v) {
  Mat3<S> m;
  m << S(0), -v.z(), v.y(), v.z(), S(0), -v.x(), -v.y(), v.x(), S(0);
  return m;
}

// X^T I X: a symmetric spatial inertia of the child (about its origin, child coordinates) about
// the parent's origin in parent coordinates. With I = [A B; B^T C] rotated into the parent,
// shifting by p gives A - B p^ + p^ B^T - p^ C p^, B + p^ C, C (p^ the cross-product matrix).
template <class S>
inline void addInertiaToParent(const Mat3<S>& R, const Vec3<S>& p, const Mat6<S>& I, Mat6<S>& parent) {
  const Mat3<S> A = R * I.template topLeftCorner<3, 3>() * R.transpose();
  const Mat3<S> B = R * I.template topRightCorner<3, 3>() * R.transpose();
  const Mat3<S> C = R * I.template bottomRightCorner<3, 3>() * R.transpose();
  const Mat3<S> P = skew<S>(p);
  const Mat3<S> BP = B * P;
  const Mat3<S> PC = P * C;
  const Mat3<S> Ao = A - BP - BP.transpose() - PC * P;  // P B^T = -(B P)^T
  const Mat3<S> Bo = B + PC;
  parent.template topLeftCorner<3, 3>() += Ao;
  parent.template topRightCorner<3, 3>() += Bo;
  parent.template bottomLeftCorner<3, 3>() += Bo.transpose();
  parent.template bottomRightCorner<3, 3>() += C;
}

// Motion subspace of a revolute joint in the child's CoM frame: [axis; axis x b].
template <class S>
inline Vec6<S> motionSubspace(const Eigen::Vector3d& axis, const Eigen::Vector3d& b) {
  Vec6<S> s;
  s.template head<3>() = axis.template cast<S>();
  s.template tail<3>() = axis.cross(b).template cast<S>();
  return s;
}

}  // namespace armopt::dynamics::spatial
