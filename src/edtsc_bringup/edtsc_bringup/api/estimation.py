"""Running the estimator cores over synchronised recorded steps, offline, and what each step tells about them.

Besides the estimates, every step records the signals the consistency metrics need (a real car's bag has no
ground truth): the speed residual and the longitudinal force balance of the torque observer, the observer
innovations of the lateral estimator. They are read from the cores after each step, never fed back, so the
estimates are exactly those of the nodes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from edtsc_bringup.api.bagdata import SyncedStep
from edtsc_bringup.api.topic_map import EstimatorIO
from edtsc_estimators.factory import make_lateral_estimator, make_torque_observer
from edtsc_estimators.slip_estimator import resistance_from_coefficients

NAN = math.nan


@dataclass
class EstimatorRun:
    """One estimator over a bag: per computed step its stamp, log time, estimate and consistency signals."""

    io: EstimatorIO
    stamps: np.ndarray  # [ns] int64, strictly increasing
    log_ns: list[int]
    estimates: list[Any]
    signals: dict[str, np.ndarray]  # consistency signals, one value per step (NaN where undefined)


def build_core(io: EstimatorIO, values: Mapping[str, Any]) -> Any:
    """The core of ``io`` from a flat parameter mapping (raises the one-line ParameterError of a bad value)."""
    if io.name == "traction":
        return make_torque_observer(values)
    return make_lateral_estimator(values)


def run_estimator(io: EstimatorIO, steps: Sequence[SyncedStep], values: Mapping[str, Any], *,
                  previous: Mapping[str, Sequence[Any]] | None = None) -> EstimatorRun:
    """``previous``: per previous-step input NAME of ``io``, one value per step (None where there is none;
    bagdata.previous_step_values); a NAME not given is None on every step."""
    core = build_core(io, values)
    if io.name == "traction":
        lateral = (previous or {}).get("lateral") or [None] * len(steps)
        estimates, signals = _run_traction(core, steps, lateral)
    else:
        estimates, signals = _run_lateral(core, steps)
    return EstimatorRun(io=io, stamps=np.fromiter((s.stamp for s in steps), dtype=np.int64, count=len(steps)),
                        log_ns=[s.log_ns for s in steps], estimates=estimates, signals=signals)


def _run_traction(core: Any, steps: Sequence[SyncedStep], lateral: Sequence[Any]
                  ) -> tuple[list[Any], dict[str, np.ndarray]]:
    """TorqueObserver.step(feedback, wheels, imu, driver, lateral of the previous step) per step, plus:

    - ``speed_innovation`` [m/s]: V_front - V^-, the speed observer's a-priori innovation (the front axle's v_x,
      front_axle.py, against the model's prediction before the correction), on the steps where the
      observer corrects toward the front wheels. The core keeps only the posterior V^ = V^- + k1 (V_front - V^-),
      so V_front - V^- = (V_front - V^) / (1 - k1). A-priori, not posterior: the posterior residual shrinks with
      the observer gain whatever the model, while the one-step prediction error is what a well-tuned observer
      minimises (the prediction-error criterion of system identification).
    - ``force_balance_residual`` [m/s^2]: (F^_RL + F^_RR - F_dr(V^)) / M_eq - a_x: the estimated drive forces
      against the accelerometer, through the observer's own longitudinal model (eq. 16, its F_dr and M_eq).
    """
    p = core.params
    step = core.step
    aero = 0.5 * p.air_density * p.drag_area
    rolling = p.rolling_resistance_coefficient * p.vehicle_mass * p.gravity
    inv_mass = 1.0 / (p.vehicle_mass + 2.0 * p.front_wheel_inertia / p.wheel_radius**2)
    n = len(steps)
    speed_innovation = np.full(n, NAN)
    force_residual = np.full(n, NAN)
    estimates = []
    for i, (s, previous_lateral) in enumerate(zip(steps, lateral, strict=True)):
        feedback, wheels, imu, driver = s.inputs
        if s.dt is not None:  # --sync latest: the stamps' period, as the node's core gets it (core_node.py)
            core.set_dt(s.dt)
        estimate = step(feedback, wheels, imu, driver, previous_lateral)
        estimates.append(estimate)
        if not estimate.valid:
            continue
        speed = estimate.vehicle_speed
        front = core.front_speed  # NaN unless the observer corrected toward the front wheels in this step
        if front == front:
            speed_innovation[i] = (front - speed) / (1.0 - core.speed_observer.gains[0])  # k1 of this step's dt
        resistance = resistance_from_coefficients(speed, aero=aero, rolling=rolling,
                                                  speed_band=p.resistance_speed_band)
        force = estimate.drive_force_left + estimate.drive_force_right
        force_residual[i] = (force - resistance) * inv_mass - imu.ax
    return estimates, {"speed_innovation": speed_innovation, "force_balance_residual": force_residual}


def _run_lateral(core: Any, steps: Sequence[SyncedStep]) -> tuple[list[Any], dict[str, np.ndarray]]:
    """LateralEstimator.step(imu, driver, wheels, feedback) per step, plus:

    - the observer's innovations y - y^ (``innovation_yaw_rate`` [rad/s], ``innovation_lateral_acceleration``
      [m/s^2]) on the steps where the observer ran (speed >= min_speed): BodySlipObserver's public ``innovation``,
      against the offset-compensated measurements it used. y^ (eq. 35, its a_y through the tyres' relaxation lag)
      is built from the previous step's posterior, so these shrink as the observer poles get faster, whatever the
      model: reported, not scored; tests/bringup/test_replay.py checks them against an independent evaluation;
    - ``model_error_yaw_rate`` [rad/s], ``model_error_lateral_acceleration`` [m/s^2]: measured minus the output of
      the estimated bicycle model simulated over the run without any measurement feedback
      (:func:`simulate_bicycle`), the output-error criterion: it is small only when the estimated stiffnesses
      explain how the car answered the steering.
    """
    p = core.params
    min_speed = p.min_speed
    observer = core.observer
    step = core.step
    n = len(steps)
    innovation_gamma = np.full(n, NAN)
    innovation_ay = np.full(n, NAN)
    columns = np.full((n, 7), NAN)  # applied delta, v, N_z, gamma_c, a_y,c, C_f, C_r (NaN: observer not running)
    estimates = []
    configured_dt = core.dt
    for i, s in enumerate(steps):
        imu, driver, wheels, feedback = s.inputs
        if s.dt is not None:  # --sync latest: the stamps' period, as the node's core gets it (core_node.py)
            core.set_dt(s.dt)
        estimate = step(imu, driver, wheels, feedback)
        estimates.append(estimate)
        if not estimate.valid:
            continue
        if core.speed >= min_speed:
            innovation_gamma[i], innovation_ay[i] = observer.innovation
            gamma = imu.yaw_rate - core.yaw_rate_offset
            ay = imu.ay - core.lateral_acceleration_offset
            # the road-wheel angle behind this step's measurements (the command steering_delay_steps earlier)
            columns[i] = (core.applied_steering, core.speed, core.yaw_moment, gamma, ay,
                          estimate.cornering_stiffness_front, estimate.cornering_stiffness_rear)
    model_gamma, model_ay = simulate_bicycle(columns, params=p, dt=configured_dt)
    return estimates, {
        "innovation_yaw_rate": innovation_gamma, "innovation_lateral_acceleration": innovation_ay,
        "model_error_yaw_rate": columns[:, 3] - model_gamma,
        "model_error_lateral_acceleration": columns[:, 4] - model_ay,
    }


def simulate_bicycle(columns: np.ndarray, *, params: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The linear bicycle model (edtsc_estimators.lateral.bicycle_matrices) driven by the applied steering and
    N_z, with the estimated stiffnesses of each step and the measured speed, open loop: (gamma, a_y) per step.

    ``columns``: (n, 7) rows of applied delta [rad], v [m/s], N_z [N m], measured gamma, a_y (unused here),
    C_f, C_r [N/rad]; a NaN row (observer not running, low speed or invalid input) restarts the model at the
    steady state of the next running step. Trapezoidal (Tustin) integration: A-stable, so the fast yaw mode at
    low speed (up to 300 1/s at 3 m/s, 1.5 per 5 ms step) stays stable and accurate.
    """
    from edtsc_estimators.lateral import bicycle_matrices

    n = columns.shape[0]
    out_gamma = np.full(n, NAN)
    out_ay = np.full(n, NAN)
    p = params
    beta = gamma = 0.0
    running = False
    half = 0.5 * dt
    previous_rate = (0.0, 0.0)
    for i in range(n):
        delta, v, nz, _, _, c_f, c_r = columns[i]
        if not math.isfinite(v):
            running = False
            continue
        a, b, _, _ = bicycle_matrices(front=c_f, rear=c_r, speed=v, mass=p.vehicle_mass, yaw_inertia=p.yaw_inertia,
                                      lf=p.cg_to_front_axle, lr=p.cg_to_rear_axle)
        (a11, a12), (a21, a22) = a
        b11, b21, b22 = b[0][0], b[1][0], b[1][1]
        u1 = b11 * delta
        u2 = b21 * delta + b22 * nz
        if not running:  # steady state: A x = -B u
            det = a11 * a22 - a12 * a21
            beta = (-u1 * a22 + a12 * u2) / det
            gamma = (-a11 * u2 + a21 * u1) / det
            running = True
        else:
            # x_k = x_{k-1} + dt/2 (f_{k-1} + A_k x_k + B_k u_k), solved for x_k (2 x 2)
            r1 = beta + half * (previous_rate[0] + u1)
            r2 = gamma + half * (previous_rate[1] + u2)
            m11, m12, m21, m22 = 1.0 - half * a11, -half * a12, -half * a21, 1.0 - half * a22
            det = m11 * m22 - m12 * m21
            beta = (m22 * r1 - m12 * r2) / det
            gamma = (m11 * r2 - m21 * r1) / det
        rate_beta = a11 * beta + a12 * gamma + u1
        previous_rate = (rate_beta, a21 * beta + a22 * gamma + u2)
        out_gamma[i] = gamma
        out_ay[i] = v * (rate_beta + gamma)  # a_y = v (dbeta/dt + gamma), eq. 21
    return out_gamma, out_ay
