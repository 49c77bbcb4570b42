"""armopt: dynamics, trajectory optimization, identification and control of serial robot arms.

The C++ libraries of armopt, from NumPy. Units are SI throughout (m, kg, kg/m^3, s, rad, rad/s,
N, N m); x = (q, qd) is the state and u the joint torques; links and joints are counted from 0.

Dynamics (armopt::dynamics)
    Model.load(path), Model.from_json(text or dict), Model.default_arm(), model.to_json(),
    model.nq, model.densities, model.friction, model.with_parameters(densities=, friction=)
    forward_dynamics(model, q, qd, u) -> qdd                 articulated-body algorithm
    constraint_dynamics(model, q, qd, u) -> .qdd, .f (nq x 3), .r (nq x 2)   with joint loads
    inverse_dynamics(model, q, qd, qdd) -> u, mass_matrix(model, q), energy(model, q, qd),
    kinetic_energy(model, q, qd), potential_energy(model, q)
    forward_kinematics(model, q, qd=None), body_point(model, q, link, point)
    DifferentiableStep(model, method="jet"): .f, .jacobian, .parameter_jacobian, .step,
        .step_jacobian(x, u, h, parameters=False), .parameters
    simulate(model, x0, duration, rate, inputs=None | table | callable, ...) -> SimulationLog
Trajectory optimization (armopt::arm_optimal_control)
    optimize(problem path | JSON text | dict, starts=1, seed=0, ipopt={...}) -> OptimizeResult
Identification (armopt::identification)
    identify(model, log path | SimulationLog | dict, fit=..., loss=...) -> Fit
    design_excitation(model, duration=10, rate=100, ...) -> Excitation
Control (armopt::control)
    lqr(model, x, q=, r=, dt=, bounds_u=, roa=) -> LqrDesign
    linear_quadratic_regulator(A, B, Q, R), discrete_time_linear_quadratic_regulator(A, B, Q, R)
    tracking_reference(optimize_result, rate=100), design_tvlqr(reference, Q=, R=, Qf=)
    track(plant, reference, controller="tvlqr" | "lqr" | "pd" | "open-loop" | Tvlqr | callable)
    PlantDistribution.from_spread / .from_fit, monte_carlo(distribution, reference, ...)
    track_trajectory(plan, trajectory=None, plant=None, controller=, monte_carlo=, ...) -> TrackResult
        `armopt track` as one call: .summary, .report(), .to_csv, .write_summary, .write_gains
    continuous_algebraic_riccati_equation(A, B, Q, R), discrete_algebraic_riccati_equation(...)
        -> RiccatiSolution (.S, .relative_residual); care_residual, dare_residual,
        solve_continuous_lyapunov(A, C), solve_discrete_lyapunov(A, C)
    PeriodMap(model): .map(x, u, h), .jacobians(x, u, h) -> (x_next, A, B)   exact ZOH flow
    region_of_attraction(model, lqr_design, bounds_u=, samples=, ...) -> RegionOfAttraction,
        final_deviations(model, lqr_design, radius), sample_direction(seed, index, nq)

Arguments: vectors are 1-D float64 arrays (lists are converted; float64 C-contiguous arrays are
used in place), matrices 2-D. A wrong shape or a NaN raises ValueError naming the argument and
the expected shape, a value that is not numbers TypeError; the library's refusals
(std::invalid_argument) raise ValueError with its message, an integration that cannot finish
IntegrationError (a RuntimeError). A solver that fails is not an exception: optimize returns
success == False.

Threads: the GIL is released in simulate, optimize, identify, design_excitation, lqr,
design_tvlqr, track, monte_carlo, track_trajectory, region_of_attraction, final_deviations and the
Riccati solvers, so they run in parallel from Python threads, each call on its own workspace. Two
exceptions: optimize calls and track_trajectory(controller="mpc") runs serialise on one lock,
ipopt_lock (Ipopt with Debian's sequential MUMPS is not thread-safe; an MPC Monte Carlo runs its
plants serially), and a DifferentiableStep or a PeriodMap object holds its own workspace: use one
per thread. ipopt_lock.locked() says whether a solve holds it, ipopt_lock.waiting how many threads
wait for it; `with armopt.ipopt_lock:` holds it (re-entrant: optimize may be called inside) around
code of your own that must not run beside an armopt solve. optimize's parallel starts fork processes; from Python threads=1 is the default (forking a
multithreaded interpreter is risky), ask for more with threads=.

Pickling (pickle, copy.deepcopy, multiprocessing): Model, DifferentiableStep and PeriodMap (their
model and options; a new workspace), and the results ConstraintDynamics, Energy, Kinematics,
SimulationLog, Excitation, LqrDesign, RegionOfAttraction(Options), RiccatiSolution, Tvlqr,
ClosedLoopLog, ClosedLoopResult, MonteCarloResult, Fit (with its log), OptimizeResult,
TrackingReference and TrackResult, field for field. The last three carry their problem as its
problem-file JSON with the model inline (no file is read when unpickling); a TrackingReference and
a TrackResult also the trajectory and rate, from which the reference is rebuilt bit for bit.

Interpreter: the module is built for one Python (CMake's Python3_EXECUTABLE, by default Debian's
/usr/bin/python3 with python3-numpy). Another interpreter of the same version that has no NumPy
(pyenv's python3 first on PATH) imports the NumPy the module was compiled against from the
directory armopt/_build.py names, appended to sys.path.
"""
import os as _os
import sys as _sys

try:
    import numpy as _numpy  # noqa: F401
except ImportError:
    # An interpreter of the build's version without a NumPy of its own (pyenv's python3 first on
    # PATH, say) uses the NumPy the module was compiled against, appended after its own paths.
    from . import _build

    if _sys.version_info[:2] == _build.PYTHON_VERSION and _os.path.isdir(_build.NUMPY_PATH) \
            and _build.NUMPY_PATH not in _sys.path:
        _sys.path.append(_build.NUMPY_PATH)
    try:
        import numpy as _numpy  # noqa: F401
    except ImportError as _e:
        raise ImportError(f"armopt needs NumPy, which {_sys.executable} cannot import; armopt was built for "
                          f"{_build.PYTHON_EXECUTABLE} (Debian: python3-numpy)") from _e

from ._armopt import (  # noqa: F401
    ConstraintDynamics,
    ClosedLoopLog,
    ClosedLoopResult,
    DifferentiableStep,
    Energy,
    Excitation,
    Fit,
    IntegrationError,
    Kinematics,
    LqrDesign,
    Model,
    MonteCarloResult,
    OptimizeResult,
    PeriodMap,
    PlantDistribution,
    RegionOfAttraction,
    RegionOfAttractionOptions,
    RiccatiSolution,
    SimulationLog,
    SolverLock,
    TrackResult,
    TrackingReference,
    Tvlqr,
    body_point,
    care_residual,
    constraint_dynamics,
    continuous_algebraic_riccati_equation,
    dare_residual,
    design_excitation,
    design_tvlqr,
    discrete_algebraic_riccati_equation,
    discrete_time_linear_quadratic_regulator,
    energy,
    final_deviations,
    forward_dynamics,
    forward_kinematics,
    identify,
    inverse_dynamics,
    ipopt_lock,
    kinetic_energy,
    linear_quadratic_regulator,
    lqr,
    mass_matrix,
    monte_carlo,
    optimize,
    potential_energy,
    region_of_attraction,
    sample_direction,
    sample_times,
    simulate,
    solve_continuous_lyapunov,
    solve_discrete_lyapunov,
    track,
    track_trajectory,
    tracking_reference,
)

__version__ = "0.1.0"
