#pragma once

#include <cmath>

namespace armopt::dynamics {

template <class S>
Eigen::Matrix<S, 3, 3> axisRotation(const Eigen::Vector3d& k, const S& angle) {
  using std::cos;
  using std::sin;
  const S c = cos(angle), s = sin(angle), t = S(1) - c;
  Eigen::Matrix<S, 3, 3> R;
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
  return R;
}

template <class S, class VecQ>
void forwardKinematics(const Model& model, DataTpl<S>& data, const Eigen::MatrixBase<VecQ>& q) {
  for (int i = 0; i < data.n; ++i) {
    const Link& l = model.links[i];
    data.R_in_parent[i] = axisRotation<S>(l.axis, S(q[i]));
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
  forwardKinematics(model, data, q);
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
