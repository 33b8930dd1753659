"""The turn report: one self-contained report.html per turn folder, and figures for papers.

``write_report`` reads a turn folder (docs/turn-files.md) and writes a page that opens with no
network: NAO drawn from the body model and animated from the executed trajectory in step with
speech.wav, a timeline of segments, words and gesture strokes, planned and executed joint curves,
and everything the turn recorded (what the person said, the reply, the LLM's attempts, metrics).
``clip=True`` writes the blinded player of a user study instead. ``write_figures`` writes PNGs.
"""

from __future__ import annotations

from pathlib import Path

from resinhr.core.errors import InputFileError
from resinhr.pipeline.report.folder import TurnFolder, load_turn_folder

__all__ = ["TurnFolder", "load_turn_folder", "write_figures", "write_report"]


def _write_text(path: Path, text: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # written aside and renamed, so that a browser (or the studio) never sees half a page
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
    except OSError as e:
        raise InputFileError(f"cannot write {path}: {e.strerror or e}", "choose another --out") from None


def write_report(turn_dir: Path, out: Path | None = None, *, clip: bool = False, title: str | None = None) -> Path:
    """Write report.html for the turn in ``turn_dir`` (default ``turn_dir/"report.html"``); returns its path.

    ``clip=True``: a blinded player (the animated robot and its voice, play/pause, ``title`` if
    given) with nothing of the turn's texts, emotions, configuration or metrics in the file.
    Raises InputFileError when a file of the folder is missing or malformed.
    """
    from resinhr.pipeline.report.page import clip_html, report_html

    turn_dir = Path(turn_dir)
    folder = load_turn_folder(turn_dir)
    path = Path(out) if out is not None else turn_dir / "report.html"
    _write_text(path, clip_html(folder, title) if clip else report_html(folder))
    return path


def write_figures(turn_dir: Path, out_dir: Path | None = None) -> list[Path]:
    """PNGs for papers in ``out_dir`` (default ``turn_dir/"figures"``): trajectories.png (angle,
    velocity and acceleration of LShoulderPitch, LElbowRoll and HeadPitch, planned vs executed)
    and jerk.png (mean |jerk| per moving joint, planned vs executed)."""
    from resinhr.pipeline.report.figures import save_figures

    turn_dir = Path(turn_dir)
    folder = load_turn_folder(turn_dir)
    target = Path(out_dir) if out_dir is not None else turn_dir / "figures"
    try:
        return save_figures(folder, target)
    except OSError as e:
        raise InputFileError(f"cannot write figures to {target}: {e.strerror or e}", "choose another folder") from None
