"""Typed parameters of the control cores (config/control.yaml, plus the vehicle.* and motor.* keys they read).

One :class:`~edtsc_common.params.ParamGroup` per controller, each under its own prefix:

- ``yaw_controller``: :class:`YawControllerParams`, reference yaw model (eqs 24-25) and yaw PI (eq. 23);
- ``slip_controller``: :class:`SlipControllerParams`, per-wheel slip-ratio PID (paper Fig. 4, label DTC);
- ``integrator``: :class:`IntegratorParams`, differential action (eqs 42-44) and the volts-per-ampere model;
- ``fis``: :class:`FisParams`, the Mamdani FIS (Table II);
- ``gate``: :class:`GateParams`, the command gate, the integrator's last stage (issue 15).

Geometry and motor constants are not copied: :class:`VehicleGeometry` and :class:`MotorConstants` read only the
fields the controllers need straight from the existing ``vehicle.*`` and ``motor.*`` keys, so the controllers
always agree with the plant on the car they control. :class:`ControlParams` bundles all seven; every control core
takes it (``YawController(ControlParams.from_values(config))``).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from edtsc_common.config import Config, Entry, default_config_dir, read_yaml_tree
from edtsc_common.errors import ParameterError
from edtsc_common.params import ParamGroup, spec
from edtsc_common.vehicle import STANDARD_GRAVITY, VehicleGeometry

GRAVITY = STANDARD_GRAVITY  # [m/s^2] for the friction bound mu g / v


@dataclass(frozen=True)
class MotorConstants(ParamGroup):
    """The rear-motor values the controllers need (prefix ``motor``, paper Table III-b and config/motor.yaml)."""

    torque_constant: float = spec("N m/A", gt=0.0)  # K_t
    resistance: float = spec("ohm", gt=0.0)  # R
    gear_ratio: float = spec("-", gt=0.0)  # G, omega_wheel = G omega_m
    supply_voltage: float = spec("V", gt=0.0)  # |V_cmd| limit
    back_emf_constant: float = spec("V s/rad", gt=0.0)  # K_E per electrical rad/s (Table III)
    pole_pairs: int = spec("-", ge=1)
    max_current: float = spec("A", gt=0.0)  # I_max, the inverter's phase-current limit (the gate's window)

    @property
    def back_emf_mechanical(self) -> float:
        """K_b [V s/rad] of eq. 2 per mechanical rad/s: pole_pairs x K_E (the reading of config/motor.yaml)."""
        return self.pole_pairs * self.back_emf_constant


@dataclass(frozen=True)
class YawControllerParams(ParamGroup):
    """Reference yaw model (eqs 24-25) and the yaw-rate PI with N_t compensation (eqs 22-23)."""

    proportional_gain: float = spec("N m s/rad", ge=0.0)  # K_p on gamma_err
    integral_gain: float = spec("N m/rad", ge=0.0)  # K_i on the integral of gamma_err
    max_yaw_moment: float = spec("N m", gt=0.0)  # |N_z| limit, also the anti-windup bound
    lateral_moment_compensation: float = spec("-", ge=0.0, le=1.0)  # weight of the eq. 23 N_t feedforward
    friction_coefficient: float = spec("-", gt=0.0)  # mu of the bound |gamma_des| <= mu g / v
    min_speed: float = spec("m/s", gt=0.0)  # below it N_z = 0 and the integrator is reset
    critical_speed_min: float = spec("m/s", gt=0.0)  # K >= -L / v_crit^2 (bounds an oversteer estimate)
    cornering_stiffness_min: float = spec("N/rad", gt=0.0)  # accepted range of the estimates, per tyre
    cornering_stiffness_max: float = spec("N/rad", gt=0.0)
    nominal_cornering_stiffness_front: float = spec("N/rad", gt=0.0)  # used until a valid estimate arrives
    nominal_cornering_stiffness_rear: float = spec("N/rad", gt=0.0)
    # v of eqs 23-24: the torque observer's estimate or the front wheels' kinematics (yaw_controller.py, step 1)
    speed_source: str = spec("-", choices=("traction_estimate", "front_wheels"))
    # gamma of eqs 23 and 45: the IMU reading, or minus the lateral estimator's learnt gyro offset (yaw_controller.py)
    yaw_rate_source: str = spec("-", choices=("offset_compensated", "imu", "observer_blend"))
    # observer_blend: w = w_0 clamp((a_end - |a_y|) / (a_end - a_start), 0, 1) of the body-slip observer's gamma^
    observer_blend_weight: float = spec("-", ge=0.0, le=1.0)  # w_0, the observer's share in the linear range
    observer_blend_lateral_acceleration_start: float = spec("m/s^2", ge=0.0)  # |a_y| where w starts to fall
    observer_blend_lateral_acceleration_end: float = spec("m/s^2", gt=0.0)  # |a_y| from which w = 0 (the gyro)

    def validate(self, prefix: str) -> None:
        if not self.cornering_stiffness_min < self.cornering_stiffness_max:
            raise ParameterError(f"{prefix}.cornering_stiffness_max: must be > cornering_stiffness_min")
        for name in ("nominal_cornering_stiffness_front", "nominal_cornering_stiffness_rear"):
            value = getattr(self, name)
            if not self.cornering_stiffness_min <= value <= self.cornering_stiffness_max:
                raise ParameterError(f"{prefix}.{name}: must lie within the accepted cornering-stiffness range")
        if not self.observer_blend_lateral_acceleration_start < self.observer_blend_lateral_acceleration_end:
            raise ParameterError(f"{prefix}.observer_blend_lateral_acceleration_end: must be > "
                                 "observer_blend_lateral_acceleration_start")


@dataclass(frozen=True)
class SlipControllerParams(ParamGroup):
    """Per-rear-wheel PID on the slip-ratio error, acting on the motor voltage (paper Fig. 4, label DTC)."""

    slip_ratio_reference: float = spec("-", gt=0.0, lt=1.0)  # lambda_ref
    proportional_gain: float = spec("V", ge=0.0)  # K_p [V per unit slip]
    integral_gain: float = spec("V/s", ge=0.0)  # K_i
    derivative_gain: float = spec("V s", ge=0.0)  # K_d
    derivative_filter_time_constant: float = spec("s", gt=0.0)  # tau_d of the first-order derivative filter
    max_voltage_correction: float = spec("V", gt=0.0)  # corrections lie in [-max, 0]
    throttle_threshold: float = spec("-", ge=0.0, lt=1.0)  # traction detected when throttle > this
    min_speed: float = spec("m/s", ge=0.0)  # inactive below this vehicle speed (slip ratio ill-conditioned)


@dataclass(frozen=True)
class IntegratorParams(ParamGroup):
    """The voltage integrator: differential action (eqs 42-44) and how the modes combine the controllers."""

    max_steering_angle: float = spec("rad", gt=0.0, lt=1.5)  # |delta| clip of the differential action
    longitudinal_slip_stiffness: float = spec("N", gt=0.0)  # C_x = dF_x / dlambda of a driven tyre, small slip


# SignedSets and SlipSets look alike but are two groups: their config keys name the sets (nl..pl on [-1, 1] for the
# yaw-rate error, vs..vl on [0, 1] for the slip), as Table II labels them.
@dataclass(frozen=True)
class GateParams(ParamGroup):
    """The command gate, the integrator's last stage (edtsc_control.command_gate; config/control.yaml ``gate``)."""

    max_voltage_step: float = spec("V", gt=0.0)  # per-step slew limit of each motor command
    correction_current_speeds: tuple[float, ...] = spec("m/s", ge=0.0)  # schedule breakpoints, increasing
    correction_current_limits: tuple[float, ...] = spec("A", ge=0.0)  # I_corr at each breakpoint

    def validate(self, prefix: str) -> None:
        speeds, limits = self.correction_current_speeds, self.correction_current_limits
        if not speeds:
            raise ParameterError(f"{prefix}.correction_current_speeds: needs at least one breakpoint")
        if len(limits) != len(speeds):
            raise ParameterError(f"{prefix}.correction_current_limits: needs one value per speed breakpoint "
                                 f"({len(speeds)}), got {len(limits)}")
        if any(b <= a for a, b in itertools.pairwise(speeds)):
            raise ParameterError(f"{prefix}.correction_current_speeds: must increase, got {list(speeds)!r}")


