"""A small model's output is checked, not taken at face value: an emotion tag that contradicts the
words, and a reply that does not address the person, are flagged in the CLI and the report."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

from dialogue_llm_standin import gesture_step
from resinhr.cli.main import main
from resinhr.core.speech import Emotion
from resinhr.dialogue.types import Reply, ReplySegment
from resinhr.pipeline.output_checks import emotion_flags, off_topic_flag, output_flags
from resinhr.speech.prosody import prosody_for

MOTION = gesture_step()


def _reply(text: str, emotion: str, valence: int, arousal: int) -> dict:
    seg = {"text": text, "emotion": emotion, "emotion_words": [], "valence": valence, "arousal": arousal}
    return {"content": json.dumps({"segments": [seg]})}


def _turn(user: str, segments: list[tuple[str, str]], source: str = "llm") -> tuple[str, Reply]:
    """What the checks read: the person's words and the reply as the turn has it."""
    phrases = [
        ReplySegment(index=i, text=t, emotion=Emotion(e), valence=0.0, arousal=0.0, voice=prosody_for(Emotion(e), 0, 0))
        for i, (t, e) in enumerate(segments)
    ]
    return user, Reply(phrases, source)  # type: ignore[arg-type]


def test_the_issue_s_replies_are_flagged_and_good_ones_are_not() -> None:
    # the replies SmolLM2 gave in the issue
    assert off_topic_flag(*_turn("I finally passed my driving test today!", [("I can't wait to go home.", "HAPPY")]))
    assert off_topic_flag(*_turn("My grandmother died last night.", [("I can't speak English.", "NEUTRAL")]))
    (flag,) = emotion_flags(_turn("I passed my exam!", [("I'm so excited for you!", "SAD")])[1])
    assert flag.check == "emotion" and flag.segment == 0
    assert "tagged SAD, but its words read positive (excited)" in flag.message
    # replies that address the person: a shared word, a question back, or the same clear feeling
    assert output_flags(*_turn("I passed my driving test!", [("Congratulations on passing your test!", "HAPPY")])) == []
    assert output_flags(*_turn("My cat died.", [("Oh no, how are you feeling?", "SAD")])) == []
    assert output_flags(*_turn("I passed my exam, I am so happy!", [("I'm so excited for you!", "HAPPY")])) == []
    assert output_flags(*_turn("I am so sad.", [("I am so sorry for your loss.", "SAD")])) == []
    # replies SmolLM2 gave to the corpus (benchmarks/bench_output_checks.py): echoes, not answers
    (echo,) = output_flags(
        *_turn(
            "We adopted a puppy from the shelter yesterday!",
            [("We adopted a puppy from the shelter yesterday!", "NEUTRAL"), ("How lovely!", "HAPPY")],
        )
    )
    assert echo.check == "echo"
    assert echo.message == "the reply repeats the person's words (“we adopted a puppy …”) instead of answering them"
    assert output_flags(*_turn("How do I plant tomato seeds?", [("How do I plant tomato seeds?", "NEUTRAL")]))
    # a given line is the user's own: never flagged
    assert output_flags(*_turn("I passed my exam!", [("I'm so excited for you!", "SAD")], source="given")) == []


def test_a_contradicting_tag_is_flagged_in_the_cli_and_the_report(llm_turn_env, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    llm_turn_env.reply_script.append(_reply("I'm so excited for you!", "SAD", -6, -3))
    llm_turn_env.gesture_script.extend([MOTION] * 4)
    out = tmp_path / "turn"
    code = main(
        [
            "respond",
            "--text",
            "I passed my exam, I am so happy!",
            "--llm",
            "openai",
            "--clock",
            "virtual",
            "--out",
            str(out),
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    doc = json.loads((out / "turn.json").read_text())
    assert doc["reply"]["source"] == "llm" and doc["segments"][0]["emotion"] == "SAD"
    assert "flag: phrase 0: tagged SAD, but its words read positive" in text
    # a field of the turn, made when it was assembled: in turn.json and the trace database
    (flag,) = doc["flags"]
    assert flag["check"] == "emotion" and flag["segment"] == 0 and "tagged SAD" in flag["message"]
    db = sqlite3.connect(tmp_path / "trace.sqlite")
    assert db.execute("SELECT segment, check_name FROM flags WHERE turn_id = ?", (doc["id"],)).fetchall() == [
        (0, "emotion")
    ]
    page = (out / "report.html").read_text()
    assert 'id="output-flags"' in page and "tagged SAD" in page
