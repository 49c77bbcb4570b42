// Shared by the binding units of armopt::control: control_design.cpp (the LQR designs),
// control_tracking.cpp (reference, period map, TVLQR, closed loop) and control_track.cpp
// (track_trajectory, Monte Carlo). The library's types are only declared here, so that the design
// unit does not parse the tracking headers.
#pragma once

#include <pybind11/pybind11.h>

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>

namespace armopt::core {
struct Dopri5Options;
}  // namespace armopt::core

namespace armopt::control {
class Controller;
struct ClosedLoopOptions;
struct EquilibriumLqr;
class TrackingReference;
struct Tvlqr;
}  // namespace armopt::control

namespace armopt::python {

namespace py = pybind11;

using ReferencePtr = std::shared_ptr<const control::TrackingReference>;
using TvlqrPtr = std::shared_ptr<control::Tvlqr>;  // the holder of the Python object (immutable there)

// What the controller argument of track / monte_carlo asks for, converted while the GIL is held
// (control_tracking.cpp).
struct ControllerSpec {
  std::string kind = "tvlqr";
  TvlqrPtr gains;
  Eigen::MatrixXd Q, R;
  Eigen::VectorXd kp, kd;
  py::handle callback;  // borrowed from the caller's argument, alive for the call
};
ControllerSpec controllerSpec(py::handle controller, py::handle Q, py::handle R, py::handle kp, py::handle kd, int nx,
                              int nu);

// Builds the controller (a TVLQR design when asked: call without the GIL).
std::unique_ptr<control::Controller> makeController(const ControllerSpec& s, const ReferencePtr& ref);

control::ClosedLoopOptions closedLoopOptions(double hold, double sigma_q, double sigma_qd, std::uint64_t seed,
                                             int delay, double success_tolerance, py::handle initial_state, int nx);

// Pickled states (common.hpp, pickleState) that more than one unit needs: the equilibrium LQR
// (control_design.cpp: an LqrDesign's, and a Tvlqr's hold) and the integrator options (results.inc:
// a Kalman filter's prediction, the region-of-attraction options, a period map's).
py::tuple equilibriumLqrState(const control::EquilibriumLqr& lqr);
control::EquilibriumLqr equilibriumLqrFromState(py::handle state);
py::tuple dopri5State(const core::Dopri5Options& options);
core::Dopri5Options dopri5FromState(py::handle state);

}  // namespace armopt::python
