"""What the planner needs from gesture retrieval: a small protocol over the motion package's retriever.

``GestureRetriever`` is all Algorithm 1 uses; ``MotionRetriever`` puts
``resinhr.motion.retrieval.Retriever`` (sentence embeddings with an emotion re-rank, BM25 when the
model is missing) behind it. Rest poses are left out: they are what a gesture returns to, not an
example of one.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from resinhr.motion.library import CATEGORIES, Gesture, GestureLibrary, default_library
from resinhr.motion.retrieval import Retriever

_SHOWN = tuple(c for c in CATEGORIES if c != "rest")


@dataclass(frozen=True)
class Retrieved:
    gesture: Gesture
    score: float
    reason: str


@runtime_checkable
class GestureRetriever(Protocol):
    name: str

    def retrieve(
        self,
        text: str,
        emotion: str | None,
        valence: float | None,
        arousal: float | None,
        k: int,
        exclude: Collection[str] = (),
    ) -> list[Retrieved]: ...


class MotionRetriever:
    """The motion package's Retriever behind the planner's protocol; ``retriever`` is shared with
    the offline composer so that the library is indexed once."""

    def __init__(self, retriever: Retriever) -> None:
        self.retriever = retriever

    @property
    def name(self) -> str:
        return f"{self.retriever.kind}:{self.retriever.engine}"

    def retrieve(
        self,
        text: str,
        emotion: str | None,
        valence: float | None,
        arousal: float | None,
        k: int,
        exclude: Collection[str] = (),
    ) -> list[Retrieved]:
        if k <= 0:
            return []
        emo = emotion if emotion and emotion.upper() != "UNKNOWN" else None
        res = self.retriever.search(text, k, emo, valence, arousal, categories=_SHOWN, exclude=tuple(exclude))
        return [Retrieved(h.gesture, float(h.score), "; ".join(h.reasons)) for h in res.hits]


def make_retriever(backend: str = "auto", library: GestureLibrary | None = None) -> MotionRetriever:
    """``auto``: embeddings when the model is installed, else BM25; ``embedding``; ``lexical``."""
    return MotionRetriever(Retriever(library or default_library(), backend))  # type: ignore[arg-type]
