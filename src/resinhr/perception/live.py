"""Live speech in: capture one utterance from a stream of audio buffers and read it.

The source is any iterator of sample buffers (a microphone through sounddevice, NAO's front
microphone through ALAudioDevice, or a test's generator); time is an injected Clock. An utterance
starts once ``live_min_speech_s`` of speech has been heard (the ``live_pre_roll_s`` before it is
kept) and ends after ``live_end_silence_s`` of silence, when it reaches ``live_max_utterance_s``,
or when the source ends. Speech and silence come from the streamed Silero VAD, frame by frame.

In a chat the utterance is read while its end is still being confirmed (``EarlyReading``), and a
reading that is a finished sentence ends it after only ``live_quick_end_s`` of silence.
"""

from __future__ import annotations

import copy
import queue
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from resinhr.core.clock import Clock, RealClock
from resinhr.core.config import PerceptionConfig
from resinhr.core.errors import AudioDeviceError, NoSpeechError
from resinhr.core.turn import UserTurn
from resinhr.perception.audio import Audio, audio_from_array
from resinhr.perception.vad import RATE, WINDOW, StreamingVad


@dataclass(frozen=True, kw_only=True)
class Captured:
    """One utterance cut from a stream; times are seconds of stream audio."""

    audio: Audio
    stream_start: float  # where the kept audio starts in the stream
    speech_onset: float
    speech_offset: float
    ended_by: str  # "silence", "max_length", "end_of_stream" or "reading" (EarlyReading.finished)
    detected_at_clock: float
    started_at_clock: float


class UtteranceDetector:
    """Frame-by-frame end-of-utterance detection over 16 kHz mono buffers."""

    def __init__(self, config: PerceptionConfig | None = None) -> None:
        self.cfg = config or PerceptionConfig()
        self._vad = StreamingVad()
        self._chunks: list[np.ndarray] = []
        self._base = 0  # stream sample index of self._chunks[0][0]
        self._total = 0  # samples received
        self._windows = 0  # VAD windows judged
        self._run = 0  # consecutive speech windows while idle
        self._silence = 0  # consecutive silent windows while in speech
        self.onset: int | None = None  # first speech sample of the utterance
        self.last_speech_end = 0
        self.ended_by: str | None = None

    @property
    def in_speech(self) -> bool:
        return self.onset is not None and self.ended_by is None

    def _windows_for(self, seconds: float) -> int:
        return max(1, int(np.ceil(seconds * RATE / WINDOW)))

    def push(self, samples: np.ndarray) -> bool:
        """Add a buffer; True once the utterance is complete."""
        if self.ended_by is not None:
            return True
        x = np.asarray(samples, dtype=np.float32).reshape(-1)
        self._chunks.append(x)
        self._total += x.size
        cfg = self.cfg
        thr, neg = cfg.vad_threshold, max(cfg.vad_threshold - 0.15, 0.01)
        need_speech = self._windows_for(cfg.live_min_speech_s)
        need_silence = self._windows_for(cfg.live_end_silence_s)
        for p in self._vad.feed(x):
            w = self._windows
            self._windows += 1
            if self.onset is None:
                self._run = self._run + 1 if p >= thr else 0
                if self._run >= need_speech:
                    self.onset = (w - self._run + 1) * WINDOW
                    self.last_speech_end = (w + 1) * WINDOW
                continue
            if p >= thr:
                self._silence = 0
                self.last_speech_end = (w + 1) * WINDOW
            elif p < neg:
                self._silence += 1
            if self._silence >= need_silence:
                self.ended_by = "silence"
                return True
            if (w + 1) * WINDOW - self.onset >= cfg.live_max_utterance_s * RATE:
                self.ended_by = "max_length"
                return True
        if self.onset is None:
            self._trim_idle()
        return False

    def _trim_idle(self) -> None:
        # while nobody speaks only the pre-roll (and a run being confirmed) can still be needed
        keep = int((self.cfg.live_pre_roll_s + self.cfg.live_min_speech_s) * RATE) + 2 * WINDOW
        while self._chunks and self._total - (self._base + self._chunks[0].size) >= keep:
            self._base += self._chunks.pop(0).size

    def finish(self, why: str = "end_of_stream") -> str:
        """Close the utterance (at the end of the stream, or ``why`` it is over); returns why it ended."""
        if self.ended_by is None:
            self.ended_by = why
        return self.ended_by

    @property
    def received(self) -> int:
        """Stream samples received so far."""
        return self._total

    @property
    def trailing_silence_s(self) -> float:
        """Audio heard since the last speech window, s (0 before any speech)."""
        return 0.0 if self.onset is None else (self._total - self.last_speech_end) / RATE

    def utterance(self, complete_tail: bool = False) -> tuple[np.ndarray, int, int, int]:
        """(samples, first kept stream sample, speech onset, speech offset) of the utterance.

        ``complete_tail``: while the end is still being confirmed, the trailing silence not heard yet
        is zeros, so that the audio read early has the same length as the final one (an utterance
        ended by its reading is completed so too: it is the audio that was read)."""
        if self.onset is None:
            raise NoSpeechError("no speech was heard")
        start = max(self._base, self.onset - int(self.cfg.live_pre_roll_s * RATE))
        # enough trailing silence for the file VAD to close the last region (it needs
        # vad_min_silence_s of it), or the utterance would seem to run to the end of the capture
        cfg = self.cfg
        tail = int(min(cfg.live_end_silence_s, cfg.vad_min_silence_s + cfg.vad_pad_s + 0.1) * RATE)
        stop = min(self._total, self.last_speech_end + tail)
        buf = np.concatenate(self._chunks) if self._chunks else np.zeros(0, dtype=np.float32)
        out = buf[start - self._base : stop - self._base]
        missing = self.last_speech_end + tail - stop
        if (complete_tail or self.ended_by == "reading") and missing > 0:
            out = np.concatenate([out, np.zeros(missing, dtype=np.float32)])
        return out, start, self.onset, self.last_speech_end