@dataclass(frozen=True)
class SignedSets(ParamGroup):
    """Five triangular sets (a, b, c) [-] on a normalised signed universe [-1, 1]: NL NS Z PS PL."""

    nl: tuple[float, ...] = spec("-", length=3)
    ns: tuple[float, ...] = spec("-", length=3)
    z: tuple[float, ...] = spec("-", length=3)
    ps: tuple[float, ...] = spec("-", length=3)
    pl: tuple[float, ...] = spec("-", length=3)


@dataclass(frozen=True)
class SlipSets(ParamGroup):
    """Five triangular sets (a, b, c) [-] on the normalised slip universe [0, 1]: VS S M L VL."""

    vs: tuple[float, ...] = spec("-", length=3)
    s: tuple[float, ...] = spec("-", length=3)
    m: tuple[float, ...] = spec("-", length=3)
    l: tuple[float, ...] = spec("-", length=3)
    vl: tuple[float, ...] = spec("-", length=3)


def _triangles(sets: ParamGroup) -> tuple[tuple[float, float, float], ...]:
    return tuple(tuple(getattr(sets, f.name)) for f in fields(sets))  # type: ignore[arg-type, misc]


def _validate_sets(sets: ParamGroup, prefix: str, universe: tuple[float, float]) -> None:
    previous_peak = -float("inf")
    for f in fields(sets):  # type: ignore[arg-type]
        a, b, c = getattr(sets, f.name)
        key = f"{prefix}.{f.name}"
        if not a < b < c:
            raise ParameterError(f"{key}: a triangle needs a < b < c, got {(a, b, c)!r}")
        if not universe[0] <= b <= universe[1]:
            raise ParameterError(f"{key}: peak {b!r} lies outside the universe {universe!r}")
        if not b > previous_peak:
            raise ParameterError(f"{key}: peaks must increase from set to set")
        previous_peak = b


