"""Prosodic features of an utterance and their z-scores against population norms.

Measured with Praat (parselmouth) over the speech span: F0 level (median) and range (10th–90th
percentile, semitones), intensity variability, speech rate (syllables of the transcript per second
of speech), voice quality (harmonics-to-noise ratio) and spectral tilt (Hammarberg index: the
strongest 0–2 kHz band minus the strongest 2–5 kHz band; effortful, aroused voices are flatter).

Absolute loudness is left out on purpose: it depends on the microphone and its distance, not on
the speaker. The norms live in a JSON file (``data/prosody_norms.json`` unless configured) that
names its sources.
"""

from __future__ import annotations

import functools
import json
import math
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from resinhr.core.config import PerceptionConfig
from resinhr.core.errors import ConfigError
from resinhr.core.turn import Prosody

RATE = 16000
_VOWEL_GROUPS = re.compile(r"[aeiouy]+")
_OCTAVE_ERROR_ST = 10.0


@dataclass(frozen=True)
class Norms:
    name: str
    f0_hz: dict[str, tuple[float, float]]  # register -> (mean Hz, SD in semitones)
    features: dict[str, tuple[float, float]]  # feature -> (mean, SD)


@functools.cache
def _load_norms(path: str | None) -> Norms:
    try:
        if path is None:
            text = resources.files("resinhr.perception").joinpath("data/prosody_norms.json").read_text("utf-8")
        else:
            text = Path(path).read_text(encoding="utf-8")
        raw: dict[str, Any] = json.loads(text)
        f0 = {k: (float(v["mean_hz"]), float(v["sd_st"])) for k, v in raw["f0_median"].items()}
        feats = {k: (float(v["mean"]), float(v["sd"])) for k, v in raw["features"].items()}
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise ConfigError(
            f"prosody norms {path or 'prosody_norms.json'} cannot be read: {e}",
            "fix perception.norms_file or unset it for the packaged norms",
        ) from None
    missing = {"f0_range", "speech_rate", "intensity_sd", "hnr", "spectral_tilt"} - set(feats)
    if missing or "pooled" not in f0:
        raise ConfigError(
            f"prosody norms {path} lack {sorted(missing) or 'the pooled F0 register'}",
            "give every feature a mean and sd",
        )
    return Norms(str(raw.get("name", Path(path or "prosody_norms.json").stem)), f0, feats)


def load_norms(config: PerceptionConfig | None = None) -> Norms:
    cfg = config or PerceptionConfig()
    return _load_norms(cfg.norms_file)


def count_syllables(text: str) -> int:
    """English syllables from spelling: vowel groups, a silent final -e dropped, at least one a word.

    Digits count as one syllable per digit: the recogniser writes "5" for "five".
    """
    total = 0
    for word in re.findall(r"[A-Za-z']+|\d", text.lower()):
        if word.isdigit():
            total += 1
            continue
        w = word.replace("'", "")
        n = len(_VOWEL_GROUPS.findall(w))
        if w.endswith("e") and not w.endswith(("le", "ee", "ye")) and n > 1:
            n -= 1
        total += max(1, n)
    return total


def _hammarberg(x: np.ndarray, voiced_times: np.ndarray) -> float:
    """Mean Hammarberg index (dB) over 40 ms frames centred on voiced pitch frames."""
    n = int(0.04 * RATE)
    win = np.hanning(n)
    freqs = np.fft.rfftfreq(n, 1.0 / RATE)
    low = freqs <= 2000.0
    high = (freqs > 2000.0) & (freqs <= 5000.0)
    starts = (voiced_times * RATE).astype(int) - n // 2
    starts = starts[(starts >= 0) & (starts + n <= len(x))]
    if starts.size == 0:
        return math.nan
    frames = x[starts[:, None] + np.arange(n)[None, :]] * win
    power = np.abs(np.fft.rfft(frames, axis=1)) ** 2 + 1e-12
    db = 10.0 * np.log10(power)
    return float(np.mean(db[:, low].max(axis=1) - db[:, high].max(axis=1)))


