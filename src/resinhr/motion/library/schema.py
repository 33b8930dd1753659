"""The gesture library's entry format, validated with pydantic.

Emotion labels are plain strings checked against the project's label set (SenseVoice's seven plus
UNKNOWN), so that this module does not depend on a shared enum that lives elsewhere.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

EMOTIONS: tuple[str, ...] = ("NEUTRAL", "HAPPY", "SAD", "ANGRY", "FEARFUL", "DISGUSTED", "SURPRISED", "UNKNOWN")
CATEGORIES: tuple[str, ...] = ("beat", "deictic", "iconic", "metaphoric", "emblem", "affect", "listening", "rest")
Category = Literal["beat", "deictic", "iconic", "metaphoric", "emblem", "affect", "listening", "rest"]
#: valence and arousal are on [-10, 10] throughout the project
VA_MIN, VA_MAX = -10.0, 10.0


def normalize_emotion(label: str) -> str:
    """An upper-case label from the project's set; raises ValueError naming the allowed ones."""
    up = str(label).strip().upper()
    if up not in EMOTIONS:
        raise ValueError(f"emotion {label!r} is not one of {', '.join(EMOTIONS)}")
    return up


class Keyframes(BaseModel):
    """NAOqi's triple with times relative to the gesture's start (first key after t = 0)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    names: list[str] = Field(min_length=1)
    times: list[list[float]]
    keys: list[list[Any]]


class GestureSpec(BaseModel):
    """One library gesture as stored in a data file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(pattern=r"^[a-z][a-z0-9_]{1,63}$")
    category: Category
    description: str = Field(min_length=10, max_length=400)
    examples: list[str] = Field(min_length=2, max_length=40)
    emotions: list[str] = Field(min_length=1)
    valence: tuple[float, float]
    arousal: tuple[float, float]
    duration: float = Field(gt=0.0, le=20.0, description="natural duration, seconds")
    stroke: float = Field(gt=0.0, description="time of the stroke (the meaningful peak), seconds")
    joints: list[str] = Field(min_length=1)
    tags: list[str] = Field(default_factory=list)
    keyframes: Keyframes

    @field_validator("examples")
    @classmethod
    def _examples(cls, v: list[str]) -> list[str]:
        out = [s.strip() for s in v]
        if any(not s for s in out):
            raise ValueError("an example phrase is empty")
        return out

    @field_validator("emotions")
    @classmethod
    def _emotions(cls, v: list[str]) -> list[str]:
        return [normalize_emotion(e) for e in v]

    @field_validator("valence", "arousal")
    @classmethod
    def _range(cls, v: tuple[float, float]) -> tuple[float, float]:
        lo, hi = v
        if not (VA_MIN <= lo <= hi <= VA_MAX):
            raise ValueError(f"[{lo}, {hi}] must be an ordered range within [-10, 10]")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> GestureSpec:
        names = self.keyframes.names
        if sorted(self.joints) != sorted(names):
            raise ValueError(f"joints {sorted(self.joints)} differ from the keyframes' names {sorted(names)}")
        end = max((max(t) for t in self.keyframes.times if t), default=0.0)
        if self.duration + 1e-9 < end:
            raise ValueError(f"duration {self.duration} s is shorter than the last key at {end} s")
        if self.stroke > self.duration + 1e-9:
            raise ValueError(f"stroke {self.stroke} s is after the end of the gesture ({self.duration} s)")
        return self

    def texts(self) -> list[str]:
        """What retrieval indexes: the description and every example phrase."""
        return [self.description, *self.examples]

    def fits_emotion(self, emotion: str | None) -> bool:
        return emotion is not None and emotion.upper() in self.emotions

    def va_distance(self, valence: float | None, arousal: float | None) -> float:
        """Distance from (valence, arousal) to this gesture's valence/arousal box (0 inside)."""

        def gap(x: float | None, lo: float, hi: float) -> float:
            if x is None:
                return 0.0
            return max(lo - x, 0.0, x - hi)

        return float((gap(valence, *self.valence) ** 2 + gap(arousal, *self.arousal) ** 2) ** 0.5)


class LibraryFile(BaseModel):
    """A data file: a version and a list of gestures (one gesture per entry)."""

    model_config = ConfigDict(extra="forbid")

    version: Literal[1] = 1
    gestures: list[dict[str, Any]]
