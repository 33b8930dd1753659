"""Step 1 of the alignment: the gesture time scale β from the segment's emotional rhythm.

    β = clip(1 + k_a·(a / 10) + k_r·(rate − 1), β_min, β_max)       (defaults k_a = −0.06, k_r = −0.2,
                                                                      β ∈ [0.9, 1.1])

with a the arousal on [-10, 10] and rate the voice's speaking-rate multiplier. Both coefficients are
≤ 0 (the config refuses others), so β never increases with arousal or with speech rate: aroused,
quick speech gets crisp, short gesture phases; calm, slow speech gets drawn-out ones. β scales
each phase's duration (T·αᵢ with T = β·T̂, see ``resinhr.timing.align``); strokes and the segment end
stay on the speech.
"""

from __future__ import annotations

import math

from resinhr.core.config import TimingConfig


def beta(arousal: float, rate: float = 1.0, config: TimingConfig | None = None) -> float:
    """β for a segment with this arousal ([-10, 10]) and speaking rate (multiplier, > 0)."""
    cfg = config or TimingConfig()
    if not (math.isfinite(arousal) and -10.0 <= arousal <= 10.0):
        raise ValueError(f"arousal must be on [-10, 10], got {arousal!r}")
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a positive number, got {rate!r}")
    raw = 1.0 + cfg.beta_arousal * (arousal / 10.0) + cfg.beta_rate * (rate - 1.0)
    return min(max(raw, cfg.beta_min), cfg.beta_max)
