"""Command integrity (issue 15) without rclpy: the run token's resolution, the plant's check, the integrator's stamp."""

from __future__ import annotations

import hashlib

import pytest

from edtsc_common.command_token import (
    REPORT_PERIOD_STEPS,
    CommandTokenCheck,
    derived_token,
    run_token,
)
from edtsc_common.config import load_config
from edtsc_common.errors import ParameterError
from edtsc_common.signals import (
    DriverInput,
    MotorFeedback,
    MotorVoltage,
    SlipControl,
    TractionEstimate,
    WheelSpeeds,
    YawControl,
)
from edtsc_control.factory import make_voltage_integrator


def _values(**changes):
    return {**load_config(scenario="dlc100").values_dict(), **changes}


def test_the_derived_token_is_the_documented_hash_of_scenario_mode_and_seed() -> None:
    # independent of the implementation's byte handling: the first 8 digest bytes, little endian, top bit cleared
    digest = hashlib.sha256(b"edtsc-sil/dlc100/fis/3").digest()
    expected = sum(b << (8 * i) for i, b in enumerate(digest[:8])) % 2**63
    assert derived_token("dlc100", "fis", 3) == expected
    assert run_token(_values(**{"run.seed": 3, "run.mode": "fis"})) == expected
    assert 0 < expected < 2**63  # a ROS int64 parameter holds it, and 0 (no check) is never derived


def test_every_run_setting_changes_the_derived_token() -> None:
    tokens = {derived_token(s, m, seed) for s in ("dlc100", "track") for m in ("off", "fis") for seed in (1, 2)}
    assert len(tokens) == 8


def test_a_configured_token_is_used_as_given_and_zero_means_no_check() -> None:
    assert run_token(_values(**{"run.command_token": 12345})) == 12345
    assert run_token(_values(**{"run.command_token": 0})) == 0


@pytest.mark.parametrize("bad", [-2, 2**63, 1.5, "abc", True])
def test_a_bad_token_is_one_line_naming_the_key(bad) -> None:
    with pytest.raises(ParameterError, match=r"^run\.command_token: "):
        run_token(_values(**{"run.command_token": bad}))


def test_the_check_applies_only_its_token_and_counts_the_others() -> None:
    check = CommandTokenCheck(77)
    assert check.accept(MotorVoltage(1.0, 1.0, run_token=77))
    assert not check.accept(MotorVoltage(0.0, 300.0))  # no token
    assert not check.accept(MotorVoltage(0.0, 300.0, run_token=78))  # another run's
    assert check.accept(MotorVoltage(2.0, 2.0, run_token=77))
    assert (check.rejected, check.last_rejected_token) == (2, 78)
    level, message, values = check.status()
    assert level == 2 and message.startswith("2 command(s) on /motors/voltage_command without this run's token")
    assert values == {"rejected_commands": "2", "token_checked": "true", "last_rejected_token": "78"}


def test_token_zero_accepts_every_command() -> None:
    check = CommandTokenCheck(0)
    assert all(check.accept(MotorVoltage(0.0, 0.0, run_token=t)) for t in (0, 1, 2**64 - 1))
    assert check.rejected == 0 and check.status()[0] == 0


def test_a_growing_count_is_reported_at_the_first_rejection_then_once_a_second() -> None:
    check = CommandTokenCheck(5)
    due = []
    for step in range(150, 700):  # a foreign message every step from step 150
        check.accept(MotorVoltage(0.0, 0.0))
        if check.report_due(step):
            due.append((step, check.rejected))
    assert due == [(150, 1), (REPORT_PERIOD_STEPS, 51), (2 * REPORT_PERIOD_STEPS, 251), (3 * REPORT_PERIOD_STEPS, 451)]
    assert check.report_due(4 * REPORT_PERIOD_STEPS)  # steps 601..699 rejected since the last report
    assert not check.report_due(5 * REPORT_PERIOD_STEPS)  # nothing new since


def test_the_integrator_stamps_its_run_token_on_every_command() -> None:
    values = _values(**{"run.seed": 4})
    integrator = make_voltage_integrator(values)
    command, _fis = integrator.step(
        DriverInput(0.0, 0.5, 50.0), YawControl(0.0, 0.0, 0.0), SlipControl(0.0, 0.0, 0.0),
        TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 10.0), MotorFeedback(0.0, 0.0, 100.0, 100.0),
        WheelSpeeds(30.0, 30.0, 30.0, 30.0))
    assert command.run_token == derived_token("dlc100", values["run.mode"], 4)
    assert make_voltage_integrator(_values(**{"run.command_token": 0})).step(
        None, None, None, None)[0].run_token == 0  # no token, even on the fallback's command
