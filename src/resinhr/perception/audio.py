"""Audio in: any common file format or a raw buffer, checked, mixed to mono and resampled to 16 kHz.

Everything the recogniser and the prosody measures see passes through here, so that a bad input is
refused once, with one message saying what was wrong and what to do: missing, empty, not audio,
truncated, too long, too short or silent. libsndfile reads WAV/FLAC/OGG/MP3; anything else (M4A,
WebM, …) goes through FFmpeg's decoders bundled with PyAV, which faster-whisper already needs.
"""

from __future__ import annotations

import io
import math
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from resinhr.core.config import PerceptionConfig
from resinhr.core.errors import AudioInputError

TARGET_RATE = 16000
_FRAME_S = 0.02


@dataclass(frozen=True)
class Audio:
    """Mono float32 samples in [-1, 1] at ``sample_rate`` (16 kHz), and where they came from."""

    samples: np.ndarray
    sample_rate: int
    source: str
    source_rate: int
    source_channels: int

    @property
    def duration(self) -> float:
        return len(self.samples) / self.sample_rate

    def crop(self, start: float, end: float) -> np.ndarray:
        a = max(0, round(start * self.sample_rate))
        b = min(len(self.samples), round(end * self.sample_rate))
        return self.samples[a:b]


def load_audio(source: str | Path | bytes, config: PerceptionConfig | None = None) -> Audio:
    """Read, check and convert an audio file (or its bytes). Raises AudioInputError on bad input."""
    cfg = config or PerceptionConfig()
    if isinstance(source, bytes):
        name, data = "<bytes>", source
    else:
        path = Path(source)
        name = str(path)
        if not path.exists():
            raise AudioInputError(f"audio file {name} does not exist", "check the path")
        if not path.is_file():
            raise AudioInputError(f"{name} is not a file", "give the path of an audio file")
        try:
            data = path.read_bytes()
        except OSError as e:
            raise AudioInputError(f"cannot read {name}: {e.strerror}", "check the file's permissions") from None
    if not data:
        raise AudioInputError(f"audio file {name} is empty (0 bytes)", "record or export the audio again")
    _check_wav_container(data, name)
    samples, rate, channels = _decode(data, name, cfg)
    return audio_from_array(samples, rate, cfg, source=name, channels=channels)


def audio_from_array(
    samples: np.ndarray,
    sample_rate: int,
    config: PerceptionConfig | None = None,
    source: str = "<buffer>",
    channels: int | None = None,
) -> Audio:
    """Check and convert raw samples: int16 or float, shape (n,) or (n, channels)."""
    cfg = config or PerceptionConfig()
    x = np.asarray(samples)
    if x.dtype == np.int16:
        x = x.astype(np.float32) / 32768.0
    elif x.dtype.kind in "iu":
        raise AudioInputError(f"{source}: unsupported sample type {x.dtype}", "give int16 or float samples")
    x = x.astype(np.float32, copy=False)
    if x.ndim == 2:
        channels = channels or x.shape[1]
        x = x.mean(axis=1, dtype=np.float32)
    elif x.ndim != 1:
        raise AudioInputError(f"{source}: samples must be 1-D or (frames, channels), got {x.shape}")
    channels = channels or 1
    if sample_rate <= 0:
        raise AudioInputError(f"{source}: sample rate {sample_rate} Hz is not positive")
    if x.size == 0:
        raise AudioInputError(f"{source} holds no samples (0 s of audio)", "record or export the audio again")
    if not np.isfinite(x).all():
        raise AudioInputError(f"{source} holds NaN or infinite samples", "the file is corrupt; export it again")
    duration = x.size / sample_rate
    _check_duration(duration, source, cfg)
    if sample_rate != TARGET_RATE:
        import soxr

        x = soxr.resample(x, sample_rate, TARGET_RATE, quality="HQ").astype(np.float32, copy=False)
    x = x - float(x.mean())  # a DC offset would read as loudness
    level = loudest_frame_dbfs(x, TARGET_RATE)
    if level < cfg.silence_dbfs:
        what = "all samples are zero" if level == -math.inf else f"loudest 20 ms at {level:.0f} dBFS"
        raise AudioInputError(
            f"{source} is silent ({what}; threshold {cfg.silence_dbfs:.0f} dBFS)",
            "check the microphone or its gain, or lower perception.silence_dbfs",
        )
    return Audio(x, TARGET_RATE, source, int(sample_rate), int(channels))


