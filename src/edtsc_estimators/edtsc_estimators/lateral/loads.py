"""Axle loads over their static values, for the stiffness at the current load (beyond the paper).

A tyre's cornering stiffness is proportional to its load (B C mu Fz), and the axle loads change with speed
(downforce, +37 % at 100 km/h) and with braking/traction (h (M a_x + F_drag) / L: the tyres' force moves the
load). The RLS's theta is therefore the stiffness at *static* load, C = theta n(t) with the load factor
n = Fz(t) / Fz_static of each axle; eq. 30's regressor is multiplied by n, the observer and the output use
theta n. With downforce_area = cg_height = 0, n = 1 and this is the paper's RLS.
"""

from __future__ import annotations

from edtsc_estimators.filters import FirstOrderLowPass
from edtsc_estimators.params import LateralEstimatorParams

__all__ = ["AxleLoads"]


class AxleLoads:
    """Load factors n_f, n_r [-] (``factor_front``, ``factor_rear``) of the two axles, and the static loads [N]
    (``static_front``, ``static_rear``) and the rear wheels' lateral load transfer per m/s^2
    (``rear_lateral_transfer_per_accel`` [kg]) that the secant ratios and the friction path share."""

    __slots__ = (
        "_downforce_per_speed2", "_drag_transfer_per_speed2", "_front_downforce_share", "_transfer_per_accel",
        "factor_front", "factor_rear", "longitudinal_acceleration", "rear_lateral_transfer_per_accel",
        "static_front", "static_rear",
    )

    def __init__(self, params: LateralEstimatorParams, *, cutoff: float, dt: float):
        p = params
        wheelbase = p.cg_to_front_axle + p.cg_to_rear_axle
        gravity_load = p.vehicle_mass * p.gravity
        self.static_front = gravity_load * p.cg_to_rear_axle / wheelbase  # [N] axle, at rest
        self.static_rear = gravity_load * p.cg_to_front_axle / wheelbase
        self._downforce_per_speed2 = 0.5 * p.air_density * p.downforce_area  # [kg/m]
        self._transfer_per_accel = p.vehicle_mass * p.cg_height / wheelbase  # [kg]: load moved per m/s^2
        self._drag_transfer_per_speed2 = 0.5 * p.air_density * p.drag_area * p.cg_height / wheelbase  # [kg/m]
        self._front_downforce_share = p.front_downforce_share
        # lateral load transfer onto one rear wheel per m/s^2: M h / t times the rear share l_f / L (the loads
        # shared in proportion to the static loads, a neutral roll-stiffness distribution)
        self.rear_lateral_transfer_per_accel = p.vehicle_mass * p.cg_height / p.track_width * p.cg_to_front_axle / (
            p.cg_to_front_axle + p.cg_to_rear_axle)
        # a_x through F(s), whose 50 ms stand in for the pitch response
        self.longitudinal_acceleration = FirstOrderLowPass(cutoff=cutoff, dt=dt)
        self.reset()

    def set_dt(self, dt: float) -> None:
        """F(s)'s step [s] for a_x (filters.FirstOrderLowPass.set_dt), the state kept."""
        self.longitudinal_acceleration.set_dt(dt)

    def reset(self) -> None:
        self.longitudinal_acceleration.reset()
        self.factor_front = self.factor_rear = 1.0

    def update(self, speed: float, ax: float) -> tuple[float, float]:
        """Load factors (front, rear) [-] at speed [m/s] and the measured a_x [m/s^2]:

        Fz_f = M g l_r / L + s_f F_down - h X / L,  Fz_r = M g l_f / L + (1 - s_f) F_down + h X / L,
        F_down = 1/2 rho C_l A v^2; X = M F[a_x] + F_drag, F_drag = 1/2 rho C_d A v^2, is the tyres' longitudinal
        force: the load moves with the force at the ground, and the drag, acting at the CG height (the plant's
        assumption, config/aero.yaml), pitches the body no more than the inertia does (at 100 km/h coasting,
        M a_x = -F_drag and no load moves; M h a_x / L alone would put 6 % too much on the front).
        Floored at 5 % of static so that a lifted axle never gives a zero or negative stiffness.
        """
        ax_f = self.longitudinal_acceleration.update(ax)
        speed2 = speed * speed
        downforce = self._downforce_per_speed2 * speed2
        transfer = self._transfer_per_accel * ax_f + self._drag_transfer_per_speed2 * speed2
        front_share = self._front_downforce_share * downforce
        front = (self.static_front + front_share - transfer) / self.static_front
        rear = (self.static_rear + downforce - front_share + transfer) / self.static_rear
        self.factor_front = front = 0.05 if front < 0.05 else front  # max(., 0.05), as a conditional
        self.factor_rear = rear = 0.05 if rear < 0.05 else rear  # (edtsc_common.scalar: 10x cheaper)
        return front, rear
