// Everything of the arm layer in one include: the arm behind optimal_control's interface, the
// joint-load limits, the problem, trajectory and duals files, and the optimize() driver with its
// summary and report.
#pragma once

#include "armopt/arm_optimal_control/arm_dynamics.hpp"
#include "armopt/arm_optimal_control/joint_load_constraint.hpp"
#include "armopt/arm_optimal_control/optimize.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/arm_optimal_control/trajectory_file.hpp"
#include "armopt/optimal_control/mesh_refinement.hpp"
#include "armopt/optimal_control/replay.hpp"
