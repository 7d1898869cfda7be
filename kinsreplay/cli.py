"""The ``kins-replay`` command line: a thin Typer app.

Each command lives in its own module under ``kinsreplay.commands`` and imports its heavy
dependencies (numpy, mcap, rerun, numba kernels) inside the command function, so that
``kins-replay --help`` stays fast.  User errors (:class:`kinsreplay.errors.KinsError`) are
printed as one line on stderr with exit code 2; ``--debug`` adds the traceback.
"""

from __future__ import annotations

import importlib
import sys

import typer

from kinsreplay import __version__

app = typer.Typer(
    name="kins-replay",
    help="Log-replay post-processing for the KINS integrated navigation system: import, "
    "replay through the KINS filters, error statistics against a reference, CSV and Rerun output.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode="rich",
)

#: top-level commands: (name, module); the module defines ``command``
COMMANDS: list[tuple[str, str]] = [
    ("info", "kinsreplay.commands.info"),
    ("batch", "kinsreplay.commands.batch"),
    ("replay", "kinsreplay.commands.replay"),
    ("stats", "kinsreplay.commands.stats"),
    ("compare", "kinsreplay.commands.compare"),
    ("export", "kinsreplay.commands.export"),
]
#: command groups: (name, module); the module defines ``app`` (a typer.Typer)
GROUPS: list[tuple[str, str]] = [
    ("config", "kinsreplay.commands.config_cmd"),
    ("import", "kinsreplay.commands.import_cmd"),
    ("simulate", "kinsreplay.commands.simulate"),
    ("calibrate", "kinsreplay.commands.calibrate"),
]

_state = {"debug": False}


def _version(value: bool) -> None:
    if value:
        typer.echo(f"kins-replay {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    debug: bool = typer.Option(False, "--debug", help="Show the traceback of an error."),
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    _state["debug"] = debug


def _register() -> None:
    for name, module in COMMANDS:
        mod = importlib.import_module(module)
        app.command(name, help=mod.command.__doc__)(mod.command)
    for name, module in GROUPS:
        mod = importlib.import_module(module)
        app.add_typer(mod.app, name=name)


_register()


def main() -> None:
    """Console-script entry point."""
    from kinsreplay.errors import KinsError

    debug = "--debug" in sys.argv[1:]
    try:
        app(standalone_mode=True)
    except KinsError as exc:
        if debug:
            import traceback

            traceback.print_exc()
        print(f"kins-replay: error: {exc}", file=sys.stderr)
        sys.exit(exc.exit_code)
    except KeyboardInterrupt:
        print("kins-replay: interrupted; no output was completed", file=sys.stderr)
        sys.exit(130)
