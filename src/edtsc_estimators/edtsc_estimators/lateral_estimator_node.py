"""lateral_estimator_node: RLS cornering stiffness and adaptive body-slip observer (paper eqs 26-41) as a ROS node.

Inputs per step: /imu/data, /driver/input (steering), /wheels/speed (speed), /motors/feedback (N_z from the
motor currents). Output: /estimation/lateral.
"""

from __future__ import annotations

import sys

from edtsc_common import signals as W
from edtsc_common import topics
from edtsc_common.ros_node import StepNode, run_node
from edtsc_common.ros_params import declare_config_parameters
from edtsc_estimators.factory import make_lateral_estimator

OK, WARN = 0, 1


class LateralEstimatorNode(StepNode):
    def __init__(self) -> None:
        super().__init__(
            "lateral_estimator",
            inputs=(("imu", topics.IMU), ("driver", topics.DRIVER), ("wheels", topics.WHEELS),
                    ("feedback", topics.MOTOR_FEEDBACK)),
            outputs=(topics.LATERAL,),
        )
        values = declare_config_parameters(self)
        # warm-up on a throw-away instance (see signals.WARM_UP_IMU): no JIT stall in the first real step
        make_lateral_estimator(values).step(
            W.WARM_UP_IMU, W.WARM_UP_DRIVER, W.WARM_UP_WHEELS, W.WARM_UP_FEEDBACK
        )
        self._core = make_lateral_estimator(values)
        self.open_endpoints()

    def compute(self, inputs: dict) -> list:
        estimate = self._core.step(inputs["imu"], inputs["driver"], inputs["wheels"], inputs["feedback"])
        if estimate.valid:
            self.set_status(OK, "ok")
        else:
            self.set_status(WARN, "non-finite input: last good estimate held")
        return [(topics.LATERAL.name, estimate)]


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node("lateral_estimator_node", LateralEstimatorNode, args))


if __name__ == "__main__":
    main()
