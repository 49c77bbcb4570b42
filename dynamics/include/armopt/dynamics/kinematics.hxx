#pragma once

#include <cmath>

namespace armopt::dynamics {

template <class S>
Eigen::Matrix<S, 3, 3> axisRotation(const Eigen::Vector3d& k, const S& angle) {
  JointRotation<S> r;
  r.set(k, angle);
  return r.matrix();
}

namespace generic {

template <class S, class VecQ>
void forwardKinematics(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q) {
  for (int i = 0; i < data.n; ++i) {
    const Link& l = model.links[i];
    data.rot[i].set(l.axis, S(q[i]));
    data.R_in_parent[i] = data.rot[i].matrix();
    data.o_in_parent[i] = l.a.template cast<S>() + data.R_in_parent[i] * l.b.template cast<S>();
    if (i == 0) {
      data.R_in0[i] = data.R_in_parent[i];
      data.o_in0[i] = data.o_in_parent[i];
    } else {
      data.o_in0[i] = data.o_in0[i - 1] + data.R_in0[i - 1] * data.o_in_parent[i];
      data.R_in0[i] = data.R_in0[i - 1] * data.R_in_parent[i];
    }
  }
}

template <class S, class VecQ, class VecV>
void forwardKinematics(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q,
                       const Eigen::MatrixBase<VecV>& qd) {
  using Vec3 = typename DataTpl<S>::Vec3;
  generic::forwardKinematics(model, data, q);
  for (int i = 0; i < data.n; ++i) {
    const Link& l = model.links[i];
    const Vec3 axis = l.axis.template cast<S>();
    const Vec3 b = l.b.template cast<S>();
    const S qdi = S(qd[i]);
    if (i == 0) {
      data.w[i] = axis * qdi;
      data.v[i] = axis.cross(b) * qdi;
    } else {
      const auto Et = data.R_in_parent[i].transpose();
      data.w[i] = Et * data.w[i - 1] + axis * qdi;
      data.v[i] = Et * (data.v[i - 1] + data.w[i - 1].cross(data.o_in_parent[i])) + axis.cross(b) * qdi;
    }
  }
}

template <class S, class VecQ>
void worldPlacements(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q) {
  using Vec3 = typename DataTpl<S>::Vec3;
  using Mat3 = typename DataTpl<S>::Mat3;
  for (int i = 0; i < data.n; ++i) {
    const Link& l = model.links[i];
    auto& R = data.rot[i];
    R.set(l.axis, S(q[i]));
    data.o_in_parent[i] = R.apply(l.b) + l.a;
    Vec3 joint, z;
    if (i == 0) {
      data.R_in0[i] = R.matrix();
      joint = l.a.template cast<S>();
      z = l.axis.template cast<S>();
      data.o_in0[i] = data.o_in_parent[i];
    } else {
      const Mat3& Rp = data.R_in0[i - 1];
      joint = Rp * l.a + data.o_in0[i - 1];
      z = Rp * l.axis;
      data.R_in0[i] = R.rightMultiply(Rp);
      data.o_in0[i] = Rp * data.o_in_parent[i] + data.o_in0[i - 1];
    }
    auto& s = data.acc[i];
    s.template head<3>() = z;
    s.template tail<3>() = joint.cross(z);
  }
}

template <class S, class VecQ>
void worldPlacementsAndInertias(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q) {
  using Vec3 = typename DataTpl<S>::Vec3;
  using Mat3 = typename DataTpl<S>::Mat3;
  generic::worldPlacements(model, data, q);
  for (int i = 0; i < data.n; ++i) {
    const S m = data.mass[i];
    const Vec3& c = data.o_in0[i];
    const Mat3& R0 = data.R_in0[i];
    const Mat3 Jw = R0 * data.inertia[i].asDiagonal() * R0.transpose();
    Mat3 C;
    C << S(0), -c.z(), c.y(), c.z(), S(0), -c.x(), -c.y(), c.x(), S(0);
    auto& I = data.IA[i];
    I.template topLeftCorner<3, 3>() = Jw - m * C * C;
    I.template topRightCorner<3, 3>() = m * C;
    I.template bottomLeftCorner<3, 3>() = -m * C;
    I.template bottomRightCorner<3, 3>() = Mat3::Identity() * m;
  }
}

}  // namespace generic

template <class S>
Eigen::Matrix<S, 3, 1> jointPosition(const Model& model, const DataTpl<S>& data, int i) {
  const Eigen::Matrix<S, 3, 1> a = model.links[i].a.template cast<S>();
  if (i == 0) return a;
  return data.o_in0[i - 1] + data.R_in0[i - 1] * a;
}

template <class S>
Eigen::Matrix<S, 3, 1> bodyPoint(const DataTpl<S>& data, int i, const Eigen::Matrix<S, 3, 1>& p_in_i) {
  return data.o_in0[i] + data.R_in0[i] * p_in_i;
}

}  // namespace armopt::dynamics
