"""Typed parameters of the two estimators (config/estimators.yaml).

Each estimator keeps its own *nominal* copy of the vehicle and motor values it uses (its model of the car), under
its own prefix, rather than reading ``vehicle.*`` / ``motor.*``: an estimator never knows the plant exactly, and
keeping the copies separate lets a run study model mismatch by changing one side only. The YAML source of every
copy says which plant key it mirrors.
"""

from __future__ import annotations

from dataclasses import dataclass

from edtsc_common.errors import ParameterError
from edtsc_common.params import ParamGroup, spec


@dataclass(frozen=True)
class TorqueObserverParams(ParamGroup):
    """Reaction-torque observer (eqs 5-15) and slip-ratio estimator (eqs 16-20). Prefix ``torque_observer``."""

    # Disturbance observer, per rear motor (eqs 5, 11-15)
    q_filter_cutoff: float = spec("rad/s", gt=0.0)  # omega_c of the Q-filter, eq. 12
    nominal_inertia: float = spec("kg m^2", gt=0.0)  # J_n = J_m + G^2 J_w, eq. 5 (eq. 3 erratum)
    nominal_torque_constant: float = spec("N m/A", gt=0.0)  # K_tn, eq. 5
    nominal_viscous_friction: float = spec("N m s/rad", ge=0.0)  # K_fn, eq. 5
    nominal_coulomb_friction: float = spec("N m", ge=0.0)  # F_c, eq. 15
    coulomb_speed_band: float = spec("rad/s", gt=0.0)  # |omega_m| below which sign(omega_m) is regularised
    gear_ratio: float = spec("-", gt=0.0)  # G, omega_wheel = G omega_m
    wheel_radius: float = spec("m", gt=0.0)  # r = d/2
    # Longitudinal vehicle model (eq. 16) and its driving resistance F_dr
    vehicle_mass: float = spec("kg", gt=0.0)  # M
    front_wheel_inertia: float = spec("kg m^2", ge=0.0)  # J_w of one free-rolling front wheel
    air_density: float = spec("kg/m^3", ge=0.0)  # rho
    drag_area: float = spec("m^2", ge=0.0)  # C_d A
    rolling_resistance_coefficient: float = spec("-", ge=0.0)  # f_r, F_roll = f_r M g
    gravity: float = spec("m/s^2", gt=0.0)  # g
    resistance_speed_band: float = spec("m/s", gt=0.0)  # tanh(V / band) for sign(V) in the rolling resistance
    track_width: float = spec("m", gt=0.0)  # t, for the per-wheel ground speed V -/+ gamma t / 2
    wheelbase: float = spec("m", gt=0.0)  # L = l_f + l_r, for the front-axle kinematic correction
    # Front-axle speed reference (front_axle.py): geometry and the front tyres' longitudinal slip
    cg_to_front_axle: float = spec("m", gt=0.0)  # l_f: the front axle's lateral velocity v_y + l_f gamma
    front_tyre_lateral_peak_slip_angle: float = spec("rad", gt=0.0, lt=1.5)  # alpha* of the front tyre
    front_tyre_longitudinal_peak_slip: float = spec("-", gt=0.0, lt=1.0)  # kappa*
    front_tyre_longitudinal_shape: float = spec("-", gt=1.0, lt=2.0)  # C_x (one interior peak: 1 < C < 2)
    front_tyre_longitudinal_curvature: float = spec("-", lt=1.0)  # E_x (E < 1)
    steering_delay_steps: int = spec("-", ge=0)  # control steps between the steering command and the wheels
    lateral_input: bool = spec("-")  # use the lateral estimate of the previous step (beta, mu); node subscribes
    # Vehicle-speed fusion toward the free-rolling front wheels
    speed_observer_bandwidth: float = spec("rad/s", gt=0.0)  # omega_v: double pole of the speed/bias observer
    front_mismatch_limit: float = spec("m/s", gt=0.0)  # gate: |r (w_FR - w_FL) - gamma t| above = unreliable
    max_speed: float = spec("m/s", gt=0.0)  # bound of the speed state
    max_acceleration_bias: float = spec("m/s^2", gt=0.0)  # bound of the speed observer's bias state
    front_wheel_dead_band: float = spec("m/s", ge=0.0)  # speed below which the wheel-speed encoders read 0
    slip_speed_floor: float = spec("m/s", gt=0.0)  # denominator floor of eq. 19 near standstill


