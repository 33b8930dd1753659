"""Evaluation of speech emotion recognition on a labelled corpus.

Two layouts are read: a folder of RAVDESS-named files (``03-01-05-02-01-01-12.wav``: modality,
vocal channel, emotion, intensity, statement, repetition, actor), searched recursively, and a CSV
of ``path,label`` rows (an optional third column holds the reference transcript; relative paths
are relative to the CSV). The report gives accuracy, per-class recall, a confusion matrix, and the
word error rate against the known statements.
"""

from __future__ import annotations

import csv
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from resinhr.core.emotion import Emotion
from resinhr.core.errors import InputFileError, ResinError
from resinhr.core.turn import UserTurn

RAVDESS_EMOTIONS = {
    1: "neutral", 2: "calm", 3: "happy", 4: "sad", 5: "angry", 6: "fearful", 7: "disgust", 8: "surprised",
}  # fmt: skip
RAVDESS_STATEMENTS = {1: "Kids are talking by the door", 2: "Dogs are sitting by the door"}
_RAVDESS_NAME = re.compile(r"^(\d{2})-(\d{2})-(\d{2})-(\d{2})-(\d{2})-(\d{2})-(\d{2})$")
_AUDIO_EXT = {".wav", ".flac", ".mp3", ".ogg", ".m4a"}
_ALIASES = {
    "neutral": Emotion.NEUTRAL, "calm": Emotion.NEUTRAL, "happy": Emotion.HAPPY, "joy": Emotion.HAPPY,
    "happiness": Emotion.HAPPY, "sad": Emotion.SAD, "sadness": Emotion.SAD, "angry": Emotion.ANGRY,
    "anger": Emotion.ANGRY, "fear": Emotion.FEARFUL, "fearful": Emotion.FEARFUL, "disgust": Emotion.DISGUSTED,
    "disgusted": Emotion.DISGUSTED, "surprise": Emotion.SURPRISED, "surprised": Emotion.SURPRISED,
    "unknown": Emotion.UNKNOWN,
}  # fmt: skip


@dataclass(frozen=True)
class RavdessName:
    modality: int  # 1 audio-video, 2 video only, 3 audio only
    vocal_channel: int  # 1 speech, 2 song
    emotion_code: int
    intensity: int  # 1 normal, 2 strong
    statement: int
    repetition: int
    actor: int  # odd: male, even: female

    @property
    def emotion_name(self) -> str:
        return RAVDESS_EMOTIONS[self.emotion_code]

    @property
    def emotion(self) -> Emotion:
        """RAVDESS's label as one of resinhr's; calm has no counterpart and counts as NEUTRAL."""
        return _ALIASES[self.emotion_name]

    @property
    def text(self) -> str:
        return RAVDESS_STATEMENTS[self.statement]

    @property
    def speaker_sex(self) -> str:
        return "male" if self.actor % 2 else "female"


def parse_ravdess_name(name: str) -> RavdessName:
    """Parse a RAVDESS file name (with or without folder and extension); ValueError if it is not one."""
    stem = Path(name).stem
    m = _RAVDESS_NAME.match(stem)
    if not m:
        raise ValueError(f"{name!r} is not a RAVDESS name (seven two-digit fields, e.g. 03-01-01-01-02-01-01)")
    f = [int(g) for g in m.groups()]
    checks = [
        (f[0] in (1, 2, 3), "modality"), (f[1] in (1, 2), "vocal channel"),
        (f[2] in RAVDESS_EMOTIONS, "emotion"), (f[3] in (1, 2), "intensity"),
        (f[4] in RAVDESS_STATEMENTS, "statement"), (f[5] in (1, 2), "repetition"), (1 <= f[6] <= 24, "actor"),
    ]  # fmt: skip
    for ok, what in checks:
        if not ok:
            raise ValueError(f"{name!r}: the {what} field is out of RAVDESS's range")
    if f[2] == 1 and f[3] == 2:
        raise ValueError(f"{name!r}: RAVDESS has no strong-intensity neutral")
    return RavdessName(*f)


def parse_label(label: str) -> Emotion:
    key = label.strip().lower()
    if key.upper() in Emotion.__members__:
        return Emotion(key.upper())
    if key not in _ALIASES:
        raise ValueError(f"unknown emotion label {label!r}; use one of {sorted(_ALIASES)}")
    return _ALIASES[key]


@dataclass(frozen=True)
class Item:
    path: Path
    label: Emotion
    reference: str | None


def collect(source: str | Path) -> list[Item]:
    """Items of a RAVDESS-style folder or a ``path,label[,transcript]`` CSV."""
    p = Path(source)
    if not p.exists():
        raise InputFileError(f"{p} does not exist", "give a RAVDESS-style folder or a CSV of path,label")
    if p.is_file():
        return _collect_csv(p)
    items = []
    skipped = 0
    for f in sorted(p.rglob("*")):
        if f.suffix.lower() not in _AUDIO_EXT or not f.is_file():
            continue
        try:
            r = parse_ravdess_name(f.name)
        except ValueError:
            skipped += 1
            continue
        if r.modality == 2:
            continue  # video only: no sound
        items.append(Item(f, r.emotion, r.text if r.vocal_channel == 1 else None))
    if not items:
        csvs = sorted(p.glob("*.csv"))
        if len(csvs) == 1:
            return _collect_csv(csvs[0])
        raise InputFileError(
            f"{p} holds no RAVDESS-named audio ({skipped} other audio files)",
            "name files like 03-01-05-02-01-01-12.wav or give a CSV of path,label",
        )
    return items


