"""The answers database: one SQLite file, written so that a crash loses nothing acknowledged.

WAL journal with ``synchronous = FULL``: each answer is one transaction, committed and synced
before the server answers, so every rating a participant saw accepted survives the server being
killed. ``BEGIN IMMEDIATE`` takes the write lock before the sequence is checked, so two submits
for the same participant cannot both take the same position.
"""

from __future__ import annotations

import csv
import re
import secrets
import sqlite3
import time
from collections.abc import Iterator
from contextlib import closing, contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TextIO

from resinhr.evaluation.study.errors import StudyError

PARTICIPANT_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,39}$")
_ASSIGN_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"  # no 0/O or 1/I: ids are read and typed back

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS participants (
  participant_id TEXT PRIMARY KEY,
  slot INTEGER NOT NULL UNIQUE,
  assigned INTEGER NOT NULL,          -- 1: the server chose the id
  consented_at REAL NOT NULL          -- Unix time
);
CREATE TABLE IF NOT EXISTS answers (
  participant_id TEXT NOT NULL REFERENCES participants(participant_id),
  position INTEGER NOT NULL,          -- 1-based place in the participant's sequence
  clip_id TEXT NOT NULL,
  ga INTEGER NOT NULL CHECK (ga BETWEEN 1 AND 7),
  ec INTEGER NOT NULL CHECK (ec BETWEEN 1 AND 7),
  on_ INTEGER NOT NULL CHECK (on_ BETWEEN 1 AND 7),
  answered_at REAL NOT NULL,          -- Unix time
  PRIMARY KEY (participant_id, position)
);
"""


class UnknownParticipantError(StudyError):
    status = 404


class StudyFullError(StudyError):
    status = 409


class SequenceError(StudyError):
    """An answer for a position that is not the participant's next one."""

    status = 409

    def __init__(self, message: str, hint: str | None = None, *, expected: int | None = None) -> None:
        super().__init__(message, hint)
        self.expected = expected


@dataclass(frozen=True)
class Participant:
    participant_id: str
    slot: int
    assigned: bool
    consented_at: float
    new: bool = False  # registered by this call (not a returning participant)


@dataclass(frozen=True)
class Answer:
    participant_id: str
    slot: int
    position: int
    clip_id: str
    ga: int
    ec: int
    on: int
    answered_at: float


