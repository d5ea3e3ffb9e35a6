"""Building every core of the closed loop from one parameter set: the one place the engine and the nodes share."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from edtsc_common import topics
from edtsc_common.command_token import CommandTokenCheck, run_token
from edtsc_common.errors import ParameterError
from edtsc_common.node_specs import core_nodes
from edtsc_common.run import RunParams
from edtsc_plant.command_timeout import CommandTimeout
from edtsc_plant.params import load_plant_params
from edtsc_plant.simulator import PlantSimulator


@dataclass
class ClosedLoop:
    """The plant and the five cores of the node graph (field names: the node names of node_specs.NODES), and the
    plant's check of the commands' run token (``command_check``, as plant_node's: edtsc_common.command_token) and
    its inverters' command timeout (``command_timeout``: edtsc_plant.command_timeout)."""

    plant: PlantSimulator
    torque_observer: Any
    lateral_estimator: Any
    yaw_controller: Any
    slip_controller: Any
    integrator: Any
    run: RunParams
    command_check: CommandTokenCheck
    command_timeout: CommandTimeout

    def core(self, name: str) -> Any:
        """The core of the node called ``name`` in node_specs.NODES."""
        return getattr(self, name)


def build_closed_loop(values: Mapping[str, Any]) -> ClosedLoop:
    """The plant and every core node's core (node_specs.NODES ``make_core``) from flat parameter ``values``;
    ``plant.ideal_yaw_moment`` needs ``run.mode`` off (ParameterError): the yaw moment then reaches the body
    directly, and the motors must get the differential action alone."""
    run = RunParams.from_values(values, prefix="run")
    plant_params = load_plant_params(values)
    if plant_params.plant.ideal_yaw_moment and run.mode != "off":
        raise ParameterError(f"plant.ideal_yaw_moment: needs run.mode off (the motors get the differential action "
                             f"alone, N_z goes straight to the body), got mode {run.mode}")
    return ClosedLoop(plant=PlantSimulator(plant_params, seed=run.seed), run=run,
                      command_check=CommandTokenCheck(run_token(values)),
                      command_timeout=CommandTimeout(topics.command_topic(values).name,
                                                     plant_params.plant.command_timeout),
                      **{spec.name: spec.build_core(values) for spec in core_nodes()})
