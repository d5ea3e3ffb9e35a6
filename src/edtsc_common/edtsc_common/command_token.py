"""Command integrity (issue 15): the run token on /motors/voltage_command, and the plant's check of it. No rclpy.

A second publisher on the motor-command topic (another process on the same ROS domain: a forgotten test node, a
second stack, ``ros2 topic pub``) must not move the car unnoticed. rclpy 7.1.6's ``MessageInfo`` carries no
publisher GID (its keys: source and received timestamps, publication and reception sequence numbers), so the
plant cannot tell publishers apart by the middleware; and SROS2, which would let only the integrator publish the
topic, is not available on these machines (README). Instead each command carries a **run token**
(``MotorVoltage.run_token``) that the integrator stamps on every command it publishes, and the plant applies only
commands carrying its own token; it rejects, counts and reports the others (:class:`CommandTokenCheck`).

The token is the parameter ``run.command_token`` (config/run.yaml), resolved by :func:`run_token`:

- ``-1`` (the default): derived from the run, the low 63 bits of SHA-256 of ``edtsc-sil/<scenario>/<mode>/<seed>``
  (never 0). Both ends compute it from their own parameters, so the SIL launcher, a bare ``ros2 run`` of the
  nodes with one params file and the in-process engine agree with no hand-over, and a lockstep bag (which records
  the token in every command) reproduces bit for bit and stays equal between the engines. A random token per run
  would break both.
- ``0``: no check. The integrator stamps 0 and the plant accepts every command (its pre-issue-15 behaviour).
- ``1 .. 2**63 - 1``: that token (a ROS integer parameter is int64, hence 63 bits).

What it is not: a secret. Anyone who knows the scenario, mode and seed can compute the token; it catches an
unintended publisher (which sends no token, 0, or another run's), not an attacker. Authenticating the publisher
is SROS2's job (README, "Command integrity").
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from typing import Any

from edtsc_common.errors import ParameterError

__all__ = ["DERIVED", "NO_CHECK", "REPORT_PERIOD_STEPS", "CommandTokenCheck", "derived_token", "run_token"]

DERIVED = -1  # run.command_token: derive the token from scenario, mode and seed
NO_CHECK = 0  # run.command_token: no token, no check
_MAX_TOKEN = 2**63 - 1  # a ROS integer parameter is int64
REPORT_PERIOD_STEPS = 200  # [steps] a growing rejection count is reported at most once a second of sim time


def _plain(value: Any) -> Any:
    return getattr(value, "value", value)  # a Config maps keys to Entry objects


def derived_token(scenario: str, mode: str, seed: int) -> int:
    """The run's token [-]: the low 63 bits of SHA-256 of ``edtsc-sil/<scenario>/<mode>/<seed>``, 1 if they are 0."""
    digest = hashlib.sha256(f"edtsc-sil/{scenario}/{mode}/{int(seed)}".encode()).digest()
    return (int.from_bytes(digest[:8], "little") & _MAX_TOKEN) or 1


def run_token(values: Mapping[str, Any]) -> int:
    """The token of the run configured by ``values`` (dotted keys): ``run.command_token`` resolved as the module
    docstring says. A bad value is a ParameterError naming the key."""
    configured = _plain(values["run.command_token"])
    if isinstance(configured, bool) or not isinstance(configured, int) or not DERIVED <= configured <= _MAX_TOKEN:
        raise ParameterError(f"run.command_token: must be an integer, -1 (derived from the run), 0 (no check) or "
                             f"1..{_MAX_TOKEN}, got {configured!r}")
    if configured != DERIVED:
        return configured
    return derived_token(str(_plain(values["scenario.name"])), str(_plain(values["run.mode"])),
                         int(_plain(values["run.seed"])))


class CommandTokenCheck:
    """The plant's gate on /motors/voltage_command: accept a command only with the run's token; count the rest.

    Parameters
    ----------
    token : int
        The run's token (:func:`run_token`); 0 accepts every command.

    Attributes
    ----------
    rejected : int
        Commands rejected so far (foreign: no token or another one).
    last_rejected_token : int or None
        The token of the last rejected command (0: it carried none).
    """

    def __init__(self, token: int) -> None:
        self.token = int(token)
        self.rejected = 0
        self.last_rejected_token: int | None = None
        self._reported = 0  # the count in the last report

    def accept(self, command: Any) -> bool:
        """True if ``command`` (a MotorVoltage) may be applied; otherwise it is counted and False."""
        if self.token == NO_CHECK or command.run_token == self.token:
            return True
        self.rejected += 1
        self.last_rejected_token = int(command.run_token)
        return False

    def report_due(self, step: int) -> bool:
        """Whether the status should be published at ``step``: at the first rejection, then every
        :data:`REPORT_PERIOD_STEPS` steps while the count grows (not once per foreign message at 200 Hz)."""
        if self.rejected == self._reported:
            return False
        if self._reported == 0 or step % REPORT_PERIOD_STEPS == 0:
            self._reported = self.rejected
            return True
        return False

    def status(self) -> tuple[int, str, dict[str, str]]:
        """(level 0 OK / 2 ERROR, message naming the count, key values) for /diagnostics."""
        values = {"rejected_commands": str(self.rejected), "token_checked": str(self.token != NO_CHECK).lower()}
        if self.rejected == 0:
            return 0, "every command carried this run's token", values
        values["last_rejected_token"] = str(self.last_rejected_token)
        return 2, (f"{self.rejected} command(s) on /motors/voltage_command without this run's token rejected "
                   f"(a foreign publisher; last token {self.last_rejected_token})"), values
