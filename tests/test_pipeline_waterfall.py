"""The latency waterfall: ordered steps from the end of the user's speech to the robot's first audio
sample, that tile the interval, in turn.json and in the report."""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

import numpy as np
import pytest

from perception_support import espeak
from resinhr.pipeline.waterfall import Marks, waterfall


def test_steps_tile_the_interval_in_the_order_passed() -> None:
    m = Marks()
    t0 = 100.0  # the end decision of a live utterance
    # perception took 0.2 s after it; marks set out of order (threads) are ordered by instant
    m.mark("robot_ready", t0 + 0.25)
    m.mark("turn_started", t0 + 0.21)
    m.mark("first_sample", t0 + 0.60)
    m.mark("reply_known", t0 + 0.45)
    m.mark("reply_known", t0 + 0.55)  # a later phrase's: the first is kept
    m.mark("perform_called", t0 + 0.58)
    steps = waterfall(m, t0, {"end_silence_ms": 300.0, "perception_ms": 200.0}, {"reply_known": "LLM first token"})
    assert [s.name for s in steps] == [
        "end_silence",
        "perception",
        "turn_started",
        "robot_ready",
        "reply_known",
        "perform_called",
        "first_sample",
    ]
    assert [round(s.ms, 6) for s in steps] == [300.0, 200.0, 10.0, 40.0, 200.0, 130.0, 20.0]
    # each step starts where the one before it ended; the total is end of speech → first sample
    for a, b in itertools.pairwise(steps):
        assert b.start_ms == pytest.approx(a.start_ms + a.ms)
    assert sum(s.ms for s in steps) == pytest.approx(300 + 600)
    assert steps[4].detail == "LLM first token"


def test_no_waterfall_when_the_robot_never_started() -> None:
    m = Marks()
    m.mark("turn_started", 1.0)
    assert waterfall(m, 0.0, {"perception_ms": 10.0}) == []
    with pytest.raises(ValueError, match="unknown waterfall step"):
        m.mark("lunch", 2.0)


@pytest.mark.parametrize("overlap", [True, False])
def test_a_respond_turn_records_where_its_response_went(tmp_path: Path, overlap: bool) -> None:
    from resinhr.core.clock import VirtualClock
    from resinhr.core.config import load_config
    from resinhr.pipeline import TurnRunner, write_turn
    from resinhr.pipeline.report import write_report

    wav = espeak("I finally passed my driving test today.", tmp_path / "user.wav")
    cfg = load_config(
        overrides={"llm": {"backend": "none"}, "pipeline": {"trace": False, "overlap": overlap}}, environ={}
    )
    r = TurnRunner(cfg, clock=VirtualClock()).respond(wav, "That is fantastic news! You must be very proud.")
    steps = r.waterfall
    names = [s["step"] for s in steps]
    assert names[0] == "perception" and names[-1] == "first_sample"
    expected = (
        ["first_phrase_planned", "first_phrase_synthesized", "first_phrase_aligned"]
        if overlap
        else ["all_planned", "all_prepared", "joined"]
    )
    assert [n for n in names if n in expected] == expected
    assert steps[0]["ms"] == pytest.approx(r.latencies_ms["perception_ms"], abs=0.01)
    # the steps add up to the turn's response time: from the file handed over to the first sample
    total = sum(s["ms"] for s in steps)
    assert total == pytest.approx(r.latencies_ms["first_sound_ms"], abs=0.05)
    assert total == pytest.approx(r.latencies_ms["response_ms"], abs=0.5)
    assert all(s["ms"] >= 0 for s in steps)
    out = tmp_path / "turn"
    write_turn(r, out, report=False, figures=False)
    doc = json.loads((out / "turn.json").read_text())
    assert doc["waterfall"] == steps
    page = write_report(out).read_text(encoding="utf-8")
    section = re.search(r'<section id="waterfall">.*?</section>', page, re.S)
    assert section is not None
    assert len(re.findall(r'<tr class="wf-row">', section.group(0))) == len(steps)
    assert f"<strong>{total:.0f} ms</strong>" in section.group(0)
    # bars are placed at their start, as a share of the whole
    lefts = [float(x) for x in re.findall(r"margin-left:([0-9.]+)%", section.group(0))]
    assert (
        lefts == sorted(lefts)
        and lefts[0] == 0.0
        and np.isclose(lefts[-1], 100 * steps[-1]["start_ms"] / total, atol=0.01)
    )


def test_a_recordings_first_turn_warms_the_embedded_llm_and_the_planner_while_it_is_heard(tmp_path: Path) -> None:
    import threading
    from types import SimpleNamespace

    from resinhr.core.clock import VirtualClock
    from resinhr.core.config import load_config
    from resinhr.dialogue.llm import NoLLM
    from resinhr.pipeline import TurnRunner

    class WarmedLLM(NoLLM):
        """No model to ask, but static prompt parts to evaluate, as the embedded backend has."""

        def __init__(self) -> None:
            self.warmed: list[str] = []

        def warm(self, prompts):  # type: ignore[no-untyped-def]
            self.warmed.append(threading.current_thread().name)
            return [SimpleNamespace(static=len(str(p))) for p in prompts]

    wav = espeak("I finally passed my driving test today.", tmp_path / "user.wav")
    cfg = load_config(overrides={"llm": {"backend": "none"}, "pipeline": {"trace": False}}, environ={})
    llm = WarmedLLM()
    runner = TurnRunner(cfg, clock=VirtualClock(), llm=llm)
    first = runner.respond(wav, "That is fantastic news! You must be very proud.")
    second = runner.respond(wav, "Well done.")
    # once, on its own thread beside perception; the turn waited for what was left of it
    assert llm.warmed == ["resinhr-warm"]
    assert first.latencies_ms["warm_wait_ms"] >= 0.0
    assert "warm_wait_ms" not in second.latencies_ms
    # no model: the offline composer plans one phrase beside perception, once
    plain = TurnRunner(cfg, clock=VirtualClock())
    warmed: list[str] = []
    plan = plain.planner.plan
    plain.planner.plan = lambda *a, **k: (warmed.append(threading.current_thread().name), plan(*a, **k))[1]  # type: ignore[method-assign]
    assert "warm_wait_ms" in plain.respond(wav, "Well done.").latencies_ms
    assert warmed[0] == "resinhr-warm" and "resinhr-warm" not in warmed[1:]
    assert "warm_wait_ms" not in plain.respond(wav, "Well done.").latencies_ms


def test_warming_beside_perception_sends_a_server_no_request() -> None:
    """A server's model would be asked to plan a phrase: only the retrieval is loaded."""
    from resinhr.core.clock import VirtualClock
    from resinhr.core.config import load_config
    from resinhr.pipeline import TurnRunner

    class Server:
        name, model = "openai", "remote"
        requests = 0

        def chat(self, *a, **k):  # type: ignore[no-untyped-def]
            Server.requests += 1
            raise AssertionError("warming sent the server a request")

        stream = chat

    cfg = load_config(overrides={"pipeline": {"trace": False}}, environ={})
    runner = TurnRunner(cfg, clock=VirtualClock(), llm=Server())
    searched: list[str] = []
    retrieve = runner.planner.retriever.retrieve
    runner.planner.retriever.retrieve = lambda text, *a, **k: (searched.append(text), retrieve(text, *a, **k))[1]  # type: ignore[method-assign]
    thread = runner._warm_beside()
    assert thread is not None
    thread.join(60)
    assert Server.requests == 0 and len(searched) == 1
    assert runner._warm_beside() is None  # once per runner
