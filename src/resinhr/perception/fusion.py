"""A transparent fusion of prosody and text affect into valence, arousal and one emotion.

1. Prosodic arousal and valence: 10·tanh(gain · Σ wᵢ·zᵢ) over the normalised features (z clipped);
   a feature that could not be measured drops out and the others are rescaled to the same total
   weight.
2. Arousal = weighted mean of prosodic and text arousal (arousal mostly from the voice), valence =
   weighted mean of text and prosodic valence (valence mostly from the words). Evidence that is
   missing (no emotion word, no voiced frame) drops out of the mean.
3. Emotion: each label has a (valence, arousal) prototype; its log-score is −d²/2σ² from the fused
   point plus ``lexicon_bonus`` times the share of the lexicon's emotion words naming it. The
   softmax of the scores gives the confidence; under ``unknown_below`` the label is UNKNOWN.

All weights, the prototypes and the thresholds are in ``FusionConfig``; ``evidence`` returns every
intermediate value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from resinhr.core.config import FusionConfig
from resinhr.core.emotion import Emotion
from resinhr.core.turn import Prosody, clamp_va
from resinhr.perception.text_affect import TextAffect


@dataclass(frozen=True)
class Fused:
    emotion: Emotion
    confidence: float
    valence: float
    arousal: float
    evidence: dict[str, Any] = field(default_factory=dict)


def prosodic_score(z: dict[str, float], weights: dict[str, float], cfg: FusionConfig) -> float | None:
    """10·tanh(gain·Σ w·z) over the features present; None when none of them was measured."""
    present = {k: w for k, w in weights.items() if k in z}
    if not present:
        return None
    total = sum(abs(w) for w in weights.values())
    have = sum(abs(w) for w in present.values())
    if have == 0:
        return None
    s = sum(w * max(-cfg.z_clip, min(cfg.z_clip, z[k])) for k, w in present.items()) * (total / have)
    return 10.0 * math.tanh(cfg.prosody_gain * s)


def _mean(parts: list[tuple[float, float | None]]) -> float:
    avail = [(w, v) for w, v in parts if v is not None and w > 0]
    if not avail:
        return 0.0
    return sum(w * v for w, v in avail) / sum(w for w, _ in avail)


def classify(
    valence: float, arousal: float, lexicon_shares: dict[str, float], cfg: FusionConfig
) -> tuple[Emotion, float, dict[str, float]]:
    """The emotion nearest the (valence, arousal) point, nudged by the lexicon; (label, p, all p)."""
    scores: dict[str, float] = {}
    for name, (pv, pa) in cfg.prototypes.items():
        d2 = (valence - pv) ** 2 + (arousal - pa) ** 2
        scores[name] = -d2 / (2.0 * cfg.prototype_sigma**2) + cfg.lexicon_bonus * lexicon_shares.get(name, 0.0)
    top = max(scores.values())
    exp = {k: math.exp(v - top) for k, v in scores.items()}
    z = sum(exp.values())
    probs = {k: round(v / z, 4) for k, v in exp.items()}
    best = max(probs, key=lambda k: probs[k])
    label = Emotion(best) if probs[best] >= cfg.unknown_below else Emotion.UNKNOWN
    return label, probs[best], probs


def fuse(prosody: Prosody | None, text: TextAffect, cfg: FusionConfig | None = None) -> Fused:
    cfg = cfg or FusionConfig()
    z = prosody.z if prosody is not None else {}
    a_pro = prosodic_score(z, cfg.arousal_features, cfg)
    v_pro = prosodic_score(z, cfg.valence_features, cfg)
    arousal = clamp_va(_mean([(cfg.arousal_prosody_weight, a_pro), (cfg.arousal_text_weight, text.arousal)]))
    valence = clamp_va(_mean([(cfg.valence_text_weight, text.valence), (cfg.valence_prosody_weight, v_pro)]))
    label, confidence, probs = classify(valence, arousal, text.lexicon_shares, cfg)
    evidence = {
        "arousal_prosody": None if a_pro is None else round(a_pro, 3),
        "arousal_text": text.arousal,
        "valence_text": text.valence,
        "valence_prosody": None if v_pro is None else round(v_pro, 3),
        "vader_compound": text.vader_compound,
        "lexicon_shares": text.lexicon_shares,
        "affect_words": list(text.affect_words),
        "class_probabilities": probs,
    }
    return Fused(label, confidence, round(valence, 3), round(arousal, 3), evidence)
