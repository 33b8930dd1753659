"""NAOqi backend against a loopback qi stand-in (ALTextToSpeech + ALMemory) in another process."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from resinhr.core.clock import RealClock
from resinhr.core.errors import SpeechError
from resinhr.speech.naoqi import NaoqiTTS
from resinhr.speech.prosody import prosody_for
from resinhr.speech.text import parse_marks
from robot_support import free_port, standin

qi = pytest.importorskip("qi")

STANDIN = Path(__file__).with_name("speech_naoqi_standin.py")
SECONDS_PER_WORD = 0.04


@pytest.fixture(scope="module")
def robot() -> Iterator[str]:
    with standin(SECONDS_PER_WORD, STANDIN) as (url, _proc):
        yield url


@pytest.fixture(scope="module")
def session(robot: str):  # type: ignore[no-untyped-def]
    s = qi.Session()
    s.connect(robot)
    yield s
    s.close()


def test_speak_reports_words_marks_and_done(robot: str, session) -> None:  # type: ignore[no-untyped-def]
    tts = NaoqiTTS(robot, timeout_s=5)
    voice = prosody_for("happy", 7, 5)
    plain, marks = parse_marks('That sounds like a <mark name="beat"/>nice scene, really.')
    seen = []
    t0 = time.monotonic()
    pb = tts.speak(plain, voice, RealClock(), marks, on_event=seen.append)
    assert time.monotonic() - t0 < 3.0
    # The robot got the voice settings as tags and a bookmark before every word.
    said = session.service("ALTextToSpeech").lastText()
    assert said.startswith("\\rst\\ \\vct=125\\ \\rspd=122\\ \\vol=75\\ ")
    for i, word in enumerate(["That", "sounds", "like", "a", "nice", "scene", "really"]):
        assert f"\\mrk={i}\\ {word}" in said
    assert "\\mrk=60000\\ \\mrk=4\\ nice" in said and "\\pau=200\\" in said
    clip = pb.clip
    assert clip.source == "spoken" and not pb.interrupted
    assert [w.text for w in clip.words] == ["That", "sounds", "like", "a", "nice", "scene", "really"]
    starts = [w.start for w in clip.words]
    assert starts == sorted(starts) and starts[0] >= 0.0
    # The stand-in speaks a word per 0.04 s / 1.22 (\\rspd=122\\): word i starts near i × 0.033 s.
    step = SECONDS_PER_WORD / 1.22
    for i, s in enumerate(starts):
        assert s == pytest.approx(i * step, abs=0.05 + 0.005 * i)
    assert clip.duration >= starts[-1] and clip.duration == pytest.approx(7 * step, abs=0.1)
    assert [(m.name, m.word_index) for m in clip.marks] == [("beat", 4)]
    assert abs(clip.marks[0].time - clip.words[4].start) < 0.02
    kinds = [e.kind for e in pb.events]
    assert kinds[0] == "started" and kinds[-1] == "done" and kinds.count("word") == 7
    assert seen == list(pb.events)


def test_speak_can_be_interrupted(robot: str) -> None:
    tts = NaoqiTTS(robot, timeout_s=5)
    cancel = threading.Event()
    threading.Timer(0.15, cancel.set).start()
    pb = tts.speak(" ".join(f"word{i}" for i in range(40)), None, RealClock(), cancel=cancel)
    assert pb.interrupted and pb.events[-1].kind == "interrupted"
    assert 1 <= len(pb.clip.words) < 40
    assert pb.clip.duration < 1.0


def test_no_audio_and_unreachable_robot_are_clear_errors(robot: str) -> None:
    with pytest.raises(SpeechError, match="returns no audio"):
        NaoqiTTS(robot).synthesize("hello")
    with pytest.raises(SpeechError, match="cannot reach NAOqi"):
        NaoqiTTS(f"tcp://127.0.0.1:{free_port()}", timeout_s=1).speak("hello")
    with pytest.raises(SpeechError, match="nothing to say"):
        NaoqiTTS(robot).speak("  ")
