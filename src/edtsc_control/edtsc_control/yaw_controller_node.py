"""yaw_controller_node: reference yaw model (eqs 24-25) and yaw PI with N_t compensation (eq. 23) as a ROS node.

Inputs per step: /imu/data, /driver/input, /wheels/speed, /estimation/lateral. Output: /control/yaw.
"""

from __future__ import annotations

import sys

from edtsc_common import signals as W
from edtsc_common import topics
from edtsc_common.ros_node import StepNode, run_node
from edtsc_common.ros_params import declare_config_parameters
from edtsc_control.factory import make_yaw_controller


class YawControllerNode(StepNode):
    def __init__(self) -> None:
        super().__init__(
            "yaw_controller",
            inputs=(("imu", topics.IMU), ("driver", topics.DRIVER), ("wheels", topics.WHEELS),
                    ("lateral", topics.LATERAL)),
            outputs=(topics.YAW,),
        )
        values = declare_config_parameters(self)
        # warm-up on a throw-away instance (see signals.WARM_UP_IMU): no JIT stall in the first real step
        make_yaw_controller(values).step(
            W.WARM_UP_IMU, W.WARM_UP_DRIVER, W.WARM_UP_WHEELS, W.WARM_UP_LATERAL
        )
        self._core = make_yaw_controller(values)
        self.open_endpoints()

    def compute(self, inputs: dict) -> list:
        control = self._core.step(inputs["imu"], inputs["driver"], inputs["wheels"], inputs["lateral"])
        return [(topics.YAW.name, control)]


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node("yaw_controller_node", YawControllerNode, args))


if __name__ == "__main__":
    main()
