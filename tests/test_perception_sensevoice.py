"""SenseVoice: its raw rich-transcription tags, the emotion mapping, and the missing-model errors."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from perception_support import alsa_clip
from resinhr.core.config import FusionConfig, PerceptionConfig
from resinhr.core.emotion import Emotion
from resinhr.core.errors import ModelUnavailableError, NoSpeechError
from resinhr.perception.audio import load_audio
from resinhr.perception.sensevoice import SenseVoicePerceiver, resolve_runtime, words_from_tokens
from resinhr.perception.sensevoice_tags import emotion_to_va, parse_rich_transcription

# raw outputs as SenseVoice-Small prints them (FunASR model.generate(..., use_itn=False) "text")
REAL_TAGS = {
    "happy": "<|en|><|HAPPY|><|Speech|><|woitn|>i am so glad you came to see me today",
    "jfk": "<|en|><|EMO_UNKNOWN|><|Speech|><|woitn|>and so my fellow americans ask not what your country "
    "can do for you ask what you can do for your country",
    "bgm": "<|en|><|EMO_UNKNOWN|><|BGM|><|woitn|>",
    "zh_itn": "<|zh|><|NEUTRAL|><|Speech|><|withitn|>欢迎大家来体验达摩院推出的语音识别模型。",
    "nospeech": "<|nospeech|><|Event_UNK|>",
    "merged": "<|en|><|NEUTRAL|><|Speech|><|woitn|>hello there<|en|><|ANGRY|><|Speech|><|woitn|>"
    "what are you doing in my house",
    "yue_laugh": "<|yue|><|HAPPY|><|Laughter|><|woitn|>哈哈",
}


def test_single_segment() -> None:
    r = parse_rich_transcription(REAL_TAGS["happy"])
    assert len(r.segments) == 1
    s = r.segments[0]
    assert (s.language, s.emotion, s.emotion_tag, s.event, s.itn) == (
        "en",
        Emotion.HAPPY,
        "HAPPY",
        "Speech",
        False,
    )
    assert r.text == "i am so glad you came to see me today"
    assert r.emotion is Emotion.HAPPY and r.language == "en" and r.has_speech


def test_emo_unknown_and_itn() -> None:
    r = parse_rich_transcription(REAL_TAGS["jfk"])
    assert r.emotion is Emotion.UNKNOWN and r.text.startswith("and so my fellow americans")
    z = parse_rich_transcription(REAL_TAGS["zh_itn"])
    assert z.language == "zh" and z.segments[0].itn is True and z.emotion is Emotion.NEUTRAL
    assert z.text.endswith("。")


def test_events_without_speech() -> None:
    bgm = parse_rich_transcription(REAL_TAGS["bgm"])
    assert bgm.segments[0].event == "BGM" and bgm.text == "" and not bgm.has_speech
    ns = parse_rich_transcription(REAL_TAGS["nospeech"])
    assert ns.language == "nospeech" and ns.segments[0].event == "Event_UNK" and not ns.has_speech
    laugh = parse_rich_transcription(REAL_TAGS["yue_laugh"])
    assert laugh.segments[0].event == "Laughter" and laugh.language == "yue" and laugh.emotion is Emotion.HAPPY


def test_merged_segments_take_the_emotion_of_most_text() -> None:
    r = parse_rich_transcription(REAL_TAGS["merged"])
    assert [s.emotion for s in r.segments] == [Emotion.NEUTRAL, Emotion.ANGRY]
    assert r.text == "hello there what are you doing in my house"
    assert r.emotion is Emotion.ANGRY
    shares = r.emotion_shares()
    assert shares[Emotion.ANGRY] == pytest.approx(30 / 41, abs=1e-3)


def test_emoji_post_processing_is_refused() -> None:
    with pytest.raises(ValueError, match="raw"):
        parse_rich_transcription("😊 i am so glad you came")


def test_emotion_to_valence_arousal() -> None:
    cfg = FusionConfig()
    v, a = emotion_to_va(Emotion.HAPPY, cfg)
    assert v > 5 and a > 3
    v, a = emotion_to_va(Emotion.SAD, cfg)
    assert v < 0 and a < 0
    v, a = emotion_to_va(Emotion.ANGRY, cfg)
    assert v < 0 and a > 5
    assert emotion_to_va(Emotion.UNKNOWN, cfg) == (0.0, 0.0)
    for e in Emotion.known():
        assert emotion_to_va(e, cfg) == tuple(cfg.prototypes[e.value])


def test_words_from_sherpa_tokens() -> None:
    tokens = ["▁i", "▁am", "▁so", "▁gl", "ad"]
    times = [0.12, 0.30, 0.48, 0.66, 0.80]
    w = words_from_tokens(tokens, times, end=1.2, offset=1.0)
    assert [x.text for x in w] == ["i", "am", "so", "glad"]
    assert (w[0].start, w[0].end, w[-1].start, w[-1].end) == (1.12, 1.30, 1.66, 2.2)


def test_missing_model_says_what_to_do(tmp_path: Path) -> None:
    with pytest.raises(ModelUnavailableError, match="no SenseVoice model is configured") as e:
        resolve_runtime(PerceptionConfig(ser="sensevoice"))
    assert "sensevoice_model" in str(e.value)
    with pytest.raises(ModelUnavailableError, match="does not exist"):
        resolve_runtime(PerceptionConfig(sensevoice_model=str(tmp_path / "nope")))
    with pytest.raises(ModelUnavailableError, match="no SenseVoice model files"):
        resolve_runtime(PerceptionConfig(sensevoice_model=str(tmp_path)))
    (tmp_path / "model.pt").write_bytes(b"x")
    with pytest.raises(ModelUnavailableError, match="sherpa-onnx"):
        resolve_runtime(PerceptionConfig(sensevoice_model=str(tmp_path), sensevoice_runtime="sherpa-onnx"))
    assert resolve_runtime(PerceptionConfig(sensevoice_model=str(tmp_path)))[0] == "funasr"


@pytest.mark.skipif(importlib.util.find_spec("sherpa_onnx") is not None, reason="sherpa-onnx is installed")
def test_missing_runtime_package_gives_the_install_hint(tmp_path: Path) -> None:
    (tmp_path / "tokens.txt").write_text("<unk> 0\n")
    (tmp_path / "model.int8.onnx").write_bytes(b"not a model")
    cfg = PerceptionConfig(ser="sensevoice", sensevoice_model=str(tmp_path))
    perceiver = SenseVoicePerceiver(cfg)
    assert perceiver.runtime == "sherpa-onnx"
    with pytest.raises(ModelUnavailableError, match="pip install sherpa-onnx"):
        perceiver.warm_up()


def _perceiver(tmp_path: Path) -> SenseVoicePerceiver:
    (tmp_path / "tokens.txt").write_text("<unk> 0\n")
    (tmp_path / "model.onnx").write_bytes(b"")
    return SenseVoicePerceiver(PerceptionConfig(ser="sensevoice", sensevoice_model=str(tmp_path)))


def test_turn_from_real_tags_on_real_audio(tmp_path: Path) -> None:
    """The backend's mapping from a raw tag string to a UserTurn, measured on a real recording."""
    p = _perceiver(tmp_path)
    audio = load_audio(alsa_clip("Front_Left"))
    happy = p.turn_from_raw(REAL_TAGS["happy"], (), audio, 0.0, audio.duration)
    sad = p.turn_from_raw(REAL_TAGS["happy"].replace("HAPPY", "SAD"), (), audio, 0.0, audio.duration)
    assert happy.emotion is Emotion.HAPPY and sad.emotion is Emotion.SAD
    assert happy.valence > 3 and sad.valence < 0  # the words ("glad") soften SAD's valence
    assert happy.arousal > sad.arousal
    assert happy.language == "en" and happy.emotion_confidence == 1.0
    assert happy.backend == "sensevoice/sherpa-onnx" and happy.evidence["raw"] == REAL_TAGS["happy"]
    assert happy.duration == pytest.approx(audio.duration, abs=1e-3)
    unknown = p.turn_from_raw(REAL_TAGS["jfk"], (), audio, 0.0, audio.duration)
    assert unknown.emotion is Emotion.UNKNOWN and unknown.emotion_confidence == 0.0
    with pytest.raises(NoSpeechError, match="BGM"):
        p.turn_from_raw(REAL_TAGS["bgm"], (), audio, 0.0, audio.duration)


def test_cli_without_model_is_one_line(tmp_path: Path) -> None:
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "resinhr.cli.main",
            "perceive",
            str(alsa_clip("Front_Left")),
            "--backend",
            "sensevoice",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)},
    )
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert "SenseVoice" in r.stderr and "RESINHR_PERCEPTION__SENSEVOICE_MODEL" in r.stderr
