"""The ``cuppe`` command: argparse subcommands, one module each with ``add_arguments`` and ``main``.

Every error the user can cause ends as exit status 2 and one line on stderr naming the file or the
flag, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from types import ModuleType

from cuppe_runtime import __version__
from cuppe_runtime.cli import (
    _c_parts,
    echo,
    foxglove,
    info,
    make_map,
    mission,
    plan,
    planner,
    record,
    recover,
    replay,
    router,
    scanner,
    snapshot,
    status,
    stepper,
)
from cuppe_runtime.errors import CuppeError
from planners.errors import PlannerError

__all__ = ["main", "script", "build_parser", "COMMANDS"]

COMMANDS: dict[str, ModuleType] = {
    "mission": mission,
    "plan": plan,
    "make-map": make_map,
    "router": router,
    "planner": planner,
    "scanner": scanner,
    "stepper": stepper,
    "record": record,
    "replay": replay,
    "recover": recover,
    "snapshot": snapshot,
    "info": info,
    "echo": echo,
    "status": status,
    "foxglove": foxglove,
}


class _Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Shows each default once: appended as ``(default: X)``, unless the help text places it
    itself (``%(default)s``) or there is none to show (None, False, an empty list: the help text
    says what happens without the flag). A default of 0 is a value, and is shown."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        d = action.default
        if d is None or d is False or d is argparse.SUPPRESS or (isinstance(d, list) and not d) or "%(default)" in text:
            return text
        return super()._get_help_string(action) or ""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cuppe",
        description="Cupp-E mission runner: plan a cup-collecting sweep of a whole building.",
        formatter_class=_Formatter,
        epilog="Run 'cuppe COMMAND --help' for the flags of one command.",
    )
    parser.add_argument("--version", action="version", version=f"cuppe {__version__} ({_c_parts.describe()})")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for name, module in COMMANDS.items():
        p = sub.add_parser(
            name,
            help=module.SUMMARY,
            description=module.DESCRIPTION,
            epilog=module.EPILOG,
            formatter_class=_Formatter,
        )
        module.add_arguments(p)
        p.set_defaults(_module=module, _parser=p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return _main(argv)[0]


def script() -> None:
    """The ``cuppe`` console script: :func:`main`, then exit.

    A command whose module sets ``EXIT_AT_ONCE`` (``cuppe plan``) leaves the process with
    ``os._exit`` once its output is flushed: tearing down the plan of a whole building, a few
    hundred thousand objects, takes a noticeable time after the work is done. Everything it writes is
    closed before it returns.
    """
    code, module = _main(None)
    if getattr(module, "EXIT_AT_ONCE", False):
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            code = 141
        try:
            sys.stderr.flush()
        finally:
            os._exit(code)
    sys.exit(code)


def _main(argv: Sequence[str] | None) -> tuple[int, ModuleType | None]:
    parser = build_parser()
    # Unknown arguments are the subcommand's to report, with its own usage: parse_args would leave
    # them to the top-level parser, whose usage names no flag of the command at all.
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        getattr(args, "_parser", parser).error(f"unrecognized arguments: {' '.join(unknown)}")
    if not getattr(args, "command", None):
        parser.print_help()
        return 2, None
    _c_parts.warn_once()
    return _run(args), args._module


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args._module.main(args))
    except (PlannerError, CuppeError) as exc:
        print(f"cuppe {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cuppe {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `cuppe info LOG | head`: the reader has had enough
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 141


if __name__ == "__main__":  # pragma: no cover
    script()
