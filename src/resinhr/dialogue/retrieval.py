"""What the planner needs from gesture retrieval: a small protocol over the motion package's retriever.

``GestureRetriever`` is all Algorithm 1 uses; ``MotionRetriever`` puts
``resinhr.motion.retrieval.Retriever`` (sentence embeddings with an emotion re-rank, BM25 when the
model is missing) behind it. Rest poses are left out: they are what a gesture returns to, not an
example of one.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Collection
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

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

    def __init__(self, retriever: Retriever, cache_size: int = 64) -> None:
        self.retriever = retriever
        self._cache: OrderedDict[tuple[Any, ...], list[Retrieved]] = OrderedDict()
        self._cache_size = cache_size
        self._lock = threading.Lock()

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
        key = (text, emo, valence, arousal)
        # one search serves a segment's from-scratch rounds too: embedding the query is most of its cost
        with self._lock:
            ranked = self._cache.get(key)
            if ranked is not None:
                self._cache.move_to_end(key)
        if ranked is None or len(ranked) < 3 * k:
            res = self.retriever.search(text, 3 * k, emo, valence, arousal, categories=_SHOWN)
            ranked = [Retrieved(h.gesture, float(h.score), "; ".join(h.reasons)) for h in res.hits]
            with self._lock:
                self._cache[key] = ranked
                while len(self._cache) > self._cache_size:
                    self._cache.popitem(last=False)
        left = [r for r in ranked if r.gesture.id not in exclude]
        if len(left) >= k:
            return left[:k]
        res = self.retriever.search(text, k, emo, valence, arousal, categories=_SHOWN, exclude=tuple(exclude))
        return [Retrieved(h.gesture, float(h.score), "; ".join(h.reasons)) for h in res.hits]


def make_retriever(backend: str = "auto", library: GestureLibrary | None = None) -> MotionRetriever:
    """``auto``: embeddings when the model is installed, else BM25; ``embedding``; ``lexical``."""
    return MotionRetriever(Retriever(library or default_library(), backend))  # type: ignore[arg-type]
