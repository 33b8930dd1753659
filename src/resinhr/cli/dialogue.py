"""`resinhr plan TEXT | --audio FILE` and `resinhr prompt show NAME`.

The planning command prints the plan (reply segments with emotion, valence, arousal and voice; per
segment the gesture's summary, attempts and recovery modes) and, with ``--out DIR``, writes
``plan.json`` (everything, prompts and raw answers included) and ``segment-N.json`` motion files.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from resinhr.core.config import ResinConfig, load_config
from resinhr.core.errors import InputFileError, ResinError
from resinhr.core.secrets import redact_data, redact_url
from resinhr.core.turn import Emotion as TurnEmotion
from resinhr.core.turn import UserTurn

ConfigOpt = Annotated[Path | None, typer.Option("--config", help="TOML file (default: $RESINHR_CONFIG)")]
OutOpt = Annotated[Path | None, typer.Option("--out", "-o", help="folder for plan.json and segment-N.json")]
LLMOpt = Annotated[str | None, typer.Option("--llm", help="llamacpp | openai | none (default: config)")]
SayOpt = Annotated[
    str | None, typer.Option("--say", help="the robot's line (skips channel 1; required with --llm none)")
]
SessionOpt = Annotated[
    Path | None, typer.Option("--session", help="JSON file with the conversation history; updated after the turn")
]
JsonOpt = Annotated[bool, typer.Option("--json", help="print plan.json instead of the summary")]


def _config(config: Path | None, llm: str | None) -> ResinConfig:
    return load_config(config, overrides={"llm": {"backend": llm}} if llm else None)


def text_turn(text: str, config: ResinConfig, command: str = "resinhr plan") -> UserTurn:
    """A UserTurn for typed text: emotion, valence and arousal from the words alone."""
    from resinhr.pipeline.session import text_turn as typed

    return typed(text, config, f'give what the person said, e.g. {command} "hello"')


def _load_session(path: Path | None) -> Any:
    from resinhr.dialogue.reply import Conversation

    if path is None or not path.is_file():
        return Conversation(path.stem if path else "default")
    try:
        return Conversation.from_dict(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError) as e:
        raise InputFileError(f"cannot read the session file {path}: {e}", "fix or delete it") from None


def _run(turn: UserTurn, config: ResinConfig, say: str | None, out: Path | None, session: Path | None, as_json: bool):
    from resinhr.dialogue.reply import given_reply
    from resinhr.dialogue.turn import plan_turn_sync
    from resinhr.dialogue.types import dumps

    history = _load_session(session)
    reply = None
    if say is not None:
        reply = given_reply(say, turn.emotion.value, turn.valence, turn.arousal, config)
    elif config.llm.backend == "none":
        raise ResinError(
            "llm.backend is 'none', so there is no model to write the reply",
            "give the robot's line with --say, or choose --llm llamacpp / openai",
        )
    plan = plan_turn_sync(turn, history, config, reply=reply)
    record = {"user_turn": turn.to_dict(), "llm": {"backend": config.llm.backend}, **plan.to_dict()}
    if config.llm.backend == "openai":
        record["llm"].update(base_url=redact_url(config.llm.base_url), model=config.llm.model)
    record = redact_data(record)  # prompts and raw answers may quote the key back
    if out is not None:
        from resinhr.motion.formats.jsonfmt import dump_json

        try:
            out.mkdir(parents=True, exist_ok=True)
            (out / "plan.json").write_text(dumps(record) + "\n", encoding="utf-8")
            for s in plan.segments:
                (out / f"segment-{s.segment.index}.json").write_text(
                    dump_json(s.gesture.timeline, "plain") + "\n", encoding="utf-8"
                )
        except OSError as e:
            raise InputFileError(f"cannot write to {out}: {e}", "choose another --out") from None
    if session is not None:
        history.add(turn.transcript, plan.reply.text)
        session.write_text(json.dumps(history.to_dict(), indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    typer.echo(dumps(record) if as_json else format_plan(turn, plan, config, out))


def format_plan(turn: UserTurn, plan: Any, config: ResinConfig, out: Path | None) -> str:
    r = plan.reply
    lines = [
        f"user: {turn.transcript!r}  ({turn.emotion.value}, valence {turn.valence:+.1f}, arousal {turn.arousal:+.1f})",
        f"reply ({'given' if r.source == 'given' else config.llm.backend}): {r.text}",
    ]
    for s in plan.segments:
        seg, g = s.segment, s.gesture
        v = seg.voice
        words = f" [{', '.join(seg.emotion_words)}]" if seg.emotion_words else ""
        lines.append(
            f"  [{seg.index}] {seg.text!r}  {seg.emotion.value}{words} v{seg.valence:+.0f} a{seg.arousal:+.0f}  "
            f"voice pitch ×{v.pitch:g} rate ×{v.rate:g} volume {v.volume:g}"
        )
        lines.append(
            f"      gesture: {g.source}, {len(g.timeline.names)} joints, {g.timeline.key_count} keys, "
            f"{g.timeline.duration:.2f} s for {g.target_duration:.2f} s of speech; ready at {s.ready_s:.2f} s"
        )
        for a in g.attempts:
            call = a.call
            if call is not None and call.error and a.parse == "skipped":
                verdict, latency = f"LLM failed: {call.error}", ""
            else:
                latency = f", LLM {call.latency_s:.2f} s" if call is not None else ""
                if a.feasible:
                    verdict = "feasible"
                elif a.parse == "failed":
                    verdict = f"parse failed: {a.parse_error}"
                else:
                    kinds = sorted({v.kind.value for v in a.violations})
                    verdict = f"{len(a.violations)} violations ({', '.join(kinds)})"
            lines.append(f"      #{a.number} {a.mode}: {verdict}{latency}  ({a.reason})")
    ttfs = plan.time_to_first_segment_s
    lines.append(f"time to first segment {ttfs:.2f} s, whole plan {plan.total_s:.2f} s")
    if out is not None:
        lines.append(f"wrote {out}/plan.json and {len(plan.segments)} segment-N.json motion files")
    return "\n".join(lines)


def register(app: typer.Typer) -> None:
    prompt_app = typer.Typer(help="The LLM prompt templates.", no_args_is_help=True)
    app.add_typer(prompt_app, name="prompt")

    @app.command("plan")
    def plan_command(
        ctx: typer.Context,
        text: Annotated[str | None, typer.Argument(help="what the person said (or --audio)")] = None,
        audio: Annotated[
            Path | None, typer.Option("--audio", help="the person's speech (WAV, FLAC, …) instead of TEXT")
        ] = None,
        out: OutOpt = None,
        llm: LLMOpt = None,
        say: SayOpt = None,
        session: SessionOpt = None,
        as_json: JsonOpt = False,
        config: ConfigOpt = None,
    ) -> None:
        """Plan the robot's reply and gestures to TEXT or AUDIO, without performing them."""
        from resinhr.cli.preflight import llm_or_fallback

        cfg, _ = llm_or_fallback(_config(config, llm), fallback=False)
        command = f"resinhr {ctx.info_name or 'plan'}"  # plan, or its second name reply: hints name the one run
        if (text is None) == (audio is None):
            raise ResinError(
                "give either what the person said (TEXT) or a recording (--audio FILE), not both or neither",
                f'e.g. {command} "I passed my exam" or {command} --audio user.wav',
            )
        if audio is not None:
            from resinhr.perception import perceive_file

            turn = perceive_file(audio, cfg.perception)
        else:
            turn = text_turn(str(text), cfg, command)
        _run(turn, cfg, say, out, session, as_json)

    # the name for planning typed text: the same command under a second name
    app.command("reply", help="Plan the robot's reply and gestures to TEXT or AUDIO (the same as `plan`).")(
        plan_command
    )

    @prompt_app.command("show")
    def prompt_show(
        name: Annotated[str, typer.Argument(help="reply | gesture | backtrack | scratch | reply_small | select")],
        rendered: Annotated[
            bool, typer.Option("--rendered", help="render it for the paper's worked example instead")
        ] = False,
        config: ConfigOpt = None,
    ) -> None:
        """Print a prompt template (its file and version), or a rendering of it."""
        from resinhr.cli import options
        from resinhr.dialogue import prompts

        options.config_file(config)
        info = prompts.info(name)
        if not rendered:
            typer.echo(f"# {info.path} (version {info.version})")
            typer.echo(info.source.rstrip("\n"))
            return
        for m in sample_messages(name, load_config(config)):
            typer.echo(f"--- {m['role']} ---")
            typer.echo(m["content"])


