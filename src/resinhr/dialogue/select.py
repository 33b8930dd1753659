"""Channel 2 for small embedded models: the LLM chooses library gestures, resinhr builds them.

A model of a few hundred million parameters cannot write NAO keyframes (measured with the
packaged SmolLM2-135M: 0 of 4 answers parsable, each 15–25 s, even with one example and a
grammar), but it can pick from a short numbered list. So with ``dialogue.prompt_profile`` small,
the model answers ``{"gestures": [numbers], "size": ...}`` under a JSON-schema grammar; the
offline composer then times, modulates and verifies exactly those gestures. The answer is data:
numbers outside the list or an unknown size are a parse failure, re-asked once with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from resinhr.dialogue.reply import extract_json

SIZES = {"small": 0.4, "normal": 1.0, "large": 1.6}  # the emotion modulation's strength


def select_schema(candidates: int) -> dict[str, Any]:
    return {
        "type": "object",
        "properties": {
            "gestures": {
                "type": "array",
                "items": {"type": "integer", "enum": list(range(1, candidates + 1))},
                "minItems": 1,
                "maxItems": 2,
            },
            "size": {"type": "string", "enum": list(SIZES)},
        },
        "required": ["gestures", "size"],
    }


@dataclass(frozen=True)
class Selection:
    indices: tuple[int, ...]  # 0-based positions in the candidate list, in order, no repeats
    size: str

    @property
    def strength(self) -> float:
        return SIZES[self.size]


def parse_selection(text: str, candidates: int) -> Selection:
    """The choice in an answer; raises ValueError saying what is wrong with it."""
    data = extract_json(text)
    if not isinstance(data, dict):
        raise ValueError("the answer is not a JSON object")
    picks = data.get("gestures")
    if isinstance(picks, int) and not isinstance(picks, bool):
        picks = [picks]
    if not isinstance(picks, list) or not picks:
        raise ValueError('"gestures" must be a list of one or two numbers from the list')
    out: list[int] = []
    for p in picks[:2]:
        if isinstance(p, bool) or not isinstance(p, int) or not 1 <= p <= candidates:
            raise ValueError(f"gesture {p!r} is not a number from 1 to {candidates}")
        if p - 1 not in out:
            out.append(p - 1)
    size = data.get("size", "normal")
    if size not in SIZES:
        raise ValueError(f"size {size!r} is not one of {', '.join(SIZES)}")
    return Selection(tuple(out), str(size))
