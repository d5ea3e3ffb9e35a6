"""``edtsc``: the umbrella command of EDTSC-SIL (thin shells over edtsc_bringup.api).

Errors in use are one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path

from edtsc_bringup.api.topic_map import ESTIMATOR_CHOICES
from edtsc_common.errors import EdtscError

EXIT_USAGE = 2

# Each command's function takes the parsed options as typed keyword arguments (the argparse dests).
COMMANDS: dict[str, tuple[str, str]] = {
    "sim": ("edtsc_bringup.api.sim", "sim_command"),
    "report": ("edtsc_bringup.api.report", "report_command"),
    "bench": ("edtsc_bringup.api.bench", "bench_command"),
    "replay": ("edtsc_bringup.api.replay", "replay_command"),
    "play": ("edtsc_bringup.api.play", "play_command"),
    "tune": ("edtsc_bringup.api.tune", "tune_command"),
    "design": ("edtsc_bringup.api.design", "design_command"),
    "faults": ("edtsc_bringup.api.fault_matrix", "faults_command"),
    "sweep": ("edtsc_bringup.api.sweep", "sweep_command"),
    "tune-control": ("edtsc_bringup.api.tune_control", "tune_control_command"),
    "demo": ("edtsc_bringup.api.demo", "demo_command"),
}


class OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse prints usage + message; the project wants one line
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override any parameter by its dotted key (repeatable), e.g. road.mu=0.4")
    p.add_argument("--params", dest="params_files", action="append", default=[], type=Path, metavar="FILE",
                   help="YAML parameter file(s), applied after config/ defaults and before --set")


def _add_topic_map(p: argparse.ArgumentParser, *, help_suffix: str = "") -> None:
    p.add_argument("--topic-map", dest="topic_map", action="append", default=[], metavar="NAME=TOPIC",
                   help="where the bag keeps an input or output, e.g. imu=/car/imu (NAMEs: imu, wheels, feedback, "
                   f"driver, ground_truth, traction, lateral){help_suffix}")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="edtsc", description="EDTSC-SIL: electronic differential with traction and "
                           "stability control, software in the loop on ROS 2 Jazzy.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    _add_sim_command(sub)
    _add_report_command(sub)
    _add_bench_command(sub)
    _add_replay_command(sub)
    _add_play_command(sub)
    _add_tune_command(sub)
    _add_design_command(sub)
    _add_faults_command(sub)
    _add_sweep_command(sub)
    _add_tune_control_command(sub)
    _add_demo_command(sub)
    return parser


def _add_sim_command(sub) -> None:
    sim = sub.add_parser("sim", help="run one closed-loop scenario and record it to an MCAP bag")
    sim.add_argument("--scenario", default=None, help="scenario name (config/scenarios/NAME.yaml)")
    sim.add_argument("--mode", choices=("off", "independent", "fis"), default=None)
    sim.add_argument("--clock", choices=("lockstep", "realtime"), default=None)
    sim.add_argument("--engine", choices=("ros", "inprocess"), default="ros")
    sim.add_argument("--compose", choices=("none", "stack"), default="none",
                     help="stack: the five estimator and controller nodes in one process (edtsc_stack)")
    sim.add_argument("--rt-priority", dest="realtime_priority", type=int, default=0, metavar="P",
                     help="realtime ROS runs: the plant and the core nodes SCHED_FIFO at priority P (1-99; root "
                          "or CAP_SYS_NICE), as a car runs its control loop; default 0: ordinary scheduling")
    sim.add_argument("--seed", type=int, default=None)
    sim.add_argument("--duration", type=float, default=None, help="sim time [s]; default: the scenario's")
    sim.add_argument("--out", type=Path, required=True, help="bag directory to create")
    sim.add_argument("--fault", dest="faults", action="append", default=[], metavar="SPEC",
                     help="inject a fault on the wire, repeatable: imu.dropout@T:D, imu.nan@T:D, imu.bias@T[:B], "
                          "wheels.stuck@T:D[:W], wheels.loss@T:D:P, feedback.delay@T:D:MS, driver.burst_loss@T:N "
                          "(edtsc_common/faults.py; in-process engine)")
    _add_run_options(sim)


def _add_report_command(sub) -> None:
    report = sub.add_parser("report", help="Table IV metrics and figures from a bag")
    report.add_argument("bag", type=Path)
    report.add_argument("--baseline", type=Path, default=None, help="bag to compute reductions against")
    report.add_argument("--json", dest="json_path", type=Path, default=None, help="write the metrics as JSON")
    report.add_argument("--plots", type=Path, default=None, help="directory for PNG figures")


def _add_bench_command(sub) -> None:
    bench = sub.add_parser("bench", help="print benchmark figures")
    bench.add_argument("target", choices=("plant", "fis", "graph", "estimators", "inprocess", "realtime"))
    bench.add_argument("--seconds", type=float, default=20.0,
                       help="realtime: seconds of each realtime run (four runs; the issue's target: 60)")
    bench.add_argument("--rt-priority", dest="realtime_priority", type=int, default=50, metavar="P",
                       help="realtime: the SCHED_FIFO priority of the two FIFO shapes")


def _add_replay_command(sub) -> None:
    replay = sub.add_parser("replay", help="re-run the estimators offline over a bag's recorded inputs and score them")
    replay.add_argument("bag", type=Path)
    replay.add_argument("--estimator", choices=ESTIMATOR_CHOICES, default="all")
    replay.add_argument("--out", type=Path, required=True, help="output bag directory to create")
    replay.add_argument("--json", dest="json_path", type=Path, default=None,
                        help="write the result (metrics, score) as JSON")
    replay.add_argument("--sync", choices=("exact", "latest"), default="exact",
                        help="input pairing: exact stamps (a SIL bag) or the IMU with the newest other samples "
                             "(a car's bag, sensors stamped apart), as the nodes' sync.policy")
    _add_run_options(replay)
    _add_topic_map(replay)


def _add_play_command(sub) -> None:
    play = sub.add_parser("play", help="publish a bag's topics over ROS with their timing, plus /clock")
    play.add_argument("bag", type=Path)
    play.add_argument("--rate", type=float, default=1.0, help="playback speed factor (ignored with --lockstep)")
    play.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                      help="topics (or NAMEs) to publish; default: every topic of the bag except /clock")
    play.add_argument("--lockstep", action="store_true",
                      help="publish each step once the running estimator nodes have answered the previous one")
    play.add_argument("--wait", type=float, default=10.0, metavar="SECONDS",
                      help="how long to wait for subscribers before playing (then plays anyway; 0: no wait), with "
                      "--lockstep for the estimator nodes to appear and to answer each step (then an error)")
    _add_topic_map(play, help_suffix=" (published under the contract name)")


def _add_tune_command(sub) -> None:
    tune = sub.add_parser("tune", help="sweep estimator parameters over a bag in parallel and rank them")
    tune.add_argument("bag", type=Path)
    tune.add_argument("--grid", action="append", required=True, metavar="KEY=V1,V2,...",
                      help="values of one parameter to sweep (repeatable: the grid is their product)")
    tune.add_argument("--estimator", choices=ESTIMATOR_CHOICES, default=None,
                      help="estimators to run and score; default: those whose parameters the grid sweeps")
    tune.add_argument("--out", type=Path, required=True, help="directory to create for tune.csv/.json/.png")
    tune.add_argument("--jobs", type=int, default=None, help="worker processes (default: every CPU core)")
    tune.add_argument("--top", type=int, default=20, help="rows of the printed ranking")
    tune.add_argument("--backend", choices=("process", "ray"), default="process",
                      help="a local process pool (default) or Ray, local or the cluster at --address")
    tune.add_argument("--address", default=None, help="with --backend ray: join this Ray cluster (e.g. auto, "
                      "HOST:6379); default: start a local Ray with --jobs CPUs")
    _add_run_options(tune)
    _add_topic_map(tune)


def _add_design_command(sub) -> None:
    design = sub.add_parser("design", help="the yaw-loop design study: identification, lags, margins, ideal bound")
    design.add_argument("--out", type=Path, required=True, help="directory for design.json and the PNG figures")
    design.add_argument("--no-bound", action="store_true", help="skip the closed-loop ideal-actuator runs")


def _add_faults_command(sub) -> None:
    faults = sub.add_parser("faults", help="the fault matrix (issue 15): every wire fault on dlc100 and track in "
                            "mode fis, in process; --report prints the README table")
    faults.add_argument("--report", action="store_true", required=True, help="run the matrix and print its table")
    faults.add_argument("--scenario", action="append", default=None, help="scenario (repeatable; default: "
                        "dlc100 and track)")
    faults.add_argument("--out", type=Path, default=None, help="also write the table to this Markdown file")
    faults.add_argument("--ros", action="store_true", help="also the ROS engine's rows (the same scenarios: every "
                        "fault of the matrix plus node.kill of the lateral estimator and of the integrator, on the "
                        "lockstep graph; 35-60 s each here)")


def _add_sweep_command(sub) -> None:
    sweep = sub.add_parser("sweep", help="closed-loop in-process runs over scenarios x grid/sampled keys x seeds, "
                           "on Ray; one row per run in OUT/runs.csv (resumable)")
    sweep.add_argument("--scenario", action="append", required=True, help="scenario name (repeatable)")
    sweep.add_argument("--mode", choices=("off", "independent", "fis"), default="fis")
    sweep.add_argument("--baseline-mode", choices=("off", "independent", "fis"), default=None,
                       help="also run each point in this mode; the row gets its metrics and the reductions")
    sweep.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                       help="values of one dotted key (repeatable: the grid is their product)")
    sweep.add_argument("--sample", action="append", default=[], metavar="KEY=LO:HI",
                       help="a key drawn uniformly from [LO, HI] (repeatable), --samples times")
    sweep.add_argument("--samples", type=int, default=0, help="number of random draws of the --sample keys")
    sweep.add_argument("--sample-seed", type=int, default=0, help="seed of the --sample draws")
    sweep.add_argument("--seeds", default="1", help="run.seed values: N, N-M or a comma list (default 1)")
    sweep.add_argument("--duration", type=float, default=None, help="sim time [s] of every run")
    sweep.add_argument("--out", type=Path, required=True, help="sweep directory (created, or resumed)")
    sweep.add_argument("--no-bag", action="store_true", help="metrics only: no bags written (same numbers)")
    sweep.add_argument("--workers", type=int, default=None,
                       help="CPUs of the embedded local Ray (default: every core)")
    sweep.add_argument("--address", default=None, help="join an existing Ray cluster (auto, HOST:6379, "
                       "ray://HOST:10001) instead of starting a local one")
    sweep.add_argument("--retry-failed", action="store_true", help="when resuming, run the failed runs again")
    _add_run_options(sweep)


def _add_tune_control_command(sub) -> None:
    tc = sub.add_parser("tune-control", help="optimise the control gains in closed loop (Optuna, parallel workers)")
    tc.add_argument("--out", type=Path, required=True, help="directory to create for trials.csv/.json, pareto.*")
    tc.add_argument("--mode", choices=("fis", "independent"), default="fis", help="the controller to tune")
    tc.add_argument("--trials", type=int, default=24, help="number of trials")
    tc.add_argument("--jobs", type=int, default=None, help="worker processes (default: every CPU core)")
    tc.add_argument("--seed", type=int, default=1, help="seed of the sampler")
    tc.add_argument("--space", action="append", default=[], metavar="KEY=LO:HI[:log]",
                    help="a parameter's search range (repeatable); default: the mode's gains")
    _add_run_options(tc)


def _add_demo_command(sub) -> None:
    demo = sub.add_parser("demo", help="the paper's comparison: track, dlc40, dlc100 with FIS off and on")
    demo.add_argument("--out", type=Path, default=Path("bags/demo"), help="directory for bags and figures")
    demo.add_argument("--engine", choices=("ros", "inprocess"), default="ros")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    options = vars(args)
    command = options.pop("command")
    module_name, function_name = COMMANDS[command]
    try:
        # Imported on use: `edtsc report` should not pay for rclpy, Ray or Optuna.
        function = getattr(importlib.import_module(module_name), function_name)
        return function(**options)
    except EdtscError as exc:
        print(f"edtsc {command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"edtsc {command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
