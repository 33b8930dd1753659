"""`resinhr library list|show ID|validate|add FILE`: the gesture library, for people who extend it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from resinhr.cli.check import violations_table
from resinhr.core.config import load_config
from resinhr.core.errors import LibraryError
from resinhr.motion.library import (
    CATEGORIES,
    GestureLibrary,
    load_file,
    load_library,
    user_library_dir,
    verify_gestures,
)
from resinhr.motion.verifier import VerifyContext


def _load(paths: list[Path] | None) -> GestureLibrary:
    return load_library(paths or None)


def register(app: typer.Typer) -> None:
    lib = typer.Typer(help="The gesture library: list, show, validate and add gestures.", no_args_is_help=True)
    app.add_typer(lib, name="library")
    paths_opt = typer.Option(None, "--library", help="library file or folder (repeatable; default: bundled + user)")

    @lib.command("list")
    def list_cmd(
        category: str | None = typer.Option(None, "--category", help=f"one of {', '.join(CATEGORIES)}"),
        as_json: bool = typer.Option(False, "--json", help="machine-readable output"),
        library: list[Path] | None = paths_opt,
    ) -> None:
        """List the gestures (id, category, emotions, duration, description)."""
        lb = _load(library)
        if category is not None and category not in CATEGORIES:
            raise LibraryError(f"unknown category {category!r}", f"use one of {', '.join(CATEGORIES)}")
        items = [g for g in lb if category is None or g.category == category]
        if as_json:
            typer.echo(
                json.dumps(
                    [
                        {
                            "id": g.id,
                            "category": g.category,
                            "emotions": g.spec.emotions,
                            "duration": g.spec.duration,
                            "description": g.spec.description,
                        }
                        for g in items
                    ],
                    indent=1,
                )
            )
            return
        table = Table(
            title=f"{len(items)} gestures ({', '.join(f'{k} {v}' for k, v in lb.counts().items())})",
            title_justify="left",
        )
        for col in ("id", "category", "emotions", "s", "description"):
            table.add_column(col, overflow="fold", no_wrap=col in ("id", "category"))
        for g in items:
            table.add_row(
                g.id, g.category, " ".join(e[:3] for e in g.spec.emotions), f"{g.spec.duration:.2f}", g.spec.description
            )
        Console(highlight=False).print(table)

    @lib.command("show")
    def show(gesture_id: str = typer.Argument(..., help="gesture id"), library: list[Path] | None = paths_opt) -> None:
        """Print one gesture's entry as JSON (with the file it comes from)."""
        g = _load(library).get(gesture_id)
        out = {"source": str(g.source), **g.spec.model_dump(mode="json")}
        typer.echo(json.dumps(out, indent=1))

    @lib.command("validate")
    def validate(
        files: list[Path] | None = typer.Argument(None, help="files or folders (default: the whole library)"),
        config: Path | None = typer.Option(None, "--config", help="TOML config file"),
    ) -> None:
        """Check the schema and verify every gesture from StandInit. Exit 0 all valid, 1 some infeasible."""
        lb = load_library(files) if files else load_library()
        ctx = VerifyContext.from_config(load_config(config))
        checks = verify_gestures(lb, ctx)
        console = Console(highlight=False)
        bad = [c for c in checks if not c.ok]
        for c in bad:
            console.print(violations_table(list(c.violations), f"{c.gesture_id}: NOT feasible"))
        console.print(
            f"{len(checks)} gestures checked from {len(lb.sources)} file(s): "
            f"{len(checks) - len(bad)} feasible, {len(bad)} infeasible"
        )
        raise typer.Exit(1 if bad else 0)

    @lib.command("add")
    def add(
        file: Path = typer.Argument(..., help='JSON file with one gesture or {"gestures": [...]}'),
        force: bool = typer.Option(False, "--force", help="replace a user file of the same name"),
        config: Path | None = typer.Option(None, "--config", help="TOML config file"),
    ) -> None:
        """Validate a gesture file and copy it into the user library folder."""
        new = load_file(file)
        current = load_library()
        clash = [g.id for g in new if g.id in current and current.get(g.id).source.resolve() != file.resolve()]
        dest = user_library_dir() / file.name
        if dest.exists() and not force:
            raise LibraryError(f"{dest} already exists", "rename the file or pass --force")
        if clash and not (force and dest.exists() and all(current.get(i).source == dest for i in clash)):
            raise LibraryError(f"{file}: gesture id(s) {', '.join(clash)} already in the library", "choose new ids")
        ctx = VerifyContext.from_config(load_config(config))
        bad = [c for c in verify_gestures(new, ctx) if not c.ok]
        if bad:
            Console(highlight=False).print(
                violations_table(list(bad[0].violations), f"{bad[0].gesture_id}: NOT feasible")
            )
            raise LibraryError(
                f"{file}: {len(bad)} gesture(s) fail verification from StandInit",
                "fix them (see the table) before adding",
            )
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(file, dest)
        typer.echo(f"added {len(new)} gesture(s) ({', '.join(g.id for g in new)}) to {dest}")
