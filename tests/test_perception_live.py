"""Live capture: end-of-utterance detection on streamed buffers, a virtual clock, and NAO's
microphone through a stand-in ALAudioDevice served over the real qi protocol on loopback."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from perception_support import alsa_clip, energy_span, espeak
from resinhr.core.clock import VirtualClock
from resinhr.core.config import PerceptionConfig
from resinhr.core.errors import AudioDeviceError, NoSpeechError
from resinhr.perception.live import capture_utterance, listen
from resinhr.perception.ser_eval import word_errors

BUFFER_S = 0.17  # ALAudioDevice's buffer length


def clip16(name: str) -> np.ndarray:
    x, rate = sf.read(str(alsa_clip(name)), dtype="int16")
    assert rate == 48000
    return x


def hiss(seconds: float, rate: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0, 20, int(seconds * rate)).astype(np.int16)


def stream(x: np.ndarray, rate: int, clock: VirtualClock, buffer_s: float = BUFFER_S) -> Iterator[np.ndarray]:
    """Buffers as a device delivers them; the virtual clock moves by each buffer's duration."""
    n = int(buffer_s * rate)
    for i in range(0, len(x), n):
        clock.advance(n / rate)
        yield x[i : i + n]


def test_utterance_ends_after_trailing_silence() -> None:
    rate = 48000
    speech = clip16("Front_Left")
    x = np.concatenate([hiss(1.0, rate), speech, hiss(3.0, rate, 1), clip16("Rear_Left")])
    clock = VirtualClock()
    cfg = PerceptionConfig(live_end_silence_s=0.8)
    cap = capture_utterance(stream(x, rate, clock), clock, cfg, source_rate=rate)
    assert cap.ended_by == "silence"
    on, off = energy_span(speech.astype(np.float32), rate)
    speech_end = 1.0 + off
    assert cap.speech_onset == pytest.approx(1.0 + on, abs=0.15)
    assert cap.speech_offset == pytest.approx(speech_end, abs=0.25)
    # detected 0.8 s after the speech ended (plus at most one buffer), long before the second clip
    assert clock.now() == pytest.approx(cap.speech_offset + 0.8, abs=BUFFER_S + 0.07)
    assert clock.now() < 1.0 + len(speech) / rate + 3.0
    assert cap.stream_start == pytest.approx(cap.speech_onset - cfg.live_pre_roll_s, abs=0.01)
    assert cap.audio.sample_rate == 16000


def test_no_speech_times_out_on_the_clock() -> None:
    clock = VirtualClock()
    cfg = PerceptionConfig(live_start_timeout_s=2.0)
    with pytest.raises(NoSpeechError, match="within 2 s"):
        capture_utterance(stream(hiss(30.0, 16000), 16000, clock), clock, cfg)
    assert clock.now() == pytest.approx(2.0, abs=BUFFER_S + 0.01)


def test_stream_ending_before_speech_and_during_speech() -> None:
    clock = VirtualClock()
    with pytest.raises(NoSpeechError, match="ended before anyone spoke"):
        capture_utterance(stream(hiss(1.0, 16000), 16000, clock), clock)
    x = np.concatenate([hiss(0.5, 48000), clip16("Side_Left")])
    cap = capture_utterance(stream(x, 48000, clock), clock, source_rate=48000)
    assert cap.ended_by == "end_of_stream"


def test_long_speech_is_cut_at_the_maximum(tmp_path: Path) -> None:
    f = espeak("one two three four five six seven eight nine ten eleven twelve", tmp_path / "n.wav", speed=140)
    x, rate = sf.read(str(f), dtype="int16")
    clock = VirtualClock()
    cap = capture_utterance(stream(x, rate, clock), clock, PerceptionConfig(live_max_utterance_s=2.0), rate)
    assert cap.ended_by == "max_length"
    assert cap.speech_offset - cap.speech_onset == pytest.approx(2.0, abs=0.1)


@pytest.mark.slow
def test_listen_gives_the_same_turn_as_the_file() -> None:
    from resinhr.perception import perceive_file

    rate = 48000
    x = np.concatenate([hiss(0.8, rate), clip16("Front_Center"), hiss(1.5, rate, 2)])
    clock = VirtualClock()
    turn = listen(stream(x, rate, clock), clock, source_rate=rate)
    direct = perceive_file(alsa_clip("Front_Center"))
    assert word_errors("front center", turn.transcript) == word_errors("front center", direct.transcript) == (0, 2)
    assert turn.duration == pytest.approx(direct.duration, abs=0.15)
    assert turn.arousal == pytest.approx(direct.arousal, abs=2.0)
    assert turn.evidence["live"]["ended_by"] == "silence"


