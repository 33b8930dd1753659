"""Evaluation of speech emotion recognition on a labelled corpus.

Two layouts are read: a folder searched recursively for RAVDESS-named files
(``03-01-05-02-01-01-12.wav``: modality, vocal channel, emotion, intensity, statement, repetition,
actor) and CREMA-D-named ones (``1001_DFA_ANG_XX.wav``: actor, sentence, emotion, level), each
actor a speaker and each sentence its reference transcript; and a CSV.
A CSV whose first row is a header names its columns (``path`` and ``label`` required;
``transcript``, ``speaker`` and ``corpus`` optional, in any order); without a header the columns are
positional, ``path,label[,transcript]``. Relative paths are relative to the CSV.

The report gives accuracy, unweighted average recall (UAR: the mean of the per-class recalls, the
field's standard since classes are unbalanced), macro-F1, per-class recall, a confusion matrix,
results per speaker and per corpus, the word error rate against known transcripts, and two
orderings that ask whether the continuous estimates point the right way whatever the label:
arousal (every pair of a high-arousal clip — ANGRY, HAPPY, FEARFUL, SURPRISED — and a low-arousal one
— SAD, NEUTRAL —, ordered right when the first has the higher arousal; ties count half) and valence
(HAPPY against SAD and ANGRY). With ``new_baseline`` (``eval ser --online-baseline``) each
speaker's clips are read in file order against a baseline of that speaker's earlier clips only.

A corpus rarely has all seven of resinhr's emotions (EmoDB and CREMA-D have no surprise). With
``classes`` the decision scored is the field's closed-set one: the most probable of the corpus's
classes, a forced choice (``closed_set``). A decision outside them can only be wrong there and says
nothing about telling the corpus's emotions apart. The turn's own decision among all seven (what the
robot reacts to, UNKNOWN included) is kept in every row as ``open_predicted`` and scored beside it
(``open_set``), so both figures are always reported.
"""

from __future__ import annotations

import bisect
import csv
import re
import time
from collections.abc import Callable, Collection, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from resinhr.core.emotion import Emotion
from resinhr.core.errors import InputFileError, ResinError
from resinhr.core.turn import UserTurn

RAVDESS_EMOTIONS = {
    1: "neutral",
    2: "calm",
    3: "happy",
    4: "sad",
    5: "angry",
    6: "fearful",
    7: "disgust",
    8: "surprised",
}
RAVDESS_STATEMENTS = {1: "Kids are talking by the door", 2: "Dogs are sitting by the door"}
_RAVDESS_NAME = re.compile(r"^(\d{2})-(\d{2})-(\d{2})-(\d{2})-(\d{2})-(\d{2})-(\d{2})$")
_AUDIO_EXT = {".wav", ".flac", ".mp3", ".ogg", ".m4a"}
_ALIASES = {
    "neutral": Emotion.NEUTRAL,
    "calm": Emotion.NEUTRAL,
    "happy": Emotion.HAPPY,
    "joy": Emotion.HAPPY,
    "happiness": Emotion.HAPPY,
    "sad": Emotion.SAD,
    "sadness": Emotion.SAD,
    "angry": Emotion.ANGRY,
    "anger": Emotion.ANGRY,
    "fear": Emotion.FEARFUL,
    "fearful": Emotion.FEARFUL,
    "disgust": Emotion.DISGUSTED,
    "disgusted": Emotion.DISGUSTED,
    "surprise": Emotion.SURPRISED,
    "surprised": Emotion.SURPRISED,
    "unknown": Emotion.UNKNOWN,
}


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
        (f[0] in (1, 2, 3), "modality"),
        (f[1] in (1, 2), "vocal channel"),
        (f[2] in RAVDESS_EMOTIONS, "emotion"),
        (f[3] in (1, 2), "intensity"),
        (f[4] in RAVDESS_STATEMENTS, "statement"),
        (f[5] in (1, 2), "repetition"),
        (1 <= f[6] <= 24, "actor"),
    ]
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


