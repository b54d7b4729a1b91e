"""Build the argparse parser; importable without numba, h5py or matplotlib (docs render it)."""

from __future__ import annotations

import argparse
import importlib

#: Subcommands in the order ``forcetopo --help`` lists them: (name, module).
COMMANDS = (
    ("simulate", "forcetopo.cli.simulate"),
    ("analyze", "forcetopo.cli.analyze"),
    ("demo", "forcetopo.cli.demo"),
)


def _version() -> str:
    from .. import __version__

    return __version__


def build_parser() -> argparse.ArgumentParser:
    """Return the ``forcetopo`` parser with every available subcommand registered."""
    parser = argparse.ArgumentParser(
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
        cmd.set_defaults(run=module.run)
    return parser
