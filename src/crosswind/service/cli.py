"""``crosswind`` command line: one module per subcommand, imported only when it is used.

Each subcommand module exposes ``add_arguments(parser)`` and ``run(args) -> int``, so start-up
stays fast and a broken optional dependency of one command cannot break the others.
"""

from __future__ import annotations

import argparse
import importlib
import pathlib
import sys
from collections.abc import Callable, Sequence

# name -> (module, one-line help). Keep sorted by name.
COMMANDS: dict[str, tuple[str, str]] = {
    "campaign": ("crosswind.sim.cmd_campaign", "Monte Carlo landing campaign (in-process)"),
    "check-config": ("crosswind.service.cmd_check", "validate the daemon configuration and exit"),
    "demo": ("crosswind.sim.cmd_demo", "SITL plant + daemon on loopback: land, report, plot"),
    "log": ("crosswind.service.cmd_log", "summarise a flight's decision logs, engagement by "
            "engagement"),
    "params": ("crosswind.service.cmd_params", "export / import / document the parameters"),
    "plan": ("crosswind.service.cmd_plan", "print and plot a landing pattern"),
    "run": ("crosswind.service.cmd_run", "run the guidance daemon"),
    "sim": ("crosswind.sim.cmd_sim", "one closed-loop flight in-process from a scenario file"),
}


def write_plot(prog: str, draw: Callable[[], pathlib.Path], target: pathlib.Path,
               announce: bool) -> int:
    """A command's --plot: run ``draw`` (which writes atomically and returns the path written);
    0, with "plot written to PATH" when ``announce``, or 1 with the OS error on stderr (an
    existing file is kept)."""
    try:
        written = draw()
    except OSError as exc:
        print(f"{prog}: cannot write {exc.filename or target}: {exc.strerror or exc}",
              file=sys.stderr)
        return 1
    if announce:
        print(f"plot written to {written}")  # OUT.png for an OUT without a suffix
    return 0


def _top_parser() -> argparse.ArgumentParser:
    from crosswind import __version__

    lines = "\n".join(f"  {name:<14} {text}" for name, (_, text) in COMMANDS.items())
    parser = argparse.ArgumentParser(
        prog="crosswind",
        description="crosswind landing guidance",
        epilog=f"commands:\n{lines}\n\n'crosswind COMMAND --help' for a command's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"crosswind {__version__}")
    parser.add_argument("command", choices=sorted(COMMANDS), metavar="COMMAND")
    parser.add_argument("args", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    top = _top_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    module_name, help_text = COMMANDS[top.command]
    module = importlib.import_module(module_name)
    parser = argparse.ArgumentParser(prog=f"crosswind {top.command}", description=help_text)
    module.add_arguments(parser)
    result: int = module.run(parser.parse_args(top.args))
    return result


if __name__ == "__main__":
    sys.exit(main())
