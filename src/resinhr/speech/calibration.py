"""Fitting the duration model from speech, and where fits are kept.

A fit is keyed by engine (name and version, e.g. ``espeak-ng 1.52.0``) and voice. Lookup order:
an explicit file, then the user's fits (``$XDG_DATA_HOME/resinhr/speech/duration_fits.json``), then
the fits shipped in the package; when no fit matches the engine exactly, the same voice on another
version of the engine is used, and the model's ``origin`` says so.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from resinhr.core.errors import SpeechError
from resinhr.core.speech import VoiceSettings
from resinhr.speech.corpus import CorpusItem
from resinhr.speech.duration import DurationFit, DurationModel, design_row, fit_coefficients, fit_key
from resinhr.speech.features import text_features
from resinhr.speech.prosody import prosody_for
from resinhr.speech.protocol import TTS

FITS_FILE = "duration_fits.json"


@dataclass(frozen=True, slots=True)
class Sample:
    text: str
    voice: VoiceSettings
    duration: float
    held_out: bool


def user_fits_path() -> Path:
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "resinhr" / "speech" / FITS_FILE


def _extra_voices(item: CorpusItem) -> list[VoiceSettings]:
    # A second rendering at a contrasting emotion widens the rates and pauses the fit sees.
    contrast = ("SAD", "ANGRY", "NEUTRAL", "SURPRISED")[item.index % 4]
    return [prosody_for(contrast)]


def collect_samples(
    tts: TTS,
    items: Sequence[CorpusItem],
    voice: str = "en-us",
    contrast: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> list[Sample]:
    """Durations of the corpus as the backend speaks it: synthesized when it can, else spoken."""
    samples = []
    for n, item in enumerate(items):
        voices = [item.voice(voice)] + ([v.with_(voice=voice) for v in _extra_voices(item)] if contrast else [])
        for v in voices:
            if tts.can_synthesize:
                dur = tts.synthesize(item.text, v).duration
            else:
                dur = tts.speak(item.text, v).clip.duration
            samples.append(Sample(item.text, v, dur, item.held_out))
        if progress is not None:
            progress(n + 1, len(items))
    return samples


def evaluate(model: DurationModel, samples: Iterable[Sample]) -> dict[str, float]:
    ape = []
    for s in samples:
        ape.append(abs(model.predict(s.text, s.voice) - s.duration) / s.duration)
    if not ape:
        return {"n": 0}
    a = np.asarray(ape)
    return {
        "n": len(a),
        "mape_pct": round(100 * float(a.mean()), 2),
        "p90_ape_pct": round(100 * float(np.percentile(a, 90)), 2),
        "max_ape_pct": round(100 * float(a.max()), 2),
    }


def fit_from_samples(samples: Sequence[Sample], engine: str, voice: str) -> DurationFit:
    train = [s for s in samples if not s.held_out]
    test = [s for s in samples if s.held_out]
    coefs = fit_coefficients([design_row(text_features(s.text), s.voice) for s in train], [s.duration for s in train])
    fit = DurationFit(engine, voice, coefs)
    model = DurationModel(fit)
    stats: dict[str, Any] = {
        "train": evaluate(model, train),
        "held_out": evaluate(model, test),
        "sentences": len({s.text for s in samples}),
        "fitted_at": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }
    return DurationFit(engine, voice, coefs, stats=stats)


def _read(path: Path) -> dict[str, DurationFit]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}
    except (OSError, ValueError) as e:
        raise SpeechError(
            f"duration fits in {path} cannot be read: {e}", "delete the file and calibrate again"
        ) from None
    fits = {}
    for entry in data.get("fits", []):
        fit = DurationFit.from_dict(entry)
        fits[fit.key] = fit
    return fits


def packaged_fits() -> dict[str, DurationFit]:
    with resources.as_file(resources.files("resinhr.speech").joinpath(f"data/{FITS_FILE}")) as p:
        return _read(Path(p))


def save_fit(fit: DurationFit, path: Path | None = None) -> Path:
    """Add or replace the fit in the store (the user's by default); returns the file written."""
    path = path or user_fits_path()
    fits = _read(path)
    fits[fit.key] = fit
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"fits": [f.to_dict() for f in fits.values()]}, indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path


def load_model(engine: str, voice: str = "en-us", path: str | Path | None = None) -> DurationModel:
    """The best fit for this engine and voice (see the module doc for the order)."""
    sources: list[tuple[str, dict[str, DurationFit]]] = []
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise SpeechError(f"duration fit file {p} does not exist", "run `resinhr speech calibrate --out` first")
        sources.append((str(p), _read(p)))
    else:
        sources.append((str(user_fits_path()), _read(user_fits_path())))
    sources.append(("packaged", packaged_fits()))
    key = fit_key(engine, voice)
    for origin, fits in sources:
        if key in fits:
            return DurationModel(fits[key], origin)
    family = engine.split(" ")[0]
    for origin, fits in sources:
        for fit in fits.values():
            if fit.voice == voice and fit.engine.split(" ")[0] == family:
                return DurationModel(fit, f"{origin}, nearest fit {fit.key} for {key}")
    for origin, fits in sources:
        for fit in fits.values():
            return DurationModel(fit, f"{origin}, uncalibrated fallback {fit.key} for {key}")
    raise SpeechError(f"no duration fit for {key}", "run `resinhr speech calibrate`")
