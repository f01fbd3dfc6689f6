"""Command-line interface: ``morphq <command> ...``.

Each subcommand lives in ``morphq.commands.<name>`` and exposes ``register(subparsers)``, which
adds its parser and sets ``func`` to a callable ``(args) -> int``. The subcommand builds a
configuration, calls one library function, writes its results and prints where they went; it
contains no numerics.

Every failure a user can cause prints one line on stderr, ``morphq CMD: error: ...``, and
exits with status 2, never a traceback: usage errors (:class:`OneLineParser`), and the errors
commands raise for bad values, files, paths and URLs (``ValueError``, ``TypeError``, the
``OSError`` of a path: missing, not a directory, no permission, no space left, name too long;
a ``RecursionError`` of a file nested too deep). Anything else is a bug: it keeps its traceback
and exits 1. Ctrl-C exits with 130 (SIGTERM of ``learn``, ``study``, ``tune``: 143), also when
it lands inside compiled code that turns it into another exception.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from morphq import __version__

#: Subcommand modules, in the order ``morphq --help`` lists them.
COMMANDS: tuple[str, ...] = (
    "aero", "learn", "study", "tune", "nodes", "plot", "report", "control", "fly", "export",
    "config",
)  # fmt: skip

#: Each command's line in ``morphq --help``: the ``help=`` of its module's parser, repeated here
#: so that ``morphq --help`` imports no command module (``tests/cli/test_cli_startup.py``
#: checks that they agree).
SUMMARIES: dict[str, str] = {
    "aero": "coefficients of one airfoil (NACA 4- or 5-digit, or a coordinate file)",
    "learn": "run the multiresolution Q-learning experiment and save a run directory",
    "study": "run a configuration over many seeds and aggregate the results",
    "tune": "tune the nodes per level with Optuna (needs morphq[tune])",
    "nodes": "generate a node set and print its coverage diagnostics",
    "plot": "draw the figures of a finished learning run or study",
    "report": "write one self-contained HTML report of a run or a study",
    "control": "morph a start shape to a requirement with a learned controller",
    "fly": "fly a schedule of requirements, morphing from each segment's end to the next",
    "export": "write a learned controller as JSON (with a plain-Python reference) or CSV tables",
    "config": "print every configuration key with its value, meaning and range (as TOML)",
}

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

#: errno values of an OSError that a user's path or device causes (one line, exit 2).
USER_ERRNOS = frozenset(
    getattr(errno, name)
    for name in (
        "ENOENT", "ENOTDIR", "EISDIR", "EACCES", "EPERM", "EEXIST", "ENOSPC", "EDQUOT",
        "EROFS", "ENAMETOOLONG", "ELOOP", "EFBIG", "ENXIO", "EINVAL", "ENOTEMPTY", "EXDEV",
    )
    if hasattr(errno, name)
)  # fmt: skip


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line: ``morphq CMD: error: ...`` (exit 2).

    argparse's default prints the usage, then the error, on two or more lines.
    """

    def error(self, message: str) -> NoReturn:
        """Print one line naming the command, the problem and where help is; exit 2."""
        text = " ".join(message.split())
        sys.stderr.write(f"{self.prog}: error: {text} (see {self.prog} --help)\n")
        sys.exit(EXIT_USAGE)


def interrupt_in(exc: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt that caused ``exc`` (itself, or in its cause/context chain).

    A Ctrl-C that lands inside compiled code (numba loading a kernel) can surface as a
    SystemError whose context is the KeyboardInterrupt.
    """
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


def user_error(exc: BaseException) -> str | None:
    """The one-line message of an error a user caused, or None for a bug."""
    if isinstance(exc, ValueError | TypeError):
        text = str(exc)
    elif isinstance(exc, OSError) and exc.errno in USER_ERRNOS:
        what = exc.strerror or str(exc)
        where = f": {exc.filename}" if exc.filename is not None else ""
        text = f"{what}{where}"
    elif isinstance(exc, FileNotFoundError | IsADirectoryError | PermissionError):
        text = str(exc)
    elif isinstance(exc, RecursionError):
        text = f"input nested too deeply to read ({exc})"
    elif isinstance(exc, RuntimeError) and "cannot cache function" in str(exc):
        text = (
            f"numba cannot write its cache ({str(exc).splitlines()[0]}); set NUMBA_CACHE_DIR "
            "to a writable directory"
        )
    else:
        return None
    return " ".join(text.split()) or type(exc).__name__


def chosen_command(argv: Sequence[str]) -> str | None:
    """The subcommand ``argv`` names: its first argument that is not an option, or None.

    The top-level parser's only options (``--help``, ``--version``) take no value, so the
    first other argument is the command (or a misspelling, which argparse then reports).
    """
    for arg in argv:
        if arg != "--" and not arg.startswith("-"):
            return arg
    return None


def build_parser(
    argv: Sequence[str] | None = None, *, every: bool = False
) -> argparse.ArgumentParser:
    """Build the top-level parser, with the full parser of the command ``argv`` names.

    Only that command's module is imported (``morphq learn ...`` does not import the other
    nine, ``morphq --help`` none): every other command gets a placeholder subparser carrying
    its :data:`SUMMARIES` line, which is all ``morphq --help`` shows of it. ``every=True``
    imports and registers every command module (the parsers the tests inspect).
    """
    parser = OneLineParser(
        prog="morphq",
        description=(
            "Multiresolution Q-learning for a morphing airfoil "
            "(Lampton, Valasek & Kumar 2011), with a doublet panel method."
        ),
    )
    parser.add_argument("--version", action="version", version=f"morphq {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = chosen_command(sys.argv[1:] if argv is None else argv)
    for name in COMMANDS:
        if every or name == chosen:
            try:
                module = importlib.import_module(f"morphq.commands.{name}")
            except ModuleNotFoundError as exc:
                if exc.name == f"morphq.commands.{name}":
                    continue  # command not built yet
                raise
            module.register(sub)
        else:
            sub.add_parser(name, help=SUMMARIES[name], add_help=False)
    return parser


def command_parser(parser: argparse.ArgumentParser, command: str | None) -> argparse.ArgumentParser:
    """The subparser of ``command`` in the top-level ``parser`` (the parser itself if none)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            sub: argparse.ArgumentParser = action.choices[command]
            return sub
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit status."""
    try:
        parser = build_parser(argv)
        args, extra = parser.parse_known_args(argv)
        if extra:  # argparse would report them as the top level's: name the command (issue 21)
            command_parser(parser, getattr(args, "command", None)).error(
                f"unrecognized arguments: {' '.join(extra)}"
            )
    except KeyboardInterrupt:
        print("morphq: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    if getattr(args, "func", None) is None:
        names = ", ".join(COMMANDS)
        print(f"morphq: error: give a command: {names} (see morphq --help)", file=sys.stderr)
        return EXIT_USAGE
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:
        return 0
    except BaseException as exc:
        if isinstance(exc, SystemExit):
            raise
        if interrupt_in(exc) is not None:
            print(f"morphq {args.command}: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        message = user_error(exc)
        if message is None:
            raise  # a bug: keep the traceback (exit 1)
        print(f"morphq {args.command}: error: {message}", file=sys.stderr)
        return EXIT_USAGE
