"""``kins-replay config show``: print the effective configuration."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(help="Inspect the configuration (sensor specifications, filter tuning, limits).",
                  no_args_is_help=True)


@app.command("show")
def show(
    config: Path | None = typer.Option(None, "--config", help="User TOML file merged over the defaults."),
) -> None:
    """Print the effective configuration (defaults merged with --config) as TOML."""
    from kinsreplay.config import dump_config, load_config

    typer.echo(dump_config(load_config(config)), nl=False)
