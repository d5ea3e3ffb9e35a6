"""The inverters' command timeout (issue 15): what the plant applies when no valid command comes for a step. No rclpy.

A real inverter whose set-points stop (its controller crashed, the bus is down) does not hold the last one for
ever: after its command timeout it goes to zero torque and reports the fault. The plant models that, with the
same rule in both engines:

- lockstep (the in-process engine, and plant_node under ``run.clock: lockstep``): time is the steps, so the step is
  the deadline. A command known not to come for step k is lost at step k and the step runs on the safe command.
  The in-process engine knows it when the integrator published nothing (``node.kill@T:integrator``); plant_node
  knows it from the fault relay's notice of step k naming its command topic (edtsc_common.fault_wire), never by
  waiting on the wall clock, so the run stays deterministic and equals the in-process one.
- realtime (plant_node's 200 Hz timer): the latest accepted command is held while its age on the node's ROS clock
  is at most ``plant.command_timeout`` [s]; older, the step runs on the safe command. Before the first command
  the plant holds zero torque as before, not counted as lost (nothing has started yet).

The **safe command** is zero torque (:func:`safe_command`): with ``command.interface: voltage`` the motors'
back-EMF V = K_b omega_m at the true shaft speeds (eq. 2 at zero current; PlantSimulator.zero_torque_command), not
0 V, which at speed brakes at the current limit; with ``current`` a 0 A set-point for the inverter's current loop.

Each lost step is counted (:attr:`CommandTimeout.lost`); /diagnostics gets ``plant/command_timeout``
(:meth:`CommandTimeout.status`: ERROR naming the lost command topic and the step while commands are lost) at the
first lost step, at most once a second of sim time while the count grows, and when commands come back. The plant's
/sim/step_timing of a lost step says ``deadline_missed`` with ``command_age`` -1 and ``command_step`` 0 (the
realtime plant's existing convention for "no command applied"). The ground truth has no field for it (it is the
car's state, and a new field would change every bag).
"""

from __future__ import annotations

from edtsc_common.command_token import REPORT_PERIOD_STEPS
from edtsc_common.signals import MotorCurrent, MotorVoltage, StepTiming

__all__ = ["STATUS_NAME", "CommandTimeout", "lost_step_timing", "safe_command"]

STATUS_NAME = "plant/command_timeout"  # the plant's /diagnostics status for lost commands


def safe_command(plant, interface: str) -> MotorVoltage | MotorCurrent:
    """Zero torque for ``plant`` (a PlantSimulator) at its current state: K_b omega_m [V] per motor with the
    ``voltage`` interface, 0 A set-points with ``current`` (module docstring)."""
    if interface == "current":
        return MotorCurrent(left=0.0, right=0.0)
    return plant.zero_torque_command()


def lost_step_timing(step: int) -> StepTiming:
    """The plant's /sim/step_timing of a step that ran on the safe command (module docstring)."""
    return StepTiming(step=step, command_age=-1.0, deadline_missed=True, command_step=0)


class CommandTimeout:
    """The plant's record of lost commands and its timeout rule (module docstring).

    Parameters
    ----------
    topic : str
        The command topic (``/motors/voltage_command`` or ``/motors/current_command``), named in the status.
    timeout : float
        ``plant.command_timeout`` [s]: the realtime rule's largest age of a held command.

    Attributes
    ----------
    lost : int
        Steps that ran on the safe command because their command was lost.
    active : bool
        True while commands are lost (from a lost step until the next applied command).
    """

    def __init__(self, topic: str, timeout: float) -> None:
        if not timeout > 0.0:
            raise ValueError(f"plant.command_timeout: must be > 0 s, got {timeout!r}")
        self.topic = topic
        self.timeout_ns = round(timeout * 1e9)
        self.lost = 0
        self.active = False
        self.first_lost_step: int | None = None
        self.last_lost_step: int | None = None
        self.resumed_step: int | None = None
        self._withheld: set[int] = set()
        self._reported = (0, False)  # (lost, active) in the last report

    # --- lockstep: a notice says the command of a step will not come ----------------------------------------
    def withhold(self, step: int) -> None:
        """The command of ``step`` will not come (a notice; it may arrive before the plant waits for the step)."""
        self._withheld.add(step)

    def withheld(self, step: int) -> bool:
        """True if the command of ``step`` is known not to come."""
        return step in self._withheld

    # --- realtime: the age of the held command ---------------------------------------------------------------
    def expired(self, now_ns: int, arrival_ns: int | None) -> bool:
        """True if a command that arrived at ``arrival_ns`` [ns, ROS clock] is too old to apply at ``now_ns``
        (None: no command yet, which is not a loss)."""
        return arrival_ns is not None and now_ns - arrival_ns > self.timeout_ns

    # --- what happened at a step -----------------------------------------------------------------------------
    def lose(self, step: int) -> None:
        """Step ``step`` runs on the safe command."""
        self._withheld.discard(step)
        self.lost += 1
        if not self.active:
            self.active = True
            self.first_lost_step = step
        self.last_lost_step = step

    def applied(self, step: int) -> None:
        """Step ``step`` runs on a valid command."""
        if self.active:
            self.active = False
            self.resumed_step = step

    def report_due(self, step: int) -> bool:
        """Whether :meth:`status` should go out at ``step``: when commands are first lost or come back, and every
        :data:`~edtsc_common.command_token.REPORT_PERIOD_STEPS` steps while the count grows."""
        if (self.lost, self.active) == self._reported:
            return False
        if self.active != self._reported[1] or step % REPORT_PERIOD_STEPS == 0:
            self._reported = (self.lost, self.active)
            return True
        return False

    def status(self) -> tuple[int, str, dict[str, str]]:
        """(level 0 OK / 1 WARN / 2 ERROR, message naming the lost command, key values) for /diagnostics."""
        values = {"lost_commands": str(self.lost), "command_topic": self.topic,
                  "timeout": f"{self.timeout_ns * 1e-9:g}"}
        if self.lost == 0:
            return 0, f"every step had its {self.topic}", values
        values.update(first_lost_step=str(self.first_lost_step), last_lost_step=str(self.last_lost_step))
        if self.active:
            return 2, (f"no {self.topic} since step {self.first_lost_step} (last lost: step {self.last_lost_step}): "
                       f"zero torque applied (the motors' back-EMF, no current); {self.lost} step(s) lost in the "
                       "run"), values
        values["resumed_step"] = str(self.resumed_step)
        return 1, (f"{self.topic} back at step {self.resumed_step} after {self.lost} step(s) on zero torque"), values
