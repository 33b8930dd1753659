"""Text handling shared by the backends: validation, word spans, marks, phrase boundaries.

Every backend and the duration model split text the same way, so that word i means the same span
of the input text everywhere.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from resinhr.core.errors import SpeechError

#: Longest text one call accepts; a reply segment is a sentence or two.
MAX_TEXT_CHARS = 20_000

# Apostrophes, hyphens and dots inside a token keep "don't", "twenty-one" and "3.5" as one word.
WORD_RE = re.compile(r"\w+(?:['’\-.:]\w+)*")
MARK_RE = re.compile(r"""<mark\s+name\s*=\s*(["'])(.*?)\1\s*/?>""", re.IGNORECASE)
# A boundary sits after clause or sentence punctuation (or a spaced dash) that more words follow.
BOUNDARY_RE = re.compile(r"(?:[,;:.!?…]+[\"'”’)\]]*|\s[-–—]+)(?=\s+\w)")


@dataclass(frozen=True, slots=True)
class WordSpan:
    index: int
    text: str
    start: int
    end: int


@dataclass(frozen=True, slots=True)
class MarkRequest:
    """A bookmark at character ``pos`` of the plain text."""

    name: str
    pos: int


def check_text(text: str) -> str:
    """The text to speak, or a SpeechError saying why there is nothing speakable."""
    if not isinstance(text, str):
        raise SpeechError(f"speech text must be a string, got {type(text).__name__}")
    if len(text) > MAX_TEXT_CHARS:
        raise SpeechError(
            f"speech text is {len(text)} characters, more than {MAX_TEXT_CHARS}",
            "split it into segments of a few sentences",
        )
    if not text.strip():
        raise SpeechError("nothing to say: the text is empty", "give at least one word")
    if WORD_RE.search(text) is None:
        raise SpeechError(f"nothing to say: {text.strip()[:40]!r} has no words", "give at least one word")
    return text


def words_of(text: str) -> list[WordSpan]:
    return [WordSpan(i, m.group(), m.start(), m.end()) for i, m in enumerate(WORD_RE.finditer(text))]


def phrase_boundaries(text: str) -> list[int]:
    """Character offsets just after each phrase-boundary punctuation inside the text."""
    return [m.end() for m in BOUNDARY_RE.finditer(text)]


def parse_marks(text: str) -> tuple[str, list[MarkRequest]]:
    """Strip ``<mark name="..."/>`` tags from the text and return where each one was."""
    plain: list[str] = []
    marks: list[MarkRequest] = []
    last = 0
    length = 0
    for m in MARK_RE.finditer(text):
        piece = text[last : m.start()]
        plain.append(piece)
        length += len(piece)
        name = m.group(2).strip()
        if not name:
            raise SpeechError("a <mark/> tag has an empty name", 'write <mark name="beat1"/>')
        marks.append(MarkRequest(name, length))
        last = m.end()
    plain.append(text[last:])
    return "".join(plain), marks


def check_marks(text: str, marks: Sequence[MarkRequest]) -> list[MarkRequest]:
    seen: set[str] = set()
    for mk in marks:
        if not 0 <= mk.pos <= len(text):
            raise SpeechError(
                f"mark {mk.name!r} is at character {mk.pos}, outside the {len(text)}-character text",
                "place marks inside the text",
            )
        if mk.name in seen:
            raise SpeechError(f"mark name {mk.name!r} is used twice", "give each mark its own name")
        seen.add(mk.name)
    return sorted(marks, key=lambda m: m.pos)


def word_index_at(words: list[WordSpan], pos: int) -> int | None:
    """The first word that starts at or after ``pos`` (the word a mark there precedes)."""
    for w in words:
        if w.start >= pos:
            return w.index
    return None
