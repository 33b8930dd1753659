"""What every TTS backend offers the planner and the robot layer."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from resinhr.core.clock import Clock
from resinhr.core.speech import Playback, SpeechClip, VoiceSettings
from resinhr.speech.playback import EventCallback
from resinhr.speech.text import MarkRequest


@runtime_checkable
class TTS(Protocol):
    """``synthesize`` renders audio with word and mark times (when ``can_synthesize``); ``speak``
    says the text live and reports started / word / mark / done events against the clock."""

    name: str
    can_synthesize: bool

    @property
    def engine_id(self) -> str:
        """Engine and version, the key of its duration fit (``espeak-ng 1.52.0``, ``naoqi``)."""
        ...

    def synthesize(
        self, text: str, voice: VoiceSettings | None = None, marks: Sequence[MarkRequest] = ()
    ) -> SpeechClip: ...

    def speak(
        self,
        text: str,
        voice: VoiceSettings | None = None,
        clock: Clock | None = None,
        marks: Sequence[MarkRequest] = (),
        on_event: EventCallback | None = None,
        cancel: threading.Event | None = None,
    ) -> Playback: ...
