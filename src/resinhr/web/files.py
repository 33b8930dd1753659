"""The turn folders the studio serves: which paths may be read, and a folder as a streamed zip.

A turn is served only when the trace database knows its id and its folder lies inside the studio's
turns directory; a file only when it resolves (symbolic links followed) inside that folder.
"""

from __future__ import annotations

import io
import re
import zipfile
from collections.abc import Iterator
from pathlib import Path

from resinhr.web.jobs import NotFoundError

#: What a turn id looks like (``20250101-120000-a1b2c3``): no separators, no dots, no wildcards.
TURN_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9-]{0,63}")

MEDIA_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".json": "application/json",
    ".py": "text/plain; charset=utf-8",
    ".txt": "text/plain; charset=utf-8",
    ".wav": "audio/wav",
    ".flac": "audio/flac",
    ".ogg": "audio/ogg",
    ".mp3": "audio/mpeg",
    ".webm": "audio/webm",
    ".png": "image/png",
    ".svg": "image/svg+xml",
    ".csv": "text/csv; charset=utf-8",
}


def check_turn_id(turn_id: str) -> str:
    if not TURN_ID.fullmatch(turn_id):
        raise NotFoundError(f"{turn_id[:80]!r} is not a turn id", "pick a turn from the list of past turns")
    return turn_id


def turn_folder(turns_dir: Path, turn_id: str) -> Path:
    """``turns_dir/turn_id``, resolved; refused when it would lie outside ``turns_dir``."""
    root = turns_dir.resolve()
    folder = (root / check_turn_id(turn_id)).resolve()
    if folder.parent != root:
        raise NotFoundError(f"turn {turn_id}'s folder is not in the studio's turns folder", "run the turn here")
    return folder


def turn_file(folder: Path, name: str) -> Path:
    """A file inside ``folder``, by its relative path; refused when it resolves anywhere else."""
    if not name or "\\" in name or "\x00" in name or name.startswith("/"):
        raise NotFoundError(f"{name[:80]!r} is not a file of this turn", "use the links the studio shows")
    target = (folder / name).resolve()
    if not target.is_relative_to(folder) or target == folder or not target.is_file():
        raise NotFoundError(f"turn {folder.name} has no file {name[:80]!r}", "use the links the studio shows")
    return target


def folder_files(folder: Path) -> list[Path]:
    """Regular files inside ``folder`` (recursively), none that a link takes outside it."""
    out = []
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.resolve().is_relative_to(folder):
            out.append(p)
    return out


class _Sink(io.RawIOBase):
    """An unseekable stream that collects what zipfile writes until it is taken."""

    def __init__(self) -> None:
        self._parts: list[bytes] = []

    def writable(self) -> bool:
        return True

    def write(self, b: bytes) -> int:  # type: ignore[override]
        self._parts.append(bytes(b))
        return len(b)

    def take(self) -> bytes:
        data = b"".join(self._parts)
        self._parts.clear()
        return data


def zip_stream(folder: Path, root_name: str, chunk: int = 256 * 1024) -> Iterator[bytes]:
    """The folder's files as a zip, produced piece by piece (no temporary file, no whole-zip buffer)."""
    sink = _Sink()
    with zipfile.ZipFile(sink, "w", zipfile.ZIP_DEFLATED, compresslevel=6) as zf:
        for path in folder_files(folder):
            arcname = f"{root_name}/{path.relative_to(folder).as_posix()}"
            with path.open("rb") as src, zf.open(arcname, "w") as dst:
                while data := src.read(chunk):
                    dst.write(data)
                    if out := sink.take():
                        yield out
            if out := sink.take():
                yield out
    if out := sink.take():
        yield out
