"""Duration prediction: accuracy against espeak-ng, predicted word times, fit storage, planning."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from resinhr.core.config import load_config
from resinhr.core.errors import SpeechError
from resinhr.core.speech import VoiceSettings
from resinhr.speech.calibration import (
    collect_samples,
    evaluate,
    fit_from_samples,
    load_model,
    packaged_fits,
    save_fit,
    user_fits_path,
)
from resinhr.speech.corpus import load_corpus
from resinhr.speech.duration import DurationModel
from resinhr.speech.espeak import EspeakTTS
from resinhr.speech.features import text_features
from resinhr.speech.naoqi import NaoqiTTS
from resinhr.speech.planning import timing_for_plan
from resinhr.speech.prosody import prosody_for
from resinhr.speech.protocol import TTS
from resinhr.speech.text import MarkRequest, phrase_boundaries


@pytest.fixture(scope="module")
def tts() -> EspeakTTS:
    # Through the config, so RESINHR_SPEECH__ESPEAK_LIBRARY=wheel|system picks the library under test.
    return EspeakTTS(load_config().speech.espeak_library)


@pytest.fixture(scope="module")
def model(tts: EspeakTTS) -> DurationModel:
    return load_model(tts.engine_id)


def test_corpus_is_varied() -> None:
    items = load_corpus()
    assert len(items) >= 200
    lengths = [len(it.text.split()) for it in items]
    assert min(lengths) == 2 and max(lengths) == 40
    assert {it.emotion for it in items} == set(prosody_for.__globals__["Emotion"])
    assert len({it.text for it in items}) == len(items)
    assert sum(it.held_out for it in items) >= 60


def test_packaged_fit_matches_this_engine(tts: EspeakTTS, model: DurationModel) -> None:
    assert model.fit.engine == tts.engine_id, model.origin
    assert model.origin == "packaged" or "duration_fits.json" in model.origin
    assert {f.engine for f in packaged_fits().values()} >= {"espeak-ng 1.52.0"}


def test_held_out_mape_is_within_target(tts: EspeakTTS, model: DurationModel) -> None:
    held = [it for it in load_corpus() if it.held_out]
    samples = collect_samples(tts, held, contrast=False)
    stats = evaluate(model, samples)
    assert stats["n"] == len(held)
    assert stats["mape_pct"] <= 8.0, stats


def test_prediction_follows_rate_and_pauses(model: DurationModel) -> None:
    text = "Well, that is a lovely idea. Let us try it tomorrow, after lunch."
    slow, fast = VoiceSettings(rate=0.7), VoiceSettings(rate=1.4)
    assert model.predict(text, slow) > 1.6 * model.predict(text, fast)
    assert (
        model.predict(text, VoiceSettings(phrase_pause=0.6))
        > model.predict(text, VoiceSettings(phrase_pause=0.1)) + 0.8
    )
    assert model.predict("Hi there.") < model.predict(text)


def test_features_count_the_boundaries_that_get_pauses() -> None:
    for item in load_corpus():
        f = text_features(item.text)
        assert f.boundaries == len(phrase_boundaries(item.text)), item.text
    f = text_features("It's 1987; 3:45 pm - José's café.")
    assert (f.digits, f.numbers, f.commas, f.stops) == (7, 3, 2, 0)


def test_predicted_clip_has_ordered_words_and_marks(model: DurationModel) -> None:
    text = "I never thought, not even once, that we would win 3 games in a row."
    clip = model.predict_clip(text, prosody_for("surprised"), [MarkRequest("win", text.index("win"))])
    assert clip.source == "predicted" and clip.pcm is None
    assert clip.duration == pytest.approx(model.predict(text, prosody_for("surprised")))
    starts = [w.start for w in clip.words]
    assert starts == sorted(starts) and starts[0] >= 0
    assert 0 < clip.duration - clip.words[-1].end < 0.3
    assert clip.marks[0].word_index == [w.text for w in clip.words].index("win")


def test_predicted_word_times_track_the_real_ones(tts: EspeakTTS, model: DurationModel) -> None:
    errors = []
    for item in [it for it in load_corpus() if it.held_out and len(it.text.split()) >= 8][:20]:
        voice = item.voice()
        real = tts.synthesize(item.text, voice)
        pred = model.predict_clip(item.text, voice)
        errors += [abs(a.start - b.start) for a, b in zip(real.words, pred.words, strict=True)]
    assert float(np.median(errors)) < 0.15


def test_planner_timing_says_where_it_came_from(tts: EspeakTTS, model: DurationModel) -> None:
    voice = prosody_for("happy", 7, 5)
    real = timing_for_plan("That sounds like a nice scene.", voice, tts, model)
    assert real.source == "synthesized" and real.has_audio
    nao = NaoqiTTS("tcp://127.0.0.1:1")  # never contacted: planning does not speak
    assert isinstance(tts, TTS) and isinstance(nao, TTS)
    pred = timing_for_plan("That sounds like a nice scene.", voice, nao, model)
    assert pred.source == "predicted" and not pred.has_audio
    assert pred.duration == pytest.approx(real.duration, rel=0.2)


def test_fit_store_round_trip(tts: EspeakTTS, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    items = load_corpus()[:60]
    samples = collect_samples(tts, items)
    fit = fit_from_samples(samples, "espeak-ng test", "en-us")
    assert fit.stats["held_out"]["n"] == 2 * sum(it.held_out for it in items)
    path = save_fit(fit)
    assert path == user_fits_path() and path.is_relative_to(tmp_path)
    loaded = load_model("espeak-ng test")
    assert loaded.fit.coefficients == pytest.approx(fit.coefficients)
    assert loaded.origin == str(path)
    # An engine version without a fit falls back to the nearest one and says so.
    other = load_model("espeak-ng 9.99")
    assert "nearest fit" in other.origin
    assert "uncalibrated" in load_model("naoqi").origin
    # A broken store is a clear error, not a traceback.
    path.write_text("{not json", encoding="utf-8")
    with pytest.raises(SpeechError, match="cannot be read"):
        load_model("espeak-ng test")
    json.loads((Path(__file__).parents[1] / "src/resinhr/speech/data/duration_fits.json").read_text())


def test_too_few_samples_is_an_error(tts: EspeakTTS) -> None:
    with pytest.raises(SpeechError, match="too few"):
        fit_from_samples(collect_samples(tts, load_corpus()[:4]), "x", "en-us")
