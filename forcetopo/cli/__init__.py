"""Command-line interface: ``forcetopo <command> ...`` (also ``python -m forcetopo``).

The CLI is a thin shell over the public Python API. Each command lives in its own module
``forcetopo/cli/<name>.py`` with two functions:

``add_parser(subparsers) -> argparse.ArgumentParser``
    Declare the command and its options (no heavy imports at module level); made by
    :func:`._parser.command` from the module's ``HELP``, ``DESCRIPTION`` (and ``EPILOG``)
    and its function declaring the options (``import``, a subcommand per format,
    ``solve`` and ``detect`` declare theirs directly).
``run(args) -> int``
    Do the work through the public API and return the exit code.

Errors: :class:`forcetopo.errors.InputError` becomes ``Error: ...`` on stderr and exit code 2;
any other :class:`forcetopo.errors.ForcetopoError` exit code 1; ``--debug`` shows tracebacks.
I/O errors have one boundary here, for every command (:mod:`._io_errors`): an
:class:`OSError` (a full disk, a file-size limit, a read-only directory, an unreadable file)
and a :class:`MemoryError` become one ``Error:`` line naming the file and exit code 1.

One writer per output directory: the commands that write a directory (``analyze``,
``render``, ``solve``, ``detect``, ``compare``, ``figures``) hold its lock
(:class:`forcetopo.ensemble.lock.DirectoryLock`) while they run, and those that write one file
``F`` (``import``, ``simulate``) the lock ``.F.lock`` beside it (:mod:`._output_lock`);
``ensemble`` and ``reproduce`` take theirs themselves. A second writer is refused with one
``Error:`` line naming the holder, exit code 2. What one run of ``analyze``, ``compare``,
``solve`` or ``figures`` writes (and each photo of ``render``) lands as one set
(:func:`forcetopo._atomic.staged_outputs`): a failure midway leaves the files of the run
before, all of them, and none of the new ones; ``import`` and ``simulate`` write one file,
atomically.

Signals are handled here, once for every command (:func:`forcetopo._signals.command_signals`):
SIGINT or SIGTERM anywhere outside a loop that checkpoints (those catch the first signal
themselves, stop cleanly and report in their own words) prints ``Interrupted by SIGTERM.`` and
exits with 130 (SIGINT) or 143 (SIGTERM); nothing else is printed. That line, and the ``Error:``
line of a failed command, is the last line on stderr and stands alone: a progress line still
open is ended first. A command returns the same
statuses when its own loop reports the interruption (``_signals.exit_status``).
"""

from __future__ import annotations

import sys

from ._parser import build_parser

__all__ = ["main", "build_parser"]


def main(argv: list[str] | None = None) -> int:
    """Run the forcetopo command line and return its exit code."""
    from .._signals import command_signals, exit_status
    from ..errors import ForcetopoError, InputError

    parser = build_parser()
    args, extras = parser.parse_known_args(argv)
    if extras:  # reported by the subcommand's parser, which names the command
        getattr(args, "parser", parser).error(f"unrecognized arguments: {' '.join(extras)}")
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return 2
    from ._io_errors import io_error_line
    from ._output_lock import output_lock

    try:
        with command_signals(), output_lock(args):
            code = args.run(args)
    except KeyboardInterrupt as exc:
        name = getattr(exc, "signal", "SIGINT")
        _last_line(f"Interrupted by {name}.")
        return exit_status(name)
    except InputError as exc:
        if args.debug:
            raise
        _last_line(f"Error: {exc}")
        return 2
    except ForcetopoError as exc:
        if args.debug:
            raise
        _last_line(f"Error: {exc}")
        return 1
    except (OSError, MemoryError) as exc:
        if args.debug:
            raise
        _last_line(f"Error: {io_error_line(exc)}")
        return 1
    return int(code or 0)


def _last_line(text: str) -> None:
    """Print a failing command's last line on stderr, alone: any progress line still open is
    ended first (:func:`forcetopo._progress.end_open_lines`)."""
    from .._progress import end_open_lines

    end_open_lines()
    print(text, file=sys.stderr, flush=True)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
