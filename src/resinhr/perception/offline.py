"""The offline speech emotion backend: VAD → Whisper words → prosody → text affect → fusion.

Runs from registry packages alone. Every model is loaded once per process (``warm_up`` loads them
ahead of the first utterance, so that a live turn does not pay for it).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from resinhr.core.config import PerceptionConfig
from resinhr.core.errors import NoSpeechError
from resinhr.core.turn import UserTurn
from resinhr.perception import asr, vad
from resinhr.perception.audio import Audio
from resinhr.perception.fusion import fuse
from resinhr.perception.prosody import count_syllables, measure
from resinhr.perception.text_affect import analyze_text

RATE = 16000


class OfflinePerceiver:
    """Reads a user's utterance with faster-whisper, Silero VAD, Praat, VADER and NRC."""

    name = "offline"

    def __init__(self, config: PerceptionConfig | None = None) -> None:
        self.config = config or PerceptionConfig()

    def warm_up(self) -> None:
        """Load every model and run each once: their first call allocates (about 0.5 s here)."""
        quiet = np.random.default_rng(0).normal(0.0, 1e-3, RATE).astype(np.float32)
        vad.speech_regions(quiet, self.config)
        asr.transcribe(quiet[: RATE // 2], config=self.config)
        measure(quiet, 0.0, 1.0, 1, self.config)
        analyze_text("warm up", self.config.fusion)

    def perceive(self, audio: Audio) -> UserTurn:
        cfg = self.config
        t0 = time.perf_counter()
        regions = vad.speech_regions(audio.samples, cfg)
        t1 = time.perf_counter()
        if not regions:
            raise NoSpeechError(
                f"{audio.source}: no speech found in {audio.duration:.1f} s of sound "
                "(the voice activity detector found none)",
                "give a recording of someone speaking, or lower perception.vad_threshold",
            )
        start, end = regions[0].start, regions[-1].end
        a0, a1 = max(0.0, start - cfg.asr_pad_s), min(audio.duration, end + cfg.asr_pad_s)
        rec = asr.transcribe(audio.crop(a0, a1), offset=a0, config=cfg)
        t2 = time.perf_counter()
        if not rec.words:
            raise NoSpeechError(
                f"{audio.source}: no words recognised in {end - start:.1f} s of voice-like sound",
                "speak clearly and closer to the microphone, or check the recording",
            )
        prosody = measure(audio.samples, start, end, count_syllables(rec.text), cfg)
        t3 = time.perf_counter()
        text = analyze_text(rec.text, cfg.fusion)
        fused = fuse(prosody, text, cfg.fusion)
        t4 = time.perf_counter()
        evidence: dict[str, Any] = dict(fused.evidence)
        evidence["vad_regions"] = [[round(r.start, 3), round(r.end, 3)] for r in regions]
        evidence["language_probability"] = round(rec.language_probability, 4)
        evidence["timings_s"] = {
            "vad": round(t1 - t0, 4), "asr": round(t2 - t1, 4), "prosody": round(t3 - t2, 4),
            "affect": round(t4 - t3, 4), "total": round(t4 - t0, 4),
        }  # fmt: skip
        return UserTurn(
            transcript=rec.text,
            words=rec.words,
            language=rec.language,
            emotion=fused.emotion,
            emotion_confidence=fused.confidence,
            valence=fused.valence,
            arousal=fused.arousal,
            duration=round(end - start, 4),
            speech_start=round(start, 4),
            speech_end=round(end, 4),
            audio_duration=round(audio.duration, 4),
            prosody=prosody,
            backend=self.name,
            evidence=evidence,
        )
