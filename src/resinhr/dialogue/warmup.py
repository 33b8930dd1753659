"""Warm-up: the static parts of the prompts a turn will send, evaluated before the first turn.

``chat``, ``serve`` and ``demo`` call ``warm_up`` at start (through ``TurnRunner.warm_llm`` where
there is a runner); without it the first turn evaluates them (and keeps them for the next), beside
the perception of a recording. ``chat`` also plans one phrase ahead (``warm_planner``). Only a backend with a ``warm`` method (the embedded llama.cpp
one) has anything to do; a server keeps its own cache.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from resinhr.core.config import ResinConfig
from resinhr.dialogue.prompts import render
from resinhr.dialogue.types import EMOTION_NAMES

Messages = list[dict[str, str]]


@dataclass(frozen=True, kw_only=True)
class WarmUp:
    """What the warm-up evaluated: per prompt kind, its static prefix's tokens; ``cache_bytes`` the
    memory the saved prefixes take."""

    prompts: tuple[str, ...]
    static_tokens: tuple[int, ...]
    seconds: float
    cache_bytes: int

    def line(self) -> str:
        kinds = ", ".join(f"{p} {n}" for p, n in zip(self.prompts, self.static_tokens, strict=True))
        return (
            f"LLM warmed up in {self.seconds:.1f} s: static prompt tokens {kinds}; "
            f"{self.cache_bytes / 2**20:.1f} MiB kept"
        )


def warm_prompts(config: ResinConfig) -> dict[str, Messages]:
    """Each prompt kind a turn begins with, its last message (the only part that varies) empty."""
    d = config.dialogue
    small = d.small_prompts(config.llm.backend)
    reply = "reply_small" if small else "reply"
    out = {
        reply: render(
            reply,
            persona=d.persona,
            max_segments=d.max_segments,
            emotions=EMOTION_NAMES,
            history=[],
            transcript="",
            emotion="NEUTRAL",
            valence=0.0,
            arousal=0.0,
            duration=None,
            affect=d.small_reply_affect == "model",  # as reply_messages renders it: the same static part
        ),
    }
    if small and d.gesture_choice == "llm":  # ranking picks the gestures without a call
        segment = {"text": "", "emotion": "NEUTRAL", "emotion_words": [], "valence": 0.0, "arousal": 0.0}
        out["select"] = render("select", segment=segment, examples=[], target_duration=1.0, problems=[])
    # the full profile's keyframe prompt is built from the planner's retrieved examples and joint
    # context: its first call evaluates and keeps its static part
    return out


def warm_planner(planner: Any, config: ResinConfig) -> float:
    """Plan one phrase's gestures now, so that the first turn does not load the retriever's
    embedding model, index the library and fill the composer's caches (measured: 2.3 s on the
    first phrase, 0.1 s after). Returns the seconds it took."""
    from resinhr.dialogue.reply import given_reply

    t = time.perf_counter()
    seg = given_reply("Hello, it is nice to see you.", "HAPPY", config=config).segments[0]
    planner.plan(seg, None, 1.8)
    return time.perf_counter() - t


def warm_retrieval(planner: Any) -> float:
    """Load the planner's gesture retrieval (embedding model, library index) with one search, and
    nothing else: where planning a phrase would ask an LLM server, warming must not send it a
    request. Returns the seconds it took (0 for a planner without retrieval)."""
    retriever = getattr(planner, "retriever", None)
    if retriever is None:
        return 0.0
    t = time.perf_counter()
    retriever.retrieve("Hello, it is nice to see you.", "HAPPY", None, None, 3)
    return time.perf_counter() - t


def warm_up(llm: Any, config: ResinConfig) -> WarmUp | None:
    """Evaluate the static prompt parts on ``llm`` now; None when it keeps no such state."""
    warm = getattr(llm, "warm", None)
    if warm is None:
        return None
    prompts = warm_prompts(config)
    t = time.perf_counter()
    stats = warm(list(prompts.values()))
    cache = getattr(llm, "prefix_cache", None)
    return WarmUp(
        prompts=tuple(prompts),
        static_tokens=tuple(s.static for s in stats),
        seconds=time.perf_counter() - t,
        cache_bytes=cache.nbytes if cache is not None else 0,
    )
