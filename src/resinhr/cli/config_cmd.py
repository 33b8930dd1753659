"""`resinhr config`: print the resolved configuration with secrets masked."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from resinhr.core.config import load_config, masked_dump


def register(app: typer.Typer) -> None:
    @app.command("config")
    def config_command(
        config: Path | None = typer.Option(None, "--config", help="TOML file (default: $RESINHR_CONFIG)"),
    ) -> None:
        """Print the resolved configuration (defaults < TOML < environment), secrets masked."""
        typer.echo(json.dumps(masked_dump(load_config(config)), indent=2))
