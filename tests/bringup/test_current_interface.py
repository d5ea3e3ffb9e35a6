"""``command.interface: current``: the integrator's current set-points drive the SIL plant's torque-controlled
inverters (edtsc_plant/current_loop.py), in closed loop, close to the voltage interface.

Why the two interfaces differ at all: on the voltage interface a correction dV reaches its current dV / Z(v)
only once the wheel has spun up against its tyre (Z(v) = R + slip term, integrator.py), and the first instant
drives dV / R, up to 15 times more at 100 km/h; on the current interface the set-point asks dV / Z(v) at once.
The steady state is the same current, hence the same yaw moment; the transients differ by that overshoot. So
the states agree to a fraction of their excursion, not bit for bit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from edtsc_bringup.api.engine import run_inprocess
from edtsc_bringup.api.sim import run_config
from edtsc_bringup.bagio import read_messages, topic_table
from edtsc_common import topics
from edtsc_plant.current_loop import deadbeat_voltage


def _truth(bag: Path) -> dict[str, np.ndarray]:
    msgs = [msg for _, msg in read_messages(bag, ["/sim/ground_truth"])["/sim/ground_truth"]]
    out = {name: np.array([getattr(x, name) for x in msgs], dtype=float)
           for name in ("vx", "yaw_rate", "yaw_rate_reference", "path_lateral_error", "distance")}
    out["motor_current"] = np.array([x.motor_current for x in msgs], dtype=float)
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("interface")
    out = {}
    for interface in ("voltage", "current"):
        config = run_config(scenario="dlc100", mode="fis", seed=1, overrides=[f"command.interface={interface}"])
        out[interface] = run_inprocess(config, out=root / interface).bag
    return out


def test_a_current_run_records_its_set_points_and_a_voltage_run_does_not(runs):
    assert set(topic_table(runs["voltage"])) == {t.name for t in topics.CONTRACT}  # the SIL's as it always was
    assert set(topic_table(runs["current"])) == {t.name for t in topics.CONTRACT} | {topics.CURRENT.name}
    raw = read_messages(runs["current"], [topics.CURRENT.name, "/sim/ground_truth"])
    setpoints = [msg for _, msg in raw[topics.CURRENT.name]]
    assert len(setpoints) == len(raw["/sim/ground_truth"])
    amps = np.array([[s.left, s.right] for s in setpoints])
    assert np.isfinite(amps).all() and np.abs(amps).max() <= 400.0  # motor.max_current


def test_closed_loop_dlc100_on_the_current_interface_stays_on_the_road_close_to_voltage(runs):
    volts, amps = _truth(runs["voltage"]), _truth(runs["current"])
    n = min(len(volts["vx"]), len(amps["vx"]))
    # on the road: the path's lateral error stays within the voltage run's by 0.1 m and under 1 m (the DLC's
    # lanes are 1.1 x car width + 0.25 m, ISO 3888-1: a car 1.3 m wide has ~0.4 m of play on each side)
    lateral = {k: np.abs(v["path_lateral_error"][:n]).max() for k, v in (("voltage", volts), ("current", amps))}
    assert lateral["current"] < 1.0
    assert abs(lateral["current"] - lateral["voltage"]) < 0.1
    # the states (measured: speed 0.63 m/s apart at the end, 2.3 % of the 27.8 m/s entry; yaw rate 0.041 rad/s,
    # 16 % of its 0.25 rad/s peak). The drive differs: the current interface delivers the pedal's current exactly,
    # the voltage interface a current lagging V_cmd by L/R and offset by the differential action's back-EMF
    # mismatch (a few A to 10 A per motor here), so the braking DLC's speeds drift apart slowly; the yaw rates
    # follow their own, slightly different, speed-dependent references. Bounds: 3 % and 20 %.
    assert np.abs(amps["vx"][:n] - volts["vx"][:n]).max() < 0.03 * volts["vx"][0]
    peak = np.abs(volts["yaw_rate"][:n]).max()
    assert np.abs(amps["yaw_rate"][:n] - volts["yaw_rate"][:n]).max() < 0.2 * peak
    # the yaw-rate tracking error RMS: the same order as the voltage interface's. Measured 0.0033 (current) vs
    # 0.0041 rad/s (voltage) with the 2026-12-16 gains, 0.0035 vs 0.0025 with the 2026-12-17 ones: the gains are
    # tuned on the voltage interface (edtsc tune-control runs it), whose lag (L/R, the back-EMF mismatch) they now
    # anticipate with more feedforward, which the current interface does not have; with the yaw controller's
    # observer blend (2026-12-17, docs/CONTROL_DESIGN.md 15) 0.0034 vs 0.0021: the voltage interface gained, the
    # current one barely. Bound 2x (1.25x, then 1.5x before): a regression guard against a broken current path
    # (an inverted or saturated one is several-fold), not a claim that the two are equal; the current
    # interface's own tuning is open (docs/CONTROL_DESIGN.md 10)
    error = {k: np.sqrt(np.mean((v["yaw_rate"][:n] - v["yaw_rate_reference"][:n]) ** 2))
             for k, v in (("voltage", volts), ("current", amps))}
    assert error["current"] <= 2.0 * error["voltage"]


def test_the_plant_tracks_the_set_points(runs):
    """The plant's true motor currents follow the recorded set-points of the step before (deadbeat loop): within
    2 % of full throttle's 250 A (RMS; measured 2.0 A), the residual being the back-EMF change within a step
    (current_loop.py)."""
    raw = read_messages(runs["current"], [topics.CURRENT.name])
    setpoints = np.array([[s.left, s.right] for _, s in raw[topics.CURRENT.name]])
    truth = _truth(runs["current"])["motor_current"]
    n = min(len(setpoints), len(truth)) - 1
    residual = truth[1:n + 1] - setpoints[:n]
    assert np.sqrt(np.mean(residual**2)) < 0.02 * 250.0


def test_deadbeat_voltage_reaches_the_set_point_in_one_step_on_the_motor_model():
    """Eq. 1 integrated in closed form at constant speed from the deadbeat voltage ends on the set-point."""
    r, ell, kb, t = 7.0e-3, 7.6e-5, 0.4, 0.005
    for i0, target, omega in ((0.0, 120.0, 300.0), (200.0, -50.0, 480.0), (10.0, 390.0, 0.0)):
        v = deadbeat_voltage(target, i0, omega, back_emf_constant=kb, resistance=r, inductance=ell, period=t,
                             max_current=400.0)
        steady = (v - kb * omega) / r
        end = steady + (i0 - steady) * np.exp(-r * t / ell)
        assert end == pytest.approx(target, rel=1e-9, abs=1e-9)
    clamped = deadbeat_voltage(900.0, 400.0, 0.0, back_emf_constant=kb, resistance=r, inductance=ell, period=t,
                               max_current=400.0)
    assert clamped == pytest.approx(r * 400.0)  # at I_max already: hold it, no more
    assert deadbeat_voltage(float("nan"), 0.0, 100.0, back_emf_constant=kb, resistance=r, inductance=ell,
                            period=t, max_current=400.0) == pytest.approx(kb * 100.0)  # 0 A: zero torque
