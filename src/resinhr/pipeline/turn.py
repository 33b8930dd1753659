"""One turn end to end: UserTurn → reply → per segment speech, gesture, alignment → performance.

Per segment: the dialogue's gesture (``plan_turn``: the LLM's reply or the given line with
llm = none, a verified gesture planned from the previous segment's final pose), its speech
(espeak-ng; the duration model's predicted clip where the backend cannot synthesize), and
``resinhr.timing.align`` on that clip (``assemble.gestures_from_timeline`` turns the planned
keyframes into word-anchored gestures). Then, in one of two modes (``pipeline.overlap``):

- overlapped (default): segment i is performed while a worker thread plans, synthesizes and aligns
  segment i+1; each segment is its own performance (speech and motion from one instant, a
  SyncMonitor fed by the robot's events) and starts the moment the previous one ends (on the
  simulator, at its next motion cycle), from the pose it ended in;
- plan all, then perform: the whole turn as one timeline and one clip, one performance, one
  SyncMonitor over the whole turn (no start at each segment boundary, but nothing moves until the
  last segment is planned).

Either way the SyncMonitor's decisions go to ``replace_remaining``, the turn's timeline and speech
are absolute from the utterance start, and ``stop()`` (Ctrl-C in the CLI) cancels planning or
silences speech and brakes every joint smoothly; the record keeps the words actually spoken.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from resinhr.core.clock import Clock, RealClock
from resinhr.core.config import ResinConfig, load_config
from resinhr.core.errors import ResinError, TimingError, UnsafeMotionError
from resinhr.core.realtime import performing
from resinhr.core.speech import SpeechClip, SpeechEvent
from resinhr.core.turn import UserTurn
from resinhr.dialogue.types import PlannedSegment, Reply, ReplySegment
from resinhr.motion.timeline import Timeline, Trajectory
from resinhr.motion.verifier import VerifyContext
from resinhr.pipeline.assemble import (
    as_planned,
    concat_clips,
    concat_timelines,
    gestures_from_timeline,
    turn_aligned,
)
from resinhr.pipeline.fallbacks import turn_fallbacks
from resinhr.pipeline.output_checks import output_flags
from resinhr.pipeline.results import SegmentResult, TurnResult
from resinhr.pipeline.stages import StageEvent, StageState
from resinhr.pipeline.waterfall import Marks, waterfall
from resinhr.robot.protocol import MotionProgress as RobotMotionProgress
from resinhr.robot.protocol import (
    PerformanceLostError,
    PerformanceResult,
    PlaybackStall,
    Robot,
    RobotEvent,
    SpeechWord,
)
from resinhr.speech.duration import reading_time
from resinhr.speech.heard_rate import HeardRate
from resinhr.timing.align import AlignedSegment, ScheduledKey, align
from resinhr.timing.metrics import SegmentTiming, turn_tsa
from resinhr.timing.monitor import Decision, MotionPosition, SyncMonitor
from resinhr.timing.plan import SegmentGestures

if TYPE_CHECKING:
    from resinhr.dialogue.llm import LLM
    from resinhr.dialogue.reply import Conversation
    from resinhr.dialogue.tokens import TokenMeter, TokenProgress
    from resinhr.dialogue.warmup import WarmUp
    from resinhr.pipeline.trace import TraceStore
    from resinhr.speech.protocol import TTS


class TurnInterruptedError(ResinError):
    """The turn was stopped before the robot started performing."""

    exit_code = 130


def with_emotion(turn: UserTurn, emotion: str | None) -> UserTurn:
    """``turn`` with ``emotion`` in place of the perceived one (valence and arousal: its defaults).

    None keeps the turn as perceived. The replaced values are kept in the turn's evidence.
    """
    import dataclasses

    from resinhr.core.emotion import Emotion
    from resinhr.speech.prosody import DEFAULT_AFFECT

    if emotion is None:
        return turn
    try:
        emo = Emotion.parse(emotion)
    except ValueError as e:
        raise ResinError(str(e), "choose one of the listed emotions") from None
    v, a = DEFAULT_AFFECT[emo]
    evidence = {
        **(turn.evidence or {}),
        "overridden": {"emotion": turn.emotion.value, "valence": turn.valence, "arousal": turn.arousal},
    }
    return dataclasses.replace(turn, emotion=emo, emotion_confidence=1.0, valence=v, arousal=a, evidence=evidence)


def _still(clip: SpeechClip, pose: Mapping[str, float], joints: tuple[str, ...], ctx: VerifyContext) -> AlignedSegment:
    """A segment spoken without a gesture: the joints hold their pose for the speech."""
    d = max(round(clip.duration, 4), 0.02)
    held = {j: float(pose[j]) for j in joints}
    # no anchors: nothing moves, so there is no motion instant to compare with the speech
    return AlignedSegment(
        timeline=Timeline.hold(held, d, joints),
        keys=(ScheduledKey(time=d, pose=held, role="rest", gesture=None, stop=True),),
        anchors=(),
        beta=1.0,
        predicted_duration=clip.duration,
        gesture_time=d,
        weights=(1.0,),
        stretches=(),
        clip_source=clip.source,
        start_pose=held,
        rest_pose=held,
        joints=joints,
        plan=SegmentGestures(()),
        clip=clip,
        context=ctx,
    )


class TurnRunner:
    """Runs turns on one robot with one set of backends (kept across turns: models load once)."""

    def __init__(
        self,
        config: ResinConfig | None = None,
        *,
        clock: Clock | None = None,
        robot: Robot | None = None,
        tts: TTS | None = None,
        llm: LLM | None = None,
        trace: TraceStore | None = None,
        on_event: Callable[[RobotEvent], None] | None = None,
        progress: Callable[[str], None] | None = None,
        conversation: Conversation | None = None,
        on_stage: Callable[[StageEvent], None] | None = None,
    ) -> None:
        from resinhr.dialogue.gestures import make_planner
        from resinhr.dialogue.llm import CancelToken, make_llm
        from resinhr.dialogue.reply import Conversation
        from resinhr.speech import duration_model, make_tts

        self.config = config or load_config()
        self.clock = clock or RealClock()
        self.ctx = VerifyContext.from_config(self.config)
        if robot is None:
            from resinhr.robot import make_robot

            robot = make_robot(self.config, self.clock)
        self.robot = robot
        self.tts = tts or make_tts(self.config.speech, self.config.nao.url)
        self.durations = duration_model(self.config.speech, self.tts)
        self.llm = llm if llm is not None else make_llm(self.config.llm)
        self.cancel = CancelToken()
        from resinhr.dialogue.llm import NoLLM
        from resinhr.dialogue.tokens import MeteredLLM

        # the planner's gesture calls are counted per phrase (plan progress) through the same LLM
        planner_llm = self.llm if isinstance(self.llm, NoLLM) else MeteredLLM(self.llm)
        self.planner = make_planner(self.config, planner_llm, cancel=self.cancel)
        self.trace = trace
        self.extra_on_event = on_event
        self.progress = progress or (lambda _msg: None)
        self.on_stage = on_stage
        self._stopped = threading.Event()
        self._performing = threading.Event()
        # performances started in this turn: the planner thread waits for each start (see _wait_start)
        self._starts = 0
        self._start_cv = threading.Condition()
        self.heard_rate = HeardRate()  # kept across turns: one robot, one voice
        self._tokens: TokenMeter | None = None  # the reply's LLM tokens, this turn (with on_stage)
        self._marks = Marks()  # the turn's instants, for its latency waterfall
        self._connected = False
        self._llm_warm = False  # the LLM's static prompts evaluated (``warm_llm``)
        self._planner_warm = False  # one phrase planned, the retrieval loaded (``warm_planner``)
        # what the person said and what the robot actually said, across this runner's turns: the
        # reply channel sees it, so a chat is one conversation and not a row of first meetings
        self.conversation = conversation if conversation is not None else Conversation()

    def speculate(self, turn: UserTurn) -> dict[str, Any] | None:
        """Evaluate the reply prompt this turn would send, ahead of the turn (``llm.speculate``): a
        live chat calls it with the early reading of an utterance whose end is still being confirmed.
        Only a backend that keeps its context (the embedded model's ``prefill``) gains from it; with
        no such backend, nothing is done (None)."""
        prefill = getattr(self.llm, "prefill", None)
        if prefill is None or not self.config.llm.speculate:
            return None
        from resinhr.dialogue.reply import reply_messages

        return prefill(reply_messages(turn, self.conversation, self.config))

    # -- control ----------------------------------------------------------------------------------

    def stop(self) -> None:
        """Stop the turn: cancel planning, or silence the speech and bring the joints to rest."""
        self._stopped.set()
        self.cancel.cancel()
        if self._performing.is_set():
            self.robot.stop()

    def _stage(
        self,
        stage: str,
        state: StageState,
        segment: int | None = None,
        message: str = "",
        ms: float | None = None,
        **detail: Any,
    ) -> None:
        if self.on_stage is not None:
            self.on_stage(StageEvent(stage=stage, state=state, segment=segment, message=message, ms=ms, detail=detail))

    def _phrase_meter(self, seg: ReplySegment) -> TokenMeter | None:
        """A phrase's planning has started: said (a spinner while its gesture is planned), and its
        gesture calls' tokens as ``plan`` progress events. None without a listener or an LLM."""
        from resinhr.dialogue.llm import NoLLM
        from resinhr.dialogue.tokens import TokenMeter

        if self.on_stage is None or isinstance(self.llm, NoLLM):
            return None
        i = seg.index
        self._stage("plan", "started", i, "planning the gesture")

        def said(p: TokenProgress) -> None:
            self._stage("plan", "progress", i, f"the LLM writes it: {p.line()}", p.elapsed_s * 1000, **p.to_dict())

        return TokenMeter(said)

    def _token_meter(self) -> TokenMeter:
        """The reply's tokens as they stream, as ``reply`` progress events (a live tokens/s)."""
        from resinhr.dialogue.tokens import TokenMeter

        def said(p: TokenProgress) -> None:
            self._stage("reply", "progress", None, p.line(), p.elapsed_s * 1000, **p.to_dict())

        return TokenMeter(said)

    def _reply_known(self, reply: Reply, ms: float | None = None) -> None:
        n = len(reply.segments)
        src = "the given line" if reply.source == "given" else "the LLM"
        self._stage(
            "reply",
            "done",
            None,
            f"{n} phrase{'' if n == 1 else 's'} from {src}",
            ms,
            text=reply.text,
            source=reply.source,
            segments=[s.text for s in reply.segments],
            # the LLM's writing speed, for the progress line (tokens/s)
            tokens=sum(c.completion_tokens or 0 for c in reply.calls),
            llm_s=round(sum(c.latency_s or 0.0 for c in reply.calls), 3),
            decode_tokens_per_s=_decode_rate(reply),
        )

    def _segment_ready(self, sr: SegmentResult) -> None:
        g, clip = sr.gesture, sr.clip
        i = sr.index
        self._stage(
            "plan",
            "done",
            i,
            f"gesture from {g.source}",
            sr.latencies_ms["gesture_ms"],
            text=sr.text,
            emotion=sr.emotion,
            source=g.source,
            modes=list(g.modes),
        )
        self._stage(
            "speech",
            "done",
            i,
            f"{clip.duration:.2f} s of speech ({clip.source})",
            sr.latencies_ms["speech_ms"],
            duration=round(clip.duration, 4),
            source=clip.source,
            words=len(clip.words),
        )
        self._stage("align", "done", i, sr.align_note, sr.latencies_ms["align_ms"], beta=round(sr.aligned.beta, 4))

    def _finished(self, result: TurnResult) -> TurnResult:
        m = result.metrics
        tsa_ms = m.get("tsa_ms")
        tsa_text = "" if tsa_ms is None else f", TSA {tsa_ms:.1f} ms"
        self._stage(
            "result",
            "done",
            None,
            f"{result.status}: {result.clip.duration:.2f} s{tsa_text}",
            result.latencies_ms.get("total_ms"),
            id=result.id,
            status=result.status,
            tsa_ms=tsa_ms,
            duration=round(result.clip.duration, 4),
        )
        return result

    def _ensure_robot(self) -> None:
        if self._connected:
            return
        t = time.perf_counter()
        self._stage("connect", "started", message=f"connecting to the {self.robot.name} robot")
        self.robot.connect()
        if not getattr(self.robot, "awake", False):  # a NAO reports no such flag: stand it up once
            self.robot.wake()
        self._connected = True
        self._stage("connect", "done", None, f"{self.robot.name} robot ready", (time.perf_counter() - t) * 1000)

    # -- entry points -----------------------------------------------------------------------------

    def say(
        self, text: str, emotion: str = "NEUTRAL", valence: float | None = None, arousal: float | None = None
    ) -> TurnResult:
        """Animate the robot's given line, in the given emotion."""
        from resinhr.dialogue.reply import given_reply

        t0 = time.perf_counter()
        reply = given_reply(text, emotion, valence, arousal, self.config)
        lat = {"reply_ms": (time.perf_counter() - t0) * 1000}
        inputs = {"text": text, "emotion": emotion, "valence": valence, "arousal": arousal}
        return self.run(None, reply, "say", inputs, lat, t0)

    def respond(
        self, audio: str | Path, say: str | None = None, emotion: str | None = None, baseline: Any = None
    ) -> TurnResult:
        """A whole turn from a recording: perceive, reply, plan, align, perform. ``emotion`` overrides
        the perceived one (with that emotion's default valence and arousal). ``baseline`` is the
        speaker's voice baseline of the conversation this recording belongs to (None: population norms)."""
        from resinhr.perception import perceive_file

        t0 = time.perf_counter()
        warming = self._warm_beside()
        self._stage("perception", "started", message="hearing the recording")
        turn = perceive_file(audio, self.config.perception, baseline)
        lat = {"perception_ms": (time.perf_counter() - t0) * 1000}
        if warming is not None:
            t_wait = time.perf_counter()
            warming.join()
            lat["warm_wait_ms"] = (time.perf_counter() - t_wait) * 1000
        turn = with_emotion(turn, emotion)
        self._stage(
            "perception",
            "done",
            None,
            f"“{turn.transcript}” — {turn.emotion.value}",
            lat["perception_ms"],
            transcript=turn.transcript,
            emotion=turn.emotion.value,
            valence=round(turn.valence, 3),
            arousal=round(turn.arousal, 3),
        )
        inputs = {"audio": str(audio), "say": say}
        if emotion is not None:
            inputs["emotion"] = emotion
        return self._reply_and_run(turn, say, "respond", inputs, lat, t0)

    def warm_llm(self) -> WarmUp | None:
        """Evaluate the LLM's static prompt parts now (``dialogue.warmup.warm_up``); None when it
        keeps no such state (a server, none)."""
        from resinhr.dialogue.warmup import warm_up

        self._llm_warm = True
        return warm_up(self.llm, self.config)

    def warm_planner(self) -> float:
        """Plan one phrase now, so that the first turn does not load the gesture retrieval
        (``dialogue.warmup.warm_planner``); the seconds it took."""
        from resinhr.dialogue.warmup import warm_planner

        self._planner_warm = True
        return warm_planner(self.planner, self.config)

    def warm_retrieval(self) -> float:
        """Load the gesture retrieval only (``dialogue.warmup.warm_retrieval``): no LLM is asked."""
        from resinhr.dialogue.warmup import warm_retrieval

        self._planner_warm = True
        return warm_retrieval(self.planner)

    def _warm_beside(self) -> threading.Thread | None:
        """This runner's first turn from a recording: what is not warm yet is warmed on a thread of
        its own while the recording is heard, so that the reply does not begin by faulting in the
        model and loading the retriever (a fresh ``respond --audio``: 0.86 s to the embedded model's
        first token instead of 0.24; 0.4–0.7 s to plan the first gesture instead of 0.01).

        The embedded model: its static prompts (``warm_llm``) and one planned phrase
        (``warm_planner``). No model: one planned phrase (the offline composer). A server keeps its
        own cache, and planning a phrase would send it a request, so only the retrieval is loaded
        (``warm_retrieval``). ``chat`` warms before the person speaks, ``demo`` the LLM."""
        from resinhr.dialogue.llm import NoLLM

        embedded = getattr(self.llm, "warm", None) is not None
        steps: list[Callable[[], object]] = []
        if embedded and not self._llm_warm:
            steps.append(self.warm_llm)
        if not self._planner_warm:
            steps.append(self.warm_planner if embedded or isinstance(self.llm, NoLLM) else self.warm_retrieval)
        if not steps:
            return None

        def warm() -> None:
            t = time.perf_counter()
            try:
                for step in steps:
                    step()
            except Exception as e:  # the turn meets (and records) the same fault itself
                self._stage("warm", "failed", message=f"warming up beside perception failed: {e}")
                return
            what = "LLM and planner" if embedded else "gesture planner"
            self._stage("warm", "done", message=f"{what} warmed beside perception", ms=(time.perf_counter() - t) * 1000)

        # marked before the thread starts: a second turn never warms again
        self._llm_warm, self._planner_warm = self._llm_warm or embedded, True
        thread = threading.Thread(target=warm, name="resinhr-warm", daemon=True)
        thread.start()
        return thread

    def respond_turn(
        self,
        turn: UserTurn,
        say: str | None = None,
        kind: str = "text",
        emotion: str | None = None,
        *,
        t_start: float | None = None,
        latencies: dict[str, float] | None = None,
    ) -> TurnResult:
        """A whole turn for a perceived (or typed) UserTurn; ``emotion`` overrides its emotion.

        ``t_start`` (``time.perf_counter``) is when the turn began for the person — a live chat
        passes the instant the end of their utterance was detected, so ``response_ms`` covers
        perception too; ``latencies`` adds stages measured before this call (``perception_ms``).
        """
        t0 = time.perf_counter() if t_start is None else t_start
        turn = with_emotion(turn, emotion)
        inputs: dict[str, Any] = {"transcript": turn.transcript, "say": say}
        if emotion is not None:
            inputs["emotion"] = emotion
        return self._reply_and_run(turn, say, kind, inputs, dict(latencies or {}), t0)

    def _reply_and_run(
        self, turn: UserTurn, say: str | None, kind: str, inputs: dict[str, Any], lat: dict[str, float], t0: float
    ) -> TurnResult:
        from resinhr.dialogue.llm import NoLLM
        from resinhr.dialogue.reply import given_reply

        reply = None
        if say is not None:
            reply = given_reply(say, turn.emotion.value, turn.valence, turn.arousal, self.config)
        elif isinstance(self.llm, NoLLM):
            raise ResinError(
                "llm.backend is 'none', so there is no model to write the reply",
                "give the robot's line with --say, or choose --llm llamacpp / openai",
            )
        return self.run(turn, reply, kind, inputs, lat, t0)

    # -- the turn ---------------------------------------------------------------------------------

    def _plan_duration(self, seg: ReplySegment) -> float:
        """The duration channel 2 plans a segment's gesture for (``pipeline.plan_duration``)."""
        if self.config.pipeline.plan_duration == "text":
            return reading_time(seg.text)
        return float(self.durations.predict(seg.text, seg.voice))

    def _clip(self, seg: ReplySegment) -> tuple[SpeechClip, float]:
        t = time.perf_counter()
        if getattr(self.tts, "can_synthesize", False):
            clip = self.tts.synthesize(seg.text, seg.voice)
        else:
            clip = self.durations.predict_clip(seg.text, seg.voice)
        # a predicted clip is planned at the rate the robot's voice has been heard at (NAOqi's
        # bookmark path: the duration model was not fitted to NAO's own voice)
        clip = self.heard_rate.retime(clip)
        return clip, (time.perf_counter() - t) * 1000

    def run(
        self,
        user_turn: UserTurn | None,
        reply: Reply | None,
        kind: str,
        inputs: dict[str, Any],
        latencies: dict[str, float],
        t_start: float,
    ) -> TurnResult:
        """The turn: plan and perform in the configured mode, then assemble one record.

        The two modes (``pipeline.overlap``) differ only in *when* a segment is prepared relative to
        its performance: overlapped, segment i is performed while segment i+1 is prepared; otherwise
        every segment is prepared first and the turn is performed as one timeline.
        """
        cfg = self.config
        self._stopped.clear()
        self.cancel = type(self.cancel)()
        self.planner.cancel = self.cancel
        turn_id = time.strftime("%Y%m%d-%H%M%S") + "-" + uuid.uuid4().hex[:6]
        created = time.time()
        self._tokens = None
        marks = self._marks = Marks()
        marks.mark("turn_started", time.perf_counter())
        if reply is not None:
            marks.mark("reply_known", time.perf_counter())
            self._reply_known(reply, latencies.get("reply_ms"))
        else:
            self._stage("reply", "started", message=f"the LLM ({cfg.llm.backend}) writes the reply")
            if self.on_stage is not None:
                self._tokens = self._token_meter()
        self._ensure_robot()
        marks.mark("robot_ready", time.perf_counter())
        start_pose = self.robot.angles()
        perform = self._prepare_while_performing if cfg.pipeline.overlap else self._prepare_then_perform
        reply, segments, performed, joined = perform(user_turn, reply, latencies, t_start, start_pose)
        result = self._assemble(
            turn_id=turn_id,
            kind=kind,
            created=created,
            user_turn=user_turn,
            reply=reply,
            segments=segments,
            performed=performed,
            joined=joined,
            start_pose=start_pose,
            inputs=inputs,
            latencies=latencies,
            t_start=t_start,
        )
        return self._finished(self._remember(result))

    def _remember(self, result: TurnResult) -> TurnResult:
        """Add the exchange to the conversation: the reply as far as it was actually spoken."""
        if result.user_turn is not None:
            if result.status == "completed":
                said = str(result.reply.text)
            else:
                said = " ".join(w["text"] for w in result.words_spoken)
                said = f"{said} … (interrupted)" if said else "(interrupted before speaking)"
            self.conversation.add(result.user_turn.transcript, said)
        return result

    # -- the two modes ------------------------------------------------------------------------------

    def _prepare_then_perform(
        self,
        user_turn: UserTurn | None,
        reply: Reply | None,
        latencies: dict[str, float],
        t_start: float,
        start_pose: dict[str, float],
    ) -> tuple[Reply, list[SegmentResult], list[SegmentPerformance], JoinedPlan]:
        """Every segment planned, synthesized and aligned first; the turn performed as one timeline
        under one SyncMonitor."""
        from resinhr.dialogue.turn import plan_turn_sync

        known = reply is not None
        clips: dict[int, Future[tuple[SpeechClip, float]]] = {}
        pool = ThreadPoolExecutor(1, thread_name_prefix="resinhr-tts")
        try:
            if reply is not None:
                # the line is known: synthesis runs while the gestures are planned
                for seg in reply.segments:
                    clips[seg.index] = pool.submit(self._clip, seg)
            self.progress("planning the reply and gestures")
            t = time.perf_counter()
            plan = plan_turn_sync(
                user_turn,
                self.conversation,
                self.config,
                reply=reply,
                planner=self.planner,
                durations=self._plan_duration,
                previous_pose=start_pose,
                cancel=self.cancel,
                tokens=self._tokens,
                phrase_tokens=self._phrase_meter,
            )
            latencies["dialogue_ms"] = (time.perf_counter() - t) * 1000
            self._marks.mark("all_planned", time.perf_counter())
            reply = plan.reply
            if not known:
                self._reply_known(reply, latencies["dialogue_ms"])
            for seg in reply.segments:
                if seg.index not in clips:
                    clips[seg.index] = pool.submit(self._clip, seg)
            if self._stopped.is_set():
                raise TurnInterruptedError("the turn was stopped while planning", "nothing was said or moved")
            segments: list[SegmentResult] = []
            pose = dict(start_pose)
            offset = 0.0
            for ps in plan.segments:
                clip, synth_ms = clips[ps.segment.index].result()
                sr = self._prepare(ps, clip, synth_ms, pose, offset)
                self._segment_ready(sr)
                segments.append(sr)
                pose = {**pose, **sr.aligned.timeline.final_pose(pose)}
                offset = _segment_end(sr)
            self._marks.mark("all_prepared", time.perf_counter())
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        t = time.perf_counter()
        joined = JoinedPlan.of(segments, start_pose)
        latencies["assemble_ms"] = (time.perf_counter() - t) * 1000
        self._marks.mark("joined", time.perf_counter())
        if self._stopped.is_set():
            raise TurnInterruptedError("the turn was stopped while planning", "nothing was said or moved")
        self.progress("performing")
        performed = self._perform_segment(joined.timeline, joined.clip, joined.aligned, t_start, None)
        return reply, segments, [performed], joined

    def _prepare_while_performing(
        self,
        user_turn: UserTurn | None,
        reply: Reply | None,
        latencies: dict[str, float],
        t_start: float,
        start_pose: dict[str, float],
    ) -> tuple[Reply, list[SegmentResult], list[SegmentPerformance], None]:
        """Segment i is performed while a worker thread plans, synthesizes and aligns segment i+1.

        Each segment is its own performance (speech and motion from one instant, its own
        SyncMonitor); segment i+1 starts the moment segment i's ends, from the pose it ended in.
        """
        import asyncio
        import queue

        from resinhr.dialogue.turn import plan_turn

        ready: queue.Queue[tuple[Reply, SegmentResult, PlannedSegment] | BaseException | None] = queue.Queue()
        planned_at: dict[str, float] = {}  # the worker's figures, read once it has finished
        queued = [0]
        with self._start_cv:
            self._starts = 0

        def produce() -> None:
            async def go() -> None:
                pose = dict(start_pose)
                t0 = time.perf_counter()
                announced = reply is not None
                last: PlannedSegment | None = None
                async for ps in plan_turn(
                    user_turn,
                    self.conversation,
                    self.config,
                    reply=reply,
                    planner=self.planner,
                    durations=self._plan_duration,
                    previous_pose=start_pose,
                    cancel=self.cancel,
                    tokens=self._tokens,
                    phrase_tokens=self._phrase_meter,
                ):
                    marks = self._marks
                    now = time.perf_counter()
                    # the first phrase was known when its gesture's planning began
                    marks.mark("reply_known", now - ps.gesture.planning_s)
                    marks.mark("first_phrase_planned", now)
                    # the LLM's reply arrives with its first phrase's gesture, or after it when that
                    # phrase was handed on before the reply was written (ps.follows known)
                    if not announced and ps.follows is None:
                        llm_ms = sum(c.latency_s for c in ps.reply.calls) * 1000
                        self._reply_known(ps.reply, llm_ms or (time.perf_counter() - t0) * 1000)
                        announced = True
                    last = ps
                    clip, synth_ms = self._clip(ps.segment)
                    marks.mark("first_phrase_synthesized", time.perf_counter())
                    sr = self._prepare(ps, clip, synth_ms, pose, 0.0)
                    marks.mark("first_phrase_aligned", time.perf_counter())
                    self._segment_ready(sr)
                    pose = {**pose, **sr.aligned.timeline.final_pose(pose)}
                    ready.put((ps.reply, sr, ps))
                    queued[0] += 1
                    self._wait_start(queued[0])
                if not announced and last is not None and last.reply is not None:
                    self._reply_known(last.reply, sum(c.latency_s for c in last.reply.calls) * 1000)
                planned_at["dialogue_ms"] = (time.perf_counter() - t0) * 1000

            try:
                asyncio.run(go())
                ready.put(None)
            except BaseException as e:  # handed to the performing thread, which raises it
                ready.put(e)

        self.progress("planning and performing, segment by segment")
        worker = threading.Thread(target=produce, name="resinhr-plan", daemon=True)
        worker.start()
        segments: list[SegmentResult] = []
        performed: list[SegmentPerformance] = []
        the_reply = reply
        try:
            while True:
                item = ready.get() if performed or the_reply is not None else self._await_reply(ready, latencies)
                if item is None:
                    break
                if isinstance(item, BaseException):
                    if self._stopped.is_set() and not performed:
                        raise TurnInterruptedError("the turn was stopped while planning", "nothing was said or moved")
                    if self._stopped.is_set():
                        break  # planning was cancelled by stop(): keep what was performed
                    raise item
                the_reply, sr, ps = item
                if self._stopped.is_set():
                    break
                actual = self.robot.angles()
                drift = max((abs(actual[j] - v) for j, v in sr.aligned.start_pose.items() if j in actual), default=0.0)
                if drift > 1e-3:
                    # the robot is not where the plan assumed (a degradation changed the previous segment's
                    # end): align again from where it is, so the gate is not asked for a jump
                    note = f"re-aligned from the robot's pose ({drift:.3f} rad from the planned start)"
                    sr = self._prepare(ps, sr.clip, sr.latencies_ms["speech_ms"], actual, 0.0)
                    sr.align_note = f"{sr.align_note}; {note}"
                self.progress(f"performing segment {sr.index}")
                done = self._perform_segment(sr.aligned.timeline, sr.clip, sr.aligned, t_start, sr.index)
                segments.append(sr)
                performed.append(done)
                if done.result.stop_reason != "completed":
                    break
        finally:
            self.cancel.cancel()  # nothing more is needed from the planner
            with self._start_cv:
                self._start_cv.notify_all()
            worker.join(timeout=5.0)
        latencies.update(planned_at)
        if not performed or the_reply is None:
            raise TurnInterruptedError("the turn was stopped while planning", "nothing was said or moved")
        t0 = performed[0].result.started_at
        for sr, p in zip(segments, performed, strict=True):
            sr.offset = round(p.result.started_at - t0, 4)
        return the_reply, segments, performed, None

    def _wait_start(self, n: int) -> None:
        """Block the planner thread until the ``n``-th performance of the turn has started.

        A performance's start is its one time-critical moment (on NAOqi the motion call is timed to
        the instant the audio sounds); the planner's work holds the GIL in long stretches (Praat's
        DTW, espeak-ng, numpy), which made that call leave tens of ms late. Waiting costs the next
        segment's preparation only the start's own ~0.1 s."""
        with self._start_cv:
            self._start_cv.wait_for(lambda: self._starts >= n or self.cancel.cancelled, timeout=5.0)

    def _started_one(self) -> None:
        with self._start_cv:
            self._starts += 1
            self._start_cv.notify_all()

    # -- one record for both modes ------------------------------------------------------------------

    def _assemble(
        self,
        *,
        turn_id: str,
        kind: str,
        created: float,
        user_turn: UserTurn | None,
        reply: Reply,
        segments: list[SegmentResult],
        performed: list[SegmentPerformance],
        joined: JoinedPlan | None,
        start_pose: dict[str, float],
        inputs: dict[str, Any],
        latencies: dict[str, float],
        t_start: float,
    ) -> TurnResult:
        """The turn's record from its prepared segments and what performing them gave.

        ``performed`` holds one performance per segment (overlapped) or one for the whole turn;
        ``joined`` is the turn's timeline and speech when they were joined before performing.
        """
        first = performed[0]
        latencies["plan_ready_to_start_ms"] = first.ready_to_start_ms
        latencies["response_ms"] = first.response_ms
        latencies["perform_wall_ms"] = sum(p.wall_ms for p in performed)
        latencies["align_ms"] = sum(s.latencies_ms["align_ms"] for s in segments)
        if any(c.latency_s for c in reply.calls):
            latencies["reply_llm_ms"] = sum(c.latency_s for c in reply.calls) * 1000
        if joined is None:
            t = time.perf_counter()
            joined = JoinedPlan.of(segments, start_pose)
            latencies["assemble_ms"] = (time.perf_counter() - t) * 1000
        result = PerformanceResult.join(
            [p.result for p in performed], [len(s.clip.words) for s in segments], joined.clip
        )
        said = list(result.speech.clip.words) if result.speech is not None else []
        words_spoken = [
            {"index": w.index, "text": w.text, "start": round(w.start, 4), "end": round(w.end, 4)} for w in said
        ]
        metrics = self._metrics(segments, joined, result, performed)
        steps = waterfall(self._marks, t_start, latencies, _waterfall_details(user_turn, reply, segments))
        if steps:
            latencies["first_sound_ms"] = sum(st.ms for st in steps)
        latencies["total_ms"] = (time.perf_counter() - t_start) * 1000
        per_segment = self.config.pipeline.overlap
        trace = [
            {"segment": i, **ev.to_dict()} if per_segment else ev.to_dict()
            for i, p in enumerate(performed)
            for ev in p.monitor.trace
        ]
        return TurnResult(
            id=turn_id,
            kind=kind,
            created=created,
            user_turn=user_turn,
            reply=reply,
            segments=segments,
            timeline=joined.timeline,
            clip=joined.clip,
            performance=result,
            robot=self.robot.name,
            llm=self.config.llm.backend,
            status="interrupted" if result.stop_reason == "stopped" else result.stop_reason,
            words_spoken=words_spoken,
            latencies_ms=latencies,
            metrics=metrics,
            decisions=[d.to_dict() for p in performed for d in p.decisions],
            monitor_trace=trace,
            gate_checks=sum(p.gate_checks for p in performed),
            inputs=inputs,
            fallbacks=turn_fallbacks(reply, [s.gesture for s in segments], self._retrieval_fallback()),
            flags=output_flags(None if user_turn is None else user_turn.transcript, reply),
            waterfall=[st.to_dict() for st in steps],
        )

    def _retrieval_fallback(self) -> str | None:
        """Why the planner's gesture retrieval runs on BM25 (its embedding model missing), or None."""
        shared = getattr(getattr(self.planner, "retriever", None), "retriever", None)
        reason = getattr(shared, "fallback_reason", None)
        return reason if isinstance(reason, str) else None

    def _await_reply(self, ready: Any, latencies: dict[str, float]) -> Any:
        """The first planned phrase, a thinking gesture shown meanwhile (``pipeline.thinking``)."""
        after = self.config.pipeline.thinking_after_s
        if after is None or not isinstance(self.clock, RealClock):
            return ready.get()
        from resinhr.pipeline.thinking import Thinking

        with Thinking(self.robot, delay_s=after) as thinking:
            item = ready.get()
        rec = thinking.record
        if rec.started_after_s is not None:
            latencies["thinking_ms"] = rec.ran_s * 1000
        self._stage("think", "done", None, f"{rec.gesture}: {rec.outcome}", rec.ran_s * 1000, **rec.to_dict())
        return item

    def _prepare(
        self, ps: PlannedSegment, clip: SpeechClip, synth_ms: float, pose: Mapping[str, float], offset: float
    ) -> SegmentResult:
        """A planned segment aligned on its clip, starting from ``pose``."""
        seg, g = ps.segment, ps.gesture
        pose = dict(pose)
        t = time.perf_counter()
        note = ""
        timing = self.config.timing
        # the speech times alignment works on (timing.align_speech); the robot still speaks ``clip``
        on = clip if timing.align_speech == "synthesized" else self.durations.predict_clip(seg.text, seg.voice)
        sg = gestures_from_timeline(g.timeline, g.start_pose or pose, on, g.target_duration)
        al: AlignedSegment | None = None
        if not timing.align_strokes and g.timeline.tracks:
            al = as_planned(g.timeline, pose, sg, clip, self.ctx.with_previous(pose), timing)
            n = len(sg.gestures) if sg is not None else 0
            note = (
                f"alignment off: performed as planned ({n} stroke{'' if n == 1 else 's'} measured against their words)"
            )
        elif sg is None:
            note = "the planned motion has no stroke to anchor: the segment is spoken still"
        else:
            try:
                follows = (
                    ps.follows
                    if ps.follows is not None
                    else (ps.reply is not None and seg.index < len(ps.reply.segments) - 1)
                )
                al = align(sg, on, seg.arousal, timing, self.ctx.with_previous(pose), pose, follows=follows)
                n = len(sg.gestures)
                note = f"{n} stroke{'' if n == 1 else 's'} anchored to words"
                if on is not clip:
                    note += " (their predicted times)"
            except TimingError as e:
                note = f"alignment failed ({e.message}): the segment is spoken still"
        if al is None:
            al = _still(clip, pose, tuple(g.timeline.names) or ("HeadPitch",), self.ctx)
        align_ms = (time.perf_counter() - t) * 1000
        return SegmentResult(
            index=seg.index,
            text=seg.text,
            emotion=seg.emotion.value,
            valence=seg.valence,
            arousal=seg.arousal,
            voice=seg.voice.to_dict(),
            offset=offset,
            clip=clip,
            predicted_duration=g.target_duration,
            gesture=g,
            aligned=al,
            align_note=note,
            latencies_ms={"speech_ms": synth_ms, "gesture_ms": g.planning_s * 1000, "align_ms": align_ms},
        )

    def _perform_segment(
        self, timeline: Timeline, clip: SpeechClip, aligned: AlignedSegment, t_start: float, segment: int | None
    ) -> SegmentPerformance:
        """Perform ``timeline`` with ``clip`` under a SyncMonitor whose decisions replace the rest of
        the motion (``segment``: which one, or None for the whole turn as one performance)."""
        monitor = SyncMonitor(aligned, self.clock, self.config.timing, self.ctx)
        plan_of = {0: 0}  # the robot's timeline number → the monitor's plan id
        start_of = {0: 0.0}  # the robot's timeline number → its t = 0, s from the start instant
        pending: list[Decision] = []
        decisions: list[Decision] = []
        first_wall: list[float] = []
        gate = getattr(self.robot, "gate", None)
        checks_before = gate.checks if gate is not None else 0

        def take(d: Decision | None) -> None:
            if d is not None and d.kind != "continue" and d.timeline is not None:
                decisions.append(d)
                pending[:] = [d]

        def on_event(ev: RobotEvent) -> None:
            if self.extra_on_event is not None:
                self.extra_on_event(ev)
            if isinstance(ev, RobotMotionProgress):
                if not first_wall:
                    first_wall.append(time.perf_counter())
                    # the plan has the words from the motion's t = 0: audio that started before a
                    # late motion is heard early, and that is drift the monitor must see
                    monitor.start(ev.time - ev.offset, ev.time - ev.offset)
                    self._started_one()
                plan = plan_of.get(ev.segment)
                if plan is None:
                    return
                position = ev.offset - start_of[ev.segment]
                take(monitor.on_motion(MotionPosition(ev.time, position, plan)))
                if pending and not self._stopped.is_set():
                    d = pending[0]
                    if d.plan != plan and position >= d.switch_position - 1e-9:
                        pending.clear()
                        try:
                            self.robot.replace_remaining(d.timeline)
                            plan_of[ev.segment + 1] = d.plan
                            start_of[ev.segment + 1] = ev.offset
                        except UnsafeMotionError as e:
                            monitor.note("replace_refused", ev.time, reason=e.message)
                take(monitor.tick(ev.time))
            elif isinstance(ev, SpeechWord):
                take(monitor.on_speech(SpeechEvent("word", ev.time, ev.offset, ev.index, ev.text)))
            elif isinstance(ev, PlaybackStall):
                take(monitor.on_playback(ev.time, stalled=not ev.resumed))

        where = f"segment {segment} on" if segment is not None else "speech and motion on"
        self._stage("perform", "started", segment, f"{where} the {self.robot.name} robot")
        t_ready = time.perf_counter()
        self._performing.set()
        try:
            if self._stopped.is_set():
                raise TurnInterruptedError("the turn was stopped before it was performed", "nothing was said or moved")
            try:
                with performing():  # an embedded LLM writing meanwhile yields to this (llm.nice)
                    result = self.robot.perform(timeline, clip, on_event=on_event)
            except PerformanceLostError as e:
                result = e.result  # the turn is recorded as far as it went; its stop reason says why
        finally:
            self._performing.clear()
            if not first_wall:  # it never reached its first cycle: the planner need not wait for it
                self._started_one()
        if result.speech is not None and clip.source == "predicted":
            self.heard_rate.observe(clip, result.speech.clip)
        t_end = time.perf_counter()
        started = first_wall[0] if first_wall else t_end
        self._marks.mark("perform_called", t_ready)
        if first_wall:
            self._marks.mark("first_sample", first_wall[0])
        self._stage(
            "perform", "done", segment, result.stop_reason, (t_end - t_ready) * 1000, stop_reason=result.stop_reason
        )
        return SegmentPerformance(
            result=result,
            monitor=monitor,
            decisions=decisions,
            gate_checks=(gate.checks - checks_before) if gate is not None else 0,
            ready_to_start_ms=(started - t_ready) * 1000,
            wall_ms=(t_end - t_ready) * 1000,
            response_ms=(started - t_start) * 1000,
        )

    def _metrics(
        self,
        segments: list[SegmentResult],
        joined: JoinedPlan,
        result: PerformanceResult,
        performed: list[SegmentPerformance],
    ) -> dict[str, Any]:
        """The turn's TSA, jerk and e_sync (``timing.metrics.turn_tsa``) on the executed trajectory,
        on the performance's axis (t = 0 at its start instant: the robot's event offsets and the
        segment offsets are on it); each segment's own figures go to its ``metrics``.

        A segment whose speech started apart from its motion (NAOqi's laptop audio) has its speech
        offset on that axis too, so a motion that left late counts as late."""
        tr = result.trajectory
        t0 = result.started_at
        zeros = np.zeros_like(tr.angles)
        executed = Trajectory(tr.times - t0, tr.names, tr.angles, zeros, zeros, zeros)
        if len(performed) == len(segments):  # one performance per segment
            speech_at = [p.result.speech_started_at for p in performed]
            apart = [None if t is None else t - t0 for t in speech_at]
        else:  # the turn as one performance: every segment is as far from its motion as the first
            lead = None if result.speech_started_at is None else result.speech_started_at - t0
            apart = [None if lead is None else s.offset + lead for s in segments]
        measured = turn_tsa(
            [
                SegmentTiming(index=s.index, offset=s.offset, aligned=s.aligned, clip=s.clip, speech_offset=a)
                for s, a in zip(segments, apart, strict=True)
            ],
            executed,
            result.speech_events,
            {w.index: w.start for w in joined.aligned.clip.words},
            [pair for p in performed for pair in p.monitor.pairs],
            sum(len(p.monitor.decisions) for p in performed),
        )
        for s, m in zip(segments, measured.segments, strict=True):
            s.metrics = m
        return measured.to_dict()


@dataclass(frozen=True, kw_only=True)
class SegmentPerformance:
    """What performing one timeline gave: a segment's (overlapped) or the whole turn's."""

    result: PerformanceResult
    monitor: SyncMonitor
    decisions: list[Decision]
    gate_checks: int  # timelines the robot's safety gate checked during it, replacements included
    ready_to_start_ms: float
    wall_ms: float
    response_ms: float  # from the turn's start (t_start) to the motion's first cycle


@dataclass(frozen=True, kw_only=True)
class JoinedPlan:
    """The turn's segments joined on one axis: timeline, speech and alignment from the utterance start."""

    timeline: Timeline
    clip: SpeechClip
    aligned: AlignedSegment

    @classmethod
    def of(cls, segments: list[SegmentResult], start_pose: Mapping[str, float]) -> JoinedPlan:
        offsets = [s.offset for s in segments]
        timeline = concat_timelines(
            [(s.offset, s.aligned.timeline, s.aligned.start_pose) for s in segments], start_pose
        )
        clip = concat_clips([s.clip for s in segments], offsets, _segment_end(segments[-1]))
        return cls(
            timeline=timeline, clip=clip, aligned=turn_aligned([s.aligned for s in segments], offsets, timeline, clip)
        )


def _decode_rate(reply: Reply) -> float | None:
    """The reply's LLM calls' writing speed: tokens after each call's first over the time after its
    first (``ChatResult.tokens_per_s``, over every call); None when no call reported a first token."""
    tokens = seconds = 0.0
    for c in reply.calls:
        if c.ttft_s is not None and c.completion_tokens and c.completion_tokens > 1 and c.latency_s > c.ttft_s:
            tokens += c.completion_tokens - 1
            seconds += c.latency_s - c.ttft_s
    return round(tokens / seconds, 1) if seconds > 0 else None


def _waterfall_details(user_turn: UserTurn | None, reply: Reply, segments: list[SegmentResult]) -> dict[str, str]:
    """What the waterfall's steps add in words: how the utterance ended and was read, the LLM's
    first token, the first phrase's own costs."""
    out: dict[str, str] = {}
    ev = user_turn.evidence if user_turn is not None else {}
    if ev.get("live_ended_by"):
        out["end_silence"] = f"ended by {ev['live_ended_by']}"
    if ev.get("early_reading_ms") is not None:
        out["perception"] = f"read in the pause: begun {ev['early_reading_ms']:.0f} ms before the end was decided"
    first = next((c for c in reply.calls if c.ttft_s is not None), None)
    if first is not None:
        out["reply_known"] = f"LLM first token after {first.ttft_s * 1000:.0f} ms ({first.backend})"
    if segments:
        lat = segments[0].latencies_ms
        out["first_phrase_synthesized"] = f"{lat.get('speech_ms', 0.0):.0f} ms synthesis"
        out["first_phrase_planned"] = f"{lat.get('gesture_ms', 0.0):.0f} ms gesture planning"
    return out


def _segment_end(segment: SegmentResult) -> float:
    """When a segment is over (its speech and its motion both), s from the utterance start."""
    return round(segment.offset + max(segment.clip.duration, segment.aligned.timeline.duration), 4)