# --- NAO: a stand-in ALAudioDevice over the real qi protocol ---------------------------------------


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class StandInAudioDevice:
    """Plays a recording to a subscriber as NAO does: processRemote(1, n, [sec, usec], int16 bytes)."""

    def __init__(self, robot_session: object, samples: np.ndarray, rate: int = 16000, stop_after: bool = False):
        self._session = robot_session
        self._samples = samples
        self._rate = rate
        self._stop_after = stop_after
        self.preferences: list[tuple[str, int, int, int]] = []
        self.subscribed: list[str] = []
        self.unsubscribed: list[str] = []
        self.sent = 0
        self._stop = threading.Event()
        self.thread: threading.Thread | None = None

    def setClientPreferences(self, name: str, rate: int, channels: int, deinterleave: int) -> None:  # noqa: N802
        self.preferences.append((name, int(rate), int(channels), int(deinterleave)))

    def subscribe(self, name: str) -> None:
        self.subscribed.append(name)
        client = self._session.service(name)  # type: ignore[attr-defined]
        self.thread = threading.Thread(target=self._play, args=(client,), daemon=True)
        self.thread.start()

    def unsubscribe(self, name: str) -> None:
        self.unsubscribed.append(name)
        self._stop.set()

    def _play(self, client: object) -> None:
        n = int(BUFFER_S * self._rate)
        for i in range(0, len(self._samples), n):
            if self._stop.is_set():
                return
            chunk = self._samples[i : i + n].astype("<i2")
            t = i / self._rate
            client.processRemote(1, len(chunk), [int(t), int((t % 1) * 1e6)], chunk.tobytes())  # type: ignore[attr-defined]
            self.sent += 1
            time.sleep(0.005)  # faster than real time, but not a flood
        if not self._stop_after:
            while not self._stop.wait(0.05):
                client.processRemote(1, n, [0, 0], np.zeros(n, dtype="<i2").tobytes())  # type: ignore[attr-defined]


@pytest.fixture
def robot():  # type: ignore[no-untyped-def]
    qi = pytest.importorskip("qi")
    url = f"tcp://127.0.0.1:{free_port()}"
    session = qi.Session()
    session.listenStandalone(url)
    yield session, url
    session.close()


def _speech_16k() -> np.ndarray:
    import soxr

    x = clip16("Front_Left").astype(np.float32) / 32768
    y = soxr.resample(x, 48000, 16000)
    pad = np.zeros(int(0.6 * 16000), dtype=np.float32)
    return (np.concatenate([pad, y, pad, pad]) * 32767).astype(np.int16)


def test_nao_microphone_streams_real_buffers_over_qi(robot) -> None:  # type: ignore[no-untyped-def]
    from resinhr.perception.nao_mic import NaoMicrophone

    session, url = robot
    samples = _speech_16k()
    device = StandInAudioDevice(session, samples)
    session.registerService("ALAudioDevice", device)
    cfg = PerceptionConfig(live_end_silence_s=0.5)
    clock = VirtualClock()
    with NaoMicrophone(url, cfg) as mic:
        cap = capture_utterance(mic.buffers(), clock, cfg)
        received = mic.received
    assert device.preferences == [(cfg.nao_client_name, 16000, 3, 0)]  # front microphone, 16 kHz
    assert device.subscribed == device.unsubscribed == [cfg.nao_client_name]
    assert cap.ended_by == "silence" and received >= 8
    # the bytes crossed the protocol intact: the captured audio is the recording's
    a = round(cap.stream_start * 16000)
    expected = samples[a : a + len(cap.audio.samples)].astype(np.float32) / 32768
    assert np.corrcoef(expected, cap.audio.samples)[0, 1] > 0.999
    assert cap.speech_onset == pytest.approx(0.6, abs=0.15)


