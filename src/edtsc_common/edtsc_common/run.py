"""Run settings shared by the launcher, the plant node, the integrator node and the in-process engine."""

from __future__ import annotations

from dataclasses import dataclass

from edtsc_common.params import ParamGroup, spec

MODES = ("off", "independent", "fis")
CLOCKS = ("lockstep", "realtime")
CONTROL_PERIOD = 0.005  # [s] the 5 ms control step of every node (200 Hz)
STEP_NS = 5_000_000  # [ns] the same, as the integer that header stamps are built from


@dataclass(frozen=True)
class RunParams(ParamGroup):
    mode: str = spec("-", choices=MODES)
    clock: str = spec("-", choices=CLOCKS)
    seed: int = spec("-", ge=0)
    duration: float = spec("s", ge=0.0)
    command_timeout: float = spec("s", gt=0.0)
    realtime_deadline: float = spec("s", gt=0.0)
    command_token: int = spec("-", ge=-1)  # edtsc_common.command_token.run_token resolves it


def step_stamp_ns(step: int) -> int:
    """Header stamp of control step k: t_k = k * 5 ms, exactly, as an integer of nanoseconds."""
    return step * STEP_NS