@dataclass(frozen=True)
class FisParams(ParamGroup):
    """The Mamdani FIS integrator (paper section IV-E, Table II)."""

    gain: float = spec("-", ge=0.0)  # k: Delta V = k V_corr R I_fs
    traction_gain: float = spec("-", ge=0.0)  # k_tr: gain of the common (traction) part of the two factors
    full_scale_current: float = spec("A", gt=0.0)  # I_fs: current of one unit of V_corr at k = 1
    yaw_rate_error_range: float = spec("rad/s", gt=0.0)  # gamma_err that normalises to 1
    slip_ratio_range: float = spec("-", gt=0.0, le=1.0)  # lambda that normalises to 1
    min_speed: float = spec("m/s", ge=0.0)  # below it the FIS sees zero inputs (no correction)
    output_points: int = spec("-", ge=3)  # points of the discretised V_corr universe [-1, 1]
    ambiguous_n_reading: str = spec("-", choices=("NS", "NL"))  # reading of Table II's "N" cells
    # extensions of the paper's FIS inputs and outputs (issue 12; 0 gives the paper's FIS, integrator.py)
    yaw_integral_gain: float = spec("1/s", ge=0.0)  # k_I: yaw input e + k_I int(e) dt (PI-shaped)
    reference_feedforward_time: float = spec("s", ge=0.0)  # T_ff: yaw input minus T_ff dgamma_des/dt
    reference_feedforward_speed_exponent: float = spec("-", ge=-2.0, le=4.0)  # q: T_ff (v_s / v)^q
    yaw_integral_leak_time: float = spec("s", ge=0.0)  # tau_S: S decays as exp(-t / tau_S); 0 = a pure integral
    yaw_integral_reference_share: float = spec("-", ge=0.0, le=1.0)  # w: k_I ((1 - w) S + w rho gamma_des)
    yaw_integral_reference_floor: float = spec("rad/s", gt=0.0)  # eps of rho' = e gamma_des / (gamma_des^2 + eps^2)
    reference_rate_filter_time_constant: float = spec("s", gt=0.0)  # tau of the dgamma_des/dt filter
    yaw_error_filter_time_constant: float = spec("s", ge=0.0)  # tau_e of the low-pass on gamma_err (0: none)
    slip_pid_weight: float = spec("-", ge=0.0, le=1.0)  # w_s: share of the slip PIDs' volts added under the FIS
    schedule_reference_speed: float = spec("m/s", gt=0.0)  # v_s: speed at which the yaw input scale is 1
    schedule_speed_exponent: float = spec("-", ge=-2.0, le=2.0)  # p: yaw input x (v_s / max(|v|, v_min))^p
    yaw_rate_error: SignedSets = None  # type: ignore[assignment]
    slip_ratio: SlipSets = None  # type: ignore[assignment]
    correction: SignedSets = None  # type: ignore[assignment]

    @classmethod
    def from_values(cls, values: Mapping[str, Any], *, prefix: str) -> FisParams:  # type: ignore[override]
        params = super().from_values(values, prefix=prefix)
        params.validate(prefix)
        return params

    def validate(self, prefix: str) -> None:
        _validate_sets(self.yaw_rate_error, f"{prefix}.yaw_rate_error", (-1.0, 1.0))
        _validate_sets(self.slip_ratio, f"{prefix}.slip_ratio", (0.0, 1.0))
        _validate_sets(self.correction, f"{prefix}.correction", (-1.0, 1.0))

    @property
    def yaw_rate_error_triangles(self) -> tuple[tuple[float, float, float], ...]:
        return _triangles(self.yaw_rate_error)

    @property
    def slip_ratio_triangles(self) -> tuple[tuple[float, float, float], ...]:
        return _triangles(self.slip_ratio)

    @property
    def correction_triangles(self) -> tuple[tuple[float, float, float], ...]:
        return _triangles(self.correction)


