// The arm model: an immutable description of a serial chain of revolute joints and prism links.
//
// Conventions (docs/formats.md, as in the seed document's homework solution):
// - frame i is attached to link i at its centre of mass; frame 0 is the world, gravity along -z0;
// - link i is a rectangular prism of uniform density: m = density * dx * dy * dz,
//   J = m/12 diag(dy^2 + dz^2, dx^2 + dz^2, dx^2 + dy^2) in frame i;
// - joint i turns link i about the unit `axis` (the same in frame i-1 and frame i):
//   R_i^(i-1) = Rot(axis, q_i);
// - `a` is joint i's location in frame i-1, `b` is frame i's origin relative to joint i, in frame i,
//   so o_i^(i-1) = a + R_i^(i-1) b;
// - `pin` is the point of frame i-1 about which the reaction torque of joint i is reported; it lies
//   on the joint's axis line through `a`;
// - joint i receives the torque u_i - friction_i * qd_i (viscous friction).
//
// The Model holds geometry and nominal parameters as doubles and never changes after loading.
// Scalar-typed parameters (for derivatives with respect to densities and friction) live in the
// Data workspace instead (see data.hpp), so differentiating never copies or reloads the model.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json_fwd.hpp>

#include <string>
#include <vector>

namespace armopt::dynamics {

struct Link {
  double density = 0.0;                          // kg/m^3
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // prism edges dx, dy, dz along frame i's axes (m)
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit joint axis (normalized on load)
  Eigen::Vector3d a = Eigen::Vector3d::Zero();   // joint location in frame i-1 (m)
  Eigen::Vector3d b = Eigen::Vector3d::Zero();   // frame i origin (CoM) relative to the joint, in frame i
  Eigen::Vector3d pin = Eigen::Vector3d::Zero();  // reaction point in frame i-1, on the axis line
  bool pin_given = false;                        // whether the file named a pin (saved back only then)

  double volume() const { return size.x() * size.y() * size.z(); }
  double mass() const { return density * volume(); }
  // Rotational inertia per unit mass about the CoM in frame i: diag of J/m. Multiplying by a
  // (possibly scalar-typed) mass gives J, which keeps J linear in the density.
  Eigen::Vector3d unitInertia() const {
    const Eigen::Vector3d s2 = size.cwiseProduct(size);
    return Eigen::Vector3d(s2.y() + s2.z(), s2.x() + s2.z(), s2.x() + s2.y()) / 12.0;
  }
  Eigen::Vector3d inertiaDiagonal() const { return mass() * unitInertia(); }
};

class Model {
 public:
  std::string name = "arm";
  double gravity = 9.81;        // m/s^2, along -z0
  std::vector<Link> links;
  // Viscous friction coefficients (N m s/rad): one entry shared by every joint, or one per joint.
  std::vector<double> friction = {0.0};

  int nq() const { return static_cast<int>(links.size()); }
  int nx() const { return 2 * nq(); }
  bool frictionPerJoint() const { return friction.size() > 1; }
  double frictionOf(int joint) const { return friction.size() == 1 ? friction[0] : friction[joint]; }

  // Throws std::invalid_argument naming the key and the link when anything is off.
  void validate() const;
};

// Loads and validates a model file (JSON, SI units). Errors name the file, key and link.
Model loadModel(const std::string& path);
// Parses a model from JSON already in memory; `source` names it in error messages.
Model modelFromJson(const nlohmann::json& j, const std::string& source = "model");
nlohmann::json modelToJson(const Model& model);
// Writes the model (axes normalized) to a temporary file, then renames it over `path`.
void saveModel(const Model& model, const std::string& path);

// The default arm of the seed (axes z, x, x).
Model defaultArm();

// Reaction-torque basis S of a joint: two orthonormal columns perpendicular to the axis, as
// docs/formats.md fixes them: +-z -> [e_x e_y], +-x -> [e_y e_z], +-y -> [e_z e_x]; any other axis:
// e1 = unit(axis x c) with c the coordinate axis least aligned with it, e2 = axis x e1.
Eigen::Matrix<double, 3, 2> reactionBasis(const Eigen::Vector3d& unit_axis);

}  // namespace armopt::dynamics