@pytest.mark.slow
def test_listen_on_nao_gives_a_user_turn(robot) -> None:  # type: ignore[no-untyped-def]
    from resinhr.perception.nao_mic import NaoMicrophone

    session, url = robot
    session.registerService("ALAudioDevice", StandInAudioDevice(session, _speech_16k()))
    cfg = PerceptionConfig(live_end_silence_s=0.5)
    with NaoMicrophone(url, cfg) as mic:
        turn = listen(mic.buffers(), VirtualClock(), cfg)
    assert turn.transcript.lower().startswith("front left")
    assert 1.0 < turn.duration < 1.8


def test_nao_that_stops_sending_is_an_error(robot) -> None:  # type: ignore[no-untyped-def]
    from resinhr.perception.nao_mic import NaoMicrophone

    session, url = robot
    session.registerService("ALAudioDevice", StandInAudioDevice(session, hiss(0.5, 16000), stop_after=True))
    cfg = PerceptionConfig(live_buffer_timeout_s=0.4)
    t = time.monotonic()
    with NaoMicrophone(url, cfg) as mic, pytest.raises(AudioDeviceError, match=r"no audio for 0\.4 s"):
        capture_utterance(mic.buffers(), VirtualClock(), cfg)
    assert time.monotonic() - t < 5


def test_unreachable_robot_is_a_clear_error() -> None:
    pytest.importorskip("qi")
    from resinhr.perception.nao_mic import NaoMicrophone

    with pytest.raises(AudioDeviceError, match="cannot reach NAOqi"):
        NaoMicrophone(f"tcp://127.0.0.1:{free_port()}").__enter__()


# --- reading the utterance while its end is being confirmed --------------------------------------


def _mono16k(name: str) -> np.ndarray:
    import soxr

    x = clip16(name).astype(np.float32) / 32768.0
    return soxr.resample(x if x.ndim == 1 else x.mean(axis=1), 48000, 16000).astype(np.float32)


def _feed(det, early, x: np.ndarray, block_s: float = 0.1) -> None:  # type: ignore[no-untyped-def]
    n = int(block_s * 16000)
    for i in range(0, len(x), n):
        if det.push(x[i : i + n]):
            return
        early.watch(det)
    det.finish()


@pytest.mark.slow
def test_a_reading_begun_in_the_pause_is_the_turns_reading() -> None:
    from resinhr.perception import get_perceiver
    from resinhr.perception.audio import audio_from_array
    from resinhr.perception.live import EarlyReading, UtteranceDetector

    cfg = PerceptionConfig()
    perceiver = get_perceiver(cfg)
    rng = np.random.default_rng(3)
    quiet = lambda s: rng.normal(0, 0.0005, int(s * 16000)).astype(np.float32)  # noqa: E731
    x = np.concatenate([quiet(0.5), _mono16k("Front_Center"), quiet(1.2)])
    det, early = UtteranceDetector(cfg), EarlyReading(perceiver, cfg)
    began: list[float] = []
    watch = early.watch

    def watching(d):  # type: ignore[no-untyped-def]
        watch(d)
        if early._job is not None and not began:
            began.append(d.trailing_silence_s)

    early.watch = watching  # type: ignore[method-assign]
    _feed(det, early, x)
    assert det.ended_by == "silence"
    assert began and cfg.live_early_s <= began[0] < cfg.live_end_silence_s  # begun in the pause
    turn, ahead = early.read(det)
    assert ahead is not None and ahead >= 0
    # the same reading as the completed utterance read at its end
    final = perceiver.perceive(audio_from_array(det.utterance()[0], 16000, cfg, source="live"))
    assert turn.transcript == final.transcript and "center" in turn.transcript.lower()
    assert turn.emotion == final.emotion
    assert turn.duration == pytest.approx(final.duration, abs=0.05)
    early.close()


def test_speech_that_resumes_after_the_pause_is_read_whole() -> None:
    from resinhr.perception.live import EarlyReading, UtteranceDetector

    class Counting:
        """Stands in for the perceiver: records what it was given to read."""

        def __init__(self) -> None:
            self.lengths: list[int] = []

        def perceive(self, audio):  # type: ignore[no-untyped-def]
            self.lengths.append(len(audio.samples))
            return ("read", len(audio.samples))

    cfg = PerceptionConfig()
    reader = Counting()
    rng = np.random.default_rng(4)
    quiet = lambda s: rng.normal(0, 0.0005, int(s * 16000)).astype(np.float32)  # noqa: E731
    word = _mono16k("Front_Center")
    x = np.concatenate([quiet(0.5), word, quiet(0.5), word, quiet(1.2)])  # a 0.5 s pause mid-utterance
    det, early = UtteranceDetector(cfg), EarlyReading(reader, cfg)
    _feed(det, early, x)
    turn, _ = early.read(det)
    assert len(reader.lengths) >= 2  # the pause was read early, then the whole (early again or at the end)
    assert turn == ("read", reader.lengths[-1]) and reader.lengths[-1] > reader.lengths[0] + len(word) // 2
    early.close()


