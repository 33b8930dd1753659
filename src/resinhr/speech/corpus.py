"""The packaged sentence corpus for calibrating and testing the duration model.

Each sentence gets an emotion (round robin over all eight labels) and a valence/arousal near that
emotion's typical values, jittered deterministically so that voices vary continuously.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

from resinhr.core.emotion import Emotion
from resinhr.core.speech import VoiceSettings
from resinhr.speech.prosody import DEFAULT_AFFECT, prosody_for

_EMOTIONS = tuple(Emotion)


@dataclass(frozen=True, slots=True)
class CorpusItem:
    index: int
    text: str
    emotion: Emotion
    valence: float
    arousal: float

    def voice(self, voice: str = "en-us") -> VoiceSettings:
        return prosody_for(self.emotion, self.valence, self.arousal, voice)

    @property
    def held_out(self) -> bool:
        """Every fourth sentence is kept out of the fit, to measure the model on unseen text."""
        return self.index % 4 == 3


def _jitter(i: int, k: int) -> float:
    # A fixed low-discrepancy sequence on [-2.5, 2.5]: reproducible without a random generator.
    return ((i * (0.6180339887 if k == 0 else 0.7548776662) + 0.5 * k) % 1.0) * 5.0 - 2.5


def load_corpus() -> list[CorpusItem]:
    raw = resources.files("resinhr.speech").joinpath("data/corpus_en.txt").read_text(encoding="utf-8")
    lines = [ln.strip() for ln in raw.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    items = []
    for i, text in enumerate(lines):
        emo = _EMOTIONS[i % len(_EMOTIONS)]
        v0, a0 = DEFAULT_AFFECT[emo]
        v = min(max(v0 + _jitter(i, 0), -10.0), 10.0)
        a = min(max(a0 + _jitter(i, 1), -10.0), 10.0)
        items.append(CorpusItem(i, text, emo, round(v, 2), round(a, 2)))
    return items
