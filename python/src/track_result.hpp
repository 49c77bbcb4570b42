// The tracking reference and track_trajectory()'s result (control_tracking.cpp and control_track.cpp
// make them; results.inc, compiled in planning.cpp, pickles them), apart from results.hpp for their
// control headers.
#pragma once

#include <memory>

#include <pybind11/pybind11.h>

#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/control/track.hpp"
#include "armopt/optimal_control/problem.hpp"

namespace armopt::python {

// A tracking reference (armReference) with what it was made from: the problem (kept alive with
// it), the trajectory and the controller rate, from which it is rebuilt, bit for bit, on unpickling.
struct ReferenceHandle {
  std::shared_ptr<const arm_optimal_control::ArmProblem> problem;
  std::shared_ptr<const control::TrackingReference> reference;
  optimal_control::Trajectory trajectory;
  double rate = control::ReferenceOptions{}.rate;
};
pybind11::tuple referenceState(const ReferenceHandle& handle);
std::shared_ptr<ReferenceHandle> referenceFromState(const pybind11::tuple& state);

// control::track's result with what it was made from: the problem and the trajectory tracked and
// the controller rate, from which the reference is rebuilt, bit for bit, on unpickling.
struct TrackHandle {
  std::shared_ptr<const arm_optimal_control::ArmProblem> problem;
  optimal_control::Trajectory trajectory;
  double rate = control::ReferenceOptions{}.rate;
  control::TrackResult result;
};

// Pickled state (results.inc; common.hpp, pickleState): every field of the result; the gains, the
// nominal run and the Monte Carlo batch as their own (picklable) Python objects.
pybind11::tuple trackState(const TrackHandle& handle);
std::shared_ptr<TrackHandle> trackFromState(const pybind11::tuple& state);

}  // namespace armopt::python
