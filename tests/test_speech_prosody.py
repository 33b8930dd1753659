"""The emotion → voice mapping and how it renders on each engine."""

from __future__ import annotations

import itertools

import pytest

from resinhr.core.emotion import Emotion
from resinhr.core.speech import VoiceSettings
from resinhr.speech.espeak import espeak_params
from resinhr.speech.naoqi import naoqi_tags, render_naoqi_text
from resinhr.speech.prosody import DEFAULT_AFFECT, prosody_for
from resinhr.speech.text import parse_marks


def test_paper_example_pitch_and_volume() -> None:
    # ReSIn-HR appendix: reply T1 at valence +7, arousal +5 is spoken with pitch 1.25, volume 0.75.
    v = prosody_for("HAPPY", 7, 5)
    assert v.pitch == pytest.approx(1.25)
    assert v.volume == pytest.approx(0.75)
    assert naoqi_tags(v).startswith("\\rst\\ \\vct=125\\ ")
    assert "\\vol=75\\" in naoqi_tags(v)


@pytest.mark.parametrize("emotion", list(Emotion))
@pytest.mark.parametrize("valence", [-10.0, -3.0, 0.0, 6.0, 10.0])
def test_pitch_and_rate_rise_with_arousal(emotion: Emotion, valence: float) -> None:
    arousals = [x / 2 for x in range(-20, 21)]
    settings = [prosody_for(emotion, valence, a) for a in arousals]
    pitches = [s.pitch for s in settings]
    rates = [s.rate for s in settings]
    pauses = [s.phrase_pause for s in settings]
    assert all(b >= a for a, b in itertools.pairwise(pitches))
    assert all(b >= a for a, b in itertools.pairwise(rates))
    assert all(b <= a for a, b in itertools.pairwise(pauses))  # type: ignore[operator]
    # Not flat: across the arousal scale the voice clearly changes.
    assert pitches[-1] - pitches[0] > 0.5
    assert rates[-1] - rates[0] > 0.4


def test_label_alone_uses_typical_affect() -> None:
    assert prosody_for("happy") == prosody_for(Emotion.HAPPY, *DEFAULT_AFFECT[Emotion.HAPPY])
    assert prosody_for("<|SAD|>").pitch < prosody_for("neutral").pitch < prosody_for("surprised").pitch
    assert prosody_for("angry", 0, 0).volume > prosody_for("happy", 0, 0).volume


def test_bad_affect_and_label_are_rejected() -> None:
    with pytest.raises(ValueError, match="arousal"):
        prosody_for("happy", 0, 11)
    with pytest.raises(ValueError, match="unknown emotion"):
        prosody_for("bored")
    with pytest.raises(ValueError, match="pitch"):
        VoiceSettings(pitch=0.0)


def test_espeak_parameters_follow_settings() -> None:
    neutral, excited = espeak_params(prosody_for("neutral")), espeak_params(prosody_for("happy", 7, 5))
    assert neutral == {"rate": 175, "volume": 65, "pitch": 50}
    assert excited["rate"] == round(175 * 1.22)
    assert excited["volume"] == 75
    assert 70 <= excited["pitch"] <= 74  # measured F0 curve: ×1.223 at 70, ×1.359 at 80


def test_naoqi_text_marks_every_word_and_pauses_at_boundaries() -> None:
    plain, marks = parse_marks('Well, I am <mark name="beat"/>here. Are you?')
    text, user = render_naoqi_text(plain, prosody_for("neutral"), marks)
    assert text.startswith("\\rst\\ \\vct=100\\ \\rspd=100\\ \\vol=65\\ ")
    body = text.split("\\vol=65\\ ", 1)[1]
    assert body == (
        "\\mrk=0\\ Well, \\pau=300\\  \\mrk=1\\ I \\mrk=2\\ am \\mrk=60000\\ \\mrk=3\\ here. \\pau=300\\  "
        "\\mrk=4\\ Are \\mrk=5\\ you?"
    )
    assert user == {60000: "beat"}
