"""Speech emotion recognition: voice features, cue profiles, the online speaker baseline, fusion, training."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from dialogue_support import heard
from perception_support import alsa_clip, espeak
from resinhr.cli.main import main
from resinhr.core.config import FusionConfig, PerceptionConfig
from resinhr.core.emotion import Emotion
from resinhr.core.errors import ConfigError, InputFileError
from resinhr.perception import cues
from resinhr.perception.audio import load_audio
from resinhr.perception.baseline import (
    NEUTRAL_WEIGHT_FLOOR,
    SpeakerBaseline,
    load_voice_norms,
    neutral_weight,
    population_zscores,
)
from resinhr.perception.fusion import TextTrust, fuse_spoken, text_trust
from resinhr.perception.ser_eval import (
    CREMA_SENTENCES,
    Item,
    class_metrics,
    collect,
    evaluate,
    ordering,
    parse_crema_name,
)
from resinhr.perception.ser_train import Corpus, fit, leave_one_speaker_out
from resinhr.perception.text_affect import analyze_text
from resinhr.perception.voice import FEATURES, measure_voice, syllable_nuclei
from resinhr.perception.voice_model import CueModel, linear_model_from_json, load_voice_model

RATE = 16000
PROTOS = FusionConfig().prototypes


def tone(seconds: float, f0: float, syllables: int = 0, amp: float = 0.3) -> np.ndarray:
    """A harmonic tone, amplitude-modulated into ``syllables`` bursts when given."""
    t = np.arange(int(seconds * RATE)) / RATE
    phase = 2 * math.pi * f0 * t
    x = sum(np.sin(k * phase) / k for k in range(1, 11))
    if syllables:
        x = x * (0.05 + 0.95 * np.sin(math.pi * syllables * t / seconds) ** 2)
    return (amp * x / np.max(np.abs(x))).astype(np.float32)


# --- features --------------------------------------------------------------------------------------


def test_syllable_nuclei_are_voiced_peaks_with_a_dip() -> None:
    times = np.arange(100) * 0.01
    db = 60 + 10 * np.sin(2 * math.pi * 5 * times) ** 2  # 10 peaks a second -> 10 in 1 s
    assert syllable_nuclei(db, times, np.ones(100, bool)).size == 10
    assert syllable_nuclei(db, times, np.zeros(100, bool)).size == 0  # unvoiced peaks are not nuclei
    flat = 60 + 0.5 * np.sin(2 * math.pi * 5 * times) ** 2  # 0.5 dB ripples are not syllables
    assert syllable_nuclei(flat, times, np.ones(100, bool)).size == 0


def test_rate_comes_from_the_audio_not_the_spelling() -> None:
    slow = measure_voice(tone(2.0, 150.0, syllables=6), 0.0, 2.0)
    fast = measure_voice(tone(2.0, 150.0, syllables=12), 0.0, 2.0)
    assert slow["speech_rate"] == pytest.approx(3.0, abs=0.6) and fast["speech_rate"] == pytest.approx(6.0, abs=0.6)
    assert slow["f0_level"] == pytest.approx(150.0, rel=0.02) and slow["f0_range"] < 0.5


def test_every_feature_is_measured_on_real_speech() -> None:
    audio = load_audio(alsa_clip("Front_Center"))
    f = measure_voice(audio.samples, 0.0, audio.duration)
    assert set(f) == set(FEATURES)
    missing = [k for k, v in f.items() if math.isnan(v)]
    assert not missing, missing
    assert 80 < f["f0_level"] < 400 and 0 < f["jitter"] < 10 and 0 < f["hnr"] < 30


def test_too_short_a_span_gives_no_evidence() -> None:
    f = measure_voice(tone(0.05, 150.0), 0.0, 0.05)
    assert all(math.isnan(v) for v in f.values())
    assert population_zscores(f, load_voice_norms()) == {}


# --- baseline ---------------------------------------------------------------------------------------


def test_baseline_starts_at_the_norms_and_learns_only_from_earlier_utterances() -> None:
    norms = load_voice_norms()
    b = SpeakerBaseline(norms=norms, prior_weight=2.0)
    mu0, sd0 = norms.prior("hnr")
    first = {"hnr": mu0 + 2 * sd0}
    assert b.zscores(first)["hnr"] == pytest.approx(2.0)  # nothing heard yet: the population
    b.update(first)
    # hand-computed: mean (2·mu0 + x) / 3, the population's SD
    x = mu0 + 2 * sd0
    mean = (2 * mu0 + x) / 3
    assert b.estimate("hnr") == pytest.approx((mean, sd0))
    assert b.zscores(first)["hnr"] == pytest.approx((x - mean) / sd0) == pytest.approx(4 / 3)
    assert b.zscores({"jitter": 1.0}).keys() == {"jitter"}  # features it has not heard yet: the norms
    snap = b.snapshot()
    assert snap["utterances"] == 1 and snap["mean"]["hnr"] == pytest.approx(mean, abs=1e-3)
    assert json.loads(json.dumps(snap)) == snap


def test_the_baseline_learns_the_speakers_neutral_voice_more_than_their_emotional_one() -> None:
    """An utterance teaches in proportion to P(NEUTRAL) (Busso et al.'s neutral reference), at least the floor."""
    norms = load_voice_norms()
    mu0, sd0 = norms.prior("hnr")
    calm, upset = {"hnr": mu0 + sd0}, {"hnr": mu0 - 3 * sd0}
    assert neutral_weight({"NEUTRAL": 0.9, "ANGRY": 0.1}) == pytest.approx(0.9)
    assert neutral_weight({"NEUTRAL": 0.01, "ANGRY": 0.99}) == NEUTRAL_WEIGHT_FLOOR == 0.25
    assert neutral_weight({"ANGRY": 1.0}) == NEUTRAL_WEIGHT_FLOOR
    b = SpeakerBaseline(norms=norms, prior_weight=3.0)
    b.update(calm, 1.0)
    b.update(upset, NEUTRAL_WEIGHT_FLOOR)
    # hand-computed: (3·mu0 + 1·(mu0 + sd0) + 0.25·(mu0 − 3·sd0)) / (3 + 1.25) = mu0 + 0.25·sd0 / 4.25
    assert b.estimate("hnr") == pytest.approx((mu0 + 0.25 * sd0 / 4.25, sd0))
    assert b.utterances == 2 and b.learnt == pytest.approx(1.25)
    assert b.knowledge == pytest.approx(1.25 / 4.25)
    snap = b.snapshot()
    assert snap["utterances"] == 2 and snap["learnt"] == pytest.approx(1.25)
    # weighted by a full count, the angry utterance would have pulled the mean down three times as far
    even = SpeakerBaseline(norms=norms, prior_weight=3.0)
    even.update(calm)
    even.update(upset)
    assert even.estimate("hnr")[0] < b.estimate("hnr")[0] - 0.3 * sd0


def test_f0_baseline_is_in_semitones_and_follows_the_register() -> None:
    norms = load_voice_norms()
    male, female = SpeakerBaseline(norms=norms, register="male"), SpeakerBaseline(norms=norms, register="female")
    assert male.zscores({"f0_level": 120.0})["f0_level"] == pytest.approx(0.0, abs=1e-9)
    assert female.zscores({"f0_level": 120.0})["f0_level"] < -3


def test_broken_norms_file_is_one_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "n.json"
    bad.write_text('{"f0": {"pooled": {"mean_hz": 160, "sd_st": 5}}, "features": {"hnr": {"mean": 1, "sd": 1}}}')
    with pytest.raises(ConfigError, match="lack"):
        load_voice_norms(str(bad))


# --- the cue model ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", cues.CLASSES)
def test_every_class_is_reachable_from_the_voice(name: str) -> None:
    """The profile of each emotion read back gives that emotion, with and without a baseline."""
    i = cues.CLASSES.index(name)
    z = {cue: prof[i] for cue, prof in cues.PROFILES.items()}
    for baseline in (False, True):
        p = cues.cue_probabilities(z, baseline)
        assert max(p, key=p.__getitem__) == name


def test_cue_arousal_and_voice_valence_point_the_right_way() -> None:
    prof = {name: {cue: p[cues.CLASSES.index(name)] for cue, p in cues.PROFILES.items()} for name in cues.CLASSES}
    a = {k: cues.cue_arousal(z, True) for k, z in prof.items()}
    assert a["ANGRY"] > a["NEUTRAL"] > a["SAD"] and a["HAPPY"] > a["NEUTRAL"]
    model = CueModel()
    happy, sad = model.read(prof["HAPPY"], True, PROTOS), model.read(prof["SAD"], True, PROTOS)
    assert happy.valence > 0 > sad.valence
    assert cues.cue_arousal({}, True) is None


def test_vocal_effort_raises_arousal_without_loudness() -> None:
    """Gain control erases loudness; a flatter spectrum and a higher F1 still say "more effort"."""
    effort = {"alpha_ratio": -1.5, "spectral_tilt": -1.5, "f1": 1.5}
    slack = {k: -v for k, v in effort.items()}
    for baseline in (0.0, 1.0):
        high, low = cues.cue_arousal(effort, baseline), cues.cue_arousal(slack, baseline)
        assert high is not None and low is not None and high > 3.0 > -3.0 > low
        assert cues.cue_arousal({"loudness": 3.0}, baseline) is None  # loudness is no arousal cue
    # against the population norms F1 (vowels, vocal-tract length) counts half
    steady_pitch_high_f1 = {"f1": 2.0, "f0_range": 0.0}
    assert cues.cue_arousal(steady_pitch_high_f1, 1.0) > cues.cue_arousal(steady_pitch_high_f1, 0.0) > 0


def test_fear_has_much_high_frequency_energy_like_the_other_aroused_classes() -> None:
    i = {name: cues.CLASSES.index(name) for name in ("FEARFUL", "ANGRY", "SAD", "NEUTRAL")}
    for cue in ("alpha_ratio", "spectral_tilt"):  # lower = more energy above 1 kHz
        prof = cues.PROFILES[cue]
        assert prof[i["FEARFUL"]] < prof[i["NEUTRAL"]] < prof[i["SAD"]] and prof[i["ANGRY"]] < prof[i["NEUTRAL"]]
    bright = {"alpha_ratio": -1.0, "spectral_tilt": -1.0}
    p = cues.cue_probabilities(bright, True)
    assert p["FEARFUL"] > p["SAD"] and p["ANGRY"] > p["SAD"]


def test_microphone_dependent_cues_count_fully_only_against_the_speakers_own_baseline() -> None:
    loud = {"loudness": 3.0}  # gain control sets loudness: never evidence
    assert cues.cue_probabilities(loud, baseline=True) == pytest.approx(cues.cue_probabilities({}, True))
    bright = {"alpha_ratio": -1.5, "spectral_tilt": -1.5}  # much high-frequency energy: ANGRY's profile
    pop, own = cues.cue_probabilities(bright, baseline=False), cues.cue_probabilities(bright, baseline=True)
    assert own["ANGRY"] > pop["ANGRY"] > pop["NEUTRAL"]


# --- fusion -----------------------------------------------------------------------------------------


def _clear_voice(name: str) -> object:
    i = cues.CLASSES.index(name)
    return CueModel().read({cue: p[i] for cue, p in cues.PROFILES.items()}, True, PROTOS)


def test_one_word_does_not_overrule_a_clear_voice() -> None:
    cfg = FusionConfig()
    voice = _clear_voice("ANGRY")
    text = analyze_text("they talked about his death yesterday")
    assert text.emotion_weight >= 1 and text.lexicon_shares
    fused = fuse_spoken(voice, text, TextTrust(1.0), cfg)
    assert fused.emotion is Emotion.ANGRY
    assert fused.evidence["weights"]["text_emotion_say"] == pytest.approx(1 / 3, abs=0.01)


def test_words_count_with_the_trust_in_the_transcript() -> None:
    cfg = FusionConfig()
    flat = CueModel().read({}, True, PROTOS)  # the voice says nothing
    words = analyze_text("I am so happy, what a joy, I am delighted and glad")
    trusted = fuse_spoken(flat, words, TextTrust(1.0), cfg)
    untrusted = fuse_spoken(flat, words, TextTrust(0.0), cfg)
    assert trusted.emotion is Emotion.HAPPY and trusted.valence > 2
    assert untrusted.evidence["class_probabilities"] == pytest.approx(cues.cue_probabilities({}, True), abs=1e-3)
    assert untrusted.valence == pytest.approx(flat.valence, abs=1e-3)


def test_trust_from_whisper_confidence_and_language() -> None:
    cfg = FusionConfig()
    assert text_trust("de", -0.1, 0.0, [0.9], cfg).reliability == 0.0
    assert text_trust("en", -0.2, 0.0, [0.9], cfg).reliability == 1.0
    assert text_trust("en", -1.5, 0.0, [0.2], cfg).reliability == 0.0
    mid = text_trust("en", -0.7, 0.5, [0.6], cfg)
    assert mid.reliability == pytest.approx(0.5 * 0.5) and mid.reasons["avg_logprob"] == -0.7


def test_intensifiers_and_negation_change_the_words_weight() -> None:
    assert analyze_text("I am very angry").emotion_weight == pytest.approx(1.5)
    assert analyze_text("I am slightly angry").emotion_weight == pytest.approx(0.5)
    assert analyze_text("I am not angry").emotion_weight == 0.0


# --- trained model ----------------------------------------------------------------------------------


def _separable(seed: int = 0) -> Corpus:
    rng = np.random.default_rng(seed)
    c = Corpus()
    for speaker in ("a", "b", "c"):
        for label, shift in (("ANGRY", 1.5), ("SAD", -1.5), ("NEUTRAL", 0.0)):
            for _ in range(8):
                c.z.append({"f0_level": shift + rng.normal(0, 0.5), "speech_rate": shift + rng.normal(0, 0.5)})
                c.labels.append(label)
                c.speakers.append(speaker)
    return c


def test_fit_and_leave_one_speaker_out_on_separable_data(tmp_path: Path) -> None:
    c = _separable()
    loso = leave_one_speaker_out(c, "speaker")
    assert loso["pooled"]["uar"] > 0.9 and set(loso["per_speaker"]) == {"a", "b", "c"}
    model = fit(c.z, c.labels, "speaker")
    path = tmp_path / "m.json"
    path.write_text(json.dumps(model.to_json()))
    loaded = load_voice_model(str(path))
    r = loaded.read({"f0_level": 2.0, "speech_rate": 2.0}, True, PROTOS)
    assert max(r.probabilities, key=r.probabilities.__getitem__) == "ANGRY"
    assert r.valence < 0  # ANGRY's circumplex valence


def test_a_broken_model_file_is_refused(tmp_path: Path) -> None:
    model = fit(_separable().z, _separable().labels, "population").to_json()
    model["coef"] = model["coef"][:1]
    with pytest.raises(ConfigError, match="coef has shape"):
        linear_model_from_json(model, "m.json")
    with pytest.raises(ConfigError, match="not a resinhr SER model"):
        linear_model_from_json({"format": "pickle"}, "m.json")
    (tmp_path / "x.json").write_text("{nope")
    with pytest.raises(ConfigError, match="cannot be read"):
        load_voice_model(str(tmp_path / "x.json"))


# --- evaluation -------------------------------------------------------------------------------------


def test_uar_and_macro_f1_by_hand() -> None:
    truth = ["A", "A", "A", "A", "B"]
    pred = ["A", "A", "A", "B", "B"]
    m = class_metrics(truth, pred)
    assert m["accuracy"] == 0.8 and m["uar"] == pytest.approx((0.75 + 1.0) / 2)
    # F1(A) = 2·1·0.75/1.75, F1(B) = 2·0.5·1/1.5
    assert m["macro_f1"] == pytest.approx((2 * 0.75 / 1.75 + 1 / 1.5) / 2)


def test_ordering_counts_pairs_and_half_ties() -> None:
    rows = [
        {"label": "ANGRY", "arousal": 5.0},
        {"label": "HAPPY", "arousal": 1.0},
        {"label": "SAD", "arousal": 1.0},
        {"label": "NEUTRAL", "arousal": 0.0},
    ]
    # pairs: (5>1, 5>0, 1=1 half, 1>0) -> 3.5 / 4
    assert ordering(rows, "arousal", cues_high(), ("SAD", "NEUTRAL")) == pytest.approx(3.5 / 4)


def cues_high() -> tuple[str, ...]:
    return ("ANGRY", "HAPPY", "FEARFUL", "SURPRISED")


def test_named_columns_in_any_order(tmp_path: Path) -> None:
    (tmp_path / "c.csv").write_text(
        "label,speaker,path,corpus,transcript\nangry,s1,a.wav,x,\nsad,s2,b.wav,y,hi there\n"
    )
    items = collect(tmp_path / "c.csv")
    assert items[0] == Item(tmp_path / "a.wav", Emotion.ANGRY, None, "s1", "x")
    assert items[1] == Item(tmp_path / "b.wav", Emotion.SAD, "hi there", "s2", "y")
    (tmp_path / "bad.csv").write_text("path,label,mood\na.wav,sad,blue\n")
    with pytest.raises(InputFileError, match="unknown column"):
        collect(tmp_path / "bad.csv")


def test_online_baseline_per_speaker_in_file_order(tmp_path: Path) -> None:
    """Each speaker's clips see a baseline of their own earlier clips only."""
    from resinhr.core.turn import UserTurn

    items = [Item(tmp_path / f"{s}{i}", Emotion.NEUTRAL, None, s, "c") for i, s in enumerate("aabab")]
    seen: list[tuple[str, int]] = []

    class Counter:
        def __init__(self, speaker: str) -> None:
            self.speaker, self.n = speaker, 0

    def perceive(path: Path, baseline: Counter) -> UserTurn:
        seen.append((baseline.speaker, baseline.n))
        baseline.n += 1
        return heard("", Emotion.NEUTRAL)

    r = evaluate(items, perceive, Counter)
    assert seen == [("a", 0), ("a", 1), ("b", 0), ("a", 2), ("b", 1)]
    assert r.online_baseline and r.groups("speaker")["a"]["n"] == 3


@pytest.mark.slow
def test_ser_train_and_eval_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A labelled folder of real-engine speech: train, LOSO printed, the model used by `eval ser`."""
    rows = ["path,label,speaker,corpus,transcript"]
    lines = ["Dogs are sitting by the door", "Kids are talking by the door", "The train leaves at noon"]
    for voice in ("en-us", "en-gb"):
        for i, text in enumerate(lines):
            for label, pitch, speed in (("ANGRY", 85, 230), ("SAD", 15, 110)):
                name = f"{voice}-{label}-{i}.wav"
                espeak(text, tmp_path / name, pitch=pitch, speed=speed, voice=voice)
                rows.append(f"{name},{label},{voice},espeak,{text}")
    csv = tmp_path / "labels.csv"
    csv.write_text("\n".join(rows) + "\n")
    model = tmp_path / "model.json"
    assert main(["ser", "train", str(csv), "--out", str(model)]) == 0
    out = capsys.readouterr().out
    assert "leave-one-speaker-out over 2 speakers, 12 clips" in out and "held out en-gb" in out
    saved = json.loads(model.read_text())
    assert saved["classes"] == ["ANGRY", "SAD"] and saved["normalisation"] == "speaker"
    conf = tmp_path / "resinhr.toml"
    conf.write_text(f'[perception]\nser_model = "{model}"\n')
    assert main(["eval", "ser", str(csv), "--online-baseline", "--json", "--config", str(conf)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["online_baseline"] and set(d["per_speaker"]) == {"en-us", "en-gb"}
    assert d["uar"] >= 0.75 and d["arousal_ordering"] >= 0.75
    assert d["rows"][0]["text_reliability"] is not None


@pytest.mark.slow
def test_ser_train_on_a_crema_d_folder_as_cloned(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """CREMA-D's own file names are the labels: the folder trains and evaluates with no CSV, each
    actor a speaker and each sentence the reference transcript."""
    audio = tmp_path / "CREMA-D" / "AudioWAV"
    audio.mkdir(parents=True)
    for actor, voice in (("1001", "en-us"), ("1002", "en-gb")):
        for code in ("DFA", "IEO", "TSI"):
            for emo, pitch, speed in (("ANG", 85, 230), ("SAD", 15, 110)):
                espeak(
                    CREMA_SENTENCES[code], audio / f"{actor}_{code}_{emo}_XX.wav", pitch=pitch, speed=speed, voice=voice
                )
    model = tmp_path / "cremad.json"
    assert main(["ser", "train", str(tmp_path / "CREMA-D"), "--out", str(model)]) == 0
    out = capsys.readouterr().out
    assert "leave-one-speaker-out over 2 speakers, 12 clips" in out and "held out crema-d-1001" in out
    assert json.loads(model.read_text())["classes"] == ["ANGRY", "SAD"]
    assert main(["eval", "ser", str(audio), "--online-baseline", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d["per_speaker"]) == {"crema-d-1001", "crema-d-1002"} and set(d["per_corpus"]) == {"crema-d"}
    assert d["classes"] == ["SAD", "ANGRY"] and d["wer"] is not None
    assert {r["reference"] for r in d["rows"]} == {CREMA_SENTENCES[c] for c in ("DFA", "IEO", "TSI")}


def test_crema_d_names_and_a_clone_without_its_audio(tmp_path: Path) -> None:
    c = parse_crema_name("AudioWAV/1091_WSI_HAP_HI.wav")
    assert (c.actor, c.sentence, c.emotion, c.level) == (1091, "WSI", Emotion.HAPPY, "HI")
    assert c.text == "We'll stop in a couple of minutes"
    for bad in ("1001_DFA_BOR_XX.wav", "1001_XYZ_ANG_XX.wav", "101_DFA_ANG_XX.wav", "1001_DFA_ANG.wav"):
        with pytest.raises(ValueError, match="not a CREMA-D name"):
            parse_crema_name(bad)
    # cloned without `git lfs pull`: pointer files where the audio should be, refused in one line
    clone = tmp_path / "AudioWAV"
    clone.mkdir()
    for name in ("1001_DFA_ANG_XX.wav", "1001_DFA_NEU_XX.wav"):
        (clone / name).write_text("version https://git-lfs.github.com/spec/v1\noid sha256:c6f9\nsize 72862\n")
    with pytest.raises(InputFileError, match="2 of 2 audio files are Git LFS pointers") as e:
        collect(clone)
    assert "git lfs pull" in e.value.hint
    # a clone with its WAV pulled and its MP3 left as pointers: each clip once, as the WAV
    root = tmp_path / "CREMA-D"
    (root / "AudioWAV").mkdir(parents=True)
    (root / "AudioMP3").mkdir()
    for name in ("1001_DFA_ANG_XX", "1001_DFA_NEU_XX"):
        (root / "AudioWAV" / f"{name}.wav").write_bytes(b"RIFF" + bytes(600))
        (root / "AudioMP3" / f"{name}.mp3").write_text("version https://git-lfs.github.com/spec/v1\nsize 9\n")
    items = collect(root)
    assert [i.path.relative_to(root).as_posix() for i in items] == [
        "AudioWAV/1001_DFA_ANG_XX.wav",
        "AudioWAV/1001_DFA_NEU_XX.wav",
    ]


def test_online_baseline_needs_speakers(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "c.csv").write_text("a.wav,sad\n")
    assert main(["eval", "ser", str(tmp_path / "c.csv"), "--online-baseline"]) == 2
    assert "names no speakers" in capsys.readouterr().err


def test_perception_config_knows_the_model_and_baseline() -> None:
    cfg = PerceptionConfig(ser_model=None, baseline_prior_weight=5.0)
    assert cfg.baseline_prior_weight == 5.0