#: CREMA-D's twelve sentences by the code in its file names (Cao et al. 2014; the corpus's README)
CREMA_SENTENCES = {
    "IEO": "It's eleven o'clock",
    "TIE": "That is exactly what happened",
    "IOM": "I'm on my way to the meeting",
    "IWW": "I wonder what this is about",
    "TAI": "The airplane is almost full",
    "MTI": "Maybe tomorrow it will be cold",
    "IWL": "I would like a new alarm clock",
    "ITH": "I think I have a doctor's appointment",
    "DFA": "Don't forget a jacket",
    "ITS": "I think I've seen this before",
    "TSI": "The surface is slick",
    "WSI": "We'll stop in a couple of minutes",
}
CREMA_EMOTIONS = {
    "ANG": Emotion.ANGRY,
    "DIS": Emotion.DISGUSTED,
    "FEA": Emotion.FEARFUL,
    "HAP": Emotion.HAPPY,
    "NEU": Emotion.NEUTRAL,
    "SAD": Emotion.SAD,
}
_CREMA_NAME = re.compile(r"^(\d{4})_([A-Z]{3})_([A-Z]{3})_(LO|MD|HI|XX|X)$")


@dataclass(frozen=True)
class CremaName:
    actor: int
    sentence: str  # the code, e.g. DFA
    emotion: Emotion
    level: str  # LO, MD, HI, or XX (unspecified)

    @property
    def text(self) -> str:
        return CREMA_SENTENCES[self.sentence]


def parse_crema_name(name: str) -> CremaName:
    """Parse a CREMA-D file name (``1001_DFA_ANG_XX.wav``); ValueError if it is not one."""
    stem = Path(name).stem
    m = _CREMA_NAME.match(stem)
    if not m or m.group(2) not in CREMA_SENTENCES or m.group(3) not in CREMA_EMOTIONS:
        raise ValueError(f"{name!r} is not a CREMA-D name (e.g. 1001_DFA_ANG_XX: actor, sentence, emotion, level)")
    return CremaName(int(m.group(1)), m.group(2), CREMA_EMOTIONS[m.group(3)], m.group(4))


@dataclass(frozen=True)
class Item:
    path: Path
    label: Emotion
    reference: str | None
    speaker: str | None = None
    corpus: str | None = None


_COLUMNS = ("path", "label", "transcript", "speaker", "corpus")
HIGH_AROUSAL = ("ANGRY", "HAPPY", "FEARFUL", "SURPRISED")
LOW_AROUSAL = ("SAD", "NEUTRAL")


def collect(source: str | Path) -> list[Item]:
    """Items of a folder of RAVDESS- or CREMA-D-named audio, or of a ``path,label[,transcript]`` CSV."""
    p = Path(source)
    if not p.exists():
        raise InputFileError(f"{p} does not exist", "give a RAVDESS- or CREMA-D-named folder or a CSV of path,label")
    items = _collect_csv(p) if p.is_file() else _collect_folder(p)
    _refuse_lfs_pointers(items, p)
    return items


def _named_item(f: Path) -> Item | None:
    """The item a RAVDESS or CREMA-D file name describes (the actor as the speaker, so a folder can
    be read with the online speaker baseline as it is); None for a RAVDESS video-only file."""
    try:
        r = parse_ravdess_name(f.name)
    except ValueError:
        c = parse_crema_name(f.name)  # ValueError: neither
        return Item(f, c.emotion, c.text, speaker=f"crema-d-{c.actor}", corpus="crema-d")
    if r.modality == 2:
        return None  # video only: no sound
    text = r.text if r.vocal_channel == 1 else None
    return Item(f, r.emotion, text, speaker=f"ravdess-{r.actor:02d}", corpus="ravdess")


def _collect_folder(p: Path) -> list[Item]:
    # one clip may be there in several formats (a CREMA-D clone has AudioWAV/ and AudioMP3/, the
    # formats not pulled from LFS as pointer files): each name counts once, real audio first, WAV first
    by_name: dict[str, list[Path]] = {}
    skipped = 0
    for f in sorted(p.rglob("*")):
        if f.suffix.lower() in _AUDIO_EXT and f.is_file():
            by_name.setdefault(f.stem, []).append(f)
    items = []
    for files in by_name.values():
        f = min(files, key=lambda g: (_is_lfs_pointer(g), _AUDIO_PREFERENCE.index(g.suffix.lower())))
        try:
            item = _named_item(f)
        except ValueError:
            skipped += 1
            continue
        if item is not None:
            items.append(item)
    if not items:
        csvs = sorted(p.glob("*.csv"))
        if len(csvs) == 1:
            return _collect_csv(csvs[0])
        raise InputFileError(
            f"{p} holds no RAVDESS- or CREMA-D-named audio ({skipped} other audio files)",
            "name files like 03-01-05-02-01-01-12.wav or 1001_DFA_ANG_XX.wav, or give a CSV of path,label",
        )
    return items