#: last words after which a speaker is not done, whatever the pause: a conjunction, a preposition or
#: article waiting for its noun, a hesitation
_GOES_ON = frozenset(
    [
        "and",
        "but",
        "or",
        "so",
        "because",
        "if",
        "then",
        "that",
        "which",
        "who",
        "when",
        "while",
        "although",
        "though",
        "unless",
        "until",
        "than",
        "as",
        "like",
        "the",
        "a",
        "an",
        "my",
        "your",
        "his",
        "her",
        "our",
        "their",
        "its",
        "this",
        "these",
        "those",
        "to",
        "of",
        "for",
        "with",
        "at",
        "in",
        "on",
        "from",
        "by",
        "about",
        "into",
        "over",
        "under",
        "between",
        "after",
        "before",
        "through",
        "without",
        "is",
        "are",
        "was",
        "were",
        "am",
        "be",
        "been",
        "i",
        "you",
        "we",
        "they",
        "he",
        "she",
        "it",
        "um",
        "uh",
        "er",
        "erm",
        "hmm",
        "well",
    ]
)


#: words that, said alone before a pause, open an utterance more often than they are one: "Wait, can I
#: ask you something?" pauses at its comma, and Whisper writes the part before it as "Wait." (with a
#: full stop, since it cannot hear what follows). Said alone they still end on the full silence.
_OPENS = frozenset(["wait", "hey", "look", "listen", "actually", "oh", "okay", "ok", "sorry", "excuse", "hi", "now"])


def reads_finished(text: str) -> bool:
    """Whether a transcript reads as a finished utterance: not cut on a comma or an ellipsis, not on
    a word that announces more (``_GOES_ON``), and not one opening word alone (``_OPENS``).
    Whisper's final full stop is not required: with a fitted window it often leaves it out."""
    t = text.strip()
    if not t or t.endswith(("...", "…", ",", ";", ":", "-")):
        return False
    words = [w.strip(".!?\"'()") for w in t.lower().replace("’", "'").split()]
    words = [w for w in words if w]
    if not words or (len(words) == 1 and words[0] in _OPENS):
        return False
    return words[-1] not in _GOES_ON


