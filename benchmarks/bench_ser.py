"""Speech emotion recognition accuracy on a labelled corpus, without and with the online speaker baseline.

Runs the offline backend end to end (file → VAD → Whisper → voice features → cue profiles + words →
fusion) on every clip of a CSV with a header ``path,label,transcript,speaker,corpus``: voice
features against the population norms, then against each speaker's earlier clips only (in file
order). Prints UAR, accuracy, macro-F1, per-class recall, arousal and valence ordering, against the
issue's targets. A clip is scored by the decision among the corpus's classes (the field's closed-set
protocol, a forced choice); the turns' own seven-way decision is printed beside it. The default
corpus is the development set ``../shared/data/ser-dev/labels.csv`` (EmoDB, research use only:
nothing of it is stored by this script).

Every clip is measured once (VAD, Whisper, Praat: ``OfflinePerceiver.measure``) and then read as
often as a mode needs (``OfflinePerceiver.read``), so the extra modes cost little:

``--nested-loso``
    The free choices of the shipped model are put to a nested leave-one-speaker-out test: for each
    speaker, every candidate in ``CANDIDATES`` is scored on the *other* speakers, the best is taken,
    and only then is the held-out speaker scored with it. Printed per fold (which candidate was
    chosen, the held-out UAR) and pooled over the held-out speakers. A choice that changes between
    folds is fitted to the sample, not a property of the method.
``--orders N``
    The online baseline with the clips in N random orders (seeds 0..N-1) instead of file order:
    mean, SD and range of the UAR. With ``--nested-loso`` the online candidates are then chosen
    and scored over file order and these N orders together.
``--conditions``
    The same clips through a telephone channel (8 kHz, 300–3400 Hz), at −12 dB and +6 dB gain
    (clipped at full scale, as a converter would), and with white noise at 20 dB SNR: each measured
    again and read in both modes.

    .venv/bin/python benchmarks/bench_ser.py [CSV] [--limit N] [--json OUT] [--nested-loso] [--orders N] [--conditions]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import random
import statistics
import sys
import time
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine
from resinhr.core.config import PerceptionConfig
from resinhr.core.errors import ResinError
from resinhr.perception import cues
from resinhr.perception.audio import Audio, audio_from_array, load_audio
from resinhr.perception.offline import Measured, OfflinePerceiver
from resinhr.perception.ser_eval import Item, collect, corpus_classes, evaluate, nested_loso, row_metrics
from resinhr.perception.voice_model import CueModel

DEV = Path(__file__).resolve().parents[2] / "shared" / "data" / "ser-dev" / "labels.csv"
TARGETS = {"uar_population": 0.40, "uar_online": 0.50, "arousal_ordering": 0.95, "valence_ordering": 0.75}


# --- the candidates of the nested protocol: every choice of the shipped model made with data in view ---


def _cue_variants() -> dict[str, cues.CueSet]:
    """The shipped cue set, the alternatives its choices were made against (round 1's forms), and
    the literature-motivated changes tried since (each kept out of the default: none helped held out)."""
    shipped = cues.DEFAULT
    fear_low_hf = dict(shipped.profiles)
    for cue in ("alpha_ratio", "spectral_tilt"):  # fear on sadness's side of the spectral balance
        p = list(fear_low_hf[cue])
        p[cues.CLASSES.index("FEARFUL")] = 1.0
        fear_low_hf[cue] = tuple(p)
    no_effort = {k: v for k, v in shipped.arousal_cues.items() if k != "f1"}
    no_effort.update(alpha_ratio=-0.1, spectral_tilt=-0.1)  # arousal without the effort correlates
    # louder voices have less jitter and shimmer and more HNR (Brockmann et al. 2008, J. Voice 22(1)):
    # anger's effort would then read regular, not irregular, in these measures
    effort_vq = {k: list(v) for k, v in shipped.profiles.items()}
    a = cues.CLASSES.index("ANGRY")
    effort_vq["jitter"][a], effort_vq["shimmer"][a], effort_vq["hnr"][a] = -0.5, -0.5, 0.5
    # jitter and shimmer against population norms as no evidence, as loudness (channel, short clips)
    vq_weights = dict(shipped.cue_weights, jitter=(0.0, 0.5), shimmer=(0.0, 0.5))
    return {
        "shipped": shipped,
        "fear-low-hf": dataclasses.replace(shipped, profiles=fear_low_hf),
        "no-effort": dataclasses.replace(shipped, arousal_cues=no_effort),
        "effort-vq": dataclasses.replace(shipped, profiles={k: tuple(v) for k, v in effort_vq.items()}),
        "vq-not-vs-pop": dataclasses.replace(shipped, cue_weights=vq_weights),
    }


#: the baseline's free choices: the neutral-learning floor and the prior's weight in utterances
FLOORS = (0.1, 0.25, 0.5, 1.0)
PRIORS = (2.0, 3.0, 5.0)


def candidates(online: bool) -> dict[str, tuple[dict[str, Any], cues.CueSet]]:
    """name -> (PerceptionConfig overrides, cue set); the shipped default first."""
    shipped = PerceptionConfig()
    out: dict[str, tuple[dict[str, Any], cues.CueSet]] = {}
    for cname, cset in _cue_variants().items():
        if not online:
            out[cname] = ({}, cset)
            continue
        combos = [(shipped.baseline_neutral_floor, shipped.baseline_prior_weight)]
        combos += [(f, k) for f in FLOORS for k in PRIORS if (f, k) != combos[0]]
        for f, k in combos:
            out[f"{cname} floor={f:g} prior={k:g}"] = (
                {"baseline_neutral_floor": f, "baseline_prior_weight": k},
                cset,
            )
    return out


# --- recording conditions (item 3 of the issue): the same clips, another channel ---


def _speech_power(x: np.ndarray, rate: int) -> float:
    n = int(0.02 * rate)
    frames = x[: len(x) // n * n].reshape(-1, n).astype(np.float64)
    p = (frames**2).mean(axis=1)
    return float(p[p > p.max() * 1e-3].mean())  # frames within 30 dB of the loudest: the speech


def telephone(a: Audio, cfg: PerceptionConfig) -> Audio:
    from scipy.signal import butter, resample_poly, sosfilt

    x8 = resample_poly(a.samples.astype(np.float64), 1, 2)
    band = butter(4, (300.0, 3400.0), btype="bandpass", fs=8000, output="sos")
    return audio_from_array(sosfilt(band, x8).astype(np.float32), 8000, cfg, source=a.source + "#tel")


def gain(db: float) -> Callable[[Audio, PerceptionConfig], Audio]:
    def apply(a: Audio, cfg: PerceptionConfig) -> Audio:
        x = np.clip(a.samples * 10.0 ** (db / 20.0), -1.0, 1.0).astype(np.float32)
        return audio_from_array(x, a.sample_rate, cfg, source=a.source + f"#{db:+g}dB")

    return apply


def noise(snr_db: float) -> Callable[[Audio, PerceptionConfig], Audio]:
    def apply(a: Audio, cfg: PerceptionConfig) -> Audio:
        # the same noise for a clip on every run, wherever the corpus lies
        rng = np.random.default_rng(zlib.crc32(Path(a.source).name.encode()))
        sd = (_speech_power(a.samples, a.sample_rate) / 10.0 ** (snr_db / 10.0)) ** 0.5
        x = np.clip(a.samples + rng.normal(0.0, sd, a.samples.size), -1.0, 1.0).astype(np.float32)
        return audio_from_array(x, a.sample_rate, cfg, source=a.source + f"#snr{snr_db:g}")

    return apply


CONDITIONS: dict[str, Callable[[Audio, PerceptionConfig], Audio]] = {
    "telephone 8 kHz": telephone,
    "gain -12 dB": gain(-12.0),
    "gain +6 dB": gain(6.0),
    "white noise 20 dB SNR": noise(20.0),
}


# --- measuring once, reading many times ---


def measure_all(
    items: list[Item], perceiver: OfflinePerceiver, transform: Callable[[Audio, PerceptionConfig], Audio] | None = None
) -> dict[str, Measured | ResinError]:
    cfg = perceiver.config
    out: dict[str, Measured | ResinError] = {}
    for item in items:
        try:
            audio = load_audio(item.path, cfg)
            out[str(item.path)] = perceiver.measure(transform(audio, cfg) if transform else audio)
        except ResinError as e:
            out[str(item.path)] = e
    return out


def read_all(
    items: list[Item],
    measured: dict[str, Measured | ResinError],
    online: bool,
    overrides: dict[str, Any] | None = None,
    cue_set: cues.CueSet = cues.DEFAULT,
    closed: bool = True,
) -> dict[str, Any]:
    """One reading of every clip; ``closed``: scored among the corpus's classes (forced choice), the
    turns' own seven-way decisions beside it in ``open_set``."""
    reader = OfflinePerceiver(PerceptionConfig(**(overrides or {})), CueModel(cue_set=cue_set))
    classes = corpus_classes(items) if closed else None

    def perceive(path: Path, baseline: Any = None) -> Any:
        m = measured[str(path)]
        if isinstance(m, ResinError):
            raise m
        return reader.read(m, baseline)

    return evaluate(items, perceive, reader.new_baseline if online else None, classes).to_dict()


def _line(d: dict[str, Any]) -> str:
    recall = [v for v in d["recall"].values() if v is not None]
    ci = d.get("uar_95ci")
    return (
        f"UAR {d['uar']:.3f}" + (f" (95% CI {ci[0]:.3f}-{ci[1]:.3f})" if ci else "") + "  "
        f"accuracy {d['accuracy']:.3f}  macro-F1 {d['macro_f1']:.3f}  "
        f"arousal ordering {d['arousal_ordering']:.3f}  valence ordering {d['valence_ordering']:.3f}  "
        f"min recall {min(recall):.2f}"
    )


def shuffled(items: list[Item], orders: int) -> list[list[Item]]:
    """The clips in ``orders`` random orders (seeds 0..orders-1): each speaker's clips reordered."""
    out = []
    for seed in range(orders):
        s = list(items)
        random.Random(seed).shuffle(s)
        out.append(s)
    return out


def nested(
    items: list[Item], measured: dict[str, Measured | ResinError], online: bool, orders: int = 0
) -> dict[str, Any]:
    """Nested LOSO over ``candidates``; online, each candidate is read in file order and ``orders``
    random orders, their rows pooled: one order's luck would otherwise decide between settings."""
    mode = "online" if online else "population"
    cands = candidates(online)
    sequences = [items, *shuffled(items, orders)] if online else [items]
    runs = {
        name: [r for seq in sequences for r in read_all(seq, measured, online, o, c)["rows"]]
        for name, (o, c) in cands.items()
    }
    default = next(iter(cands))
    folds, pooled = nested_loso(runs, default)
    how = f", each read in {len(sequences)} clip orders" if len(sequences) > 1 else ""
    print(f"  nested LOSO, {mode} ({len(cands)} candidates{how}; chosen on 4 speakers, scored on the 5th):")
    for f in folds:
        m = f.held_out_metrics
        print(
            f"    held out {f.held_out}: chose {f.chosen!r} (UAR {f.training_uar:.3f} on the others)  "
            f"held-out UAR {m['uar']:.3f}  min recall {m['min_recall']:.2f}"
        )
    print(
        f"    pooled held-out: UAR {pooled['uar']:.3f}  accuracy {pooled['accuracy']:.3f}  "
        f"arousal ordering {pooled['arousal_ordering']:.3f}  valence ordering {pooled['valence_ordering']:.3f}  "
        f"min recall {pooled['min_recall']:.2f}"
    )
    chosen = sorted({f.chosen for f in folds})
    print(f"    choices: {'the same in every fold' if len(chosen) == 1 else 'CHANGE between folds'}: {chosen}")
    best_overall = max(runs, key=lambda c: row_metrics(runs[c])["uar"])
    fixed = row_metrics(runs[default])
    print(
        f"    for comparison: the shipped default, fixed (no choice), on the same rows: UAR {fixed['uar']:.3f};"
        f" the best candidate with every speaker in view: {best_overall!r}"
    )
    return {
        "candidates": list(cands),
        "folds": [dataclasses.asdict(f) for f in folds],
        "pooled": pooled,
        "shipped_fixed_uar": fixed["uar"],
        "stable": len(chosen) == 1,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("csv", nargs="?", default=str(DEV))
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--json", default=None, help="write every report here")
    ap.add_argument("--nested-loso", action="store_true", help="nested leave-one-speaker-out selection")
    ap.add_argument("--orders", type=int, default=0, help="the online baseline in this many random clip orders")
    ap.add_argument("--conditions", action="store_true", help="telephone band, gain and noise conditions")
    args = ap.parse_args()
    cfg = PerceptionConfig()
    perceiver = OfflinePerceiver(cfg)
    perceiver.warm_up()
    items = collect(args.csv)[: args.limit]
    print(f"machine: {machine()}")
    print(f"corpus: {args.csv} ({len(items)} clips, {len({i.speaker for i in items})} speakers)")
    t = time.perf_counter()
    measured = measure_all(items, perceiver)
    measure_s = time.perf_counter() - t
    lat = sorted(
        m.timings_s["vad"] + m.timings_s["asr"] + m.timings_s["prosody"]
        for m in measured.values()
        if isinstance(m, Measured)
    )
    print(f"measured in {measure_s:.0f} s (p50 {lat[len(lat) // 2]:.2f} s/clip)")
    out: dict[str, Any] = {}
    for mode in ("population", "online"):
        d = read_all(items, measured, mode == "online")
        out[mode] = d
        recall = {k: v for k, v in d["recall"].items() if v is not None}
        print(f"{mode:>10}: {_line(d)}  (targets: UAR {TARGETS['uar_' + mode]:.2f}, arousal 0.95, valence 0.75)")
        print("            recall: " + "  ".join(f"{k}={v:.2f}" for k, v in recall.items()))
        o = d["open_set"]
        print(
            f"            the turns' own 7-way decision (UNKNOWN included): UAR {o['uar']:.3f}  "
            f"accuracy {o['accuracy']:.3f}  macro-F1 {o['macro_f1']:.3f}"
        )
        print("            per speaker UAR: " + "  ".join(f"{k} {v['uar']:.2f}" for k, v in d["per_speaker"].items()))
    if args.nested_loso:
        out["nested"] = {m: nested(items, measured, m == "online", args.orders) for m in ("population", "online")}
    if args.orders:
        reads = [read_all(seq, measured, True) for seq in shuffled(items, args.orders)]
        uars, open_uars = [d["uar"] for d in reads], [d["open_set"]["uar"] for d in reads]
        sd = statistics.stdev(uars) if len(uars) > 1 else 0.0
        print(
            f"  online baseline over {args.orders} random clip orders: UAR mean {statistics.mean(uars):.3f}  "
            f"SD {sd:.3f}  range {min(uars):.3f}-{max(uars):.3f}  (file order {out['online']['uar']:.3f});  "
            f"the 7-way decision: mean {statistics.mean(open_uars):.3f}  range {min(open_uars):.3f}-{max(open_uars):.3f}"
        )
        out["orders"] = {"uar": uars, "mean": statistics.mean(uars), "sd": sd, "open_uar": open_uars}
    if args.conditions:
        out["conditions"] = {}
        for name, transform in CONDITIONS.items():
            m = measure_all(items, perceiver, transform)
            pop, onl = read_all(items, m, False), read_all(items, m, True)
            out["conditions"][name] = {"population": pop, "online": onl}
            print(
                f"  {name:>22}: population UAR {pop['uar']:.3f} ({pop['uar'] - out['population']['uar']:+.3f})  "
                f"online UAR {onl['uar']:.3f} ({onl['uar'] - out['online']['uar']:+.3f})  "
                f"arousal ordering {pop['arousal_ordering']:.3f} / {onl['arousal_ordering']:.3f}  "
                f"failures {len(pop['failures'])}"
            )
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=str), encoding="utf-8")
    print(f"machine at the end: {machine()}")


if __name__ == "__main__":
    main()
