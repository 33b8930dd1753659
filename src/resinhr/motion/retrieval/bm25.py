"""Okapi BM25 over gesture documents (description + example phrases), in numpy.

Written here rather than taken from rank-bm25: it is thirty lines, the index is a dense
(terms x gestures) matrix that scores a query with one sum, and the library has no other use for
the dependency.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np

from resinhr.motion.retrieval.text import tokenize


class BM25Index:
    def __init__(self, documents: Sequence[str], k1: float = 1.2, b: float = 0.75) -> None:
        docs = [tokenize(d) for d in documents]
        vocab: dict[str, int] = {}
        for d in docs:
            for w in d:
                vocab.setdefault(w, len(vocab))
        n = len(docs)
        tf = np.zeros((len(vocab), n), dtype=np.float32)
        for j, d in enumerate(docs):
            for w, c in Counter(d).items():
                tf[vocab[w], j] = c
        lengths = np.array([len(d) for d in docs], dtype=np.float32)
        avg = float(lengths.mean()) if n and lengths.mean() > 0 else 1.0
        df = (tf > 0).sum(axis=1)
        idf = np.log(1.0 + (n - df + 0.5) / (df + 0.5)).astype(np.float32)
        norm = k1 * (1.0 - b + b * lengths / avg)
        self.weights = idf[:, None] * tf * (k1 + 1.0) / (tf + norm[None, :])
        self.vocab = vocab
        self.size = n

    def scores(self, query: str) -> np.ndarray:
        """BM25 score of every document for ``query`` (repeated query words count once)."""
        rows = sorted({self.vocab[w] for w in tokenize(query) if w in self.vocab})
        if not rows:
            return np.zeros(self.size, dtype=np.float32)
        return self.weights[rows].sum(axis=0)
