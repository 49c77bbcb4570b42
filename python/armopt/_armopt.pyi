# Type stubs of the compiled module (python/src/*.cpp); docstrings are on the objects themselves.
import os
from typing import Callable, Iterator, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

ArrayLike = Union[npt.ArrayLike, Sequence[float]]
Path = Union[str, os.PathLike]
Vector = npt.NDArray[np.float64]

class IntegrationError(RuntimeError): ...

class Model:
    @staticmethod
    def load(path: Path) -> Model: ...
    @staticmethod
    def from_json(text: Union[str, dict]) -> Model: ...
    @staticmethod
    def default_arm() -> Model: ...
    def to_json(self) -> str: ...
    def to_dict(self) -> dict: ...
    def save(self, path: Path) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def nq(self) -> int: ...
    @property
    def nx(self) -> int: ...
    @property
    def gravity(self) -> float: ...
    @property
    def densities(self) -> Vector: ...
    @property
    def masses(self) -> Vector: ...
    @property
    def friction(self) -> Vector: ...
    def with_parameters(self, densities: Optional[ArrayLike] = None,
                        friction: Optional[Union[float, ArrayLike]] = None) -> Model: ...

class ConstraintDynamics:
    qdd: Vector
    f: Vector
    r: Vector

class Energy:
    kinetic: float
    potential: float
    total: float
    def __iter__(self) -> Iterator[float]: ...
    def __float__(self) -> float: ...

class Kinematics:
    rotations: Vector
    positions: Vector
    joint_positions: Vector
    angular_velocities: Optional[Vector]
    velocities: Optional[Vector]

