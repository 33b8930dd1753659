"""The one mapping from (emotion, valence, arousal) to voice settings.

Arousal drives the voice, as in the paper (its example: valence +7, arousal +5 → pitch ×1.25,
volume 0.75); valence only nudges the speaking rate; the emotion label adds a small, fixed offset
so that, for instance, anger is louder than joy at the same arousal. With a the arousal and v the
valence, both on [-10, 10]:

    pitch        = 1 + 0.05·a                 + Δpitch(emotion)   clipped to [0.6, 1.6]
    rate         = 1 + 0.03·a + 0.01·v        + Δrate(emotion)    clipped to [0.6, 1.5]
    volume       = 0.65 + 0.02·a              + Δvolume(emotion)  clipped to [0.3, 1.0]
    phrase_pause = 0.30 − 0.02·a  (seconds)                       clipped to [0.08, 0.6]

Pitch and rate increase with arousal for every emotion and valence (the offsets do not depend on
arousal), and pauses at phrase boundaries shorten. The pitch range [0.6, 1.6] is what espeak-ng can
render (its pitch parameter spans ×0.66…×1.67 of the voice's F0); NAOqi's ``\\vct=`` accepts 50–200.
"""

from __future__ import annotations

from resinhr.core.emotion import Emotion
from resinhr.core.speech import VoiceSettings

PITCH_RANGE = (0.6, 1.6)
RATE_RANGE = (0.6, 1.5)
VOLUME_RANGE = (0.3, 1.0)
PAUSE_RANGE = (0.08, 0.6)

#: (Δpitch, Δrate, Δvolume) per emotion; HAPPY, NEUTRAL and UNKNOWN are the plain mapping.
EMOTION_OFFSETS: dict[Emotion, tuple[float, float, float]] = {
    Emotion.NEUTRAL: (0.0, 0.0, 0.0),
    Emotion.HAPPY: (0.0, 0.0, 0.0),
    Emotion.SAD: (-0.03, -0.05, -0.05),
    Emotion.ANGRY: (-0.03, 0.03, 0.10),
    Emotion.FEARFUL: (0.04, 0.05, -0.03),
    Emotion.DISGUSTED: (-0.04, -0.04, 0.0),
    Emotion.SURPRISED: (0.06, 0.0, 0.03),
    Emotion.UNKNOWN: (0.0, 0.0, 0.0),
}

#: Typical (valence, arousal) of each label, for when only the label is known. HAPPY is the paper's
#: example reply (+7, +5).
DEFAULT_AFFECT: dict[Emotion, tuple[float, float]] = {
    Emotion.NEUTRAL: (0.0, 0.0),
    Emotion.HAPPY: (7.0, 5.0),
    Emotion.SAD: (-6.0, -5.0),
    Emotion.ANGRY: (-6.0, 7.0),
    Emotion.FEARFUL: (-6.0, 6.0),
    Emotion.DISGUSTED: (-6.0, 2.0),
    Emotion.SURPRISED: (3.0, 7.0),
    Emotion.UNKNOWN: (0.0, 0.0),
}


def _clip(x: float, lo_hi: tuple[float, float]) -> float:
    return min(max(x, lo_hi[0]), lo_hi[1])


def _check_affect(name: str, value: float) -> float:
    v = float(value)
    if not -10.0 <= v <= 10.0:
        raise ValueError(f"{name} must be on [-10, 10], got {value!r}")
    return v


def prosody_for(
    emotion: Emotion | str,
    valence: float | None = None,
    arousal: float | None = None,
    voice: str = "en-us",
) -> VoiceSettings:
    """Voice settings for a segment; a missing valence or arousal takes the emotion's typical value."""
    emo = Emotion.parse(emotion)
    dv, da = DEFAULT_AFFECT[emo]
    v = _check_affect("valence", dv if valence is None else valence)
    a = _check_affect("arousal", da if arousal is None else arousal)
    d_pitch, d_rate, d_volume = EMOTION_OFFSETS[emo]
    return VoiceSettings(
        voice=voice,
        pitch=round(_clip(1.0 + 0.05 * a + d_pitch, PITCH_RANGE), 4),
        rate=round(_clip(1.0 + 0.03 * a + 0.01 * v + d_rate, RATE_RANGE), 4),
        volume=round(_clip(0.65 + 0.02 * a + d_volume, VOLUME_RANGE), 4),
        phrase_pause=round(_clip(0.30 - 0.02 * a, PAUSE_RANGE), 4),
    )