_LFS_POINTER = b"version https://git-lfs.github.com/spec/"
_AUDIO_PREFERENCE = (".wav", ".flac", ".ogg", ".mp3", ".m4a")


def _is_lfs_pointer(path: Path) -> bool:
    try:
        return path.stat().st_size < 512 and path.read_bytes().startswith(_LFS_POINTER)
    except OSError:
        return False  # a file that is not there is reported when it is read


def _refuse_lfs_pointers(items: list[Item], source: Path) -> None:
    """A corpus cloned without its Git LFS objects (CREMA-D's audio) holds pointer files where the
    audio should be: say so once, instead of a decoding error for every clip."""
    pointers = [item.path for item in items if _is_lfs_pointer(item.path)]
    if pointers:
        raise InputFileError(
            f"{source}: {len(pointers)} of {len(items)} audio files are Git LFS pointers, not audio "
            f"(e.g. {pointers[0]})",
            'fetch the audio first: git lfs pull --include "AudioWAV/*" in the clone',
        )


def _collect_csv(path: Path) -> list[Item]:
    try:
        rows = list(csv.reader(path.read_text(encoding="utf-8").splitlines()))
    except (OSError, UnicodeDecodeError) as e:
        raise InputFileError(f"cannot read {path}: {e}", "give a UTF-8 CSV of path,label") from None
    items = []
    columns = {"path": 0, "label": 1, "transcript": 2}
    for i, row in enumerate(rows, 1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        cells = {c.strip().lower() for c in row}
        if not items and "label" in cells and cells & {"path", "file", "filename"}:
            columns = _header(row, path, i)
            continue
        if len(row) < 2:
            raise InputFileError(f"{path}:{i}: expected path,label", "one file and its emotion per line")
        try:
            label = parse_label(_cell(row, columns, "label") or "")
        except ValueError as e:
            raise InputFileError(f"{path}:{i}: {e}") from None
        where = _cell(row, columns, "path")
        if where is None:
            raise InputFileError(f"{path}:{i}: the path is empty", "one file and its emotion per line")
        f = Path(where)
        # an empty transcript cell means "not known" (EmoDB's German has none), not "silence"
        items.append(
            Item(
                f if f.is_absolute() else path.parent / f,
                label,
                _cell(row, columns, "transcript"),
                _cell(row, columns, "speaker"),
                _cell(row, columns, "corpus"),
            )
        )
    if not items:
        raise InputFileError(f"{path} lists no files", "one path,label per line")
    return items


def _cell(row: list[str], columns: dict[str, int], name: str) -> str | None:
    j = columns.get(name)
    return row[j].strip() if j is not None and j < len(row) and row[j].strip() else None


def _header(row: list[str], path: Path, line: int) -> dict[str, int]:
    names = ["path" if c.strip().lower() in ("file", "filename") else c.strip().lower() for c in row]
    unknown = [n for n in names if n and n not in _COLUMNS]
    if unknown or "label" not in names:
        raise InputFileError(
            f"{path}:{line}: header {','.join(row)} "
            + (f"has unknown column(s) {unknown}" if unknown else "lacks label"),
            f"name the columns from {','.join(_COLUMNS)} (path and label required)",
        )
    return {n: j for j, n in enumerate(names) if n}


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


def class_metrics(truth: list[str], predicted: list[str]) -> dict[str, Any]:
    """Accuracy, UAR and macro-F1 over the classes present in ``truth`` (UNKNOWN counts as wrong)."""
    classes = sorted(set(truth))
    n = len(truth)
    recall: dict[str, float] = {}
    f1: dict[str, float] = {}
    for c in classes:
        tp = sum(t == c and p == c for t, p in zip(truth, predicted, strict=True))
        support, claimed = truth.count(c), predicted.count(c)
        recall[c] = tp / support
        precision = tp / claimed if claimed else 0.0
        f1[c] = 2 * precision * recall[c] / (precision + recall[c]) if precision + recall[c] else 0.0
    return {
        "n": n,
        "accuracy": sum(t == p for t, p in zip(truth, predicted, strict=True)) / n if n else None,
        "uar": sum(recall.values()) / len(recall) if recall else None,
        "macro_f1": sum(f1.values()) / len(f1) if f1 else None,
        "recall": recall,
    }


def uar_interval(
    truth: list[str], predicted: list[str], level: float = 0.95, resamples: int = 1000, seed: int = 0
) -> tuple[float, float] | None:
    """Percentile bootstrap interval of the UAR, clips resampled with replacement (a class that a
    resample happens to miss is left out of that resample's mean). None for fewer than 2 clips.

    A corpus of a few hundred clips pins its UAR down to about ±0.07 (208 EmoDB clips: 0.47–0.61
    around 0.54): a difference between two settings smaller than that is not shown by one corpus."""
    import numpy as np

    n = len(truth)
    if n < 2:
        return None
    classes = sorted(set(truth))
    t = np.array([classes.index(x) for x in truth])
    hit = np.array([a == b for a, b in zip(truth, predicted, strict=True)])
    idx = np.random.default_rng(seed).integers(0, n, (resamples, n))
    onehot = t[idx][..., None] == np.arange(len(classes))  # (resamples, n, classes)
    support = onehot.sum(axis=1)
    correct = (onehot & hit[idx][..., None]).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        uar = np.nanmean(np.where(support > 0, correct / support, np.nan), axis=1)
    lo, hi = np.percentile(uar, [50 * (1 - level), 50 * (1 + level)])
    return float(lo), float(hi)


def ordering(rows: list[dict[str, Any]], key: str, high: tuple[str, ...], low: tuple[str, ...]) -> float | None:
    """Share of (high, low) pairs whose ``key`` is ordered high > low; ties count half (an AUC)."""
    hi = [r[key] for r in rows if r["label"] in high and r.get(key) is not None]
    lo = [r[key] for r in rows if r["label"] in low and r.get(key) is not None]
    if not hi or not lo:
        return None
    lo_sorted = sorted(lo)
    wins = sum(
        bisect.bisect_left(lo_sorted, h) + 0.5 * (bisect.bisect_right(lo_sorted, h) - bisect.bisect_left(lo_sorted, h))
        for h in hi
    )
    return wins / (len(hi) * len(lo))


def corpus_classes(items: Iterable[Item]) -> tuple[str, ...]:
    """The emotions a corpus labels, in resinhr's order (UNKNOWN is no class)."""
    present = {i.label.value for i in items}
    return tuple(e.value for e in Emotion.known() if e.value in present)


def parse_classes(spec: str, items: Iterable[Item]) -> tuple[str, ...] | None:
    """``corpus`` (the labels the corpus uses), ``all`` (None: the turn's own seven-way decision) or a
    comma-separated list of emotion names; ValueError saying which name is not an emotion."""
    key = spec.strip().lower()
    if key == "all":
        return None
    if key == "corpus":
        return corpus_classes(items)
    names = [n for n in (part.strip() for part in spec.split(",")) if n]
    chosen = {parse_label(n).value for n in names}
    if Emotion.UNKNOWN.value in chosen or len(chosen) < 2:
        raise ValueError(f"--classes {spec!r} must name at least two emotions (or be corpus or all)")
    return tuple(e.value for e in Emotion.known() if e.value in chosen)


def closed_set(turn: UserTurn, classes: Collection[str]) -> str:
    """The turn's decision among ``classes`` only: the most probable of them (a forced choice).

    A backend whose turn carries no class probabilities keeps its own decision.
    """
    probs = turn.evidence.get("class_probabilities")
    among = {k: float(v) for k, v in probs.items() if k in classes} if isinstance(probs, dict) else {}
    if not among:
        return turn.emotion.value
    order = [e.value for e in Emotion.known()]
    return max(among, key=lambda k: (among[k], -order.index(k) if k in order else 0))


@dataclass(kw_only=True)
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
    online_baseline: bool = False
    classes: tuple[str, ...] | None = None  # the closed set decided among; None: the turn's own decision

    @property
    def accuracy(self) -> float | None:
        return self.correct / self.n if self.n else None

    def metrics(self) -> dict[str, Any]:
        return class_metrics([r["label"] for r in self.rows], [r["predicted"] for r in self.rows])

    def groups(self, key: str) -> dict[str, dict[str, Any]]:
        """Accuracy, UAR and macro-F1 of each speaker (``key="speaker"``) or corpus."""
        out: dict[str, dict[str, Any]] = {}
        for name in sorted({r[key] for r in self.rows if r.get(key)}):
            sub = [r for r in self.rows if r.get(key) == name]
            m = class_metrics([r["label"] for r in sub], [r["predicted"] for r in sub])
            m.pop("recall")
            out[name] = m
        return out

    def uar_interval(self) -> tuple[float, float] | None:
        """The 95 % bootstrap interval of the scored decisions' UAR (``uar_interval``)."""
        return uar_interval([r["label"] for r in self.rows], [r["predicted"] for r in self.rows])

    def open_set(self) -> dict[str, Any]:
        """Accuracy, UAR, macro-F1 and recall of the turns' own seven-way decisions (UNKNOWN included)."""
        return class_metrics([r["label"] for r in self.rows], [r["open_predicted"] for r in self.rows])

    @property
    def arousal_ordering(self) -> float | None:
        return ordering(self.rows, "arousal", HIGH_AROUSAL, LOW_AROUSAL)

    @property
    def valence_ordering(self) -> float | None:
        return ordering(self.rows, "valence", ("HAPPY",), ("SAD", "ANGRY"))

    @property
    def wer(self) -> float | None:
        return self.word_errors / self.reference_words if self.reference_words else None

    def to_dict(self) -> dict[str, Any]:
        lat = sorted(self.latencies_s)
        m = self.metrics()
        return {
            "n": self.n,
            "online_baseline": self.online_baseline,
            "classes": None if self.classes is None else list(self.classes),
            "accuracy": self.accuracy,
            "uar": m["uar"],
            "uar_95ci": self.uar_interval(),
            "macro_f1": m["macro_f1"],
            "arousal_ordering": self.arousal_ordering,
            "valence_ordering": self.valence_ordering,
            "per_speaker": self.groups("speaker"),
            "per_corpus": self.groups("corpus"),
            "recall": self.recall,
            "open_set": self.open_set(),
            "labels": self.labels,
            "confusion": self.confusion,
            "wer": self.wer,
            "latency_p50_s": lat[len(lat) // 2] if lat else None,
            "failures": [{"path": p, "error": e} for p, e in self.failures],
            "rows": self.rows,
        }


def evaluate(
    items: list[Item],
    perceive: Callable[..., UserTurn],
    new_baseline: Callable[[str], Any] | None = None,
    classes: Collection[str] | None = None,
) -> Report:
    """Run ``perceive`` on every item; a file that fails counts against accuracy as UNKNOWN.

    With ``classes`` each turn is scored by its decision among those classes (``closed_set``), else
    by its own; every row keeps both (``predicted``, ``open_predicted``).

    With ``new_baseline``, an item with a speaker is read as ``perceive(path, baseline)`` with that
    speaker's baseline, made on their first item and carried through their later ones in file
    order (online: a clip is never normalised with a clip after it). Items without a speaker are
    read as ``perceive(path)``.
    """
    labels = [e.value for e in Emotion.known()] + [Emotion.UNKNOWN.value]
    index = {name: i for i, name in enumerate(labels)}
    confusion = [[0] * len(labels) for _ in labels]
    report = Report(
        labels=labels,
        confusion=confusion,
        n=0,
        correct=0,
        recall={},
        word_errors=0,
        reference_words=0,
        latencies_s=[],
        online_baseline=new_baseline is not None,
        classes=None if classes is None else tuple(classes),
    )
    baselines: dict[str, Any] = {}
    for item in items:
        t = time.perf_counter()
        turn: UserTurn | None = None
        try:
            if new_baseline is not None and item.speaker:
                if item.speaker not in baselines:
                    baselines[item.speaker] = new_baseline(item.speaker)
                turn = perceive(item.path, baselines[item.speaker])
            else:
                turn = perceive(item.path)
            own, transcript = turn.emotion.value, turn.transcript
            predicted = own if classes is None else closed_set(turn, classes)
        except ResinError as e:
            own = predicted = Emotion.UNKNOWN.value
            transcript = ""
            report.failures.append((str(item.path), str(e)))
        report.latencies_s.append(time.perf_counter() - t)
        report.n += 1
        report.correct += predicted == item.label.value
        confusion[index[item.label.value]][index[predicted]] += 1
        row: dict[str, Any] = {
            "path": str(item.path),
            "label": item.label.value,
            "predicted": predicted,
            "open_predicted": own,
        }
        row.update(speaker=item.speaker, corpus=item.corpus)
        if turn is not None:
            row.update(valence=turn.valence, arousal=turn.arousal, confidence=turn.emotion_confidence)
            trust = turn.evidence.get("text_trust")
            if isinstance(trust, dict):
                row["text_reliability"] = trust.get("reliability")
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
    mode = "online per-speaker baseline" if report.online_baseline else "population norms (no speaker baseline)"
    lines = [f"files: {report.n}   failures: {len(report.failures)}   voice normalised against: {mode}"]
    if report.classes is not None:
        lines.append(f"decided among the {len(report.classes)} classes {', '.join(report.classes)} (forced choice)")
    m = report.metrics()
    ci = report.uar_interval()
    ci_text = f" (95% CI {ci[0]:.3f}-{ci[1]:.3f}, clips resampled)" if ci else ""
    lines.append(
        f"accuracy: {_f(report.accuracy)}   UAR: {_f(m['uar'])}{ci_text}   macro-F1: {_f(m['macro_f1'])}   "
        f"arousal ordering: {_f(report.arousal_ordering)}   valence ordering: {_f(report.valence_ordering)}"
    )
    if report.classes is not None:
        o = report.open_set()
        lines.append(
            f"the turns' own decision among all 7 (UNKNOWN included): accuracy {_f(o['accuracy'])}   "
            f"UAR {_f(o['uar'])}   macro-F1 {_f(o['macro_f1'])}"
        )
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
    for key in ("speaker", "corpus"):
        for name, g in report.groups(key).items():
            lines.append(
                f"{key} {name}: n={g['n']} accuracy {_f(g['accuracy'])} UAR {_f(g['uar'])} macro-F1 {_f(g['macro_f1'])}"
            )
    for path, err in report.failures[:10]:
        lines.append(f"failed: {path}: {err}")
    return "\n".join(lines)


def _f(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3f}"


def row_metrics(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """UAR, accuracy, macro-F1, per-class recall, the smallest recall and both orderings of ``rows``."""
    m = class_metrics([r["label"] for r in rows], [r["predicted"] for r in rows])
    m["min_recall"] = min(m["recall"].values()) if m["recall"] else None
    m["arousal_ordering"] = ordering(rows, "arousal", HIGH_AROUSAL, LOW_AROUSAL)
    m["valence_ordering"] = ordering(rows, "valence", ("HAPPY",), ("SAD", "ANGRY"))
    return m


@dataclass(frozen=True, kw_only=True)
class NestedFold:
    held_out: str  # the speaker scored
    chosen: str  # the candidate the other speakers chose
    training_uar: float  # the chosen candidate's UAR on the other speakers
    held_out_metrics: dict[str, Any]


def nested_loso(runs: dict[str, list[dict[str, Any]]], default: str) -> tuple[list[NestedFold], dict[str, Any]]:
    """Nested leave-one-speaker-out selection among candidate settings, and its held-out score.

    ``runs`` maps each candidate setting to its report rows on the whole corpus (each row with its
    ``speaker``). Every speaker is held out once: the candidate with the best UAR on the *other*
    speakers' rows is chosen (a tie goes to ``default``, then to the first named), and only then are
    the held-out speaker's rows of that candidate scored. The held-out speaker never takes part in
    the choice, so the pooled held-out rows say how the selection procedure does on a new speaker.
    This is valid because a row depends on its own speaker's clips only (population norms, or that
    speaker's online baseline). Returns the folds and the metrics of the pooled held-out rows.
    """
    if default not in runs:
        raise ValueError(f"the default candidate {default!r} is not among {sorted(runs)}")
    speakers = sorted({r["speaker"] for r in runs[default] if r.get("speaker")})
    if len(speakers) < 2:
        raise ValueError("nested leave-one-speaker-out needs at least two speakers")
    order = [default] + [c for c in runs if c != default]
    folds: list[NestedFold] = []
    pooled: list[dict[str, Any]] = []
    for s in speakers:
        scores = {c: row_metrics([r for r in runs[c] if r.get("speaker") != s])["uar"] for c in order}
        best = max(order, key=lambda c: (scores[c], -order.index(c)))
        held = [r for r in runs[best] if r.get("speaker") == s]
        folds.append(NestedFold(held_out=s, chosen=best, training_uar=scores[best], held_out_metrics=row_metrics(held)))
        pooled.extend(held)
    return folds, row_metrics(pooled)
