"""The emotion labels every tier shares: SenseVoice's seven plus UNKNOWN."""

from __future__ import annotations

from enum import StrEnum


class Emotion(StrEnum):
    """SenseVoice's emotion labels plus UNKNOWN (no or contradictory evidence)."""

    NEUTRAL = "NEUTRAL"
    HAPPY = "HAPPY"
    SAD = "SAD"
    ANGRY = "ANGRY"
    FEARFUL = "FEARFUL"
    DISGUSTED = "DISGUSTED"
    SURPRISED = "SURPRISED"
    UNKNOWN = "UNKNOWN"

    @classmethod
    def parse(cls, value: str | Emotion) -> Emotion:
        """Case-insensitive; SenseVoice's ``<|HAPPY|>`` form is accepted too."""
        if isinstance(value, Emotion):
            return value
        key = str(value).strip().strip("<|>").upper()
        try:
            return cls(key)
        except ValueError:
            names = ", ".join(e.value.lower() for e in cls)
            raise ValueError(f"unknown emotion {value!r}; use one of {names}") from None

    @classmethod
    def known(cls) -> tuple[Emotion, ...]:
        """The seven labels a classifier can choose between (UNKNOWN is the abstention)."""
        return tuple(e for e in cls if e is not cls.UNKNOWN)
