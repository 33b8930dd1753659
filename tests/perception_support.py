"""Shared helpers of the perception tests: real recordings and synthesized speech.

The alsa-utils clips (Debian package alsa-utils) are real voice recordings of channel names; the
pyannote.audio wheel ships 30 s of real telephone speech with a reference transcript; espeak-ng
(Debian package espeak-ng) synthesizes speech with chosen pitch and rate. scripts/setup.sh installs
the Debian packages.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

ALSA_DIR = Path("/usr/share/sounds/alsa")
ALSA_CLIPS = {
    "Front_Center": "front center",
    "Front_Left": "front left",
    "Front_Right": "front right",
    "Rear_Center": "rear center",
    "Rear_Left": "rear left",
    "Rear_Right": "rear right",
    "Side_Left": "side left",
    "Side_Right": "side right",
}


def alsa_clip(name: str) -> Path:
    p = ALSA_DIR / f"{name}.wav"
    if not p.is_file():
        pytest.skip(f"{p} missing: install the Debian package alsa-utils (scripts/setup.sh does)")
    return p


def espeak(text: str, path: Path, pitch: int = 50, speed: int = 160, voice: str = "en-us") -> Path:
    exe = shutil.which("espeak-ng")
    if exe is None:
        pytest.skip("espeak-ng missing: install the Debian package espeak-ng (scripts/setup.sh does)")
    subprocess.run(
        [exe, "-v", voice, "-p", str(pitch), "-s", str(speed), "-w", str(path), text],
        check=True,
        capture_output=True,
        timeout=30,
    )
    return path


def pyannote_sample() -> tuple[Path, Path]:
    """(sample.wav, sample.stm) from the pyannote.audio wheel, fetched once with pip and cached."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "resinhr-tests" / "pyannote"
    wav, stm = base / "sample.wav", base / "sample.stm"
    if wav.is_file() and stm.is_file():
        return wav, stm
    base.mkdir(parents=True, exist_ok=True)
    dl = base / "wheel"
    try:
        subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "download",
                "--no-deps",
                "--quiet",
                "-d",
                str(dl),
                "pyannote.audio",
            ],
            check=True,
            capture_output=True,
            timeout=180,
        )
    except (subprocess.CalledProcessError, subprocess.TimeoutExpired) as e:
        pytest.skip(f"cannot fetch the pyannote.audio wheel from the package registry: {e}")
    wheel = next(dl.glob("pyannote*.whl"))
    with zipfile.ZipFile(wheel) as z:
        wav.write_bytes(z.read("pyannote/audio/sample/sample.wav"))
        stm.write_bytes(z.read("pyannote/audio/sample/sample.stm"))
    shutil.rmtree(dl, ignore_errors=True)
    return wav, stm


def stm_transcript(stm: Path) -> tuple[str, float, float]:
    """Reference text, first start and last end of an STM file."""
    texts, starts, ends = [], [], []
    for line in stm.read_text(encoding="utf-8").splitlines():
        parts = line.split()
        if len(parts) >= 6:
            starts.append(float(parts[3]))
            ends.append(float(parts[4]))
            texts.append(" ".join(parts[5:]))
    return " ".join(texts), min(starts), max(ends)


def energy_span(x: np.ndarray, rate: int, floor_db: float = -40.0) -> tuple[float, float]:
    """Where 10 ms frames are within ``floor_db`` of the loudest: a model-free speech span."""
    n = rate // 100
    frames = x[: len(x) // n * n].reshape(-1, n).astype(np.float64)
    db = 10 * np.log10(np.mean(frames**2, axis=1) + 1e-12)
    on = np.nonzero(db > db.max() + floor_db)[0]
    return on[0] * n / rate, (on[-1] + 1) * n / rate
