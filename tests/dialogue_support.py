"""The person's turn as perception hands it on, for tests that begin after perception."""

from __future__ import annotations

from typing import Any

from resinhr.core.emotion import Emotion
from resinhr.core.turn import UserTurn


def heard(
    transcript: str,
    emotion: Emotion | str = Emotion.HAPPY,
    valence: float = 7.0,
    arousal: float = 6.0,
    *,
    duration: float = 1.8,
    audio_duration: float | None = None,
    evidence: dict[str, Any] | None = None,
) -> UserTurn:
    """``transcript`` heard as ``emotion`` (confidence 0.8): speech from 0.1 s for ``duration`` s, in a
    recording that ends 0.1 s after it unless ``audio_duration`` says otherwise; ``evidence`` is what
    perception recorded (e.g. ``class_probabilities``)."""
    return UserTurn.stated(
        transcript,
        Emotion(emotion),
        valence,
        arousal,
        confidence=0.8,
        backend="test",
        speech_start=0.1,
        duration=duration,
        audio_duration=duration + 0.2 if audio_duration is None else audio_duration,
        evidence=evidence,
    )
