// Small spatial-algebra helpers shared by ABA and RNEA. Spatial vectors are [angular; linear];
// a link-to-parent transform is (R = R_i^(i-1), p = o_i^(i-1)).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace armopt::dynamics::spatial {

template <class S>
using Vec3 = Eigen::Matrix<S, 3, 1>;
template <class S>
using Vec6 = Eigen::Matrix<S, 6, 1>;
template <class S>
using Mat3 = Eigen::Matrix<S, 3, 3>;
template <class S>
using Mat6 = Eigen::Matrix<S, 6, 6>;

// Motion vector of the parent (at the parent's origin, parent coordinates) expressed at the
// child's origin in child coordinates: [R^T w; R^T (v + w x p)].
template <class S>
inline Vec6<S> motionToChild(const Mat3<S>& R, const Vec3<S>& p, const Vec6<S>& m) {
  Vec6<S> out;
  const Vec3<S> w = m.template head<3>();
  out.template head<3>().noalias() = R.transpose() * w;
  out.template tail<3>().noalias() = R.transpose() * (m.template tail<3>() + w.cross(p));
  return out;
}

// Force vector of the child (about the child's origin, child coordinates) expressed about the
// parent's origin in parent coordinates: [R n + p x (R f); R f].
template <class S>
inline Vec6<S> forceToParent(const Mat3<S>& R, const Vec3<S>& p, const Vec6<S>& f) {
  Vec6<S> out;
  const Vec3<S> fp = R * f.template tail<3>();
  out.template head<3>() = R * f.template head<3>() + p.cross(fp);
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