def _gate_params(values: Mapping[str, Any]) -> GateParams:
    gate = GateParams.from_values(values, prefix="gate")
    gate.validate("gate")
    return gate


@dataclass(frozen=True)
class ControlParams:
    """Everything the control cores read, in one object: the four controller groups plus vehicle and motor."""

    vehicle: VehicleGeometry
    motor: MotorConstants
    yaw_controller: YawControllerParams
    slip_controller: SlipControllerParams
    integrator: IntegratorParams
    fis: FisParams
    gate: GateParams

    PREFIXES = ("vehicle", "motor", "yaw_controller", "slip_controller", "integrator", "fis", "gate")

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> ControlParams:
        """From a :class:`~edtsc_common.config.Config` (units checked) or a dotted-key -> value mapping."""
        yaw = YawControllerParams.from_values(values, prefix="yaw_controller")
        yaw.validate("yaw_controller")
        return cls(
            vehicle=VehicleGeometry.from_values(values, prefix="vehicle"),
            motor=MotorConstants.from_values(values, prefix="motor"),
            yaw_controller=yaw,
            slip_controller=SlipControllerParams.from_values(values, prefix="slip_controller"),
            integrator=IntegratorParams.from_values(values, prefix="integrator"),
            fis=FisParams.from_values(values, prefix="fis"),
            gate=_gate_params(values),
        )

    @classmethod
    def default(cls, config_dir: Path | None = None) -> ControlParams:
        """The config/*.yaml defaults as they stand, without a scenario's overrides (units checked)."""
        directory = Path(config_dir) if config_dir else default_config_dir()
        entries: dict[str, Entry] = {}
        for path in sorted(directory.glob("*.yaml")):
            entries.update(read_yaml_tree(path))
        return cls.from_values(Config(entries))