def measure(
    samples: np.ndarray,
    start: float,
    end: float,
    syllables: int,
    config: PerceptionConfig | None = None,
) -> Prosody:
    """Measure the span [start, end] (seconds) of 16 kHz mono ``samples``."""
    import parselmouth

    cfg = config or PerceptionConfig()
    norms = load_norms(cfg)
    a, b = max(0, int(start * RATE)), min(len(samples), math.ceil(end * RATE))
    x = np.asarray(samples[a:b], dtype=np.float64)
    duration = max(len(x) / RATE, 1e-3)
    snd = parselmouth.Sound(x, RATE)
    pitch = snd.to_pitch(time_step=0.01, pitch_floor=cfg.pitch_floor_hz, pitch_ceiling=cfg.pitch_ceiling_hz)
    f0 = pitch.selected_array["frequency"]
    times = pitch.xs()
    voiced = f0 > 0
    voiced_fraction = float(voiced.mean()) if f0.size else 0.0
    if voiced.sum() >= 3:
        # frames an octave-ish away from the median are pitch-tracking errors (halving/doubling),
        # and would otherwise dominate the range
        semis = 12.0 * np.log2(f0[voiced] / np.median(f0[voiced]))
        clean = f0[voiced][np.abs(semis) < _OCTAVE_ERROR_ST]
        p10, p50, p90 = np.percentile(clean, [10, 50, 90])
        f0_median, f0_range = float(p50), float(12.0 * math.log2(p90 / p10))
    else:
        f0_median, f0_range = math.nan, math.nan
    if duration > 6.4 / cfg.pitch_floor_hz:
        intensity = snd.to_intensity(minimum_pitch=cfg.pitch_floor_hz, time_step=0.01).values[0]
        # frames within 30 dB of the peak: the speech, not the pauses between words
        loud = intensity[intensity > intensity.max() - 30.0]
        intensity_sd = float(loud.std()) if loud.size > 2 else math.nan
        hnr_values = snd.to_harmonicity_cc(time_step=0.01, minimum_pitch=cfg.pitch_floor_hz).values[0]
        hnr_values = hnr_values[hnr_values > -199.0]  # Praat marks unvoiced frames with -200
        hnr = float(hnr_values.mean()) if hnr_values.size else math.nan
    else:
        intensity_sd, hnr = math.nan, math.nan
    tilt = _hammarberg(x, times[voiced]) if voiced.any() else math.nan
    rate = syllables / duration if syllables > 0 else math.nan

    raw = {
        "f0_level": (f0_median, "f0"),
        "f0_range": (f0_range, "f0_range"),
        "speech_rate": (rate, "speech_rate"),
        "intensity_sd": (intensity_sd, "intensity_sd"),
        "hnr": (hnr, "hnr"),
        "spectral_tilt": (tilt, "spectral_tilt"),
    }
    z: dict[str, float] = {}
    for key, (value, norm_key) in raw.items():
        if math.isnan(value):
            continue  # a feature that could not be measured gives no evidence (not a zero)
        if norm_key == "f0":
            mean_hz, sd_st = norms.f0_hz.get(cfg.speaker_register, norms.f0_hz["pooled"])
            z[key] = round(12.0 * math.log2(value / mean_hz) / sd_st, 4)
        else:
            mean, sd = norms.features[norm_key]
            z[key] = round((value - mean) / sd, 4)
    return Prosody(
        f0_median_hz=round(f0_median, 2),
        f0_range_st=round(f0_range, 3),
        intensity_sd_db=round(intensity_sd, 3),
        speech_rate_syl_s=round(rate, 3),
        hnr_db=round(hnr, 3),
        spectral_tilt_db=round(tilt, 3),
        voiced_fraction=round(voiced_fraction, 3),
        register=cfg.speaker_register,
        norms=norms.name,
        z=z,
    )
