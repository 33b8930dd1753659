"""Audio in: formats, rates, channels, and a clear error for each kind of bad input."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from perception_support import alsa_clip
from resinhr.core.config import PerceptionConfig
from resinhr.core.errors import AudioInputError, ResinError
from resinhr.perception.audio import TARGET_RATE, audio_from_array, load_audio, loudest_frame_dbfs


def tone(seconds: float, rate: int, freq: float = 220.0, amp: float = 0.3) -> np.ndarray:
    t = np.arange(int(seconds * rate)) / rate
    return (amp * np.sin(2 * math.pi * freq * t)).astype(np.float32)


def encode_av(path: Path, x: np.ndarray, rate: int, codec: str, fmt: str) -> Path:
    import av

    with av.open(str(path), "w", format=fmt) as out:
        stream = out.add_stream(codec, rate=rate, layout="mono")
        frame = av.AudioFrame.from_ndarray(x.reshape(1, -1), format="flt", layout="mono")
        frame.rate = rate
        for packet in stream.encode(frame):
            out.mux(packet)
        for packet in stream.encode(None):
            out.mux(packet)
    return path


def test_real_clip_is_resampled_to_16k_mono() -> None:
    a = load_audio(alsa_clip("Front_Left"))
    info = sf.info(str(alsa_clip("Front_Left")))
    assert (a.sample_rate, a.source_rate, a.source_channels) == (16000, 48000, 1)
    assert a.samples.dtype == np.float32 and a.samples.ndim == 1
    assert a.duration == pytest.approx(info.duration, abs=1e-3)


def test_stereo_44k_flac_becomes_mono_16k_with_same_pitch(tmp_path: Path) -> None:
    x = tone(1.0, 44100, 440.0)
    stereo = np.stack([x, x], axis=1)
    f = tmp_path / "s.flac"
    sf.write(str(f), stereo, 44100)
    a = load_audio(f)
    assert (a.source_rate, a.source_channels, a.sample_rate) == (44100, 2, TARGET_RATE)
    assert a.duration == pytest.approx(1.0, abs=1e-3)
    spectrum = np.abs(np.fft.rfft(a.samples))
    peak_hz = np.argmax(spectrum) * TARGET_RATE / len(a.samples)
    assert peak_hz == pytest.approx(440.0, abs=2.0)


@pytest.mark.parametrize(("suffix", "codec", "fmt"), [(".m4a", "aac", "mp4"), (".mp3", "libmp3lame", "mp3")])
def test_compressed_formats_decode(tmp_path: Path, suffix: str, codec: str, fmt: str) -> None:
    f = encode_av(tmp_path / f"x{suffix}", tone(1.5, 22050), 22050, codec, fmt)
    a = load_audio(f)
    assert a.source_rate == 22050
    assert a.duration == pytest.approx(1.5, abs=0.1)
    assert loudest_frame_dbfs(a.samples, TARGET_RATE) > -20


def test_bytes_input_equals_file_input() -> None:
    p = alsa_clip("Rear_Left")
    assert np.array_equal(load_audio(p.read_bytes()).samples, load_audio(p).samples)


def test_int16_buffer() -> None:
    x = (tone(0.5, 16000) * 32767).astype(np.int16)
    a = audio_from_array(x, 16000)
    assert a.samples.max() == pytest.approx(0.3, abs=0.01)


def _err(source: object, cfg: PerceptionConfig | None = None) -> str:
    with pytest.raises(AudioInputError) as e:
        load_audio(source, cfg)  # type: ignore[arg-type]
    msg = str(e.value)
    assert "\n" not in msg and e.value.hint, "errors are one line and say what to do"
    return msg


def test_missing_and_directory(tmp_path: Path) -> None:
    assert "does not exist" in _err(tmp_path / "nope.wav")
    assert "not a file" in _err(tmp_path)


def test_empty_file(tmp_path: Path) -> None:
    (tmp_path / "e.wav").write_bytes(b"")
    assert "empty (0 bytes)" in _err(tmp_path / "e.wav")


def test_not_audio(tmp_path: Path) -> None:
    (tmp_path / "t.wav").write_text("this is a text file, not a recording\n" * 20)
    assert "not an audio file" in _err(tmp_path / "t.wav")
    (tmp_path / "r.bin").write_bytes(np.random.default_rng(1).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    msg = _err(tmp_path / "r.bin")
    assert "not an audio file" in msg or "not audio" in msg


def test_truncated_wav(tmp_path: Path) -> None:
    data = alsa_clip("Front_Left").read_bytes()
    (tmp_path / "cut.wav").write_bytes(data[: len(data) // 3])
    msg = _err(tmp_path / "cut.wav")
    assert "truncated" in msg and "header promises" in msg
    (tmp_path / "hdr.wav").write_bytes(data[:30])
    assert "truncated" in _err(tmp_path / "hdr.wav")


def test_streamed_wav_with_unknown_size_is_accepted(tmp_path: Path) -> None:
    buf = io.BytesIO()
    sf.write(buf, tone(1.0, 16000), 16000, format="WAV", subtype="PCM_16")
    data = bytearray(buf.getvalue())
    pos = data.index(b"data")
    data[pos + 4 : pos + 8] = (0xFFFFFFFF).to_bytes(4, "little")  # what a writer that cannot seek leaves
    (tmp_path / "stream.wav").write_bytes(bytes(data))
    assert load_audio(tmp_path / "stream.wav").duration == pytest.approx(1.0, abs=0.01)


def test_silent_and_near_silent(tmp_path: Path) -> None:
    sf.write(str(tmp_path / "z.wav"), np.zeros((44100, 2)), 44100)
    assert "silent" in _err(tmp_path / "z.wav")
    sf.write(str(tmp_path / "hiss.wav"), tone(1.0, 16000, amp=1e-4), 16000)  # -83 dBFS
    assert "silent" in _err(tmp_path / "hiss.wav")
    # a DC offset alone is no sound
    sf.write(str(tmp_path / "dc.wav"), np.full(16000, 0.5, dtype=np.float32), 16000)
    assert "silent" in _err(tmp_path / "dc.wav")


def test_duration_cap_is_configurable(tmp_path: Path) -> None:
    sf.write(str(tmp_path / "long.wav"), tone(3.0, 16000), 16000)
    msg = _err(tmp_path / "long.wav", PerceptionConfig(max_duration_s=2.0))
    assert "over the 2 s cap" in msg and "max_duration_s" in msg
    assert load_audio(tmp_path / "long.wav", PerceptionConfig(max_duration_s=4.0)).duration == pytest.approx(3.0)


def test_too_short(tmp_path: Path) -> None:
    sf.write(str(tmp_path / "blip.wav"), tone(0.05, 16000), 16000)
    assert "only 50 ms" in _err(tmp_path / "blip.wav")


def test_nan_samples() -> None:
    x = tone(1.0, 16000)
    x[100] = np.nan
    with pytest.raises(AudioInputError, match="NaN"):
        audio_from_array(x, 16000)


def test_errors_are_resin_errors_with_exit_code_2() -> None:
    assert issubclass(AudioInputError, ResinError) and AudioInputError.exit_code == 2
