"""`resinhr align`: align sample gestures to a sentence spoken by espeak-ng, report the timing."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from resinhr.core.config import load_config
from resinhr.core.errors import InputFileError, SpeechError, TimingError
from resinhr.core.speech import Emotion


def _gestures(specs: list[str]):  # type: ignore[no-untyped-def]
    from resinhr.timing.samples import SAMPLES

    out = []
    for spec in specs:
        name, sep, anchor = spec.partition("@")
        if name not in SAMPLES or not sep or not anchor:
            raise TimingError(
                f"gesture {spec!r} is not NAME@WORD", f"use one of {', '.join(SAMPLES)}, e.g. open_arms@wonderful"
            )
        out.append(SAMPLES[name](int(anchor) if anchor.isdigit() else anchor))
    return out


def register(app: typer.Typer) -> None:
    @app.command("align")
    def align_command(
        text: Annotated[str, typer.Argument(help="the sentence to speak")],
        out: Annotated[Path, typer.Option("--out", "-o", help="folder for motion.json and timing.json")],
        gesture: Annotated[
            list[str] | None,
            typer.Option("--gesture", "-g", help="NAME@WORD (word text or index); default: chosen anchors"),
        ] = None,
        emotion: Annotated[str, typer.Option("--emotion", "-e")] = "neutral",
        valence: Annotated[float | None, typer.Option("--valence")] = None,
        arousal: Annotated[float | None, typer.Option("--arousal")] = None,
        predicted: Annotated[
            bool, typer.Option("--predicted", help="align on the duration model's prediction, not the synthesized clip")
        ] = False,
        config: Annotated[Path | None, typer.Option("--config", help="TOML file")] = None,
    ) -> None:
        """Align gestures to TEXT, write the Timeline (motion JSON) and a timing report with TSA
        measured on the motion sampled at the motion cycle against espeak-ng's word times."""
        from resinhr.core.clock import VirtualClock
        from resinhr.motion.formats.jsonfmt import dump_json
        from resinhr.motion.verifier import VerifyContext, verify
        from resinhr.speech import duration_model, make_tts, prosody_for
        from resinhr.speech.playback import play_clip
        from resinhr.timing import SegmentGestures, align, anchor_specs, choose_anchors, cycle_samples, jerk, tsa
        from resinhr.timing.samples import SAMPLES

        cfg = load_config(config)
        try:
            emo = Emotion.parse(emotion)
            voice = prosody_for(emo, valence, arousal, cfg.speech.voice)
        except ValueError as e:
            raise SpeechError(str(e), "give --valence and --arousal on [-10, 10]") from None
        from resinhr.speech.prosody import DEFAULT_AFFECT

        a = DEFAULT_AFFECT[emo][1] if arousal is None else arousal
        tts = make_tts(cfg.speech)
        actual = tts.synthesize(text, voice)
        clip = duration_model(cfg.speech, tts).predict_clip(text, voice) if predicted else actual
        if gesture:
            gestures = _gestures(gesture)
        else:
            names = list(SAMPLES)
            anchors = choose_anchors(clip.words, 1 if clip.duration < 2.0 else 2, end_s=clip.duration)
            if not anchors:
                raise TimingError("no word of the sentence suits a stroke", "name one with --gesture NAME@WORD")
            gestures = [SAMPLES[names[i % len(names)]](w) for i, w in enumerate(anchors)]
        ctx = VerifyContext.from_config(cfg)
        aligned = align(SegmentGestures(tuple(gestures)), clip, float(a), cfg.timing, ctx)
        cycle = cfg.robot.motion_cycle_s
        executed = cycle_samples(aligned.timeline, cycle)
        result = tsa(executed, anchor_specs(aligned), play_clip(actual, VirtualClock()).events)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InputFileError(f"cannot create the output folder {out}: {e}", "choose another --out") from None
        (out / "motion.json").write_text(dump_json(aligned.timeline, "bezier") + "\n", encoding="utf-8")
        report = aligned.to_dict()
        report.pop("motion")
        report.update(
            text=text,
            gestures=[g.name for g in gestures],
            voice=voice.to_dict(),
            tsa=result.to_dict(),
            tsa_measured_on=f"the aligned Timeline sampled at the {cycle * 1000:g} ms motion cycle vs espeak-ng word times",
            jerk=jerk(executed).to_dict(),
            violations=[v.message for v in verify(aligned.timeline, ctx)],
        )
        (out / "timing.json").write_text(json.dumps(report, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
        strokes = ", ".join(f"{p.word_text} {p.offset * 1000:+.0f} ms" for p in result.pairs if p.kind == "stroke")
        typer.echo(
            f"{out}: motion.json, timing.json — β {aligned.beta:.3f}, {len(gestures)} gestures "
            f"({strokes}), TSA {result.tsa_ms:.1f} ms on {clip.source} timing"
        )
