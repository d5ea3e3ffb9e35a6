"""slip_controller_node: per-wheel slip-ratio PID (direct torque control, paper Fig. 5) as a ROS node.

Inputs per step: /estimation/traction, /driver/input. Output: /control/slip.
"""

from __future__ import annotations

import sys

from edtsc_common import signals as W
from edtsc_common import topics
from edtsc_common.ros_node import StepNode, run_node
from edtsc_common.ros_params import declare_config_parameters
from edtsc_control.factory import make_slip_controller


class SlipControllerNode(StepNode):
    def __init__(self) -> None:
        super().__init__(
            "slip_controller",
            inputs=(("traction", topics.TRACTION), ("driver", topics.DRIVER)),
            outputs=(topics.SLIP,),
        )
        values = declare_config_parameters(self)
        # warm-up on a throw-away instance (see signals.WARM_UP_IMU): no JIT stall in the first real step
        make_slip_controller(values).step(
            W.WARM_UP_TRACTION, W.WARM_UP_DRIVER
        )
        self._core = make_slip_controller(values)
        self.open_endpoints()

    def compute(self, inputs: dict) -> list:
        return [(topics.SLIP.name, self._core.step(inputs["traction"], inputs["driver"]))]


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node("slip_controller_node", SlipControllerNode, args))


if __name__ == "__main__":
    main()