class EarlyReading:
    """Reads an utterance while its end is still being confirmed.

    The detector ends an utterance after ``live_end_silence_s`` (0.8 s) of silence. Once
    ``live_early_s`` of a pause has passed, the utterance so far (the silence still to come as
    zeros) is read on one background thread. If the silence is then confirmed, that reading is the
    turn's, ready at or soon after the end; if it reads as a finished sentence (``reads_finished``)
    the utterance ends as soon as it is ready and ``live_quick_end_s`` of silence has passed
    (``finished``), without waiting for the rest of the silence. Speech that resumes makes it stale;
    the next pause is read after it (readings queue on the one thread, so the models are never used
    by two threads at once, and a queued stale reading is dropped before it starts).

    ``baseline`` is the speaker's voice baseline: a reading works on a copy, and only the reading
    that becomes the turn's is kept (``self.baseline``), so a stale reading never teaches it an
    utterance that was not one.
    """

    def __init__(
        self,
        perceiver: Any,
        config: PerceptionConfig,
        baseline: Any = None,
        on_read: Callable[[UserTurn], None] | None = None,
    ) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self.perceiver = perceiver
        self.cfg = config
        self.baseline = baseline
        #: called on the reading thread with each reading made in a pause, the moment it is ready
        #: (a chat evaluates its reply prompt from it); it must hand any long work to another thread
        self.on_read = on_read
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="resinhr-early-reading")
        self._job: tuple[tuple[int, int], Any, float] | None = None

    def watch(self, det: UtteranceDetector) -> None:
        """After each buffer: start reading the pause once the trailing silence is long enough."""
        after = self.cfg.live_early_s
        if after is None or not det.in_speech or det.trailing_silence_s < after:
            return
        assert det.onset is not None
        key = (det.onset, det.last_speech_end)
        if self._job is not None:
            if self._job[0] == key:
                return  # this pause is being read
            self._job[1].cancel()  # a stale reading not begun yet is dropped; a running one finishes
        samples = det.utterance(complete_tail=True)[0]
        self._job = (key, self._pool.submit(self._read, samples), time.perf_counter())

    def reading(self, det: UtteranceDetector) -> bool:
        """Whether this pause's reading has been started and may end the utterance early."""
        job = self._job
        return job is not None and det.in_speech and job[0] == (det.onset, det.last_speech_end)

    def finished(self, det: UtteranceDetector) -> bool:
        """True when this pause's reading is ready, reads as a finished sentence, and
        ``live_quick_end_s`` of silence has passed: the utterance is over (``det.finish("reading")``)."""
        quick = self.cfg.live_quick_end_s
        job = self._job
        if quick is None or job is None or not det.in_speech or det.trailing_silence_s < quick:
            return False
        if job[0] != (det.onset, det.last_speech_end) or not job[1].done() or job[1].cancelled():
            return False
        if job[1].exception() is not None:
            return False  # the confirmed end reads it again and reports the error
        turn = job[1].result()[0]
        return reads_finished(getattr(turn, "transcript", ""))

    def _read(self, samples: np.ndarray, early: bool = True) -> tuple[UserTurn, Any]:
        audio = audio_from_array(samples, RATE, self.cfg, source="live")
        if self.baseline is None:
            turn, learner = self.perceiver.perceive(audio), None
        else:
            learner = copy.deepcopy(self.baseline)
            turn = self.perceiver.perceive(audio, learner)
        if early and self.on_read is not None:
            self.on_read(turn)
        return turn, learner

    def read(self, det: UtteranceDetector) -> tuple[UserTurn, float | None]:
        """The completed utterance read: (turn, seconds its reading began before this call; None
        when it was read only now)."""
        job, self._job = self._job, None
        if job is not None and det.onset is not None and job[0] == (det.onset, det.last_speech_end):
            ahead = time.perf_counter() - job[2]
            turn, self.baseline = job[1].result()
            return turn, ahead
        if job is not None:
            job[1].cancel()
        # on the reading thread, after any stale reading still running there
        turn, learned = self._pool.submit(self._read, det.utterance()[0], False).result()
        if learned is not None:
            self.baseline = learned
        return turn, None

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


def _to_mono_float(buf: Any) -> np.ndarray:
    x = np.asarray(buf)
    if x.dtype == np.int16:
        x = x.astype(np.float32) / 32768.0
    x = x.astype(np.float32, copy=False)
    return x.mean(axis=1) if x.ndim == 2 else x.reshape(-1)


class MonoStream:
    """A source of buffers (int16 or float, mono or (n, channels), any rate) as 16 kHz mono float32,
    resampled on the fly; one stream can be read by several consumers in turn."""

    def __init__(self, source: Iterable[Any], rate: int = RATE) -> None:
        self._it: Iterator[Any] = iter(source)
        self._resampler = None
        if rate != RATE:
            import soxr

            self._resampler = soxr.ResampleStream(rate, RATE, 1, dtype="float32", quality="HQ")
        self.ended = False

    def __iter__(self) -> Iterator[np.ndarray]:
        return self

    def __next__(self) -> np.ndarray:
        x = self.next()
        if x is None:
            raise StopIteration
        return x

    def next(self) -> np.ndarray | None:
        """The next buffer, or None once the source has ended."""
        if self.ended:
            return None
        try:
            buf = next(self._it)
        except StopIteration:
            self.ended = True
            return None
        x = _to_mono_float(buf)
        return self._resampler.resample_chunk(x) if self._resampler is not None else x