@dataclass(frozen=True)
class LateralEstimatorParams(ParamGroup):
    """RLS cornering stiffness (eqs 26-33) and adaptive body-slip observer (eqs 34-41). Prefix ``lateral_estimator``."""

    # Nominal vehicle (the bicycle model of eqs 21-23)
    vehicle_mass: float = spec("kg", gt=0.0)  # M
    yaw_inertia: float = spec("kg m^2", gt=0.0)  # I (= I_z)
    cg_to_front_axle: float = spec("m", gt=0.0)  # l_f
    cg_to_rear_axle: float = spec("m", gt=0.0)  # l_r
    track_width: float = spec("m", gt=0.0)  # t, lever arm of the rear drive forces in N_z
    wheel_radius: float = spec("m", gt=0.0)  # r
    torque_constant: float = spec("N m/A", gt=0.0)  # K_t, drive force F = K_t I / (G r)
    gear_ratio: float = spec("-", gt=0.0)  # G
    cg_height: float = spec("m", ge=0.0)  # h, longitudinal load transfer M h a_x / L
    air_density: float = spec("kg/m^3", ge=0.0)  # rho
    downforce_area: float = spec("m^2", ge=0.0)  # C_l A, downforce 1/2 rho C_l A v^2
    drag_area: float = spec("m^2", ge=0.0)  # C_d A: the tyres carry M a_x + drag, which moves the load
    front_downforce_share: float = spec("-", ge=0.0, le=1.0)  # s_f, aero balance
    gravity: float = spec("m/s^2", gt=0.0)  # g
    relaxation_length: float = spec("m", ge=0.0)  # sigma_y: the tyre force lags the slip angle by sigma / v
    steering_delay_steps: int = spec("-", ge=0)  # control steps between the steering command and its effect
    offset_time_constant: float = spec("s", gt=0.0)  # learning time constant of the gyro / a_y offsets
    straight_steering_angle: float = spec("rad", ge=0.0)  # |delta| at most this counts as driving straight
    straight_lateral_acceleration: float = spec("m/s^2", ge=0.0)  # |a_y| at most this counts as driving straight
    straight_yaw_rate: float = spec("rad/s", ge=0.0)  # |gamma - offset| at most this counts as driving straight
    # RLS (eqs 28-33)
    regressor_filter_cutoff: float = spec("rad/s", gt=0.0)  # omega of F(s) in eq. 30
    forgetting_factor: float = spec("-", gt=0.0, le=1.0)  # rho, beyond the paper
    measurement_variance_front: float = spec("N^2", gt=0.0)  # R[0,0], eq. 32 (front axle force)
    measurement_variance_rear: float = spec("N^2", gt=0.0)  # R[1,1]
    initial_stiffness_front: float = spec("N/rad", gt=0.0)  # C_f(0), per tyre
    initial_stiffness_rear: float = spec("N/rad", gt=0.0)  # C_r(0), per tyre
    initial_variance: float = spec("(N/rad)^2", gt=0.0)  # Gamma(0) diagonal
    variance_min: float = spec("(N/rad)^2", gt=0.0)  # lower bound of Gamma's diagonal (never freezes)
    variance_max: float = spec("(N/rad)^2", gt=0.0)  # upper bound (never blows up)
    stiffness_min: float = spec("N/rad", gt=0.0)  # projection bounds of theta, per tyre
    stiffness_max: float = spec("N/rad", gt=0.0)
    excitation_lateral_acceleration: float = spec("m/s^2", ge=0.0)  # gate: |F[a_y]| at least this
    excitation_yaw_acceleration: float = spec("rad/s^2", ge=0.0)  # gate: |F[dgamma/dt]| at least this (transient)
    excitation_slip_angle: float = spec("rad", ge=0.0)  # gate: |F[xi]| / 2 at least this, per axle
    linear_slip_angle: float = spec("rad", gt=0.0)  # gate: |F[Y]| / (2 C) at most this (linear tyre region)
    linear_slip_ratio: float = spec("-", gt=0.0)  # gate: rear |lambda| at most this (combined slip negligible)
    min_speed: float = spec("m/s", gt=0.0)  # v guard: below it no RLS update, kinematic body slip
    # Observer (eqs 34-41): assigned poles of A - K C
    observer_pole_slip: float = spec("1/s", lt=0.0)  # lambda_1 (body slip error)
    observer_pole_yaw_rate: float = spec("1/s", lt=0.0)  # lambda_2 (yaw-rate error)
    # Road-friction EKF with the nominal tyre shape (friction.py; beyond the paper)
    tyre_front_lateral_peak_slip_angle: float = spec("rad", gt=0.0, lt=0.5)  # alpha* of the front MF
    tyre_front_lateral_shape: float = spec("-", gt=1.0, lt=2.0)  # C_y front (one interior peak: 1 < C < 2)
    tyre_front_lateral_curvature: float = spec("-", lt=1.0)  # E_y front (E < 1)
    tyre_rear_lateral_peak_slip_angle: float = spec("rad", gt=0.0, lt=0.5)  # alpha* of the rear MF
    tyre_rear_lateral_shape: float = spec("-", gt=1.0, lt=2.0)  # C_y rear
    tyre_rear_lateral_curvature: float = spec("-", lt=1.0)  # E_y rear
    tyre_longitudinal_peak_slip: float = spec("-", gt=0.0)  # kappa*, normalised combined slip of the rear
    initial_friction: float = spec("-", gt=0.0)  # mu(0)
    friction_initial_variance: float = spec("-", gt=0.0)  # P_mu(0), also the cap of P_mu
    friction_min: float = spec("-", gt=0.0)  # projection bounds of mu
    friction_max: float = spec("-", gt=0.0)
    friction_random_walk: float = spec("1/s^0.5", gt=0.0)  # sqrt(q_mu): how fast mu may change
    body_slip_random_walk: float = spec("rad/s^0.5", gt=0.0)  # sqrt(q_beta) of the model body slip
    slip_angle_uncertainty: float = spec("rad", ge=0.0)  # per-axle slip-angle error beyond beta (in R)
    friction_authority_std: float = spec("-", gt=0.0)  # sqrt(P_mu) at most this: the friction path is trusted
    friction_steady_yaw_acceleration: float = spec("rad/s^2", gt=0.0)  # |F[dgamma/dt]| below: mu written to theta

    def __post_init__(self) -> None:
        if not self.variance_min < self.variance_max:
            raise ParameterError("lateral_estimator.variance_min: must be < variance_max")
        if not self.stiffness_min < self.stiffness_max:
            raise ParameterError("lateral_estimator.stiffness_min: must be < stiffness_max")
        for name in ("initial_stiffness_front", "initial_stiffness_rear"):
            if not self.stiffness_min <= getattr(self, name) <= self.stiffness_max:
                raise ParameterError(f"lateral_estimator.{name}: must lie in [stiffness_min, stiffness_max]")
        if not self.excitation_slip_angle < self.linear_slip_angle:
            raise ParameterError("lateral_estimator.excitation_slip_angle: must be < linear_slip_angle")
        if not self.friction_min < self.friction_max:
            raise ParameterError("lateral_estimator.friction_min: must be < friction_max")
        if not self.friction_min <= self.initial_friction <= self.friction_max:
            raise ParameterError("lateral_estimator.initial_friction: must lie in [friction_min, friction_max]")
