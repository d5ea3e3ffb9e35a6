"""edtsc_common.retune: a parameter change applied to a running core keeps its state and equals, in every
parameter-derived attribute, a core built on the new values."""

from __future__ import annotations

import math

import pytest

from edtsc_common.config import load_config
from edtsc_common.node_specs import by_name
from edtsc_common.retune import retune
from edtsc_common.signals import DriverInput, ImuReading, LateralEstimate, TractionEstimate, WheelSpeeds

BASE = load_config(overrides={"run.mode": "fis"})

CHANGES = {
    "yaw_controller": {"yaw_controller.integral_gain": 3.0, "yaw_controller.proportional_gain": 900.0},
    "slip_controller": {"slip_controller.proportional_gain": 30.0},
    "integrator": {"fis.gain": 0.5, "gate.max_voltage_step": 3.0, "fallback.input_timeout": 0.02},
    "torque_observer": {"torque_observer.q_filter_cutoff": 80.0},
    "lateral_estimator": {"lateral_estimator.forgetting_factor": 0.99,
                          "lateral_estimator.regressor_filter_cutoff": 15.0},
}


def _cores(name: str):
    spec = by_name(name)
    make = spec.core_factory()
    old, new = BASE.values_dict(), BASE.with_values(CHANGES[name], origin="test").values_dict()
    live = make(old)
    for _ in range(30):
        live.step(*spec.warm_up)
    return live, make(old), make(new)


@pytest.mark.parametrize("name", sorted(CHANGES))
def test_the_changed_core_equals_a_new_core_in_every_parameter_derived_attribute(name):
    live, before, after = _cores(name)
    changed = retune(live, before, after)
    assert "params" in changed and changed  # the change was found
    # nothing left to copy: a second pass against the new pristine core finds no parameter difference
    assert retune(live, after, after) == []
    for path in changed:  # each copied attribute now holds the new core's value
        obj_live, obj_new = live, after
        *parents, leaf = path.split(".")
        for part in parents:
            obj_live, obj_new = getattr(obj_live, part), getattr(obj_new, part)
        value, expected = getattr(obj_live, leaf), getattr(obj_new, leaf)
        assert value is expected or value == expected or (isinstance(value, float) and math.isnan(value)), path


def test_the_yaw_pi_keeps_its_integral_and_uses_the_new_gain_from_the_next_step():
    live, before, after = _cores("yaw_controller")
    omega = 20.0 / 0.23

    def step(core):
        return core.step(ImuReading(0.01, 0.0, 0.0), DriverInput(0.0, 0.3, 100.0), WheelSpeeds(*(omega,) * 4),
                         LateralEstimate(0.0, 0.01, 20000.0, 20000.0, 0.0, 0.0), TractionEstimate(
                             0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 20.0))

    live.reset()
    for _ in range(40):
        step(live)
    integral = live.integral
    assert integral == pytest.approx(0.01 * 0.005 * 40)
    retune(live, before, after)
    assert live.integral == integral  # kept
    out = step(live)
    assert live.integral == pytest.approx(integral + 0.01 * 0.005)  # and it goes on
    # N_z = feedforward - K_p e - K_i S with the new gains: the same step on a new core with S preset agrees
    fresh = after
    fresh.integral = integral
    assert out.yaw_moment == pytest.approx(step(fresh).yaw_moment, rel=1e-12)


def test_the_lateral_estimator_keeps_its_rls_and_observer_state():
    live, before, after = _cores("lateral_estimator")
    # a learnt state (as after a run): theta, its variances, the body slip and a filter's memory
    live.rls.front, live.rls.rear, live.rls.variance_front = 17_321.0, 23_456.0, 1.5e6
    live.observer.slip = 0.0123
    live.signals.yaw_rate.reset(0.2)
    retune(live, before, after)
    assert (live.rls.front, live.rls.rear, live.rls.variance_front) == (17_321.0, 23_456.0, 1.5e6)
    assert live.observer.slip == 0.0123 and live.signals.yaw_rate.output == 0.2
    assert live.params.forgetting_factor == 0.99 and live.rls._inv_rho == 1.0 / 0.99  # the new forgetting factor
    assert live.signals.yaw_rate._cutoff == 15.0  # F(s) at the new cutoff, its memory kept (above)


def test_the_integrators_watchdog_takes_the_new_timeout_after_the_hook():
    live, before, after = _cores("integrator")
    assert live.watchdog is not None
    retune(live, before, after)
    live.after_retune()
    assert set(live.watchdog._timeouts.values()) == {20_000_000}
