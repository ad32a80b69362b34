"""Command line: `dshumanoid run <scenario>`, `dshumanoid bench <name>` (also `python -m dshumanoid`)."""
from __future__ import annotations

import argparse
import importlib
import sys

# name -> (module, one-line description); modules are imported only when used.
SCENARIOS = {
    "grasp": ("dshumanoid.scenarios.grasp",
              "reach, squeeze, lift and hold the box; a person moves it, then takes it out of reach (MP4, plots, JSON)"),
    "model": ("dshumanoid.scenarios.model_summary", "load the iCub model, print a summary, plot its frames standing"),
}
BENCHMARKS = {
    "kinematics": ("dshumanoid.bench.kinematics", "FK / Jacobians / CoM: ours (Python and C++) against Pinocchio"),
    "ik": ("dshumanoid.bench.ik", "whole-body IK: one QP against DAQP/quadprog, full IK against pink"),
    "collision": ("dshumanoid.bench.collision", "self-collision: ours (C++, Python) against FCL C++ and python-fcl"),
    "scenario-grasp": ("dshumanoid.bench.scenario_grasp",
                       "grasp scenario without video: real-time factor, controller tick (estimate / DS / feasibility / IK / collision / rest)"),
    "lpvds": ("dshumanoid.bench.lpvds",
              "LPV-DS learning on the 26 LASA shapes (--data folder): errors, DTWD, stability, fit time; A-step vs cvxpy SDP"),
    "ds": ("dshumanoid.bench.ds", "LPV-DS evaluation (K=8, M=2,3) against NumPy; one grasp-DS step"),
}


def _table(entries: dict) -> str:
    return "\n".join(f"  {name:<14} {desc}" for name, (_, desc) in entries.items())


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dshumanoid", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario", description="scenarios:\n" + _table(SCENARIOS),
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("scenario", help="scenario name (see `dshumanoid list`)")
    run.add_argument("--out", default=None, help="output folder (default: out/<scenario>)")
    run.add_argument("--model", default=None, help="icub-models robot name (default iCubGazeboV2_5)")
    bench = sub.add_parser("bench", help="run a benchmark", description="benchmarks:\n" + _table(BENCHMARKS),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    bench.add_argument("name", help="benchmark name (see `dshumanoid list`)")
    bench.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    bench.add_argument("--samples", type=int, default=None,
                       help="number of random configurations (scenario-grasp: simulated seconds)")
    bench.add_argument("--seed", type=int, default=0)
    bench.add_argument("--data", default=None, help="dataset folder for benchmarks that read one (lpvds: LASA .mat files)")
    sub.add_parser("list", help="list scenarios and benchmarks")
    return parser


def _lookup(kind: str, entries: dict, name: str):
    if name not in entries:
        raise SystemExit(f"dshumanoid: unknown {kind} {name!r}; available: {', '.join(entries)}")
    return importlib.import_module(entries[name][0])


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "list":
        print("scenarios:\n" + _table(SCENARIOS) + "\nbenchmarks:\n" + _table(BENCHMARKS))
        return 0
    if args.command == "run":
        module = _lookup("scenario", SCENARIOS, args.scenario)
        return module.main(out=args.out or f"out/{args.scenario}", model_name=args.model)
    module = _lookup("benchmark", BENCHMARKS, args.name)
    extra = {"data": args.data} if args.data else {}
    return module.main(json_output=args.json, samples=args.samples, seed=args.seed, **extra)


if __name__ == "__main__":
    sys.exit(main())
