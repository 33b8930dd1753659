"""`resinhr perceive FILE`, `resinhr listen` and `resinhr eval ser DIR`: speech in, read for affect."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from resinhr.core.config import PerceptionConfig, load_config
from resinhr.core.turn import UserTurn

#: The `eval` group; other evaluation commands add themselves to it.
eval_app = typer.Typer(name="eval", help="Evaluate parts of the pipeline on corpora.", no_args_is_help=True)

ConfigOpt = Annotated[Path | None, typer.Option("--config", help="TOML file (default: $RESINHR_CONFIG)")]
JsonOpt = Annotated[bool, typer.Option("--json", help="print JSON instead of text")]
BackendOpt = Annotated[str | None, typer.Option("--backend", help="offline | sensevoice (default: config)")]


def _config(config: Path | None, backend: str | None) -> PerceptionConfig:
    overrides = {"perception": {"ser": backend}} if backend else None
    return load_config(config, overrides=overrides).perception


def format_turn(turn: UserTurn) -> str:
    lines = [
        f"transcript: {turn.transcript}",
        f"language:   {turn.language}",
        f"emotion:    {turn.emotion.value} (confidence {turn.emotion_confidence:.2f})",
        f"valence:    {turn.valence:+.1f}   arousal: {turn.arousal:+.1f}   (on -10..10)",
        f"duration:   {turn.duration:.2f} s of speech ({turn.speech_start:.2f}-{turn.speech_end:.2f} s "
        f"of {turn.audio_duration:.2f} s)",
        "words:      " + " ".join(f"{w.text}[{w.start:.2f}-{w.end:.2f}]" for w in turn.words),
    ]
    p = turn.prosody
    if p is not None:
        lines.append(
            f"prosody:    F0 {p.f0_median_hz:.0f} Hz, range {p.f0_range_st:.1f} st, "
            f"rate {p.speech_rate_syl_s:.1f} syl/s, intensity SD {p.intensity_sd_db:.1f} dB, "
            f"HNR {p.hnr_db:.1f} dB, tilt {p.spectral_tilt_db:.1f} dB (norms {p.norms}, {p.register})"
        )
        lines.append("z-scores:   " + ", ".join(f"{k} {v:+.2f}" for k, v in p.z.items()))
    ev = turn.evidence
    voice = ev.get("voice")
    if isinstance(voice, dict):
        best = sorted((voice.get("probabilities") or {}).items(), key=lambda kv: -kv[1])[:3]
        lines.append(
            "voice:      "
            + ", ".join(f"{k} {p:.2f}" for k, p in best)
            + f" ({voice.get('model')}, against {voice.get('normalised_against')})"
        )
        trust, weights = ev.get("text_trust") or {}, ev.get("weights") or {}
        lines.append(
            f"text:       trusted {trust.get('reliability', 0):.2f}"
            + (f" ({trust['why']})" if trust.get("why") else f" (avg log-prob {trust.get('avg_logprob')})")
            + f", say in the class {weights.get('text_emotion_say', 0):.2f}, "
            f"affect words {', '.join((ev.get('text') or {}).get('affect_words') or []) or 'none'}"
        )
    if "arousal_prosody" in ev:
        lines.append(
            f"evidence:   arousal prosody {ev.get('arousal_prosody')} text {ev.get('arousal_text')}; "
            f"valence text {ev.get('valence_text')} prosody {ev.get('valence_prosody')}"
        )
    lines.append(f"backend:    {turn.backend}")
    return "\n".join(lines)


def _emit(turn: UserTurn, as_json: bool) -> None:
    typer.echo(json.dumps(turn.to_dict(), indent=2, ensure_ascii=False) if as_json else format_turn(turn))


@eval_app.command("ser")
def eval_ser_command(
    corpus: Annotated[
        Path,
        typer.Argument(
            help="folder of RAVDESS- or CREMA-D-named clips, or a CSV (header path,label,transcript,speaker,corpus)"
        ),
    ],
    as_json: JsonOpt = False,
    limit: Annotated[int | None, typer.Option("--limit", min=1, help="evaluate only the first N files")] = None,
    online_baseline: Annotated[
        bool,
        typer.Option(
            "--online-baseline",
            help="normalise each speaker's voice against their earlier clips only (needs a speaker column)",
        ),
    ] = False,
    classes: Annotated[
        str,
        typer.Option(
            "--classes",
            help="decide among: corpus (the emotions the corpus labels, a forced choice), all (the turn's own "
            "seven-way decision), or a list such as happy,sad,angry,neutral; the seven-way figures are always shown",
        ),
    ] = "corpus",
    backend: BackendOpt = None,
    config: ConfigOpt = None,
) -> None:
    """Speech emotion recognition: accuracy, UAR, macro-F1, confusion, per speaker/corpus, orderings, WER."""
    from resinhr.core.errors import InputFileError, ResinError
    from resinhr.perception import get_perceiver, load_audio
    from resinhr.perception.ser_eval import collect, evaluate, format_report, parse_classes

    try:
        parse_classes(classes, [])  # a typo is refused before the corpus is read
    except ValueError as e:
        raise ResinError(str(e), "give --classes corpus, all, or emotion names such as happy,sad") from None
    cfg = _config(config, backend)
    everything = collect(corpus)
    items = everything[:limit]
    decide_among = parse_classes(classes, everything)  # the corpus's classes, not just the first N's
    perceiver = get_perceiver(cfg)
    if online_baseline and not any(item.speaker for item in items):
        raise InputFileError(
            f"{corpus} names no speakers, so there is no one to keep a baseline for",
            "give a CSV with a header and a speaker column, or leave out --online-baseline",
        )
    if online_baseline and perceiver.new_baseline("probe") is None:
        raise InputFileError(
            f"the {perceiver.name} backend keeps no per-speaker voice baseline",
            "use --backend offline, or leave out --online-baseline",
        )

    def perceive(path: Path, baseline: object = None) -> UserTurn:
        return perceiver.perceive(load_audio(path, cfg), baseline)

    report = evaluate(items, perceive, perceiver.new_baseline if online_baseline else None, decide_among)
    typer.echo(json.dumps(report.to_dict(), indent=2) if as_json else format_report(report))


ser_app = typer.Typer(name="ser", help="Speech emotion recognition models.", no_args_is_help=True)


@ser_app.command("train")
def ser_train_command(
    corpus: Annotated[
        Path,
        typer.Argument(
            help="CSV with a header path,label[,speaker,corpus,transcript], or a folder of RAVDESS- or CREMA-D-named clips"
        ),
    ],
    out: Annotated[Path, typer.Option("--out", help="where to write the model (JSON coefficients)")],
    normalisation: Annotated[
        str,
        typer.Option(
            "--normalisation",
            help="speaker: z-scores against each speaker's earlier clips (use with chat); population: the norms",
        ),
    ] = "speaker",
    c: Annotated[float, typer.Option("--c", min=1e-4, help="inverse L2 regularisation strength")] = 0.5,
    config: ConfigOpt = None,
) -> None:
    """Fit the voice model on a labelled corpus; print leave-one-speaker-out figures; save JSON."""
    from resinhr.core.errors import InputFileError
    from resinhr.perception.ser_eval import collect
    from resinhr.perception.ser_train import build_corpus, fit, format_loso, leave_one_speaker_out

    if normalisation not in ("speaker", "population"):
        raise InputFileError(
            f"--normalisation {normalisation!r} is neither speaker nor population",
            "give --normalisation speaker or --normalisation population",
        )
    cfg = _config(config, None)
    items = collect(corpus)

    def progress(i: int, n: int) -> None:
        if i % 25 == 0:
            typer.echo(f"measuring {i + 1}/{n}…", err=True)

    data = build_corpus(items, cfg, normalisation, progress=progress)
    loso = leave_one_speaker_out(data, normalisation, c=c)
    typer.echo(format_loso(loso))
    model = fit(
        data.z,
        data.labels,
        normalisation,
        c=c,
        meta={
            "trained_on": str(corpus),
            "clips": len(data.labels),
            "speakers": sorted(set(data.speakers)),
            "skipped": len(data.skipped),
            "leave_one_speaker_out": loso.get("pooled"),
            "C": c,
        },
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(model.to_json(), indent=1), encoding="utf-8")
    for path, why in data.skipped[:10]:
        typer.echo(f"skipped: {path}: {why}", err=True)
    typer.echo(
        f"model: {out} ({len(model.classes)} classes, {len(model.features)} features, "
        f'{len(data.labels)} clips); use it with [perception] ser_model = "{out}"'
    )


def register(app: typer.Typer) -> None:
    @app.command("perceive")
    def perceive_command(
        file: Annotated[Path, typer.Argument(help="audio file (WAV, FLAC, OGG, MP3, M4A, …)")],
        as_json: JsonOpt = False,
        backend: BackendOpt = None,
        config: ConfigOpt = None,
    ) -> None:
        """Read one utterance: transcript, word times, emotion, valence/arousal, duration."""
        from resinhr.perception import perceive_file

        _emit(perceive_file(file, _config(config, backend)), as_json)

    @app.command("listen")
    def listen_command(
        as_json: JsonOpt = False,
        device: Annotated[str | None, typer.Option("--device", help="sounddevice input (index or name)")] = None,
        nao: Annotated[
            str | None,
            typer.Option("--nao", help="read NAO's microphone instead, e.g. tcp://192.168.1.20:9559"),
        ] = None,
        backend: BackendOpt = None,
        config: ConfigOpt = None,
    ) -> None:
        """Wait for one utterance on the microphone (or NAO's), then read it like `perceive`."""
        from resinhr.core.clock import RealClock
        from resinhr.perception import get_perceiver
        from resinhr.perception.live import listen, microphone_source

        if nao:
            from resinhr.pipeline.session import naoqi_url

            naoqi_url(nao)  # a mistyped address is refused before the models load
        cfg = _config(config, backend)
        if not nao:
            # the device is looked up now (the stream opens when it is first read): a bad --device
            # is said in the first second, not after the models have loaded
            dev: int | str | None = int(device) if device and device.isdigit() else device
            source, rate = microphone_source(cfg, dev)
        perceiver = get_perceiver(cfg)
        perceiver.warm_up()  # models load before the person speaks, not after
        if nao:
            from resinhr.perception.nao_mic import NaoMicrophone

            with NaoMicrophone(nao, cfg) as mic:
                typer.echo("listening on NAO's microphone…", err=True)
                turn = listen(mic.buffers(), RealClock(), cfg, perceiver=perceiver)
        else:
            typer.echo("listening…", err=True)
            turn = listen(source, RealClock(), cfg, source_rate=rate, perceiver=perceiver)
        _emit(turn, as_json)

    app.add_typer(eval_app)
    app.add_typer(ser_app)