def sample_messages(name: str, config: ResinConfig) -> list[dict[str, str]]:
    """A prompt rendered for the paper's worked example ("Kids are talking by the door.")."""
    from resinhr.core.speech import Emotion
    from resinhr.core.violations import Violation, ViolationKind
    from resinhr.dialogue.gestures import example_view, make_planner
    from resinhr.dialogue.llm import NoLLM
    from resinhr.dialogue.prompts import render
    from resinhr.dialogue.reply import reply_messages
    from resinhr.dialogue.retrieval import make_retriever
    from resinhr.dialogue.types import ReplySegment
    from resinhr.speech.prosody import prosody_for

    turn = UserTurn.stated(
        "Kids are talking by the door.",
        TurnEmotion.NEUTRAL,
        0.5,
        -1.0,
        confidence=0.6,
        backend="example",
        speech_start=0.2,
        duration=1.6,
        audio_duration=2.0,
    )
    if name in ("reply", "reply_small"):
        profile = "small" if name == "reply_small" else "full"
        cfg = config.model_copy(update={"dialogue": config.dialogue.model_copy(update={"prompt_profile": profile})})
        return reply_messages(turn, None, cfg)
    seg = ReplySegment(
        index=0,
        text="That sounds like a nice scene.",
        emotion=Emotion.HAPPY,
        valence=7.0,
        arousal=5.0,
        voice=prosody_for("HAPPY", 7, 5),
    )
    planner = make_planner(config, NoLLM(), make_retriever("lexical"))
    hits = planner.retrieve(seg, ())
    ctx = planner.prompt_context(seg, hits, planner.vctx.body.posture("StandInit"), 1.51)
    if name == "gesture":
        return render("gesture", **ctx)
    if name == "select":
        views = [example_view(h) for h in planner.retriever.retrieve(seg.text, "HAPPY", 7.0, 5.0, 4, ())]
        return render("select", segment=ctx["segment"], examples=views, target_duration=1.51, problems=[])
    v = Violation(
        kind=ViolationKind.SPEED, message="RShoulderPitch moves at 9.1 rad/s at t=0.42 s, over its 5.9 rad/s limit"
    )
    if name == "backtrack":
        return render(
            "backtrack",
            **ctx,
            violations=[v.message],
            kept_until=0.3,
            kept_keys={"names": ["HeadPitch"], "times": [[0.3]], "keys": [[-0.1]]},
            terminal_pose=ctx["start_pose"],
        )
    revised = {
        "joints": planner.joints,
        "max_joints": 6,
        "max_keys": 4,
        "min_gap": 0.3,
        "amplitude": 0.5,
        "speed_pct": 40,
    }
    return render("scratch", **ctx, history=[v.message], revised=revised)
