"""The ``momtsp`` command line: ``momtsp demo``, ``solve``, ``replan``, ``train`` and ``reproduce``."""

from __future__ import annotations

import argparse
import sys

from experiments.commands import demo, replan, reproduce, solve, train


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="momtsp", description="Multi-objective multiple TSP tools")
    sub = parser.add_subparsers(dest="command", required=True)
    demo.add_arguments(sub.add_parser("demo", help="solve a built-in N20A2 instance, print its front, write a PNG"))
    solve.add_arguments(sub.add_parser("solve", help="run one method on a dataset or TSPLIB instance"))
    replan.add_arguments(sub.add_parser("replan", help="re-plan a site's plan after events (a robot fails, targets appear)"))
    train.add_arguments(sub.add_parser("train", help="train the CAMO neural solver (resumable; torchrun for DDP)"))
    reproduce.add_arguments(sub.add_parser("reproduce", help="regenerate a table or figure of the paper (resumable)"))
    args = parser.parse_args(argv)
    commands = {"demo": demo.run, "solve": solve.run, "replan": replan.run, "train": train.run, "reproduce": reproduce.run}
    try:
        return commands[args.command](args)
    except (ValueError, FileNotFoundError, FileExistsError) as exc:
        parser.exit(2, f"momtsp {args.command}: error: {exc}\n")


if __name__ == "__main__":
    sys.exit(main())