class AnswerStore:
    """Participants and their answers for one study (``study_id`` guards against mixing builds)."""

    def __init__(self, path: Path, study_id: str) -> None:
        self.path = Path(path)
        self.study_id = study_id
        with self._connect() as db:
            db.execute("PRAGMA journal_mode = WAL")
            db.executescript(SCHEMA)
            db.execute("INSERT OR IGNORE INTO meta VALUES ('study_id', ?)", (study_id,))
            (stored,) = db.execute("SELECT value FROM meta WHERE key = 'study_id'").fetchone()
        if stored != study_id:
            raise StudyError(
                f"{self.path} holds answers of another build of this study",
                "keep each build's answers with its study folder; move this file away",
            )

    @contextmanager
    def _connect(self) -> Iterator[sqlite3.Connection]:
        # one connection per operation: the server's worker threads never share one
        with closing(sqlite3.connect(self.path, timeout=10.0, isolation_level=None)) as db:
            db.execute("PRAGMA synchronous = FULL")
            db.execute("PRAGMA foreign_keys = ON")
            yield db

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        with self._connect() as db:
            db.execute("BEGIN IMMEDIATE")
            try:
                yield db
            except BaseException:
                db.execute("ROLLBACK")
                raise
            db.execute("COMMIT")

    # -- participants -----------------------------------------------------------------------------

    def register(self, participant_id: str | None, slots: int) -> Participant:
        """A returning participant as they were; else a new one in the next free slot."""
        pid = (participant_id or "").strip() or None
        if pid is not None and not PARTICIPANT_ID.match(pid):
            raise StudyError(
                f"participant id {pid!r} is not valid",
                "use 1–40 letters, digits, '-' or '_', starting with a letter or digit; or leave it empty",
            )
        with self._write() as db:
            if pid is not None:
                row = db.execute("SELECT * FROM participants WHERE participant_id = ?", (pid,)).fetchone()
                if row is not None:
                    return Participant(row[0], row[1], bool(row[2]), row[3])
            (slot,) = db.execute("SELECT COUNT(*) FROM participants").fetchone()
            if slot >= slots:
                raise StudyFullError(
                    f"the study is full: all {slots} participant places are taken",
                    "rebuild the study with a larger --participants (the same --seed keeps the orders)",
                )
            assigned = pid is None
            while pid is None or db.execute("SELECT 1 FROM participants WHERE participant_id = ?", (pid,)).fetchone():
                pid = "".join(secrets.choice(_ASSIGN_ALPHABET) for _ in range(6))
            now = time.time()
            db.execute("INSERT INTO participants VALUES (?, ?, ?, ?)", (pid, slot, int(assigned), now))
            return Participant(pid, slot, assigned, now, new=True)

    def participant(self, participant_id: str) -> Participant:
        with self._connect() as db:
            row = db.execute("SELECT * FROM participants WHERE participant_id = ?", (participant_id,)).fetchone()
        if row is None:
            raise UnknownParticipantError(
                f"no participant with id {participant_id!r}", "start at the study's first page to get an id"
            )
        return Participant(row[0], row[1], bool(row[2]), row[3])

    # -- answers ----------------------------------------------------------------------------------

    def answered(self, participant_id: str) -> int:
        with self._connect() as db:
            (n,) = db.execute("SELECT COUNT(*) FROM answers WHERE participant_id = ?", (participant_id,)).fetchone()
        return int(n)

    def add_answer(self, participant_id: str, position: int, clip_id: str, ga: int, ec: int, on: int) -> Answer:
        """Store one answer in its own transaction; ``position`` must be the participant's next one."""
        with self._write() as db:
            (n,) = db.execute("SELECT COUNT(*) FROM answers WHERE participant_id = ?", (participant_id,)).fetchone()
            if position != n + 1:
                what = "was already rated" if position <= n else "is not next"
                raise SequenceError(
                    f"clip {position} {what}; participant {participant_id} is at clip {n + 1}",
                    f"rate clip {n + 1} next",
                    expected=n + 1,
                )
            now = time.time()
            db.execute(
                "INSERT INTO answers VALUES (?, ?, ?, ?, ?, ?, ?)", (participant_id, position, clip_id, ga, ec, on, now)
            )
            (slot,) = db.execute("SELECT slot FROM participants WHERE participant_id = ?", (participant_id,)).fetchone()
        return Answer(participant_id, slot, position, clip_id, ga, ec, on, now)

    def answers(self) -> list[Answer]:
        with self._connect() as db:
            rows = db.execute(
                "SELECT a.participant_id, p.slot, a.position, a.clip_id, a.ga, a.ec, a.on_, a.answered_at "
                "FROM answers a JOIN participants p USING (participant_id) ORDER BY p.slot, a.position"
            ).fetchall()
        return [Answer(*r) for r in rows]

    def participants(self) -> list[Participant]:
        with self._connect() as db:
            rows = db.execute("SELECT * FROM participants ORDER BY slot").fetchall()
        return [Participant(r[0], r[1], bool(r[2]), r[3]) for r in rows]


def open_store(path: Path, study_id: str, *, create: bool) -> AnswerStore:
    if not create and not Path(path).is_file():
        raise StudyError(f"{path} does not exist: no answers yet", "run `resinhr study serve` and collect ratings")
    return AnswerStore(path, study_id)


def iso(t: float) -> str:
    return datetime.fromtimestamp(t, UTC).isoformat(timespec="milliseconds")


def export_csv(answers: list[Answer], out: Path, unblind: dict[str, tuple[str, str]] | None = None) -> int:
    """Write the answers as CSV (``unblind``: clip id → (utterance, configuration) adds those columns)."""
    cols = ["participant_id", "slot", "position", "clip_id", "ga", "ec", "on", "answered_at", "answered_unix"]
    if unblind is not None:
        cols += ["utterance", "configuration"]
    try:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        with Path(out).open("w", newline="", encoding="utf-8") as f:
            _write_rows(f, cols, answers, unblind)
    except OSError as e:
        raise StudyError(f"cannot write {out}: {e.strerror or e}", "give a writable --out file") from None
    return len(answers)


def _write_rows(f: TextIO, cols: list[str], answers: list[Answer], unblind: dict[str, tuple[str, str]] | None) -> None:
    w = csv.writer(f)
    w.writerow(cols)
    for a in answers:
        row: list[object] = [a.participant_id, a.slot, a.position, a.clip_id, a.ga, a.ec, a.on, iso(a.answered_at)]
        row.append(f"{a.answered_at:.3f}")
        if unblind is not None:
            row += list(unblind.get(a.clip_id, ("", "")))
        w.writerow(row)