def test_no_early_reading_when_switched_off() -> None:
    from resinhr.perception.live import EarlyReading, UtteranceDetector

    cfg = PerceptionConfig(live_early_s=None)
    calls: list[int] = []

    class Reader:
        def perceive(self, audio):  # type: ignore[no-untyped-def]
            calls.append(1)
            return "read"

    rng = np.random.default_rng(5)
    x = np.concatenate(
        [
            rng.normal(0, 0.0005, 8000).astype(np.float32),
            _mono16k("Front_Center"),
            rng.normal(0, 0.0005, 20000).astype(np.float32),
        ]
    )
    det, early = UtteranceDetector(cfg), EarlyReading(Reader(), cfg)
    _feed(det, early, x)
    assert calls == []  # nothing read before the end
    assert early.read(det) == ("read", None) and calls == [1]
    early.close()


# --- ending an utterance on a finished reading ------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "finished"),
    [
        ("Front center.", True),
        ("Rear left", True),  # Whisper's full stop is not required
        ("I went to the", False),
        ("I was thinking that maybe,", False),
        ("and then...", False),
        ("So I told him and", False),
        ("um", False),
        ("", False),
        ("Wait.", False),  # "Wait, can I ask you something?" read at its comma
        ("Hey!", False),
        ("I can't wait.", True),  # an opening word that closes a sentence
        ("Thanks.", True),
        ("No.", True),
        ("...", False),
    ],
)
def test_reads_finished(text: str, finished: bool) -> None:
    from resinhr.perception.live import reads_finished

    assert reads_finished(text) is finished


