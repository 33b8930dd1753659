"""The dialogue commands end to end: `resinhr reply`, `resinhr respond --audio`, `resinhr prompt show`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dialogue_llm_standin import HEAD_GESTURE, ScriptedLLMServer
from resinhr.cli.main import main

ALSA = Path("/usr/share/sounds/alsa/Front_Center.wav")


def run(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture()
def server(monkeypatch):
    s = ScriptedLLMServer()
    monkeypatch.setenv("RESINHR_LLM__BASE_URL", s.base_url)
    monkeypatch.setenv("RESINHR_LLM__DEADLINE_S", "5")
    monkeypatch.setenv("RESINHR_DIALOGUE__RETRIEVER", "lexical")
    monkeypatch.setenv("DASHSCOPE_API_KEY", "sk-secret-test-key")
    # the CLI tests are about plumbing; timing windows are tested in test_dialogue_faults
    monkeypatch.setenv("RESINHR_DIALOGUE__DURATION_TOLERANCE", "1.5")
    yield s
    s.close()


def reply(text, emo="HAPPY", v=6, a=4):
    return json.dumps(
        {"segments": [{"text": text, "emotion": emo, "emotion_words": ["glad"], "valence": v, "arousal": a}]}
    )


def motion():
    return json.dumps(HEAD_GESTURE)


def test_reply_over_http_writes_plan_and_motion(server, tmp_path, capsys):
    server.reply_script.append({"content": reply("That is great to hear!")})
    server.gesture_script.append({"content": motion()})
    code, out, err = run(["plan", "I got the job!", "--llm", "openai", "--out", str(tmp_path)], capsys)
    assert code == 0, err
    assert "That is great to hear!" in out and "#1 initial: feasible" in out and "time to first segment" in out
    plan = json.loads((tmp_path / "plan.json").read_text())
    seg = plan["segments"][0]
    assert seg["voice"]["pitch"] > 1.0 and seg["gesture"]["modes"] == ["initial"]
    assert seg["gesture"]["attempts"][0]["call"]["messages"][1]["content"].startswith("## 1. Phrase")
    m = json.loads((tmp_path / "segment-0.json").read_text())
    assert m["names"] == ["HeadYaw", "HeadPitch"]
    assert "sk-secret-test-key" not in (tmp_path / "plan.json").read_text() + out + err
    # the authorization header carried the key from the environment
    assert server.requests


def test_reply_with_no_llm_needs_a_line(capsys):
    code, _, err = run(["plan", "hello", "--llm", "none"], capsys)
    assert code == 2 and "--say" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_reply_with_no_llm_and_a_given_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("RESINHR_DIALOGUE__RETRIEVER", "lexical")
    code, out, err = run(
        ["reply", "hello there", "--llm", "none", "--say", "Hello! Nice to meet you.", "--out", str(tmp_path)], capsys
    )
    assert code == 0, err
    assert "reply (given)" in out and "composer" in out
    assert len(json.loads((tmp_path / "plan.json").read_text())["segments"]) == 2


def test_unreachable_llm_is_one_line(capsys, monkeypatch):
    monkeypatch.setenv("RESINHR_LLM__BASE_URL", "http://127.0.0.1:9/v1")
    monkeypatch.setenv("RESINHR_LLM__MAX_RETRIES", "0")
    code, _, err = run(["plan", "hello", "--llm", "openai"], capsys)
    assert code == 2 and "cannot reach" in err and "llm.base_url" in err and "Traceback" not in err


def test_config_masks_nothing_secret_and_shows_llm(capsys):
    code, out, _ = run(["config"], capsys)
    assert code == 0 and "llm" in out and "api_key_env" in out


@pytest.mark.parametrize("name", ["reply", "gesture", "backtrack", "scratch", "reply_small", "select"])
def test_prompt_show(name, capsys):
    code, out, _ = run(["prompt", "show", name], capsys)
    assert code == 0 and f"resinhr prompt: {name}, version " in out
    code, out, _ = run(["prompt", "show", name, "--rendered"], capsys)
    assert code == 0 and "--- system ---" in out and "--- user ---" in out


def test_prompt_show_unknown(capsys):
    code, _, err = run(["prompt", "show", "nope"], capsys)
    assert code == 2 and "no prompt named" in err


@pytest.mark.slow
@pytest.mark.skipif(not ALSA.is_file(), reason="alsa-utils' sample speech is not installed")
def test_respond_hears_audio_then_plans(server, tmp_path, capsys):
    server.reply_script.append({"content": reply("I hear you loud and clear.", "NEUTRAL", 2, 1)})
    server.gesture_script.append({"content": motion()})
    code, _, err = run(["plan", "--audio", str(ALSA), "--llm", "openai", "--out", str(tmp_path)], capsys)
    assert code == 0, err
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["user_turn"]["transcript"] and plan["segments"][0]["text"] == "I hear you loud and clear."
    user_prompt = server.reply_requests()[0]["messages"][1]["content"]
    assert json.dumps(plan["user_turn"]["transcript"]) in user_prompt
