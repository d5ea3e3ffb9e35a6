"""torque_observer_node: motor reaction-torque observer and slip-ratio estimator (paper eqs 5-20) as a ROS node.

Inputs per step: /motors/feedback, /wheels/speed, /imu/data, /driver/input (steering), and /estimation/lateral of
the previous step (body slip and road friction for the front-axle speed reference; not subscribed with
``torque_observer.lateral_input`` false, for a car without the lateral estimator). Output: /estimation/traction.
"""

from __future__ import annotations

import sys

from edtsc_common import signals as W
from edtsc_common import topics
from edtsc_common.ros_node import StepNode, run_node
from edtsc_common.ros_params import declare_config_parameters
from edtsc_estimators.factory import make_torque_observer

OK, WARN = 0, 1


class TorqueObserverNode(StepNode):
    def __init__(self) -> None:
        super().__init__(
            "torque_observer",
            inputs=(("feedback", topics.MOTOR_FEEDBACK), ("wheels", topics.WHEELS), ("imu", topics.IMU),
                    ("driver", topics.DRIVER)),
            outputs=(topics.TRACTION,),
        )
        values = declare_config_parameters(self)
        # warm-up on a throw-away instance (see signals.WARM_UP_IMU): no JIT stall in the first real step
        make_torque_observer(values).step(
            W.WARM_UP_FEEDBACK, W.WARM_UP_WHEELS, W.WARM_UP_IMU, W.WARM_UP_DRIVER, W.WARM_UP_LATERAL
        )
        self._core = make_torque_observer(values)
        lateral_input = self._core.params.lateral_input
        self.open_endpoints(previous_step_inputs=(("lateral", topics.LATERAL),) if lateral_input else ())

    def compute(self, inputs: dict) -> list:
        estimate = self._core.step(inputs["feedback"], inputs["wheels"], inputs["imu"], inputs["driver"],
                                   inputs.get("lateral"))
        if not estimate.valid:
            self.set_status(WARN, "non-finite input: last good estimate held")
        elif self._core.lateral_rejected:
            self.set_status(WARN, "lateral estimate invalid or non-finite: speed reference without body slip")
        else:
            self.set_status(OK, "ok")
        return [(topics.TRACTION.name, estimate)]


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node("torque_observer_node", TorqueObserverNode, args))


if __name__ == "__main__":
    main()
