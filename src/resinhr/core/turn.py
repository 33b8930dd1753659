"""What the perception tier hands on: one user utterance, read.

A ``UserTurn`` says what the person said (words with times), in which language, with which emotion,
how positive (valence) and how aroused (arousal) on [-10, 10], and for how long they spoke. It is
plain data: no backend is imported here, so every later stage can use it without the models.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from resinhr.core.emotion import Emotion

VA_MIN = -10.0
VA_MAX = 10.0


def clamp_va(x: float) -> float:
    """Clamp a valence or arousal value onto [-10, 10]; NaN becomes 0 (no evidence)."""
    if math.isnan(x):
        return 0.0
    return max(VA_MIN, min(VA_MAX, float(x)))


@dataclass(frozen=True)
class Word:
    """One recognised word; times are seconds from the start of the audio given."""

    text: str
    start: float
    end: float
    probability: float = 1.0

    def __post_init__(self) -> None:
        if self.end < self.start:
            raise ValueError(f"word {self.text!r} ends ({self.end}) before it starts ({self.start})")


@dataclass(frozen=True, kw_only=True)
class Prosody:
    """The prosodic measurements the emotion estimate used, raw and normalised.

    ``z`` holds each feature as a z-score against the population norms named by ``norms`` (for F0
    level, against the register ``register``); the fusion weights apply to those z-scores.
    """

    f0_median_hz: float
    f0_range_st: float
    intensity_sd_db: float
    speech_rate_syl_s: float
    hnr_db: float
    spectral_tilt_db: float
    voiced_fraction: float
    register: str
    norms: str
    z: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class UserTurn:
    """One utterance, recognised and read for affect.

    ``duration`` is the speech span (first speech onset to last offset, leading and trailing
    silence excluded); ``speech_start`` / ``speech_end`` locate it in the audio. ``evidence`` holds
    the fusion's intermediate values (text valence, prosodic arousal, class scores, …) so that the
    decision can be audited.
    """

    transcript: str
    words: tuple[Word, ...]
    language: str
    emotion: Emotion
    emotion_confidence: float
    valence: float
    arousal: float
    duration: float
    speech_start: float
    speech_end: float
    audio_duration: float
    prosody: Prosody | None
    backend: str
    evidence: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("valence", "arousal"):
            v = getattr(self, name)
            if not VA_MIN <= v <= VA_MAX:
                raise ValueError(f"{name} {v} is outside [{VA_MIN}, {VA_MAX}]")
        if not 0.0 <= self.emotion_confidence <= 1.0:
            raise ValueError(f"emotion confidence {self.emotion_confidence} is outside [0, 1]")
        if self.duration < 0:
            raise ValueError(f"duration {self.duration} is negative")

    @classmethod
    def stated(
        cls,
        transcript: str,
        emotion: Emotion,
        valence: float = 0.0,
        arousal: float = 0.0,
        *,
        confidence: float = 1.0,
        backend: str,
        speech_start: float = 0.0,
        duration: float = 0.0,
        audio_duration: float | None = None,
        evidence: dict[str, Any] | None = None,
    ) -> UserTurn:
        """A turn whose words and emotion are given, not heard (typed text, a corpus line, a test or
        benchmark): English, no word times, no prosody; the speech from ``speech_start`` for
        ``duration`` s, in audio that ends with it unless ``audio_duration`` says otherwise."""
        end = speech_start + duration
        return cls(
            transcript=transcript,
            words=(),
            language="en",
            emotion=emotion,
            emotion_confidence=confidence,
            valence=valence,
            arousal=arousal,
            duration=duration,
            speech_start=speech_start,
            speech_end=end,
            audio_duration=end if audio_duration is None else audio_duration,
            prosody=None,
            backend=backend,
            evidence={} if evidence is None else evidence,
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data: the enum as its name, an unmeasured value (NaN) as None."""
        d = _json_safe(asdict(self))
        d["emotion"] = self.emotion.value
        return d


def _json_safe(node: Any) -> Any:
    if isinstance(node, float) and math.isnan(node):
        return None
    if isinstance(node, dict):
        return {k: _json_safe(v) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_json_safe(v) for v in node]
    return node
