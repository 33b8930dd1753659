"""What the planner needs from gesture retrieval, and how it gets it.

``GestureRetriever`` is the small protocol Algorithm 1 uses. ``make_retriever`` wraps the motion
package's retriever (``resinhr.motion.retrieval.Retriever``: sentence embeddings with an emotion
re-rank, BM25 when the model is missing) when that package is present; until then, and for the
``lexical`` setting when it is absent, ``LexicalRetriever`` ranks the library by word overlap with
each gesture's description and example phrases plus its emotion fit.
"""

from __future__ import annotations

import math
import re
from collections.abc import Collection
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from resinhr.motion.library import CATEGORIES, Gesture, GestureLibrary, default_library

_WORD = re.compile(r"[a-z']+")
_STOP = frozenset(
    [
        "a",
        "an",
        "the",
        "and",
        "or",
        "but",
        "of",
        "to",
        "in",
        "on",
        "at",
        "for",
        "with",
        "is",
        "are",
        "was",
        "were",
        "be",
        "been",
        "it",
        "this",
        "that",
        "i",
        "you",
        "we",
        "they",
        "he",
        "she",
        "me",
        "my",
        "your",
        "our",
        "so",
        "do",
        "does",
        "did",
        "not",
        "no",
        "yes",
        "just",
        "very",
        "really",
    ]
)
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


def _tokens(text: str) -> list[str]:
    out = []
    for w in _WORD.findall(text.lower()):
        w = w.strip("'")
        if len(w) < 2 or w in _STOP:
            continue
        # a crude suffix strip so that "waves" meets "wave" and "talking" meets "talk"
        for suf in ("ing", "ed", "es", "s"):
            if len(w) > len(suf) + 2 and w.endswith(suf):
                w = w[: -len(suf)]
                break
        out.append(w)
    return out


class LexicalRetriever:
    """Word-overlap (idf-weighted) ranking with an emotion and valence/arousal fit; no model needed."""

    name = "lexical"

    def __init__(self, library: GestureLibrary | None = None) -> None:
        self.library = library or default_library()
        docs = [set(_tokens(" ".join(g.spec.texts()))) for g in self.library]
        df: dict[str, int] = {}
        for d in docs:
            for w in d:
                df[w] = df.get(w, 0) + 1
        n = len(docs)
        self._idf = {w: math.log(1.0 + n / c) for w, c in df.items()}
        self._docs = docs

    def retrieve(
        self,
        text: str,
        emotion: str | None,
        valence: float | None,
        arousal: float | None,
        k: int,
        exclude: Collection[str] = (),
    ) -> list[Retrieved]:
        q = set(_tokens(text))
        norm = sum(self._idf.get(w, 0.0) for w in q) or 1.0
        emo = emotion.upper() if emotion else None
        scored: list[tuple[float, int, str]] = []
        for i, (g, d) in enumerate(zip(self.library, self._docs, strict=True)):
            if g.id in exclude or g.category == "rest":
                continue
            shared = q & d
            words = sum(self._idf.get(w, 0.0) for w in shared) / norm
            fit = 0.0
            why = []
            if shared:
                why.append("words " + ", ".join(sorted(shared)[:4]))
            if emo and emo not in ("NEUTRAL", "UNKNOWN"):
                if g.spec.fits_emotion(emo):
                    fit += 0.3
                    why.append(f"fits {emo}")
                else:
                    fit -= 0.3
            dist = g.spec.va_distance(valence, arousal)
            fit -= 0.03 * dist
            if dist == 0 and (valence is not None or arousal is not None):
                why.append("valence/arousal in range")
            scored.append((words + fit, i, "; ".join(why) or "emotion fit only"))
        scored.sort(key=lambda s: (-s[0], s[1]))
        gestures = self.library.gestures
        return [Retrieved(gestures[i], s, why) for s, i, why in scored[: max(k, 0)]]


class MotionRetrieverAdapter:
    """The motion package's Retriever behind the planner's protocol."""

    def __init__(self, retriever: Any) -> None:
        self._r = retriever
        self.name = f"{retriever.kind}:{retriever.engine}"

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
        # rest poses are what a gesture returns to, not examples of one
        res = self._r.search(text, k, emo, valence, arousal, categories=_SHOWN, exclude=tuple(exclude))
        return [Retrieved(h.gesture, float(h.score), "; ".join(h.reasons)) for h in res.hits]


def make_retriever(backend: str = "auto", library: GestureLibrary | None = None) -> GestureRetriever:
    library = library or default_library()
    try:
        from resinhr.motion.retrieval import Retriever  # type: ignore[attr-defined]
    except ImportError:
        return LexicalRetriever(library)
    return MotionRetrieverAdapter(Retriever(library, backend))
