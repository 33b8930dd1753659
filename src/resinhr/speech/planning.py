"""The speech timing the planner aligns gestures to: the real clip when it can be synthesized
before speaking, the duration model's prediction when it cannot (NAO speaks on the robot).

``clip.source`` ("synthesized" or "predicted") and ``clip.backend`` go into the trace, so every
plan says which timing it was built on.
"""

from __future__ import annotations

from collections.abc import Sequence

from resinhr.core.speech import SpeechClip, VoiceSettings
from resinhr.speech.duration import DurationModel
from resinhr.speech.protocol import TTS
from resinhr.speech.text import MarkRequest


def timing_for_plan(
    text: str,
    voice: VoiceSettings,
    tts: TTS | None,
    model: DurationModel,
    marks: Sequence[MarkRequest] = (),
) -> SpeechClip:
    if tts is not None and tts.can_synthesize:
        return tts.synthesize(text, voice, marks)
    return model.predict_clip(text, voice, marks)