class _Reads:
    """Stands in for the perceiver: answers ``text`` for every reading, and counts them."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.calls = 0

    def perceive(self, audio):  # type: ignore[no-untyped-def]
        from types import SimpleNamespace

        self.calls += 1
        return SimpleNamespace(transcript=self.text)


def _until_end(det, early, x: np.ndarray, block_s: float = 0.032) -> float:  # type: ignore[no-untyped-def]
    """Feed blocks, waiting for each reading to finish (a fast reader); the trailing silence at
    the end decision, s."""
    n = int(block_s * 16000)
    for i in range(0, len(x), n):
        if det.push(x[i : i + n]):
            break
        early.watch(det)
        if early._job is not None:
            early._job[1].exception()  # the reading is ready before the next block
        if early.finished(det):
            det.finish("reading")
            break
    else:
        det.finish()
    return det.trailing_silence_s


@pytest.mark.parametrize(("text", "ended_by"), [("Front center.", "reading"), ("Front center and", "silence")])
def test_a_finished_sentence_ends_after_the_quick_silence(text: str, ended_by: str) -> None:
    from resinhr.perception.live import EarlyReading, UtteranceDetector

    cfg = PerceptionConfig()
    rng = np.random.default_rng(6)
    quiet = lambda s: rng.normal(0, 0.0005, int(s * 16000)).astype(np.float32)  # noqa: E731
    x = np.concatenate([quiet(0.5), _mono16k("Front_Center"), quiet(1.5)])
    det, early = UtteranceDetector(cfg), EarlyReading(_Reads(text), cfg)
    silence = _until_end(det, early, x)
    assert det.ended_by == ended_by
    assert cfg.live_quick_end_s is not None
    if ended_by == "reading":
        # at the quick end (one 32 ms block of slack), well before live_end_silence_s
        assert cfg.live_quick_end_s <= silence < cfg.live_quick_end_s + 0.07
        # the audio read is the utterance's: its missing silence completed, as the reading had it
        samples = det.utterance()[0]
        assert len(samples) == len(det.utterance(complete_tail=True)[0])
    else:
        assert silence >= cfg.live_end_silence_s
    turn, ahead = early.read(det)
    assert turn.transcript == text and ahead is not None  # the reading of the pause, not a new one
    early.close()


def test_quick_end_switched_off_waits_for_the_silence() -> None:
    from resinhr.perception.live import EarlyReading, UtteranceDetector

    cfg = PerceptionConfig(live_quick_end_s=None)
    rng = np.random.default_rng(7)
    quiet = lambda s: rng.normal(0, 0.0005, int(s * 16000)).astype(np.float32)  # noqa: E731
    x = np.concatenate([quiet(0.5), _mono16k("Front_Center"), quiet(1.5)])
    det, early = UtteranceDetector(cfg), EarlyReading(_Reads("Front center."), cfg)
    assert _until_end(det, early, x) >= cfg.live_end_silence_s and det.ended_by == "silence"
    early.close()


def test_a_stale_reading_not_begun_is_dropped_for_the_newer_pause() -> None:
    """Readings queue on one thread: while one runs, a newer pause replaces the queued one."""
    from resinhr.perception.live import EarlyReading, UtteranceDetector

    gate = threading.Event()

    class Slow(_Reads):
        def perceive(self, audio):  # type: ignore[no-untyped-def]
            gate.wait(5)
            return super().perceive(audio)

    cfg = PerceptionConfig()
    rng = np.random.default_rng(8)
    quiet = lambda s: rng.normal(0, 0.0005, int(s * 16000)).astype(np.float32)  # noqa: E731
    word = _mono16k("Front_Center")
    # three pauses of 0.3 s (each read early), then the end; the first reading is held until the end
    x = np.concatenate([quiet(0.5), word, quiet(0.3), word, quiet(0.3), word, quiet(0.3), word, quiet(1.2)])
    reader = Slow("Front center and")
    det, early = UtteranceDetector(cfg), EarlyReading(reader, cfg)
    jobs = []
    n = int(0.032 * 16000)
    for i in range(0, len(x), n):
        if det.push(x[i : i + n]):
            break
        early.watch(det)
        if early._job is not None and (not jobs or jobs[-1] is not early._job[1]):
            jobs.append(early._job[1])
    gate.set()
    turn, _ = early.read(det)
    early.close()
    assert len(jobs) >= 4  # one reading asked for per pause (the clip has a short pause of its own)
    assert not jobs[0].cancelled()  # running when the next pause came: it finished
    assert all(j.cancelled() for j in jobs[1:-1])  # queued behind it, each replaced by a newer pause
    assert not jobs[-1].cancelled() and jobs[-1].done()
    assert reader.calls == 2 and turn.transcript == "Front center and"


def test_read_ahead_gives_buffers_in_order_waits_and_passes_errors_on() -> None:
    from resinhr.perception.live import MonoStream, ReadAhead

    gate = threading.Event()

    def source():  # type: ignore[no-untyped-def]
        yield np.ones(160, dtype=np.float32)
        gate.wait(5)  # a device that has not delivered the next buffer yet
        yield np.full(160, 2.0, dtype=np.float32)

    r = ReadAhead(MonoStream(source()))
    assert r.next()[0] == 1.0
    assert r.next(0.02) is ReadAhead.WAITING  # nothing yet: the caller can act in between
    gate.set()
    assert r.next(5)[0] == 2.0
    assert r.next(5) is None and r.ended and r.next() is None

    def failing():  # type: ignore[no-untyped-def]
        yield np.ones(160, dtype=np.float32)
        raise AudioDeviceError("the microphone delivered no audio for 3 s", "check it")

    r = ReadAhead(MonoStream(failing()))
    assert r.next(5)[0] == 1.0
    with pytest.raises(AudioDeviceError, match="no audio"):
        r.next(5)
    assert r.ended


def test_read_ahead_stops_reading_once_closed() -> None:
    from resinhr.perception.live import MonoStream, ReadAhead

    pulled: list[int] = []

    def source():  # type: ignore[no-untyped-def]
        for i in range(1000):
            pulled.append(i)
            time.sleep(0.005)
            yield np.zeros(160, dtype=np.float32)

    r = ReadAhead(MonoStream(source()))
    r.next(5)
    r.close()
    time.sleep(0.1)
    n = len(pulled)
    time.sleep(0.1)
    assert len(pulled) == n < 1000
