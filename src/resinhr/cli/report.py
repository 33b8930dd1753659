"""`resinhr report TURN_DIR`: the turn's report.html (and figures) from its folder.

`say`, `respond`, `chat` and `demo` already write both for every turn; this command writes them again (for a
folder from an older version, or elsewhere with ``--out``), or a blinded clip for a user study.
"""

from __future__ import annotations

import webbrowser
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console


def register(app: typer.Typer) -> None:
    @app.command("report")
    def report_command(
        turn_dir: Annotated[Path, typer.Argument(help="a turn folder (turn.json, executed.json, motion.json, …)")],
        out: Annotated[
            Path | None, typer.Option("--out", "-o", help="the HTML file to write (default TURN_DIR/report.html)")
        ] = None,
        figures: Annotated[
            bool, typer.Option("--figures/--no-figures", help="also write PNG figures to TURN_DIR/figures")
        ] = True,
        clip: Annotated[
            bool, typer.Option("--clip", help="a blinded player: the robot and its voice only, for a user study")
        ] = False,
        title: Annotated[str | None, typer.Option("--title", help="a heading for --clip")] = None,
        open_it: Annotated[bool, typer.Option("--open", help="open the page in the web browser")] = False,
    ) -> None:
        """Write the turn's self-contained report.html: the animated robot with its voice, timeline, plots, LLM log."""
        from resinhr.pipeline.report import write_figures, write_report

        console = Console(highlight=False)
        page = write_report(turn_dir, out, clip=clip, title=title)
        console.print(f"report: {page} ({page.stat().st_size / 1024:.0f} KiB)")
        if figures and not clip:
            for p in write_figures(turn_dir):
                console.print(f"figure: {p}")
        if open_it:
            webbrowser.open(page.resolve().as_uri())
