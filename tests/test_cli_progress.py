"""A turn's progress is printed as it happens, on stderr under --json (stdout stays the JSON)."""

from __future__ import annotations

import io
import json
import logging
from pathlib import Path

import pytest
from rich.console import Console

from dialogue_llm_standin import gesture_step
from resinhr.cli.main import main
from resinhr.cli.progress import TurnProgress
from resinhr.pipeline.stages import StageEvent


def test_say_json_keeps_stdout_clean_and_reports_each_phrase_on_stderr(tmp_path: Path, monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setenv("RESINHR_PIPELINE__TRACE_PATH", str(tmp_path / "trace.sqlite"))
    code = main(
        [
            "say",
            "Hello there. See you soon!",
            "--llm",
            "none",
            "--clock",
            "virtual",
            "--json",
            "--out",
            str(tmp_path / "turn"),
        ]
    )
    cap = capsys.readouterr()
    assert code == 0
    doc = json.loads(cap.out)  # nothing but the record
    assert [s["text"] for s in doc["segments"]] == ["Hello there.", "See you soon!"]
    err = cap.err.splitlines()
    first = next(i for i, x in enumerate(err) if x.startswith("loaded the speech engine"))
    order = [
        next(i for i, x in enumerate(err) if x.startswith(p))
        for p in (
            "reply from the given line: Hello there. See you soon! (2 phrases)",
            "[0] planned “Hello there.” NEUTRAL: gesture from composer",
            "[0] playing “Hello there.”",
            "[1] planned “See you soon!”",
            "[1] played: completed",
        )
    ]
    assert first < order[0] and order[0] < order[1] < order[2] and order[3] < order[4]


def test_stages_logs_and_warnings_become_lines() -> None:
    buf = io.StringIO()
    with TurnProgress(Console(file=buf, width=200)) as p:
        p(StageEvent(stage="perception", state="started", message="hearing the recording"))
        p(
            StageEvent(
                stage="perception",
                state="done",
                segment=None,
                message="",
                ms=812.0,
                detail={"transcript": "I passed!", "emotion": "HAPPY", "valence": 6.0, "arousal": 4.0},
            )
        )
        p(
            StageEvent(
                stage="reply",
                state="done",
                segment=None,
                message="",
                ms=2400.0,
                detail={"text": "Well done!", "source": "llm", "segments": ["Well done!"], "tokens": 30, "llm_s": 1.5},
            )
        )
        logging.getLogger("resinhr.motion.retrieval.embedding").info("exporting the model (90 MB) once")
        logging.getLogger("resinhr.motion.retrieval.retriever").warning("the embedding model is missing: BM25")
        p(StageEvent(stage="plan", state="failed", segment=0, message="the LLM timed out"))
    assert p.lines[0] == "heard: “I passed!” — HAPPY, valence +6.0, arousal +4.0 [dim](812 ms)[/]"
    assert "30 tokens in 1.5 s: 20 tokens/s" in p.lines[1]
    assert p.lines[2] == "[dim]… exporting the model (90 MB) once[/]"
    assert p.lines[3] == "[yellow]warning[/]: the embedding model is missing: BM25"
    assert p.lines[4] == "[yellow]warning[/]: [0] plan failed: the LLM timed out"
    assert logging.getLogger("resinhr").handlers == []  # the bridge is gone after the turn
    assert "heard: “I passed!”" in buf.getvalue()


def test_the_token_meter_reports_a_live_count_and_the_decoding_rate() -> None:
    from resinhr.dialogue.tokens import TokenMeter

    now = [0.0]
    seen = []
    meter = TokenMeter(seen.append, every_s=0.2, clock=lambda: now[0])
    meter.call_started()
    now[0] = 0.5  # the prompt's evaluation: not decoding
    meter.token("Hel")
    for _ in range(10):  # then one token every 50 ms
        now[0] += 0.05
        meter.token("lo")
    # the first token is said at once, then at most every 0.2 s: not 11 redraws
    assert [p.tokens for p in seen] == [1, 5, 9]
    last = meter.last
    assert last.tokens == 11 and last.first_token_s == 0.5
    assert last.tokens_per_s == pytest.approx(10 / 0.5)  # the tokens after the first over the time after the first
    assert last.line() == "11 tokens, 20 tokens/s"
    meter.call_started()  # the reply asked again: a new count
    now[0] += 1.0
    meter.token("x")
    assert seen[-1].call == 2 and seen[-1].tokens == 1 and seen[-1].line() == "1 token (asked again: 2)"


def test_the_reply_s_tokens_are_reported_while_the_llm_streams(llm_turn_env) -> None:  # type: ignore[no-untyped-def]
    from resinhr.pipeline.session import make_runner, text_turn, turn_config

    reply = json.dumps(
        {"segments": [{"text": "Well done, I am so proud of you!", "emotion": "HAPPY", "emotion_words": [],
                       "valence": 7, "arousal": 5}]}
    )  # fmt: skip
    # the real protocol, streamed: 4 characters a chunk, one chunk every 30 ms
    llm_turn_env.reply_script.append({"content": reply, "chunk": 4, "chunk_delay": 0.03})
    llm_turn_env.gesture_script.extend([{**MOTION, "chunk": 4, "chunk_delay": 0.03}] * 4)
    cfg = turn_config(None, "openai")
    events: list[StageEvent] = []
    runner = make_runner(cfg, "virtual", on_stage=events.append)
    runner.respond_turn(text_turn("I passed my exam!", cfg), kind="text")
    reply_events = [e for e in events if e.stage == "reply"]
    assert reply_events[0].state == "started" and reply_events[-1].state == "done"
    live = [e for e in reply_events if e.state == "progress"]
    assert len(live) >= 3  # ~40 chunks over ~1.2 s, said every 0.2 s
    counts = [e.detail["tokens"] for e in live]
    assert counts == sorted(counts) and counts[0] == 1 and counts[-1] < len(reply) / 4 + 1
    rate = live[-1].detail["tokens_per_s"]
    # ≈33 chunks/s are sent; a loaded machine may read them late and in bursts, so only a sane range
    assert rate is not None and 3 < rate < 300
    assert live[-1].message == f"{counts[-1]} tokens, {rate:.0f} tokens/s"
    done = reply_events[-1].detail
    assert done["decode_tokens_per_s"] is not None and done["tokens"] >= counts[-1]
    # the phrase's gesture, written by the LLM: its planning is said, and its tokens counted for it
    plan = [e for e in events if e.stage == "plan" and e.segment == 0]
    assert plan[0].state == "started" and plan[-1].state == "done" and plan[-1].detail["source"] == "llm"
    counted = [e.detail["tokens"] for e in plan if e.state == "progress"]
    assert len(counted) >= 2 and counted == sorted(counted) and counted[0] == 1
    assert all(e.message.startswith("the LLM writes it: ") for e in plan if e.state == "progress")
    assert not [e for e in events if e.stage == "reply" and e.state == "progress" and e.detail["tokens"] > counts[-1]]


def test_a_progress_event_updates_the_running_spinner_and_prints_nothing() -> None:
    buf = io.StringIO()
    with TurnProgress(Console(file=buf, width=200)) as p:
        # a phrase planned twice (an early start discarded) keeps one spinner, not two
        p(StageEvent(stage="plan", state="started", segment=0, message="planning the gesture"))
        p(StageEvent(stage="plan", state="started", segment=0, message="planning the gesture"))
        assert len(p._bar.tasks) == 1
        p(StageEvent(stage="plan", state="done", segment=0, detail={"text": "Hi.", "source": "llm"}))
        assert len(p._bar.tasks) == 0
        p.lines.clear()
        p(StageEvent(stage="reply", state="started", message="the LLM (llamacpp) writes the reply"))
        p(StageEvent(stage="reply", state="progress", message="12 tokens, 80 tokens/s", detail={"tokens": 12}))
        p(StageEvent(stage="reply", state="progress", message="30 tokens, 85 tokens/s", detail={"tokens": 30}))
    assert p.lines == []
    assert p.updates == [
        "the LLM (llamacpp) writes the reply: 12 tokens, 80 tokens/s",
        "the LLM (llamacpp) writes the reply: 30 tokens, 85 tokens/s",
    ]
    # not a terminal: no live display, and no blank line left behind; only the plan's done line
    assert buf.getvalue().splitlines() == ["[0] planned “Hi.” : gesture from llm"]


MOTION = gesture_step()


def test_respond_text_says_what_was_heard_before_the_reply(tmp_path: Path, monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setenv("RESINHR_PIPELINE__TRACE_PATH", str(tmp_path / "trace.sqlite"))
    argv = [
        "respond",
        "--text",
        "I am so happy, this is wonderful news!",
        "--say",
        "Well done!",
        "--llm",
        "none",
        "--clock",
        "virtual",
    ]
    assert main([*argv, "--json", "--out", str(tmp_path / "turn")]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["user_turn"]["transcript"] == "I am so happy, this is wonderful news!"
    err = cap.err.splitlines()
    heard = next(i for i, x in enumerate(err) if x.startswith("heard: “I am so happy, this is wonderful news!” — "))
    assert "valence +" in err[heard]  # the words' own affect
    assert heard < next(i for i, x in enumerate(err) if x.startswith("reply from the given line: Well done!"))
