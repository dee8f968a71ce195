"""The ``scarp`` Typer app, its shared options and the helpers every command uses.

Results go to stdout (one JSON object per line with ``--json``); messages
for people go to stderr. Exit codes: 0 success, 1 some batch items failed,
2 bad input or usage with nothing written.
"""

from __future__ import annotations

import functools
import sys
from typing import Annotated, Callable, Optional

import typer

from scarp import __version__
from scarp.errors import ScarpError

app = typer.Typer(
    name="scarp",
    help="Point clouds of objects in arbitrary poses: distances, completion and pose.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)

EXIT_PARTIAL = 1
EXIT_BAD_INPUT = 2

FormatOpt = Annotated[Optional[str], typer.Option("--format", help="Format of a '-' (stdin) input: ply, pcd, xyz, csv, npy, ...")]
SampleOpt = Annotated[Optional[int], typer.Option("--sample", help="Points drawn from a mesh input (default 16384).")]
SeedOpt = Annotated[int, typer.Option("--seed", help="Seed of mesh sampling.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of plain text.")]
WorkersOpt = Annotated[int, typer.Option("--workers", help="Threads for nearest-neighbour queries; -1 uses all cores.")]


def say(message: str) -> None:
    print(message, file=sys.stderr)


def handle_errors(command: Callable) -> Callable:
    """Turn ScarpError into a one-line message and exit code 2, Ctrl-C into 130."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except ScarpError as error:
            say(f"scarp: error: {error}")
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except KeyboardInterrupt:
            say("scarp: interrupted")
            raise typer.Exit(130) from None

    return wrapper


def number(value: float | None) -> str:
    return "null" if value is None else f"{value:.9g}"


def _version(value: bool) -> None:
    if value:
        print(f"scarp {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Point clouds of objects in arbitrary poses: distances, completion and pose."""


def stderr_console():
    from rich.console import Console

    return Console(stderr=True)


def counting_progress(label: str):
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    console = stderr_console()
    # A log or a pipe gets the messages alone, not the bar's last frame.
    return Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                    console=console, disable=not console.is_terminal)
