"""The ``momtsp`` command line: ``momtsp demo``, ``solve``, ``replan``, ``train``, ``reproduce``, ``compare``,
``fronts``, ``export-instances`` and ``score``.

Each command's module is imported only when that command runs (``momtsp --help`` imports none of them,
``momtsp solve --method nsga2`` no torch)."""

from __future__ import annotations

import argparse
import os
import sys
from importlib import import_module
from importlib.util import find_spec
from pathlib import Path

__all__ = ["COMMANDS", "main", "version"]

#: command -> (its module in experiments.commands, its line in ``momtsp --help``)
COMMANDS = {
    "demo": ("demo", "solve a built-in N20A2 instance, print its front, write a PNG"),
    "solve": ("solve", "run one method on a dataset or TSPLIB instance"),
    "replan": ("replan", "re-plan a site's plan after events (a robot fails, targets appear)"),
    "train": ("train", "train the CAMO neural solver (resumable; torchrun for DDP)"),
    "reproduce": ("reproduce", "regenerate a table or figure of the paper (resumable)"),
    "compare": ("compare", "compare methods of a store or run files: tests, ranks, CD and EAF plots"),
    "fronts": ("fronts", "freeze a store's best-known fronts (the tables' reference) and say what changed"),
    "export-instances": ("export_instances", "write a set's instances (json or npz, each with its sha256) to hand out"),
    "score": ("score", "verify and score fronts made anywhere (their routes replayed), as a run file for compare"),
}


def version() -> str:
    """The release: ``momtsp_env/VERSION``, the file of ``momtsp_env.__version__``, read without importing it."""
    return Path(find_spec("momtsp_env").origin).with_name("VERSION").read_text().strip()


def _parser(command: str | None) -> argparse.ArgumentParser:
    """The parser, with the arguments of ``command`` alone (the others are listed, not imported)."""
    parser = argparse.ArgumentParser(prog="momtsp", description="Multi-objective multiple TSP tools")
    parser.add_argument("--version", action="version", version=f"momtsp {version()}")
    parser.add_argument(
        "--plugin",
        metavar="MODULE",
        action="append",
        help="import MODULE first, for the solvers it registers (before the command; also MOMTSP_PLUGINS=a,b)",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, text) in COMMANDS.items():
        sub_parser = sub.add_parser(name, help=text)
        if name == command:
            import_module(f"experiments.commands.{module}").add_arguments(sub_parser)
    return parser


def _plugins(argv: list[str]) -> tuple[list[str], list[str]]:
    """The ``--plugin MODULE`` (or ``--plugin=MODULE``) options before the command, and the rest of ``argv``."""
    modules, k = [], 0
    while k < len(argv) and argv[k].startswith("--plugin"):
        if argv[k] == "--plugin":
            if k + 1 == len(argv):
                break  # argparse says what is missing
            modules.append(argv[k + 1])
            k += 2
        else:
            modules.append(argv[k].partition("=")[2])
            k += 1
    return modules, argv[k:]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    modules, argv = _plugins(argv)
    if modules or os.environ.get("MOMTSP_PLUGINS"):  # solvers of the user's own modules (imported only then)
        from solvers import load_plugins

        try:
            load_plugins(modules)
        except ValueError as exc:
            print(f"momtsp: error: {exc}", file=sys.stderr)
            return 2
    command = next((a for a in argv if not a.startswith("-")), None)  # momtsp has no options of its own but --help
    parser = _parser(command if command in COMMANDS else None)
    args = parser.parse_args(argv)
    run = import_module(f"experiments.commands.{COMMANDS[args.command][0]}").run
    try:
        return run(args)
    except (ValueError, OSError, ImportError) as exc:  # OSError: a place that cannot be read or written, named
        # in its message; ImportError: an optional package a method needs, named with its install line
        parser.exit(2, f"momtsp {args.command}: error: {exc}\n")


if __name__ == "__main__":
    sys.exit(main())
