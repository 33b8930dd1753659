"""Tokens for lexical retrieval: lower-case words, a small stop list and a light suffix stripper."""

from __future__ import annotations

import re

_WORD = re.compile(r"[a-z0-9]+(?:'[a-z]+)?")
# function words carry no gesture meaning; kept short so that "you", "me", "no", "up" survive,
# because they are exactly what deictic and emblem gestures are about
STOPWORDS = frozenset(
    [
        "a",
        "an",
        "the",
        "and",
        "or",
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
        "being",
        "it",
        "its",
        "this",
        "that",
        "these",
        "those",
        "there's",
        "it's",
        "so",
        "as",
        "by",
        "from",
        "into",
        "than",
        "then",
        "just",
        "very",
        "really",
        "do",
        "does",
        "did",
        "am",
        "i'm",
        "i'd",
        "i'll",
        "you're",
        "we're",
        "they're",
        "have",
        "has",
        "had",
        "would",
        "could",
        "should",
        "will",
        "shall",
        "can",
        "may",
        "might",
        "what",
        "which",
        "who",
        "whom",
        "whose",
        "when",
        "where",
        "why",
        "how",
        "all",
        "any",
        "some",
        "such",
        "own",
        "same",
        "too",
        "s",
        "t",
    ]
)
_CONTRACTIONS = {"n't": " not", "'re": " are", "'m": " am", "'ll": " will", "'ve": " have", "'d": " would"}


def stem(word: str) -> str:
    """Strip common English inflections; crude, but the same on queries and documents, which is what matters."""
    for suf in ("ing", "edly", "ed", "ies", "es", "s", "ly"):
        if word.endswith(suf) and len(word) - len(suf) >= 3:
            base = word[: -len(suf)]
            return base + "y" if suf == "ies" else base
    return word


def tokenize(text: str) -> list[str]:
    t = text.lower().replace("’", "'")
    for k, v in _CONTRACTIONS.items():
        t = t.replace(k, v)
    return [stem(w) for w in _WORD.findall(t) if w not in STOPWORDS]