def loudest_frame_dbfs(x: np.ndarray, rate: int) -> float:
    """RMS level of the loudest 20 ms frame, in dB relative to full scale."""
    n = max(1, int(rate * _FRAME_S))
    usable = (len(x) // n) * n
    frames = x[:usable].reshape(-1, n) if usable else x.reshape(1, -1)
    rms = float(np.sqrt(np.max(np.mean(frames.astype(np.float64) ** 2, axis=1))))
    return -math.inf if rms <= 0 else 20.0 * math.log10(rms)


def _check_duration(duration: float, source: str, cfg: PerceptionConfig) -> None:
    if duration > cfg.max_duration_s:
        raise AudioInputError(
            f"{source} is {duration:.1f} s long, over the {cfg.max_duration_s:g} s cap",
            "cut it into utterances or raise perception.max_duration_s",
        )
    if duration < cfg.min_duration_s:
        raise AudioInputError(
            f"{source} is only {duration * 1000:.0f} ms long (minimum {cfg.min_duration_s:g} s)",
            "give a whole utterance",
        )


def _check_wav_container(data: bytes, name: str) -> None:
    """Refuse a RIFF/WAVE file whose data chunk promises more bytes than the file holds.

    libsndfile reads such a file without complaint and returns the samples that are there, so a
    cut-off recording would pass as a short one.
    """
    if len(data) < 12 or data[:4] not in (b"RIFF", b"RIFX") or data[8:12] != b"WAVE":
        if data[:4] in (b"RIFF", b"RIFX"):
            raise AudioInputError(f"{name} is a truncated RIFF file (no WAVE header)", "export it again")
        return
    order = "<" if data[:4] == b"RIFF" else ">"
    pos = 12
    while pos + 8 <= len(data):
        cid = data[pos : pos + 4]
        (size,) = struct.unpack(order + "I", data[pos + 4 : pos + 8])
        if cid == b"data":
            # 0 and 0xFFFFFFFF are what streaming writers leave when they cannot seek back
            if size not in (0, 0xFFFFFFFF) and pos + 8 + size > len(data):
                have = len(data) - pos - 8
                raise AudioInputError(
                    f"{name} is truncated: its header promises {size} bytes of audio, the file holds {have}",
                    "copy or export the recording again",
                )
            return
        pos += 8 + size + (size & 1)
    raise AudioInputError(f"{name} is a WAV file without audio data (truncated header)", "export it again")


def _decode(data: bytes, name: str, cfg: PerceptionConfig) -> tuple[np.ndarray, int, int]:
    import soundfile as sf

    try:
        info = sf.info(io.BytesIO(data))
    except (sf.LibsndfileError, RuntimeError, TypeError):
        return _decode_av(data, name, cfg)
    if info.samplerate > 0 and info.frames > 0:
        _check_duration(info.frames / info.samplerate, name, cfg)
    try:
        x, rate = sf.read(io.BytesIO(data), dtype="float32", always_2d=True)
    except (sf.LibsndfileError, RuntimeError) as e:
        raise AudioInputError(
            f"{name} is corrupt or truncated ({info.format} could not be decoded: {e})",
            "export the recording again",
        ) from None
    if info.frames > 0 and x.shape[0] < 0.98 * info.frames:
        raise AudioInputError(
            f"{name} is truncated: {x.shape[0]} of {info.frames} frames could be read", "export it again"
        )
    return x, int(rate), int(info.channels)


def _decode_av(data: bytes, name: str, cfg: PerceptionConfig) -> tuple[np.ndarray, int, int]:
    import av

    try:
        container = av.open(io.BytesIO(data), mode="r")
    except (av.error.FFmpegError, ValueError, OSError):
        raise AudioInputError(
            f"{name} is not an audio file (no decoder recognises it)",
            "give a WAV, FLAC, OGG, MP3, M4A or another common audio format",
        ) from None
    with container:
        streams = container.streams.audio
        if not streams:
            raise AudioInputError(f"{name} is not audio (it has no audio stream)", "give an audio file")
        stream = streams[0]
        rate = int(stream.rate or stream.codec_context.sample_rate or 0)
        channels = int(stream.codec_context.channels or 1)
        if stream.duration is not None and stream.time_base is not None:
            _check_duration(float(stream.duration * stream.time_base), name, cfg)
        elif container.duration:
            _check_duration(container.duration / 1_000_000, name, cfg)
        # mono float at the source rate: soxr does the resampling for every path alike
        resampler = av.AudioResampler(format="flt", layout="mono", rate=rate)
        chunks: list[np.ndarray] = []
        total = 0
        cap = int((cfg.max_duration_s + 1.0) * rate)
        try:
            for frame in container.decode(stream):
                for out in resampler.resample(frame):
                    arr = out.to_ndarray().reshape(-1)
                    chunks.append(arr)
                    total += arr.size
                if total > cap:
                    break
            for out in resampler.resample(None):
                chunks.append(out.to_ndarray().reshape(-1))
        except (av.error.FFmpegError, ValueError) as e:
            raise AudioInputError(f"{name} is corrupt or truncated ({e})", "export the recording again") from None
    if not chunks:
        raise AudioInputError(f"{name} holds no decodable audio", "export the recording again")
    return np.concatenate(chunks).astype(np.float32), rate, channels