def forward_dynamics(model: Model, q: ArrayLike, qd: ArrayLike, u: ArrayLike) -> Vector: ...
def constraint_dynamics(model: Model, q: ArrayLike, qd: ArrayLike, u: ArrayLike) -> ConstraintDynamics: ...
def inverse_dynamics(model: Model, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Vector: ...
def mass_matrix(model: Model, q: ArrayLike) -> Vector: ...
def energy(model: Model, q: ArrayLike, qd: ArrayLike) -> Energy: ...
def kinetic_energy(model: Model, q: ArrayLike, qd: ArrayLike) -> float: ...
def potential_energy(model: Model, q: ArrayLike) -> float: ...
def forward_kinematics(model: Model, q: ArrayLike, qd: Optional[ArrayLike] = None) -> Kinematics: ...
def body_point(model: Model, q: ArrayLike, link: int, point: ArrayLike) -> Vector: ...

class DifferentiableStep:
    def __init__(self, model: Model, method: str = "jet", path: str = "reduced",
                 friction_per_joint: bool = False) -> None: ...
    model: Model
    method: str
    nq: int
    nx: int
    nu: int
    np: int
    parameters: Vector
    def nominal_parameters(self) -> Vector: ...
    def f(self, x: ArrayLike, u: ArrayLike) -> Vector: ...
    def jacobian(self, x: ArrayLike, u: ArrayLike) -> tuple[Vector, Vector, Vector]: ...
    def parameter_jacobian(self, x: ArrayLike, u: ArrayLike) -> tuple[Vector, Vector]: ...
    def step(self, x: ArrayLike, u: ArrayLike, h: float) -> Vector: ...
    def step_jacobian(self, x: ArrayLike, u: ArrayLike, h: float, parameters: bool = False) -> tuple: ...

class SimulationLog:
    t: Vector
    q: Vector
    qd: Vector
    u: Vector
    samples: int
    joints: int
    steps: int
    def __len__(self) -> int: ...
    def to_csv(self, path: Path) -> None: ...

def simulate(model: Model, x0: ArrayLike, duration: float, rate: float,
             inputs: Union[None, Path, ArrayLike, tuple, Callable[[float, Vector], ArrayLike], object] = None,
             rtol: float = 1e-10, noise_q: float = 0.0, noise_qd: float = 0.0, seed: int = 0,
             integrator: str = "dopri5") -> SimulationLog: ...
def sample_times(duration: float, rate: float) -> Vector: ...

class OptimizeResult:
    success: bool
    status: str
    cost: float
    iterations: int
    local_error: float
    tolerance_met: bool
    solve_seconds: float
    duration: float
    t: Vector
    q: Vector
    qd: Vector
    u: Vector
    node: list[int]
    summary: dict
    warnings: list[str]
    def report(self) -> str: ...
    def to_csv(self, path: Path, duals: bool = True) -> None: ...
    def write_summary(self, path: Path) -> None: ...
    # pickles field for field (the problem with its model inline)

class SolverLock:
    """armopt.ipopt_lock: taken by optimize and MPC runs (Ipopt with sequential MUMPS is not thread-safe)."""
    waiting: int  # threads blocked waiting for it
    def acquire(self, blocking: bool = True) -> bool: ...
    def release(self) -> None: ...
    def locked(self) -> bool: ...
    def __enter__(self) -> "SolverLock": ...
    def __exit__(self, *args: object) -> None: ...

ipopt_lock: SolverLock

def optimize(problem: Union[Path, str, dict], starts: int = 1, seed: int = 0, threads: int = 1,
             ipopt: Optional[dict] = None, guess: Optional[Path] = None, max_refinements: int = 8,
             print_level: int = 0) -> OptimizeResult: ...

class Fit:
    parameters: list[str]
    estimate: Vector
    std: Vector
    covariance: Vector
    correlation: Vector
    densities: Vector
    density_std: Vector
    friction: Vector
    friction_std: Vector
    initial_state: Vector
    initial_state_std: Vector
    warnings: list[str]
    rms_residual: float
    sigma_q: float
    sigma_qd: float
    iterations: int
    converged: bool
    solve_seconds: float
    model: Model
    json: dict
    def report(self) -> str: ...
    def to_json(self, path: Path) -> None: ...

def identify(model: Model, log: Union[Path, SimulationLog, dict, object],
             fit: Union[str, Sequence[str]] = "friction,densities", loss: str = "squared",
             sigma_q: Optional[float] = None, sigma_qd: Optional[float] = None, columns: Optional[str] = None,
             velocities: bool = True, threads: int = 1) -> Fit: ...

class Excitation:
    t: Vector
    u: Vector
    baseline_u: Vector
    parameters: list[str]
    predicted_std: Vector
    baseline_std: Vector
    model_value: Vector
    log_det: float
    baseline_log_det: float
    max_velocity_ratio: float
    feasible: bool
    evaluations: int
    solve_seconds: float
    def to_csv(self, path: Path) -> None: ...

def design_excitation(model: Model, duration: float = 10.0, rate: float = 100.0,
                      bounds_u: Union[None, float, ArrayLike] = None, bounds_qd: Union[None, float, ArrayLike] = None,
                      x0: Optional[ArrayLike] = None, harmonics: int = 3, base_frequency: float = 0.0,
                      starts: int = 4, max_evaluations: int = 250, max_seconds: float = 0.0, criterion: str = "d",
                      sigma_q: float = 1e-3, sigma_qd: float = 0.0, fit: Union[str, Sequence[str]] = "friction,densities",
                      seed: int = 0) -> Excitation: ...

def linear_quadratic_regulator(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike) -> tuple[Vector, Vector]: ...
def discrete_time_linear_quadratic_regulator(A: ArrayLike, B: ArrayLike, Q: ArrayLike,
                                             R: ArrayLike) -> tuple[Vector, Vector]: ...

class LqrDesign:
    K: Vector
    S: Vector
    A: Vector
    B: Vector
    A_d: Vector
    B_d: Vector
    x: Vector
    u: Vector
    Q: Vector
    R: Vector
    dt: Optional[float]
    closed_loop_eigenvalues: npt.NDArray[np.complex128]
    riccati_residual: float
    json: dict
    region_of_attraction: Optional[dict]
    def report(self) -> str: ...
    def control(self, x: ArrayLike) -> Vector: ...

def lqr(model: Model, x: ArrayLike, q: Union[None, float, ArrayLike] = None, r: Union[None, float, ArrayLike] = None,
        u: Optional[ArrayLike] = None, dt: Optional[float] = None, bounds_u: Union[None, float, ArrayLike] = None,
        roa: int = 0, seed: int = 1, threads: int = 0) -> LqrDesign: ...

class TrackingReference:
    rate: float
    period: float
    duration: float
    ticks: int
    x_ref: Vector
    u_ff: Vector
    final_state: Vector
    hold_torque: Vector
    def control(self, t: float) -> Vector: ...
    # pickles: its problem (model inline), trajectory and rate; rebuilt bit for bit

def tracking_reference(plan: Union[OptimizeResult, Path], trajectory: Optional[Path] = None,
                       rate: float = 100.0) -> TrackingReference: ...

class Tvlqr:
    period: float
    t: Vector
    x_ref: Vector
    u_ff: Vector
    K: Vector
    S: Vector
    A: Vector
    B: Vector
    hold_defect: Vector
    Q: Vector
    R: Vector
    Qf: Vector
    hold_K: Vector
    design_seconds: float
    json: dict
    def to_csv(self, path: Path) -> None: ...
    def to_json(self, path: Path) -> None: ...

def design_tvlqr(reference: TrackingReference, Q: Optional[ArrayLike] = None, R: Optional[ArrayLike] = None,
                 Qf: Optional[ArrayLike] = None) -> Tvlqr: ...

class ClosedLoopLog:
    t: Vector
    q: Vector
    qd: Vector
    u: Vector
    q_ref: Vector
    qd_ref: Vector
    u_ff: Vector
    q_meas: Vector
    qd_meas: Vector
    def to_csv(self, path: Path) -> None: ...

class ClosedLoopResult:
    controller: str
    log: ClosedLoopLog
    trajectory_end_error: float
    final_error: float
    final_error_qd: float
    max_tracking_error: float
    saturated_fraction: float
    effort: float
    success: bool
    peak_joint_force: Vector
    peak_joint_torque: Vector
    seconds: float
    summary: dict
    def to_csv(self, path: Path) -> None: ...
    def write_summary(self, path: Path) -> None: ...

Controller = Union[str, Tvlqr, Callable[[float, Vector], ArrayLike]]

def track(plant: Model, reference: TrackingReference, controller: Controller = "tvlqr",
          Q: Optional[ArrayLike] = None, R: Optional[ArrayLike] = None, kp: Optional[ArrayLike] = None,
          kd: Optional[ArrayLike] = None, hold: float = 1.0, sigma_q: float = 0.0, sigma_qd: float = 0.0,
          seed: int = 0, delay: int = 0, success_tolerance: float = 0.02,
          initial_state: Optional[ArrayLike] = None) -> ClosedLoopResult: ...

class PlantDistribution:
    @staticmethod
    def from_spread(model: Model, density: float = 0.05, friction: float = 0.2) -> PlantDistribution: ...
    @staticmethod
    def from_fit(model: Model, fit: Union[Fit, dict, Path]) -> PlantDistribution: ...
    names: list[str]
    mean: Vector
    covariance: Vector
    notes: list[str]
    def plant(self, p: ArrayLike) -> Model: ...

class MonteCarloResult:
    names: list[str]
    successes: int
    success_rate: float
    worst: int
    seconds: float
    parameters: Vector
    final_error: Vector
    success: list[bool]
    json: dict

def monte_carlo(distribution: PlantDistribution, reference: TrackingReference, controller: Controller = "tvlqr",
                plants: int = 100, seed: int = 0, threads: int = 0, Q: Optional[ArrayLike] = None,
                R: Optional[ArrayLike] = None, kp: Optional[ArrayLike] = None, kd: Optional[ArrayLike] = None,
                hold: float = 1.0, sigma_q: float = 0.0, sigma_qd: float = 0.0, delay: int = 0,
                success_tolerance: float = 0.02) -> MonteCarloResult: ...

Diagonal = Union[None, float, ArrayLike]

class TrackResult:
    controller: str
    success: bool
    nominal: ClosedLoopResult
    gains: Optional[Tvlqr]
    monte_carlo: Optional[MonteCarloResult]
    reference: TrackingReference
    plant_source: str
    parameter_names: list[str]
    nominal_parameters: Vector
    design_seconds: float
    mpc: Optional[dict]  # the summary's "mpc" object; None unless controller="mpc"
    summary: dict
    def report(self) -> str: ...
    def to_csv(self, path: Path) -> None: ...
    def write_summary(self, path: Path) -> None: ...
    def write_gains(self, path: Path) -> None: ...
    # pickles field for field (the reference rebuilt from the problem, trajectory and rate)

def track_trajectory(plan: Union[OptimizeResult, Path, str, dict],
                     trajectory: Union[None, Path, OptimizeResult] = None, plant: Union[None, Model, Path] = None,
                     controller: str = "tvlqr", rate: float = 100.0, hold: float = 1.0, q: Diagonal = None,
                     r: Diagonal = None, qf: Diagonal = None, kp: Diagonal = None, kd: Diagonal = None,
                     sigma_q: float = 0.0, sigma_qd: float = 0.0, delay: int = 0, seed: int = 0, sense: str = "x",
                     monte_carlo: int = 0, spread: Union[None, str, dict] = None, from_fit: Optional[Path] = None,
                     success_tolerance: float = 0.02, threads: int = 0, kalman_sigma_q: Optional[float] = None,
                     kalman_sigma_u: Optional[float] = None, mpc_rate: Optional[float] = None,
                     horizon: Optional[float] = None, mpc_budget: Optional[str] = None,
                     mpc_iterations: Optional[int] = None) -> TrackResult: ...

class RiccatiSolution:
    S: Vector
    relative_residual: float
    iterations: int

def continuous_algebraic_riccati_equation(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike,
                                          method: str = "sign-function", refinement_steps: int = 2,
                                          rank_tolerance: float = 1e-8, symmetry_tolerance: float = 1e-10,
                                          convergence_tolerance: float = 1e-13, max_iterations: int = 200,
                                          initial_gain: Optional[ArrayLike] = None) -> RiccatiSolution: ...
def discrete_algebraic_riccati_equation(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike,
                                        method: str = "doubling", rank_tolerance: float = 1e-8,
                                        symmetry_tolerance: float = 1e-10, convergence_tolerance: float = 1e-13,
                                        max_iterations: int = 200, initial_gain: Optional[ArrayLike] = None,
                                        max_initial_steps: int = 10000) -> RiccatiSolution: ...
def care_residual(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, S: ArrayLike) -> float: ...
def dare_residual(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, S: ArrayLike) -> float: ...
def solve_continuous_lyapunov(A: ArrayLike, C: ArrayLike) -> Vector: ...
def solve_discrete_lyapunov(A: ArrayLike, C: ArrayLike) -> Vector: ...

class PeriodMap:
    def __init__(self, model: Model, method: str = "extrapolation", rtol: float = 1e-11, atol: float = 1e-13,
                 max_steps: int = 1000000) -> None: ...
    model: Model
    nx: int
    nu: int
    stats: dict
    def map(self, x: ArrayLike, u: ArrayLike, h: float) -> Vector: ...
    def jacobians(self, x: ArrayLike, u: ArrayLike, h: float) -> tuple[Vector, Vector, Vector]: ...

class RegionOfAttractionOptions:
    def __init__(self) -> None: ...
    samples: int
    success_fraction: float
    horizon: float
    convergence_tolerance: float
    max_radius: float
    radius_tolerance: float
    seed: int
    threads: int
    rtol: float
    atol: float
    max_steps: int

class RegionOfAttraction:
    radius: float
    fraction: float
    failed_radius: float
    failed_fraction: float
    reached_max_radius: bool
    trials: list[tuple[float, int, float]]
    simulations: int
    evaluations: int

def region_of_attraction(model: Model, design: LqrDesign, bounds_u: Union[None, float, ArrayLike] = None,
                         options: Optional[RegionOfAttractionOptions] = None, **fields) -> RegionOfAttraction: ...
def final_deviations(model: Model, design: LqrDesign, radius: float, bounds_u: Union[None, float, ArrayLike] = None,
                     options: Optional[RegionOfAttractionOptions] = None, **fields) -> Vector: ...
def sample_direction(seed: int, index: int, nq: int) -> Vector: ...
