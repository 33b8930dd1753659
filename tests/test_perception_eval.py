"""`resinhr eval ser`: RAVDESS names, CSV corpora, WER and the confusion matrix."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dialogue_support import heard
from perception_support import espeak
from resinhr.cli.main import main
from resinhr.core.emotion import Emotion
from resinhr.core.errors import AudioInputError, InputFileError
from resinhr.core.turn import UserTurn
from resinhr.perception.ser_eval import (
    Item,
    closed_set,
    collect,
    corpus_classes,
    evaluate,
    format_report,
    parse_classes,
    parse_label,
    parse_ravdess_name,
    uar_interval,
    wer,
    word_errors,
)


def test_the_papers_example_file_name() -> None:
    r = parse_ravdess_name("03-01-01-01-02-01-01.wav")
    assert (r.modality, r.vocal_channel, r.emotion_code, r.intensity, r.statement, r.repetition, r.actor) == (
        3,
        1,
        1,
        1,
        2,
        1,
        1,
    )
    assert r.emotion is Emotion.NEUTRAL and r.emotion_name == "neutral"
    # statement 02 is "Dogs are sitting by the door" in RAVDESS's documentation
    assert r.text == "Dogs are sitting by the door" and r.speaker_sex == "male"


@pytest.mark.parametrize(
    ("name", "emotion"),
    [
        ("03-01-02-01-01-01-02.wav", Emotion.NEUTRAL),  # calm has no counterpart
        ("03-01-03-02-01-02-24.wav", Emotion.HAPPY),
        ("03-01-04-01-01-01-10.wav", Emotion.SAD),
        ("03-01-05-02-02-02-12.wav", Emotion.ANGRY),
        ("03-01-06-01-01-01-03.wav", Emotion.FEARFUL),
        ("03-01-07-02-02-01-05.wav", Emotion.DISGUSTED),
        ("Actor_08/03-01-08-01-01-01-08.wav", Emotion.SURPRISED),
    ],
)
def test_every_ravdess_emotion(name: str, emotion: Emotion) -> None:
    assert parse_ravdess_name(name).emotion is emotion


@pytest.mark.parametrize(
    "name",
    [
        "03-01-09-01-01-01-01.wav",
        "03-01-01-02-01-01-01.wav",
        "03-01-01-01-03-01-01.wav",
        "03-01-01-01-01-01-25.wav",
        "04-01-01-01-01-01-01.wav",
        "03-01-01-01-01-01.wav",
        "kids.wav",
    ],
)
def test_invalid_names(name: str) -> None:
    with pytest.raises(ValueError):
        parse_ravdess_name(name)


def test_wer() -> None:
    assert wer("Kids are talking by the door", "kids are talking by the door.") == 0.0
    assert word_errors("Kids are talking by the door", "Kid-mart talking by the door") == (2, 6)
    assert word_errors("front left", "") == (2, 2)
    assert word_errors("a b c", "a x c d") == (2, 3)
    assert parse_label("Fear") is Emotion.FEARFUL and parse_label("DISGUSTED") is Emotion.DISGUSTED


def test_metrics_on_a_hand_computed_example(tmp_path: Path) -> None:
    """Four files, predictions given: accuracy 2/4, recall HAPPY 1/2, SAD 1/1, ANGRY 0/1 (failed)."""
    items = [
        Item(tmp_path / "a", Emotion.HAPPY, "kids are talking by the door"),
        Item(tmp_path / "b", Emotion.HAPPY, "dogs are sitting by the door"),
        Item(tmp_path / "c", Emotion.SAD, "kids are talking by the door"),
        Item(tmp_path / "d", Emotion.ANGRY, "dogs are sitting by the door"),
    ]
    answers = {
        "a": heard("kids are talking by the door", Emotion.HAPPY),
        "b": heard("dogs are sitting by a door", Emotion.SAD),
        "c": heard("kids talking by the door", Emotion.SAD),
    }

    def perceive(p: Path) -> UserTurn:
        if p.name not in answers:
            raise AudioInputError(f"{p} is silent")
        return answers[p.name]

    r = evaluate(items, perceive)
    assert r.n == 4 and r.accuracy == 0.5
    assert r.recall["HAPPY"] == 0.5 and r.recall["SAD"] == 1.0 and r.recall["ANGRY"] == 0.0
    assert r.recall["NEUTRAL"] is None
    idx = {name: i for i, name in enumerate(r.labels)}
    assert r.confusion[idx["HAPPY"]][idx["SAD"]] == 1 and r.confusion[idx["ANGRY"]][idx["UNKNOWN"]] == 1
    assert sum(map(sum, r.confusion)) == 4
    assert (r.word_errors, r.reference_words) == (0 + 1 + 1 + 6, 24)
    assert len(r.failures) == 1 and "silent" in r.failures[0][1]


def test_closed_set_scores_the_best_of_the_corpus_classes_and_keeps_the_turns_own(tmp_path: Path) -> None:
    """A corpus without surprise: a turn that said SURPRISED is scored by its best corpus class.

    a: SURPRISED 0.5 > HAPPY 0.3 > ANGRY 0.2, truth HAPPY: closed HAPPY (right), own SURPRISED (wrong)
    b: UNKNOWN (under the confidence floor), ANGRY most probable, truth ANGRY: closed right, own wrong
    c: SAD, truth SAD: right both ways.  d: no probabilities (another backend): its own NEUTRAL stands.
    """
    items = [
        Item(tmp_path / "a", Emotion.HAPPY, None),
        Item(tmp_path / "b", Emotion.ANGRY, None),
        Item(tmp_path / "c", Emotion.SAD, None),
        Item(tmp_path / "d", Emotion.SAD, None),
    ]
    answers = {
        "a": heard(
            "", Emotion.SURPRISED, evidence={"class_probabilities": {"SURPRISED": 0.5, "HAPPY": 0.3, "ANGRY": 0.2}}
        ),
        "b": heard(
            "",
            Emotion.UNKNOWN,
            evidence={"class_probabilities": {"ANGRY": 0.3, "HAPPY": 0.29, "FEARFUL": 0.29, "SURPRISED": 0.12}},
        ),
        "c": heard("", Emotion.SAD, evidence={"class_probabilities": {"SAD": 0.9, "NEUTRAL": 0.1}}),
        "d": heard("", Emotion.NEUTRAL),
    }
    assert corpus_classes(items) == ("HAPPY", "SAD", "ANGRY")
    assert closed_set(answers["a"], corpus_classes(items)) == "HAPPY"
    assert closed_set(answers["d"], corpus_classes(items)) == "NEUTRAL"

    closed = evaluate(items, lambda p: answers[p.name], classes=corpus_classes(items))
    assert [r["predicted"] for r in closed.rows] == ["HAPPY", "ANGRY", "SAD", "NEUTRAL"]
    assert [r["open_predicted"] for r in closed.rows] == ["SURPRISED", "UNKNOWN", "SAD", "NEUTRAL"]
    # closed: HAPPY 1/1, ANGRY 1/1, SAD 1/2 -> UAR 5/6; own: 0, 0, 1/2 -> 1/6
    assert closed.metrics()["uar"] == pytest.approx(5 / 6) and closed.accuracy == 0.75
    assert closed.open_set()["uar"] == pytest.approx(1 / 6) and closed.open_set()["accuracy"] == 0.25
    d = closed.to_dict()
    assert d["classes"] == ["HAPPY", "SAD", "ANGRY"] and d["open_set"]["uar"] == pytest.approx(1 / 6)
    text = format_report(closed)
    assert "decided among the 3 classes HAPPY, SAD, ANGRY" in text and "UAR 0.167" in text

    own = evaluate(items, lambda p: answers[p.name])
    assert [r["predicted"] for r in own.rows] == [r["open_predicted"] for r in own.rows]
    assert own.metrics()["uar"] == pytest.approx(1 / 6) and own.to_dict()["classes"] is None
    assert "decided among" not in format_report(own)


def test_uar_interval_narrows_with_the_corpus_and_holds_the_estimate() -> None:
    truth = ["HAPPY"] * 10 + ["SAD"] * 10
    assert uar_interval(truth, truth) == (1.0, 1.0)
    assert uar_interval(truth, ["ANGRY"] * 20) == (0.0, 0.0)
    # HAPPY 6/10 right, SAD 8/10: UAR 0.7
    half = ["HAPPY"] * 6 + ["SAD"] * 4 + ["SAD"] * 8 + ["HAPPY"] * 2
    small = uar_interval(truth, half)
    large = uar_interval(truth * 10, half * 10)
    assert small is not None and large is not None
    assert small[0] < 0.7 < small[1] and large[0] < 0.7 < large[1]
    assert (large[1] - large[0]) < 0.45 * (small[1] - small[0])  # about 1/sqrt(10) as wide
    assert uar_interval(["SAD"], ["SAD"]) is None


def test_parse_classes() -> None:
    items = [Item(Path("a"), Emotion.SAD, None), Item(Path("b"), Emotion.NEUTRAL, None)]
    assert parse_classes("corpus", items) == ("NEUTRAL", "SAD")
    assert parse_classes("ALL", items) is None
    assert parse_classes("sad, joy,anger", items) == ("HAPPY", "SAD", "ANGRY")
    with pytest.raises(ValueError, match="bored"):
        parse_classes("happy,bored", items)
    with pytest.raises(ValueError, match="at least two"):
        parse_classes("happy", items)
    with pytest.raises(ValueError, match="at least two"):
        parse_classes("happy,unknown", items)


def test_eval_ser_refuses_unknown_classes_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "c.csv").write_text("path,label\na.wav,happy\n")
    assert main(["eval", "ser", str(tmp_path / "c.csv"), "--classes", "happy,bored"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bored" in err and "--classes corpus, all" in err


def test_csv_corpus(tmp_path: Path) -> None:
    (tmp_path / "labels.csv").write_text("path,label,transcript\nclips/a.wav,happy,hello there\n/abs/b.wav,SAD\n")
    items = collect(tmp_path / "labels.csv")
    assert items[0] == Item(tmp_path / "clips/a.wav", Emotion.HAPPY, "hello there")
    assert items[1] == Item(Path("/abs/b.wav"), Emotion.SAD, None)
    (tmp_path / "bad.csv").write_text("a.wav,bored\n")
    with pytest.raises(InputFileError, match="bored"):
        collect(tmp_path / "bad.csv")
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "x.wav").write_bytes(b"")
    with pytest.raises(InputFileError, match="no RAVDESS- or CREMA-D-named audio"):
        collect(tmp_path / "d")
    with pytest.raises(InputFileError, match="does not exist"):
        collect(tmp_path / "nope")


@pytest.mark.slow
def test_eval_ser_cli_on_a_ravdess_style_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Synthesized stand-ins named like RAVDESS; the text report and the JSON agree."""
    corpus = tmp_path / "Actor_01"
    corpus.mkdir()
    espeak("Kids are talking by the door", corpus / "03-01-01-01-01-01-01.wav", speed=150)
    espeak("Dogs are sitting by the door", corpus / "03-01-05-02-02-01-01.wav", pitch=80, speed=200)
    espeak("Dogs are sitting by the door", corpus / "03-01-04-01-02-02-01.wav", pitch=20, speed=120)
    (corpus / "notes.wav").write_bytes(b"")  # not a RAVDESS name: ignored
    assert main(["eval", "ser", str(tmp_path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n"] == 3 and sum(map(sum, d["confusion"])) == 3
    assert 0.0 <= d["wer"] <= 0.8 and d["latency_p50_s"] > 0
    assert {row["label"] for row in d["rows"]} == {"NEUTRAL", "ANGRY", "SAD"}
    # the actor field names the speaker: the folder can be read with the online baseline as it is
    assert {row["speaker"] for row in d["rows"]} == {"ravdess-01"} and d["per_corpus"]["ravdess"]["n"] == 3
    assert main(["eval", "ser", str(tmp_path), "--online-baseline", "--json"]) == 0
    online = json.loads(capsys.readouterr().out)
    assert online["online_baseline"] and online["n"] == 3
    assert main(["eval", "ser", str(tmp_path), "--limit", "1"]) == 0
    out = capsys.readouterr().out
    assert "files: 1" in out and "confusion" in out and "WER:" in out
