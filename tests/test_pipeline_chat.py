"""`resinhr chat`: a conversation heard from a stream, answered turn by turn, with barge-in."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from dialogue_llm_standin import gesture_step
from resinhr.cli.main import main
from resinhr.speech import make_tts, prosody_for
from resinhr.speech.wav import write_wav

RATE = 16000


def speech(text: str, emotion: str = "HAPPY") -> np.ndarray:
    clip = make_tts().synthesize(text, prosody_for(emotion))
    pcm = clip.pcm.astype(np.float32) / 32768.0 if clip.pcm.dtype == np.int16 else clip.pcm.astype(np.float32)
    if clip.sample_rate != RATE:
        import soxr

        pcm = soxr.resample(pcm, clip.sample_rate, RATE)
    return pcm


def silence(seconds: float) -> np.ndarray:
    return np.zeros(int(seconds * RATE), dtype=np.float32)


def reply(text: str, emotion: str = "HAPPY", valence: int = 6, arousal: int = 4) -> dict:
    return {
        "content": json.dumps(
            {
                "segments": [
                    {"text": text, "emotion": emotion, "emotion_words": [], "valence": valence, "arousal": arousal}
                ]
            }
        )
    }


MOTION = gesture_step()


def test_a_recorded_conversation_is_answered_turn_by_turn_with_memory(llm_turn_env, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    conv = np.concatenate(
        [
            silence(0.5),
            speech("I got the job, I start on Monday!"),
            silence(1.5),
            speech("Thank you. How should I celebrate tonight?", "NEUTRAL"),
            silence(1.2),
        ]
    )
    wav = tmp_path / "conversation.wav"
    write_wav(wav, (conv * 32767).astype(np.int16), RATE)
    llm_turn_env.reply_script.extend(
        [reply("Congratulations, that is wonderful!"), reply("Maybe a nice dinner with your friends.", "NEUTRAL", 3, 1)]
    )
    llm_turn_env.gesture_script.extend([MOTION, MOTION])
    out = tmp_path / "chat"
    code = main(
        ["chat", "--audio", str(wav), "--fast", "--clock", "virtual", "--llm", "openai", "--out", str(out), "--json"]
    )
    assert code == 0
    cap = capsys.readouterr()
    lines = [json.loads(x) for x in cap.out.splitlines()]  # stdout: the JSON lines alone
    assert [t["status"] for t in lines] == ["completed", "completed"]
    # each turn's progress as it happens, on stderr: heard (with its emotion) before the reply is
    # written, then each phrase as planned and as it plays
    err = cap.err.splitlines()

    def at(prefix: str, after: int = -1) -> int:
        return next(i for i, x in enumerate(err) if i > after and x.startswith(prefix))

    loaded = at("loaded the perception models")
    heard = at("heard: “I got", loaded)  # whisper tiny.en hears the synthetic voice's words nearly right
    assert "job" in err[heard] and "valence" in err[heard] and "arousal" in err[heard]
    replied = at("reply from the LLM: Congratulations, that is wonderful!", heard)
    planned = at("[0] planned “Congratulations, that is wonderful!”", replied)
    played = at("[0] played: completed", at("[0] playing “Congratulations", planned))
    assert "celebrate" in err[at("heard: “Thank you.", played)]
    assert "job" in lines[0]["heard"].lower() and "celebrate" in lines[1]["heard"].lower()
    assert all(t["ended_by"] == "silence" for t in lines)
    # the second reply prompt carries the first exchange: one conversation, not two first meetings
    second = json.dumps(llm_turn_env.reply_requests()[1]["messages"])
    assert "Congratulations, that is wonderful!" in second and "Monday" in second
    first = json.dumps(llm_turn_env.reply_requests()[0]["messages"])
    assert "Congratulations" not in first
    for t in lines:
        doc = json.loads((Path(t["out_dir"]) / "turn.json").read_text())
        assert doc["kind"] == "chat" and doc["id"] == t["turn_id"]
        assert doc["latency_ms"]["perception_ms"] > 0
        assert doc["latency_ms"]["response_ms"] > doc["latency_ms"]["perception_ms"]


def test_chat_without_an_llm_is_refused_clearly(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    wav = tmp_path / "u.wav"
    write_wav(wav, (speech("hello") * 32767).astype(np.int16), RATE)
    assert main(["chat", "--audio", str(wav), "--llm", "none"]) == 2
    assert "needs an LLM" in capsys.readouterr().err


@pytest.mark.slow
def test_speaking_again_stops_the_robot_and_is_the_next_turn(llm_turn_env, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from resinhr.core.clock import RealClock
    from resinhr.core.config import load_config
    from resinhr.perception import get_perceiver
    from resinhr.pipeline import TurnRunner
    from resinhr.pipeline.chat import ChatSession, paced

    long_line = (
        "Oh, that reminds me of a long story about a robot who learned to dance, "
        "and it took many weeks of patient practice in the lab every single evening."
    )
    llm_turn_env.reply_script.extend(
        [reply(long_line, "NEUTRAL", 2, 1), reply("Of course, go ahead.", "NEUTRAL", 2, 0)]
    )
    llm_turn_env.gesture_script.extend([MOTION, MOTION])
    cfg = load_config(overrides={"llm": {"backend": "openai"}, "pipeline": {"trace": False}})
    # the second utterance starts 2.5 s after the first ends: the robot is mid-story by then
    conv = np.concatenate(
        [
            speech("Tell me something about yourself.", "NEUTRAL"),
            silence(2.5),
            speech("Wait, can I ask you something?", "NEUTRAL"),
            silence(1.5),
        ]
    )
    runner = TurnRunner(cfg, clock=RealClock())
    perceiver = get_perceiver(cfg.perception)
    perceiver.warm_up()
    session = ChatSession(runner=runner, perceiver=perceiver, barge_in=True, live=True)
    t0 = time.perf_counter()
    turns = session.run(paced(conv, RATE), RATE)
    assert [t.barged_in for t in turns] == [True, False], [(t.heard and t.heard.transcript, t.error) for t in turns]
    assert turns[0].result is not None, turns[0].error
    first, second = turns
    assert first.result.status == "interrupted"
    spoken = [w["text"] for w in first.result.words_spoken]
    assert 0 < len(spoken) < len(long_line.split()) // 2  # stopped early in the story
    assert "ask you something" in second.heard.transcript.lower()
    # the user's voice baseline lives with the chat: the second utterance is read against the first
    assert first.heard.evidence["baseline"]["utterances"] == 0
    assert second.heard.evidence["baseline"]["utterances"] == 1
    assert session.voice_baseline.utterances == 2
    assert second.result.status == "completed"
    # the conversation remembers the story as far as it was told
    remembered = runner.conversation.messages[1]["content"]
    assert remembered.endswith("(interrupted)") and long_line not in remembered
    assert time.perf_counter() - t0 < 30


@pytest.mark.slow
def test_a_live_turn_records_its_waterfall_from_the_last_speech(llm_turn_env) -> None:  # type: ignore[no-untyped-def]
    """Paced in real time: the utterance ends on its finished reading, and the turn's waterfall
    starts at the last speech window with the end-of-utterance silence, then perception."""
    from resinhr.core.clock import RealClock
    from resinhr.core.config import load_config
    from resinhr.perception import get_perceiver
    from resinhr.pipeline import TurnRunner
    from resinhr.pipeline.chat import ChatSession, paced

    llm_turn_env.reply_script.append(reply("That is wonderful news!"))
    llm_turn_env.gesture_script.append(MOTION)
    cfg = load_config(overrides={"llm": {"backend": "openai"}, "pipeline": {"trace": False}})
    conv = np.concatenate([silence(0.5), speech("I finally passed my driving test today."), silence(2.5)])
    runner = TurnRunner(cfg, clock=RealClock())
    perceiver = get_perceiver(cfg.perception)
    perceiver.warm_up()
    session = ChatSession(runner=runner, perceiver=perceiver, live=True)
    (turn,) = session.run(paced(conv, RATE), RATE, max_turns=1)
    assert turn.result is not None, turn.error
    assert turn.ended_by == "reading" and turn.heard.evidence["live_ended_by"] == "reading"
    steps = turn.result.waterfall
    assert [s["step"] for s in steps][:2] == ["end_silence", "perception"] and steps[-1]["step"] == "first_sample"
    assert steps[0]["detail"] == "ended by reading"
    lat = turn.result.latencies_ms
    # it waited at least the quick end's silence, and less than the full end silence plus a buffer
    assert cfg.perception.live_quick_end_s * 1000 <= steps[0]["ms"] < (cfg.perception.live_end_silence_s + 0.1) * 1000
    assert sum(s["ms"] for s in steps) == pytest.approx(lat["first_sound_ms"], abs=0.05)
    # from the end decision on, the waterfall is the turn's response time
    assert lat["first_sound_ms"] - lat["end_silence_ms"] == pytest.approx(lat["response_ms"], abs=0.5)


def test_the_reply_prompt_is_speculated_from_the_early_reading_before_the_end(llm_turn_env) -> None:  # type: ignore[no-untyped-def]
    """A live chat hands each early reading to the LLM's ``prefill`` (the embedded model evaluates
    it while the end is confirmed): the prompt speculated is the one the turn then sends."""
    from resinhr.core.clock import RealClock
    from resinhr.core.config import load_config
    from resinhr.perception import get_perceiver
    from resinhr.pipeline import TurnRunner
    from resinhr.pipeline.chat import ChatSession, paced

    llm_turn_env.reply_script.append(reply("That is wonderful news!"))
    llm_turn_env.gesture_script.append(MOTION)
    cfg = load_config(overrides={"llm": {"backend": "openai"}, "pipeline": {"trace": False}})
    conv = np.concatenate([silence(0.5), speech("I finally passed my driving test today."), silence(2.5)])
    runner = TurnRunner(cfg, clock=RealClock())
    events: list[tuple[str, object]] = []
    runner.llm.prefill = lambda messages: events.append(("prefill", messages))  # type: ignore[attr-defined]
    perceiver = get_perceiver(cfg.perception)
    perceiver.warm_up()
    session = ChatSession(
        runner=runner, perceiver=perceiver, live=True, on_heard=lambda heard, _ms: events.append(("heard", heard))
    )
    (turn,) = session.run(paced(conv, RATE), RATE, max_turns=1)
    assert turn.result is not None and turn.ended_by == "reading", turn.error
    (call,) = turn.result.reply.calls
    kinds = [k for k, _ in events]
    assert "prefill" in kinds and kinds.index("prefill") < kinds.index("heard")  # before the end was decided
    spec = [m for k, m in events if k == "prefill"]
    assert spec[-1] == call.messages  # the very prompt the reply was asked with: the words and the affect
    assert turn.heard is not None and turn.heard.transcript in call.messages[-1]["content"]

    # switched off, nothing is speculated
    events.clear()
    runner.config = load_config(overrides={"llm": {"backend": "openai", "speculate": False}})
    assert runner.speculate(turn.heard) is None and not events
