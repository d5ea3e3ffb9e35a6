"""Driver model against independent closed loops: a linear bicycle model on a circle, a point-mass EV launch.

The vehicle models here are written in the test (not the plant's): the driver must work on any car that
behaves like the theory, and the expected values come from that theory.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import pytest

from edtsc_common.config import load_config
from edtsc_common.errors import ParameterError
from edtsc_plant.driver import Driver, DriverParams, SineWithDwell, SpeedProfile, ThrottlePolicy
from edtsc_plant.paths import ReferencePath

DT = 0.005  # [s] control period
M, IZ, LF, LR = 260.0, 60.0, 0.83, 0.70  # Table III
WHEELBASE = LF + LR
G0 = 9.80665
# axle cornering stiffnesses from the plant's tyre data (B C = 21.8 / 29.9 per rad, D = mu Fz, mu = 1)
C_F = 21.8 * M * G0 * LR / WHEELBASE  # [N/rad]
C_R = 29.9 * M * G0 * LF / WHEELBASE
K_US = M / WHEELBASE * (LR / C_F - LF / C_R)  # [rad s^2/m] bicycle-model understeer gradient
K_B, R_MOTOR, SUPPLY, GEAR, RADIUS_W, K_T, L_MOTOR = 0.4, 7e-3, 300.0, 0.25, 0.23, 0.5, 7.6e-5


@pytest.fixture(scope="module")
def params() -> DriverParams:
    return DriverParams.from_values(load_config(), prefix="driver")


def make_driver(params: DriverParams, path: ReferencePath, *, speed: float = 12.0, **kw) -> Driver:
    kw.setdefault("speed_profile", SpeedProfile.constant(speed))
    kw.setdefault("throttle_policy", ThrottlePolicy("track"))
    return Driver(params, path=path, wheelbase=WHEELBASE, cg_to_front_axle=LF, back_emf_constant=K_B,
                  motor_resistance=R_MOTOR, supply_voltage=SUPPLY, dt=DT, **kw)


class Bicycle:
    """Linear single-track model at constant forward speed u (Milliken ch. 5): states v_y, r, X, Y, psi."""

    def __init__(self, u: float, *, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> None:
        self.u, self.vy, self.r, self.x, self.y, self.yaw = u, 0.0, 0.0, x, y, yaw

    def deriv(self, s: tuple[float, ...], delta: float) -> tuple[float, ...]:
        vy, r, _, _, yaw = s
        u = self.u
        fyf = C_F * (delta - (vy + LF * r) / u)
        fyr = C_R * (-(vy - LR * r) / u)
        return ((fyf + fyr) / M - u * r, (LF * fyf - LR * fyr) / IZ,
                u * math.cos(yaw) - vy * math.sin(yaw), u * math.sin(yaw) + vy * math.cos(yaw), r)

    def step(self, delta: float, dt: float) -> None:  # RK4, input held
        s0 = (self.vy, self.r, self.x, self.y, self.yaw)
        k1 = self.deriv(s0, delta)
        k2 = self.deriv(tuple(a + 0.5 * dt * b for a, b in zip(s0, k1, strict=True)), delta)
        k3 = self.deriv(tuple(a + 0.5 * dt * b for a, b in zip(s0, k2, strict=True)), delta)
        k4 = self.deriv(tuple(a + dt * b for a, b in zip(s0, k3, strict=True)), delta)
        self.vy, self.r, self.x, self.y, self.yaw = (a + dt / 6.0 * (b + 2 * c + 2 * d + e)
                                                     for a, b, c, d, e in zip(s0, k1, k2, k3, k4, strict=True))


def drive_bicycle(driver: Driver, car: Bicycle, seconds: float) -> list[tuple[float, float]]:
    """Closed loop; returns (t, lateral error) per step."""
    log = []
    omega_m = car.u / (GEAR * RADIUS_W)
    for k in range(round(seconds / DT)):
        t = k * DT
        cmd = driver.step(t=t, x=car.x, y=car.y, yaw=car.yaw, vx=car.u, vy=car.vy, yaw_rate=car.r,
                          motor_speed_left=omega_m, motor_speed_right=omega_m)
        car.step(cmd.steering_angle, DT)
        log.append((t, driver.lateral_error))
    return log


def circle_path(radius: float, entry: float = 20.0) -> ReferencePath:
    return ReferencePath.from_curvature([0.0, entry, entry + 6.0, entry + 6.0 + 3 * math.tau * radius],
                                        [0.0, 0.0, 1.0 / radius, 1.0 / radius])


def test_path_following_on_a_circle_converges_and_learns_the_understeer_gradient(params):
    radius, speed = 40.0, 12.0  # 3.6 m/s^2, inside the adaptation's linear range
    driver = make_driver(dataclasses.replace(params, understeer_gradient=0.0), circle_path(radius), speed=speed)
    log = drive_bicycle(driver, Bicycle(speed), 30.0)
    late = [abs(e) for t, e in log if t > 25.0]
    # theory: on the circle the bicycle's steady state is delta = (L + K v^2) / R; once the driver's K has
    # adapted to the car's K_US the preview law leaves no offset. Tolerances: 2 cm lateral, K within 5 %
    assert max(late) < 0.02
    assert driver.understeer_gradient == pytest.approx(K_US, rel=0.05)
    assert driver.steering_angle == pytest.approx((WHEELBASE + K_US * speed**2) / radius, rel=0.02)


def test_without_adaptation_a_wrong_internal_model_leaves_a_steady_offset(params):
    # the adaptation is what removes the offset: frozen at K = 0 the driver settles off the line
    frozen = dataclasses.replace(params, understeer_gradient=0.0, adaptation_time_constant=1e9)
    driver = make_driver(frozen, circle_path(40.0), speed=12.0)
    log = drive_bicycle(driver, Bicycle(12.0), 25.0)
    late = [e for t, e in log if t > 20.0]
    assert max(late) - min(late) < 0.01  # settled
    assert abs(sum(late) / len(late)) > 0.05  # but off the path


def test_straight_path_recovers_from_a_lateral_offset_without_overshoot(params):
    path = ReferencePath.from_curvature([0.0, 300.0], [0.0, 0.0])
    driver = make_driver(params, path, speed=20.0)
    log = drive_bicycle(driver, Bicycle(20.0, y=1.0), 8.0)
    errors = [e for _, e in log]
    assert abs(errors[-1]) < 0.01  # back on the line within 8 s (tolerance 1 cm)
    # theory: on a kinematic car the feedback e'' = -(2 v / L_p) e' - (2 v^2 / L_p^2) e has zeta = 1/sqrt(2)
    # (4.3 % overshoot); the 0.1 s neuromuscular lag and the car's yaw lag take damping away. Required: zeta >= 0.5,
    # i.e. overshoot exp(-pi zeta / sqrt(1 - zeta^2)) <= 16.3 % of the 1 m offset
    assert min(errors) > -0.163


def longitudinal_run(driver: Driver, *, v0: float, seconds: float, drag_area: float = 1.0) -> list[float]:
    """Point-mass EV: two rear motors (eq. 2 with L dI/dt, torque K_t I through the gear), aero drag."""
    v, x, current = v0, 0.0, 0.0
    speeds = []
    for k in range(round(seconds / DT)):
        omega_m = v / (GEAR * RADIUS_W)
        cmd = driver.step(t=k * DT, x=x, y=0.0, yaw=0.0, vx=v, vy=0.0, yaw_rate=0.0,
                          motor_speed_left=omega_m, motor_speed_right=omega_m)
        for _ in range(10):  # 0.5 ms substeps: L/R = 11 ms
            h = DT / 10
            current += h * (cmd.voltage_demand - R_MOTOR * current - K_B * omega_m) / L_MOTOR
            force = 2.0 * K_T * current / (GEAR * RADIUS_W) - 0.5 * 1.225 * drag_area * v * v
            v += h * force / M
            x += h * v
            omega_m = v / (GEAR * RADIUS_W)
        speeds.append(v)
    return speeds


def test_speed_pi_reaches_and_holds_the_target_against_drag(params):
    path = ReferencePath.from_curvature([0.0, 500.0], [0.0, 0.0])
    driver = make_driver(params, path, speed=25.0)
    speeds = longitudinal_run(driver, v0=20.0, seconds=12.0)
    # tolerances: within 0.05 m/s of the target after 12 s, overshoot below 0.5 m/s
    assert speeds[-1] == pytest.approx(25.0, abs=0.05)
    assert max(speeds) < 25.5
    assert 0.0 < driver._last.throttle < 1.0  # holding speed needs part throttle (drag 383 N at 25 m/s)


def test_voltage_demand_is_back_emf_plus_pedal_current_drop(params):
    path = ReferencePath.from_curvature([0.0, 10.0], [0.0, 0.0])
    driver = make_driver(params, path)
    # steady state of eq. 2: I = (V - K_b omega) / R, so throttle 0 is zero current and 1 is I_max
    assert driver.voltage_demand(0.0, 200.0, 220.0) == pytest.approx(K_B * 210.0, rel=1e-15)
    v_full = driver.voltage_demand(1.0, 200.0, 220.0)
    assert (v_full - K_B * 210.0) / R_MOTOR == pytest.approx(params.max_current, rel=1e-12)
    assert driver.voltage_demand(1.0, 2000.0, 2000.0) == SUPPLY  # clamped to the supply
    assert driver.voltage_demand(0.0, -50.0, -50.0) == 0.0  # never negative


def test_lift_off_releases_the_pedal_for_good_and_coasts_at_zero_current(params):
    path = ReferencePath.from_curvature([0.0, 200.0], [0.0, 0.0])
    driver = make_driver(params, path, speed=30.0, throttle_policy=ThrottlePolicy("track", lift_off_distance=20.0))
    omega = 20.0 / (GEAR * RADIUS_W)
    before = driver.step(t=0.0, x=19.0, y=0.0, yaw=0.0, vx=20.0, vy=0.0, yaw_rate=0.0, motor_speed_left=omega,
                         motor_speed_right=omega)
    assert before.throttle > 0.0
    after = driver.step(t=DT, x=20.1, y=0.0, yaw=0.0, vx=20.0, vy=0.0, yaw_rate=0.0, motor_speed_left=omega,
                        motor_speed_right=omega)
    back = driver.step(t=2 * DT, x=10.0, y=0.0, yaw=0.0, vx=20.0, vy=0.0, yaw_rate=0.0, motor_speed_left=omega,
                       motor_speed_right=omega)
    assert after.throttle == back.throttle == 0.0
    assert after.voltage_demand == pytest.approx(K_B * omega, rel=1e-15)


def test_a_pedal_release_time_takes_the_pedal_to_zero_linearly_from_its_lift_off_position(params):
    """driver.pedal_release_time T_r: u = u_0 max(0, 1 - n dt / T_r) at the n-th step after lift-off, u_0 the
    pedal of the step before; 0 from n = T_r / dt on, and never back up (the lift-off is for good)."""
    release = 0.1  # [s]: 20 steps
    path = ReferencePath.from_curvature([0.0, 200.0], [0.0, 0.0])
    driver = make_driver(dataclasses.replace(params, pedal_release_time=release), path, speed=30.0,
                         throttle_policy=ThrottlePolicy("track", lift_off_distance=20.0))
    omega = 20.0 / (GEAR * RADIUS_W)

    def step(k: int, x: float) -> float:
        return driver.step(t=k * DT, x=x, y=0.0, yaw=0.0, vx=20.0, vy=0.0, yaw_rate=0.0, motor_speed_left=omega,
                           motor_speed_right=omega).throttle

    u0 = step(0, 19.0)
    assert 0.0 < u0 <= 1.0
    released = [step(k, 20.1 + 0.1 * k) for k in range(1, 26)]
    expected = [u0 * max(0.0, 1.0 - n * DT / release) for n in range(1, 26)]
    assert released == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert released[19:] == [0.0] * 6 and all(b <= a for a, b in itertools.pairwise(released))


def test_full_throttle_policy_floors_the_pedal(params):
    path = ReferencePath.from_curvature([0.0, 200.0], [0.0, 0.0])
    driver = make_driver(params, path, throttle_policy=ThrottlePolicy("full"))
    cmd = driver.step(t=0.0, x=0.0, y=0.0, yaw=0.0, vx=0.0, vy=0.0, yaw_rate=0.0, motor_speed_left=0.0,
                      motor_speed_right=0.0)
    assert cmd.throttle == 1.0
    assert cmd.voltage_demand == pytest.approx(R_MOTOR * params.max_current, rel=1e-12)


def test_sine_with_dwell_has_the_fmvss_126_timing():
    a = math.radians(5.0)
    sd = SineWithDwell(amplitude=a, frequency=0.7, dwell=0.5)
    period = 1.0 / 0.7
    assert sd.angle(0.0) == 0.0
    assert sd.angle(0.25 * period) == pytest.approx(a, abs=1e-12)  # first peak, steering left
    assert sd.angle(0.75 * period) == pytest.approx(-a, abs=1e-12)  # second peak ...
    assert sd.angle(0.75 * period + 0.25) == -a  # ... held during the 500 ms dwell
    assert sd.angle(0.75 * period + 0.4999) == -a
    assert sd.angle(period + 0.5 - 1e-9) == pytest.approx(0.0, abs=1e-8)  # back to zero at the end
    assert sd.duration == pytest.approx(1.9286, abs=1e-4)  # FMVSS 126: 1.93 s manoeuvre
    assert sd.angle(5.0) == 0.0
    # the angle is continuous (no step) everywhere: largest change between 1 ms samples below A w dt
    samples = [sd.angle(k * 1e-3) for k in range(2500)]
    assert max(abs(b - c) for b, c in itertools.pairwise(samples)) <= a * math.tau * 0.7 * 1e-3 * 1.0001


def test_steering_override_takes_over_at_its_trigger_without_lag(params):
    path = ReferencePath.from_curvature([0.0, 200.0], [0.0, 0.0])
    sd = SineWithDwell(amplitude=0.05, start_distance=30.0)
    driver = make_driver(params, path, steering_override=sd)
    car = Bicycle(20.0)
    omega = 20.0 / (GEAR * RADIUS_W)
    t_start = None
    for k in range(round(4.0 / DT)):
        t = k * DT
        cmd = driver.step(t=t, x=car.x, y=car.y, yaw=car.yaw, vx=car.u, vy=car.vy, yaw_rate=car.r,
                          motor_speed_left=omega, motor_speed_right=omega)
        if driver.override_start_time is not None:
            t_start = driver.override_start_time if t_start is None else t_start
            assert cmd.steering_angle == sd.angle(t - t_start)
        else:
            assert abs(cmd.steering_angle) < 1e-9  # following the straight before the trigger
        car.step(cmd.steering_angle, DT)
    assert t_start == pytest.approx(30.0 / 20.0, abs=DT)


def test_non_finite_input_holds_the_last_command_and_flags_it(params):
    path = ReferencePath.from_curvature([0.0, 200.0], [0.0, 0.0])
    driver = make_driver(params, path)
    good = driver.step(t=0.0, x=0.0, y=0.2, yaw=0.0, vx=10.0, vy=0.0, yaw_rate=0.0, motor_speed_left=170.0,
                       motor_speed_right=170.0)
    held = driver.step(t=DT, x=math.nan, y=0.2, yaw=0.0, vx=10.0, vy=0.0, yaw_rate=0.0, motor_speed_left=170.0,
                       motor_speed_right=170.0)
    assert held == good and not driver.valid
    driver.step(t=2 * DT, x=0.1, y=0.2, yaw=0.0, vx=10.0, vy=0.0, yaw_rate=0.0, motor_speed_left=170.0,
                motor_speed_right=math.inf)
    assert not driver.valid
    driver.step(t=3 * DT, x=0.1, y=0.2, yaw=0.0, vx=10.0, vy=0.0, yaw_rate=0.0, motor_speed_left=170.0,
                motor_speed_right=170.0)
    assert driver.valid


def test_inconsistent_preview_bounds_are_a_parameter_error_naming_the_key(params):
    bad = dataclasses.replace(params, preview_distance_min=10.0, preview_distance_max=5.0)
    with pytest.raises(ParameterError, match=r"^driver\.preview_distance_max"):
        make_driver(bad, ReferencePath.from_curvature([0.0, 10.0], [0.0, 0.0]))


def test_same_inputs_give_bit_identical_commands(params):
    runs = []
    for _ in range(2):
        driver = make_driver(params, circle_path(40.0), speed=12.0)
        drive_bicycle(driver, Bicycle(12.0, y=0.3), 3.0)
        runs.append((driver._last, driver.understeer_gradient, driver.progress, driver.lateral_error))
    assert runs[0] == runs[1]


def test_speed_profile_interpolates_and_holds_its_ends():
    profile = SpeedProfile([0.0, 10.0, 20.0], [5.0, 15.0, 10.0])
    assert profile(-1.0) == 5.0 and profile(25.0) == 10.0
    assert profile(5.0) == pytest.approx(10.0) and profile(15.0) == pytest.approx(12.5)


def benchmark_driver_step() -> None:
    """Prints the cost of one Driver.step() (not a timed test)."""
    import time

    params = DriverParams.from_values(load_config(), prefix="driver")
    driver = make_driver(params, circle_path(40.0), speed=12.0)
    car = Bicycle(12.0)
    drive_bicycle(driver, car, 5.0)
    n = 50_000
    t0 = time.process_time()
    for k in range(n):
        driver.step(t=k * DT, x=car.x, y=car.y, yaw=car.yaw, vx=12.0, vy=car.vy, yaw_rate=car.r,
                    motor_speed_left=200.0, motor_speed_right=200.0)
    print(f"driver_step_us: {(time.process_time() - t0) / n * 1e6:.2f}")


if __name__ == "__main__":
    benchmark_driver_step()