def _collect_csv(path: Path) -> list[Item]:
    try:
        rows = list(csv.reader(path.read_text(encoding="utf-8").splitlines()))
    except (OSError, UnicodeDecodeError) as e:
        raise InputFileError(f"cannot read {path}: {e}", "give a UTF-8 CSV of path,label") from None
    items = []
    for i, row in enumerate(rows, 1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        if i == 1 and row[0].strip().lower() in ("path", "file", "filename"):
            continue
        if len(row) < 2:
            raise InputFileError(f"{path}:{i}: expected path,label", "one file and its emotion per line")
        try:
            label = parse_label(row[1])
        except ValueError as e:
            raise InputFileError(f"{path}:{i}: {e}") from None
        f = Path(row[0].strip())
        items.append(Item(f if f.is_absolute() else path.parent / f, label, row[2].strip() if len(row) > 2 else None))
    if not items:
        raise InputFileError(f"{path} lists no files", "one path,label per line")
    return items


def _words(text: str) -> list[str]:
    return re.findall(r"[a-z0-9']+", text.lower().replace("-", " "))


def word_errors(reference: str, hypothesis: str) -> tuple[int, int]:
    """(edit distance in words, reference length), after lowercasing and dropping punctuation."""
    ref, hyp = _words(reference), _words(hypothesis)
    prev = list(range(len(hyp) + 1))
    for i, r in enumerate(ref, 1):
        cur = [i] + [0] * len(hyp)
        for j, h in enumerate(hyp, 1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (r != h))
        prev = cur
    return prev[-1], len(ref)


def wer(reference: str, hypothesis: str) -> float:
    e, n = word_errors(reference, hypothesis)
    return e / n if n else float(e > 0)


@dataclass
class Report:
    labels: list[str]
    confusion: list[list[int]]  # rows: reference, columns: prediction (UNKNOWN last)
    n: int
    correct: int
    recall: dict[str, float | None]
    word_errors: int
    reference_words: int
    latencies_s: list[float]
    failures: list[tuple[str, str]] = field(default_factory=list)
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def accuracy(self) -> float | None:
        return self.correct / self.n if self.n else None

    @property
    def wer(self) -> float | None:
        return self.word_errors / self.reference_words if self.reference_words else None

    def to_dict(self) -> dict[str, Any]:
        lat = sorted(self.latencies_s)
        return {
            "n": self.n,
            "accuracy": self.accuracy,
            "recall": self.recall,
            "labels": self.labels,
            "confusion": self.confusion,
            "wer": self.wer,
            "latency_p50_s": lat[len(lat) // 2] if lat else None,
            "failures": [{"path": p, "error": e} for p, e in self.failures],
            "rows": self.rows,
        }


def evaluate(items: list[Item], perceive: Callable[[Path], UserTurn]) -> Report:
    """Run ``perceive`` on every item; a file that fails counts against accuracy as UNKNOWN."""
    labels = [e.value for e in Emotion.known()] + [Emotion.UNKNOWN.value]
    index = {name: i for i, name in enumerate(labels)}
    confusion = [[0] * len(labels) for _ in labels]
    report = Report(labels, confusion, 0, 0, {}, 0, 0, [])
    for item in items:
        t = time.perf_counter()
        try:
            turn = perceive(item.path)
            predicted, transcript = turn.emotion.value, turn.transcript
        except ResinError as e:
            predicted, transcript = Emotion.UNKNOWN.value, ""
            report.failures.append((str(item.path), str(e)))
        report.latencies_s.append(time.perf_counter() - t)
        report.n += 1
        report.correct += predicted == item.label.value
        confusion[index[item.label.value]][index[predicted]] += 1
        row: dict[str, Any] = {"path": str(item.path), "label": item.label.value, "predicted": predicted}
        if item.reference is not None:
            e, n = word_errors(item.reference, transcript)
            report.word_errors += e
            report.reference_words += n
            row.update(reference=item.reference, transcript=transcript, wer=round(e / n, 4) if n else None)
        report.rows.append(row)
    for name, i in index.items():
        support = sum(confusion[i])
        if name != Emotion.UNKNOWN.value:
            report.recall[name] = confusion[i][i] / support if support else None
    return report


def format_report(report: Report) -> str:
    lines = [f"files: {report.n}   failures: {len(report.failures)}"]
    acc = report.accuracy
    lines.append(f"accuracy: {acc:.3f}" if acc is not None else "accuracy: n/a")
    w = report.wer
    lines.append(f"WER: {w:.3f} ({report.word_errors}/{report.reference_words} words)" if w is not None else "WER: n/a")
    if report.latencies_s:
        lat = sorted(report.latencies_s)
        lines.append(f"latency p50: {lat[len(lat) // 2]:.3f} s  max: {lat[-1]:.3f} s")
    lines.append("recall: " + "  ".join(f"{k}={'n/a' if v is None else f'{v:.2f}'}" for k, v in report.recall.items()))
    short = [name[:4] for name in report.labels]
    lines.append("confusion (rows: truth, columns: predicted)")
    lines.append(" " * 10 + " ".join(f"{s:>5}" for s in short))
    for name, row in zip(report.labels, report.confusion, strict=True):
        if name == Emotion.UNKNOWN.value:
            continue
        lines.append(f"{name:<10}" + " ".join(f"{c:>5}" for c in row))
    for path, err in report.failures[:10]:
        lines.append(f"failed: {path}: {err}")
    return "\n".join(lines)
