"""integrator_node: differential action (eqs 42-44) and the FIS integrator (Table II) as a ROS node.

Inputs per step: /driver/input, /control/yaw, /control/slip, /estimation/traction. Outputs:
/motors/voltage_command (saturated, always finite) and /control/fis. The mode (off | independent | fis) is the
parameter run.mode.
"""

from __future__ import annotations

import sys

from edtsc_common import signals as W
from edtsc_common import topics
from edtsc_common.ros_node import StepNode, run_node
from edtsc_common.ros_params import declare_config_parameters
from edtsc_control.factory import make_voltage_integrator

OK, WARN = 0, 1


class IntegratorNode(StepNode):
    def __init__(self) -> None:
        super().__init__(
            "integrator",
            inputs=(("driver", topics.DRIVER), ("yaw", topics.YAW), ("slip", topics.SLIP),
                    ("traction", topics.TRACTION)),
            outputs=(topics.VOLTAGE, topics.FIS),
        )
        values = declare_config_parameters(self)
        # warm-up on a throw-away instance (see signals.WARM_UP_IMU): no JIT stall in the first real step
        make_voltage_integrator(values).step(
            W.WARM_UP_DRIVER, W.WARM_UP_YAW, W.WARM_UP_SLIP, W.WARM_UP_TRACTION
        )
        self._core = make_voltage_integrator(values)
        self.open_endpoints()

    def compute(self, inputs: dict) -> list:
        command, fis = self._core.step(inputs["driver"], inputs["yaw"], inputs["slip"], inputs["traction"])
        rejected = getattr(self._core, "rejected_inputs", 0)
        if rejected:
            self.set_status(WARN, f"{rejected} step(s) with non-finite inputs: fell back to a finite command")
        return [(topics.VOLTAGE.name, command), (topics.FIS.name, fis)]


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node("integrator_node", IntegratorNode, args))


if __name__ == "__main__":
    main()