class ReadAhead:
    """A ``MonoStream`` read on its own thread, so that a consumer can wait for the next buffer and
    still act in between (a live chat ends an utterance the moment its reading is ready, not when
    the next buffer happens to arrive). ``next`` gives buffers in order, None once the source has
    ended, or ``ReadAhead.WAITING`` when ``timeout`` passed first."""

    WAITING = np.zeros(0, dtype=np.float32)

    def __init__(self, stream: MonoStream) -> None:
        import threading

        self._stream = stream
        self._q: queue.Queue[np.ndarray | BaseException | None] = queue.Queue()
        self.ended = False
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._pump, name="resinhr-audio-in", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop reading the source (after the buffer being waited for, if any)."""
        self._closed.set()

    def _pump(self) -> None:
        try:
            while not self._closed.is_set():
                x = self._stream.next()
                self._q.put(x)
                if x is None:
                    return
        except BaseException as e:  # an audio device error reaches the consumer, not a dead thread
            self._q.put(e)

    def next(self, timeout: float | None = None) -> np.ndarray | None:
        if self.ended:
            return None
        try:
            x = self._q.get(timeout=timeout)
        except queue.Empty:
            return self.WAITING
        if isinstance(x, BaseException):
            self.ended = True
            raise x
        if x is None:
            self.ended = True
        return x


def capture_utterance(
    source: Iterable[Any],
    clock: Clock | None = None,
    config: PerceptionConfig | None = None,
    source_rate: int = RATE,
) -> Captured:
    """Read buffers (int16 or float, mono or (n, channels)) until one utterance is complete."""
    cfg = config or PerceptionConfig()
    clk = clock or RealClock()
    det = UtteranceDetector(cfg)
    t0 = clk.now()
    for x in MonoStream(source, source_rate):
        if det.push(x):
            break
        if not det.in_speech and clk.now() - t0 > cfg.live_start_timeout_s:
            raise NoSpeechError(
                f"no speech heard within {cfg.live_start_timeout_s:g} s",
                "speak towards the microphone, check its level, or raise perception.live_start_timeout_s",
            )
    else:
        if det.onset is None:
            raise NoSpeechError("the audio stream ended before anyone spoke", "check the audio source")
        det.finish()
    samples, start, onset, offset = det.utterance()
    audio = audio_from_array(samples, RATE, cfg, source="live")
    return Captured(
        audio=audio,
        stream_start=start / RATE,
        speech_onset=onset / RATE,
        speech_offset=offset / RATE,
        ended_by=det.ended_by or "end_of_stream",
        detected_at_clock=clk.now(),
        started_at_clock=t0,
    )


def listen(
    source: Iterable[Any],
    clock: Clock | None = None,
    config: PerceptionConfig | None = None,
    source_rate: int = RATE,
    perceiver: Any = None,
) -> UserTurn:
    """Capture one utterance from ``source`` and read it into a UserTurn.

    Word and speech times count from the start of the captured audio (the pre-roll included);
    ``evidence["live"]`` places that audio in the stream and says why the utterance ended.
    """
    from dataclasses import replace

    from resinhr.perception import get_perceiver

    cfg = config or PerceptionConfig()
    cap = capture_utterance(source, clock, cfg, source_rate)
    turn = (perceiver or get_perceiver(cfg)).perceive(cap.audio)
    evidence = dict(turn.evidence)
    evidence["live"] = {
        "ended_by": cap.ended_by,
        "stream_start_s": round(cap.stream_start, 4),
        "vad_onset_s": round(cap.speech_onset, 4),
        "vad_offset_s": round(cap.speech_offset, 4),
        "capture_clock_s": round(cap.detected_at_clock - cap.started_at_clock, 4),
    }
    return replace(turn, evidence=evidence)


def microphone_source(
    config: PerceptionConfig | None = None, device: int | str | None = None, block_s: float = 0.1
) -> tuple[Iterator[np.ndarray], int]:
    """Buffers from a local microphone (sounddevice / PortAudio) and their sample rate."""
    cfg = config or PerceptionConfig()
    try:
        import sounddevice as sd
    except (ImportError, OSError) as e:
        raise AudioDeviceError(
            f"cannot use the microphone: {e}",
            "pip install sounddevice and install PortAudio (Debian: libportaudio2)",
        ) from None
    try:
        info = sd.query_devices(device, "input")
    except (ValueError, sd.PortAudioError) as e:
        raise AudioDeviceError(
            f"no usable input device ({e})",
            "plug in a microphone or pass --device (list them: python -m sounddevice)",
        ) from None
    rate = int(info["default_samplerate"]) or RATE

    def gen() -> Iterator[np.ndarray]:
        q: queue.Queue[np.ndarray] = queue.Queue()

        def callback(indata: np.ndarray, frames: int, time: Any, status: Any) -> None:
            q.put(indata[:, 0].copy())

        try:
            stream = sd.InputStream(
                samplerate=rate,
                channels=1,
                dtype="float32",
                blocksize=int(rate * block_s),
                device=device,
                callback=callback,
            )
        except sd.PortAudioError as e:
            raise AudioDeviceError(f"cannot open the microphone: {e}", "check --device") from None
        with stream:
            while True:
                try:
                    yield q.get(timeout=cfg.live_buffer_timeout_s)
                except queue.Empty:
                    raise AudioDeviceError(
                        f"the microphone delivered no audio for {cfg.live_buffer_timeout_s:g} s",
                        "check that it is connected and not used by another program",
                    ) from None

    return gen(), rate
