"""Typed parameters of the plant, one frozen group per subsystem, filled from config/*.yaml.

Dotted keys: ``vehicle.*`` (config/vehicle.yaml), ``motor.*`` (motor.yaml), ``tyre.*`` (tyre.yaml),
``aero.*`` (aero.yaml), ``sim.*`` and ``plant.*`` (simulation.yaml), plus the scenario engineer's ``road.*``,
``driver.*``, ``sensors.*`` and ``scenario.*`` groups, defined in their modules (road.py, driver.py, sensors.py,
scenarios.py) and composed here. Every field carries the unit the code expects (checked against the YAML unit
string) and its valid range.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from edtsc_common.params import ParamGroup, spec
from edtsc_common.vehicle import VehicleGeometry
from edtsc_plant.driver import DriverParams
from edtsc_plant.road import RoadParams
from edtsc_plant.scenarios import ScenarioParams
from edtsc_plant.sensors import SensorParams

T = TypeVar("T", bound="_TopLevel")



@dataclass(frozen=True)
class VehicleParams(VehicleGeometry):
    """Rigid body and wheels (paper Table III-a, plus the gaps the paper leaves); the geometry is shared."""

    wheel_inertia: float = spec("kg m^2", gt=0.0)  # J_w, every wheel
    cg_height: float = spec("m", gt=0.0)  # h, for the quasi-static load transfer
    load_transfer_time_constant: float = spec("s", gt=0.0)  # first-order lag of the load transfer


@dataclass(frozen=True)
class MotorParams(ParamGroup):
    """One rear drive motor, paper eqs (1)-(2), Table III-b (both motors alike); config/motor.yaml."""

    rotor_inertia: float = spec("kg m^2", gt=0.0)  # J_m
    torque_constant: float = spec("N m/A", gt=0.0)  # K_t
    viscous_friction: float = spec("N m s/rad", ge=0.0)  # K_f
    back_emf_constant: float = spec("V s/rad", gt=0.0)  # K_E, per electrical rad/s (see motor.yaml)
    pole_pairs: int = spec("-", ge=1)
    resistance: float = spec("ohm", gt=0.0)  # R
    inductance: float = spec("H", gt=0.0)  # L
    coulomb_friction: float = spec("N m", ge=0.0)  # F_c of eq. 4
    gear_ratio: float = spec("-", gt=0.0)  # G, omega_wheel = G omega_m
    supply_voltage: float = spec("V", gt=0.0)  # |V_cmd| limit
    coulomb_friction_smoothing_speed: float = spec("rad/s", gt=0.0)  # tanh regularisation of sign(omega_m)
    max_current: float = spec("A", gt=0.0)  # I_max, the inverter's phase-current limit (both directions)

    @property
    def back_emf_mechanical(self) -> float:
        """K_b of eq. 2 per mechanical rad/s: pole_pairs * K_E [V s/rad] (motor.yaml, K_E gap)."""
        return self.pole_pairs * self.back_emf_constant

    def combined_inertia(self, wheel_inertia: float) -> float:
        """J of eq. 3 at the motor shaft [kg m^2]: J_m + G^2 J_w (Paper erratum: the paper prints J_w / G^2;
        with omega_wheel = G omega_m the kinetic energy J_w (G omega_m)^2 / 2 gives G^2 J_w)."""
        return self.rotor_inertia + self.gear_ratio**2 * wheel_inertia


@dataclass(frozen=True)
class AxleTyreParams(ParamGroup):
    """Magic-formula shape of the tyres of one axle, given by where the pure-slip force peaks.

    The MF stiffness factor B is derived from the peak slip (tyre.py), so that the configured peak slip is
    exactly where F = D = mu Fz.
    """

    longitudinal_peak_slip: float = spec("-", gt=0.0, lt=1.0)  # kappa at the Fx peak (ISO slip, see tyre.py)
    longitudinal_shape: float = spec("-", gt=1.0, lt=2.0)  # C_x
    longitudinal_curvature: float = spec("-", lt=1.0)  # E_x
    lateral_peak_slip_angle: float = spec("rad", gt=0.0, lt=0.7)  # alpha at the Fy peak
    lateral_shape: float = spec("-", gt=1.0, lt=2.0)  # C_y
    lateral_curvature: float = spec("-", lt=1.0)  # E_y


@dataclass(frozen=True)
class TyreParams(ParamGroup):
    """Tyres (config/tyre.yaml): per-axle MF shapes, transient slip, low-speed treatment, rolling resistance."""

    front: AxleTyreParams
    rear: AxleTyreParams
    longitudinal_relaxation_length: float = spec("m", gt=0.0)  # sigma_kappa
    lateral_relaxation_length: float = spec("m", gt=0.0)  # sigma_alpha
    low_speed_threshold: float = spec("m/s", gt=0.0)  # floor of |V_cx| in the relaxation equations
    low_speed_damping: float = spec("s/m", ge=0.0)  # slip added per m/s of slip velocity at standstill
    low_speed_damping_fade_speed: float = spec("m/s", gt=0.0)  # the damping fades to 0 at this |V_cx|
    rolling_resistance_coefficient: float = spec("-", ge=0.0, lt=0.2)  # f_r
    rolling_resistance_smoothing_speed: float = spec("rad/s", gt=0.0)  # tanh regularisation of sign(omega)


@dataclass(frozen=True)
class AeroParams(ParamGroup):
    """Aerodynamics (config/aero.yaml). Centre of pressure taken at CG height (tyre.yaml/aero.yaml sources)."""

    air_density: float = spec("kg/m^3", gt=0.0)  # rho
    drag_area: float = spec("m^2", ge=0.0)  # C_d A
    downforce_area: float = spec("m^2", ge=0.0)  # C_l A (downforce positive)
    front_downforce_share: float = spec("-", ge=0.0, le=1.0)  # aero balance: share of downforce on the front axle


@dataclass(frozen=True)
class SimulationParams(ParamGroup):
    """Fixed-step integration (config/simulation.yaml)."""

    control_period: float = spec("s", gt=0.0)  # the 5 ms control step (ZOH inputs over it)
    substeps: int = spec("-", ge=1, le=1000)  # RK4 substeps per control period


@dataclass(frozen=True)
class PlantOptions(ParamGroup):
    """Options of the plant (config/simulation.yaml, ``plant.*``): the design study's ideal actuator, the inverters'
    command timeout."""

    ideal_yaw_moment: bool = spec("-")  # N_z of /control/yaw applied straight to the body (simulator.py)
    command_timeout: float = spec("s", gt=0.0)  # realtime: largest age of a held command (command_timeout.py)


class _TopLevel(ParamGroup):
    """A composition of subsystem groups whose keys are top-level (``vehicle.mass``, not ``plant.vehicle.mass``)."""

    @classmethod
    def load(cls: type[T], values: Mapping[str, Any]) -> T:
        """Fill every group from a Config (dotted key -> Entry: units checked) or a plain key -> value mapping;
        a missing or bad value raises a one-line ParameterError naming its key."""
        hints = typing.get_type_hints(cls)
        return cls(**{f.name: hints[f.name].from_values(values, prefix=f.name) for f in dataclasses.fields(cls)})

    @classmethod
    def from_values(cls: type[T], values: Mapping[str, Any], *, prefix: str = "") -> T:  # type: ignore[override]
        if prefix:
            raise ValueError(f"{cls.__name__}: its groups are top-level keys, no prefix")
        return cls.load(values)  # type: ignore[attr-defined]

    @classmethod
    def keys(cls, *, prefix: str = "") -> list[str]:
        hints = typing.get_type_hints(cls)
        out = [k for f in dataclasses.fields(cls) for k in hints[f.name].keys(prefix=f.name)]
        return [f"{prefix}.{k}" for k in out] if prefix else out


@dataclass(frozen=True)
class DynamicsParams(_TopLevel):
    """Everything the vehicle-dynamics core needs (model.py, integrator.py): no road, driver, sensor or scenario."""

    vehicle: VehicleParams
    motor: MotorParams
    tyre: TyreParams
    aero: AeroParams
    sim: SimulationParams


@dataclass(frozen=True)
class PlantParams(DynamicsParams):
    """The whole plant: the dynamics groups plus the scenario engineer's road, driver, sensors and scenario."""

    road: RoadParams
    driver: DriverParams
    sensors: SensorParams
    scenario: ScenarioParams
    plant: PlantOptions


def load_plant_params(config: Mapping[str, Any]) -> PlantParams:
    """PlantParams from a Config (units are checked) or a plain dotted-key -> value mapping (ROS parameters)."""
    return PlantParams.load(config)
