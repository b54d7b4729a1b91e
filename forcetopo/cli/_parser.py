"""Build the argparse parser; importable without numba, h5py or matplotlib (docs render it)."""

from __future__ import annotations

import argparse
import importlib
import re

#: Subcommands in the order ``forcetopo --help`` lists them: (name, module).
COMMANDS = (
    ("simulate", "forcetopo.cli.simulate"),
    ("analyze", "forcetopo.cli.analyze"),
    ("ensemble", "forcetopo.cli.ensemble"),
    ("compare", "forcetopo.cli.compare"),
    ("demo", "forcetopo.cli.demo"),
    ("figures", "forcetopo.cli.figures"),
    ("reproduce", "forcetopo.cli.reproduce"),
    ("render", "forcetopo.cli.render"),
    ("detect", "forcetopo.cli.detect"),
    ("solve", "forcetopo.cli.solve"),
    ("import", "forcetopo.cli.importer"),
)


class OneLineErrorParser(argparse.ArgumentParser):
    """An ArgumentParser that reports a bad or unknown option (``--n abc``, ``--speed 3``) as
    one ``Error:`` line with exit code 2, like every other bad input, instead of the usage
    block. Subcommand parsers inherit the class."""

    def error(self, message: str):  # type: ignore[override]
        option = re.match(r"argument (--[\w-]+)", message)
        if option and message.endswith("expected one argument"):  # --box -0.5,...: a flag?
            message += f" (if the value starts with '-', write it as {option[1]}=-0.5,...)"
        self.exit(2, f"Error: {self.prog}: {message}; see {self.prog} --help\n")


def command(name: str, declare, *, help: str, description: str, epilog: str | None = None):
    """The ``add_parser(subparsers, parents=())`` of the subcommand ``name``: it declares the
    subcommand with ``parents`` (the options every command shares), ``help`` (its line in
    ``forcetopo --help``), ``description`` and ``epilog`` (its ``--help``), then calls
    ``declare(p)`` to add the command's own options to its parser ``p``, and returns ``p``."""

    def add_parser(subparsers, parents=()) -> argparse.ArgumentParser:
        p = subparsers.add_parser(name, parents=list(parents), help=help,
                                  description=description, epilog=epilog)
        declare(p)
        return p

    add_parser.__doc__ = f"Declare ``forcetopo {name}`` and its options."
    return add_parser


def _version() -> str:
    from .. import __version__

    return __version__


def build_parser() -> argparse.ArgumentParser:
    """Return the ``forcetopo`` parser with every available subcommand registered."""
    parser = OneLineErrorParser(
        prog="forcetopo",
        description="Topological measures of force networks in granular packings.",
    )
    parser.add_argument("--version", action="version", version=f"forcetopo {_version()}")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    common.add_argument("-v", "--verbose", action="count", default=0, help="more messages")
    parser.set_defaults(debug=False, verbose=0)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module_name in COMMANDS:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            continue
        cmd = module.add_parser(sub, parents=[common])
        cmd.set_defaults(run=module.run, parser=cmd)
    return parser
