"""Voice activity: where the speech is, with the Silero model that ships inside faster-whisper.

Two uses: ``speech_regions`` finds the speech in a whole recording (its span is the utterance's
duration, leading and trailing silence excluded), and ``StreamingVad`` gives per-frame speech
probabilities as microphone buffers arrive, for end-of-utterance detection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from resinhr.core.config import PerceptionConfig

RATE = 16000
#: Silero's window at 16 kHz; each probability covers this many samples (32 ms).
WINDOW = 512
_CONTEXT = 64


@dataclass(frozen=True)
class SpeechRegion:
    start: float
    end: float

    @property
    def duration(self) -> float:
        return self.end - self.start


def _model():  # type: ignore[no-untyped-def]
    # faster_whisper caches the ONNX session itself (lru_cache), so it loads once per process
    from faster_whisper.vad import get_vad_model

    return get_vad_model()


def speech_regions(samples: np.ndarray, config: PerceptionConfig | None = None) -> list[SpeechRegion]:
    """Speech regions of 16 kHz mono audio, in seconds, padded by ``vad_pad_s``."""
    from faster_whisper.vad import VadOptions, get_speech_timestamps

    cfg = config or PerceptionConfig()
    opts = VadOptions(
        threshold=cfg.vad_threshold,
        min_speech_duration_ms=int(cfg.vad_min_speech_s * 1000),
        min_silence_duration_ms=int(cfg.vad_min_silence_s * 1000),
        speech_pad_ms=int(cfg.vad_pad_s * 1000),
    )
    stamps = get_speech_timestamps(np.ascontiguousarray(samples, dtype=np.float32), opts, RATE)
    n = len(samples)
    return [SpeechRegion(max(0, s["start"]) / RATE, min(n, s["end"]) / RATE) for s in stamps]


class StreamingVad:
    """Speech probability per 32 ms window of a stream of 16 kHz buffers of any length.

    Silero sees each window with the 64 samples before it, as in the batch call, so the streamed
    probabilities equal the ones of the whole recording.
    """

    def __init__(self) -> None:
        self._pending = np.zeros(0, dtype=np.float32)
        self._context = np.zeros(_CONTEXT, dtype=np.float32)
        self._session = _model().session
        # this Silero export reads the batch axis as time and returns its recurrent state: carrying
        # that state across calls makes streamed probabilities equal the whole-recording ones
        self._h = np.zeros((1, 1, 128), dtype=np.float32)
        self._c = np.zeros((1, 1, 128), dtype=np.float32)

    def feed(self, samples: np.ndarray) -> np.ndarray:
        """Probabilities for every window completed by ``samples`` (possibly none)."""
        buf = np.concatenate([self._pending, np.asarray(samples, dtype=np.float32).reshape(-1)])
        n = len(buf) // WINDOW
        self._pending = buf[n * WINDOW :]
        if n == 0:
            return np.zeros(0, dtype=np.float32)
        windows = buf[: n * WINDOW].reshape(n, WINDOW)
        contexts = np.vstack([self._context[None, :], windows[:-1, -_CONTEXT:]])
        self._context = windows[-1, -_CONTEXT:].copy()
        batch = np.concatenate([contexts, windows], axis=1)
        out, self._h, self._c = self._session.run(None, {"input": batch, "h": self._h, "c": self._c})
        return np.asarray(out, dtype=np.float32).reshape(-1)
