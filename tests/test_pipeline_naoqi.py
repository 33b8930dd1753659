"""A turn on NaoqiRobot against the loopback qi stand-in: its speech drifts from the synthesized
times, so the SyncMonitor must resynchronize through replace_remaining (and the gate sees it)."""

from __future__ import annotations

import json

import pytest

from resinhr.core.config import load_config
from resinhr.pipeline import TurnRunner
from robot_support import standin

qi = pytest.importorskip("qi")


def test_say_on_a_naoqi_standin_resyncs_through_replace_remaining() -> None:
    cfg = load_config(overrides={"llm": {"backend": "none"}, "pipeline": {"trace": False}}, environ={})
    from resinhr.robot.naoqi_robot import NaoqiRobot

    with standin(0.25) as (url, _):  # 0.25 s a word: far slower than espeak-ng's times
        robot = NaoqiRobot(url, connect_timeout_s=3, call_timeout_s=3)
        try:
            runner = TurnRunner(cfg, robot=robot)
            result = runner.say("That is wonderful news! I am really proud of you today.", "HAPPY")
        finally:
            robot.close()
        s = qi.Session()
        s.connect(url)
        methods = [c["method"] for c in json.loads(s.service("StandInLog").calls())]
        s.close()
    assert result.status == "completed" and result.robot == "naoqi"
    assert len(result.segments) == 2
    assert [w["text"] for w in result.words_spoken] == [w.text for w in result.clip.words]
    assert result.decisions and result.decisions[0]["kind"] in ("resync", "simplify")
    sent = methods.count("angleInterpolationBezier")
    assert sent == len(result.performance.timelines) == result.gate_checks >= 2
    assert methods.index("say") < methods.index("angleInterpolationBezier")
