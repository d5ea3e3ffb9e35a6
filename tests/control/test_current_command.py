"""Current set-points: eq. 1's steady state for the differential action, Z(v) for the corrections."""

from __future__ import annotations

import math

import pytest
from scipy.integrate import solve_ivp

from edtsc_control.current_command import current_setpoint

K_B, R, L = 0.4, 7.0e-3, 7.6e-5  # config/motor.yaml (mechanical K_b = pole pairs x K_E)


def _settled_current(voltage: float, motor_speed: float) -> float:
    """Eq. 1 integrated independently at a held shaft speed until it settles (50 L/R)."""
    solution = solve_ivp(lambda t, i: [(voltage - R * i[0] - K_B * motor_speed) / L], (0.0, 50 * L / R), [0.0],
                         rtol=1e-10, atol=1e-9)
    return float(solution.y[0, -1])


@pytest.mark.parametrize("voltage, speed", [(70.0, 174.0), (195.0, 483.0), (1.75, 0.0), (60.0, 150.5)])
def test_the_differential_action_alone_gives_eq_1s_steady_current(voltage, speed):
    ours = current_setpoint(voltage, voltage, speed, back_emf_constant=K_B, resistance=R, volts_per_ampere=R,
                            max_current=1e6)
    assert ours == pytest.approx(_settled_current(voltage, speed), rel=1e-6, abs=1e-6)


def test_a_correction_is_converted_at_the_volts_per_ampere_of_the_voltage_path():
    # 1 V of correction at Z = 0.116 ohm (100 km/h) is 8.6 A, not the 143 A it would be at R
    base = current_setpoint(195.0, 195.0, 483.0, back_emf_constant=K_B, resistance=R, volts_per_ampere=0.116,
                            max_current=1e6)
    corrected = current_setpoint(196.0, 195.0, 483.0, back_emf_constant=K_B, resistance=R, volts_per_ampere=0.116,
                                 max_current=1e6)
    assert corrected - base == pytest.approx(1.0 / 0.116)


def test_at_standstill_z_is_r_and_the_two_conversions_agree():
    split = current_setpoint(2.0, 1.0, 0.0, back_emf_constant=K_B, resistance=R, volts_per_ampere=R, max_current=1e6)
    assert split == pytest.approx(_settled_current(2.0, 0.0), rel=1e-6)


def test_the_set_point_is_bounded_by_the_inverter_limit_in_both_directions():
    kwargs = dict(back_emf_constant=K_B, resistance=R, volts_per_ampere=R, max_current=400.0)
    assert current_setpoint(0.0, 0.0, 483.0, **kwargs) == -400.0  # 0 V at 100 km/h: -27,600 A unbounded
    assert current_setpoint(300.0, 300.0, 0.0, **kwargs) == 400.0


def test_a_non_finite_input_gives_nan_for_the_caller_to_hold():
    for args in [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, math.nan)]:
        assert math.isnan(current_setpoint(*args, back_emf_constant=K_B, resistance=R, volts_per_ampere=R,
                                           max_current=400.0))


def test_both_motors_take_the_drivers_current_split_equally_plus_the_corrections_at_z():
    """current_setpoints: the common part is the pedal's current whatever the shaft speeds (the driver's V_cmd is
    K_b mean(omega_m) + throttle R I_max of the same speeds), the differential action splits it equally, and each
    correction adds (V - V_diff) / Z."""
    from edtsc_control.current_command import current_setpoints

    speeds = (480.0, 486.0)  # a left turn at 100 km/h: the outer (right) wheel faster
    pedal = 0.3 * 250.0  # [A] throttle 0.3 of I_max 250 A
    v_cmd = K_B * 0.5 * sum(speeds) + 0.3 * R * 250.0
    x = 0.012  # t tan(delta) / (2 L)
    differential = (v_cmd * (1 - x), v_cmd * (1 + x))
    z = 0.116
    plain = current_setpoints(differential, differential, speeds, back_emf_constant=K_B, resistance=R,
                              volts_per_ampere=z, max_current=400.0)
    assert plain == pytest.approx((pedal, pedal), rel=1e-9)
    corrected = current_setpoints((differential[0] - 1.0, differential[1] + 1.0), differential, speeds,
                                  back_emf_constant=K_B, resistance=R, volts_per_ampere=z, max_current=400.0)
    assert corrected == pytest.approx((pedal - 1.0 / z, pedal + 1.0 / z), rel=1e-9)
