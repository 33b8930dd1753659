"""What every front end of a turn shares: the configuration with its per-turn choices, the runner,
a typed user line, and keeping the turn (its folder and its trace record).

The command line (``resinhr say`` / ``turn`` / ``reply``) and the web studio both build turns from
these, so a turn run from either is configured, run and recorded the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from resinhr.core.clock import RealClock, VirtualClock
from resinhr.core.config import ResinConfig, load_config
from resinhr.core.errors import ResinError
from resinhr.core.turn import UserTurn
from resinhr.pipeline.stages import StageEvent

if TYPE_CHECKING:
    from resinhr.dialogue.llm import LLM
    from resinhr.pipeline.results import TurnResult
    from resinhr.pipeline.trace import TraceStore
    from resinhr.pipeline.turn import TurnRunner
    from resinhr.robot.protocol import Robot
    from resinhr.speech.protocol import TTS

DEFAULT_NAOQI_PORT = 9559


def naoqi_url(address: str) -> str:
    """``tcp://HOST:PORT`` from ``HOST``, ``HOST:PORT`` or a ``tcp://`` URL (port 9559 by default)."""
    a = address.strip()
    rest = a.removeprefix("tcp://")
    if not rest or any(c.isspace() for c in rest) or "/" in rest or "@" in rest:
        raise ResinError(
            f"{address!r} is not a NAO address", "give the robot's IP, e.g. 192.168.1.12 or 192.168.1.12:9559"
        )
    host, port = rest, str(DEFAULT_NAOQI_PORT)
    if rest.startswith("["):  # an IPv6 literal, [::1]:9559
        end = rest.find("]")
        if end < 0:
            raise ResinError(f"{address!r} is not a NAO address", "write an IPv6 address as [::1]:9559")
        host, tail = rest[: end + 1], rest[end + 1 :]
        if tail:
            if not tail.startswith(":"):
                raise ResinError(f"{address!r} is not a NAO address", "write an IPv6 address as [::1]:9559")
            port = tail[1:]
    elif ":" in rest:
        host, port = rest.rsplit(":", 1)
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ResinError(f"{address!r} is not a NAO address", "the port must be a number in 1–65535, e.g. :9559")
    return f"tcp://{host}:{int(port)}"


def turn_config(
    path: str | Path | None = None,
    llm: str | None = None,
    robot: str | None = None,
    nao_ip: str | None = None,
    base: dict[str, Any] | None = None,
) -> ResinConfig:
    """The resolved configuration with a turn's choices on top: LLM backend, robot, NAO address."""
    over: dict[str, Any] = dict(base or {})
    if llm:
        over["llm"] = {**over.get("llm", {}), "backend": llm}
    if robot or nao_ip:
        r: dict[str, Any] = dict(over.get("robot", {}))
        if robot:
            r["backend"] = robot
        if nao_ip:
            # one address for every NAOqi client: the robot, NAO's own voice, its microphones
            over["nao"] = {**over.get("nao", {}), "url": naoqi_url(nao_ip)}
            r.setdefault("backend", "naoqi")
        over["robot"] = r
    return load_config(path, overrides=over or None)


def make_runner(
    cfg: ResinConfig,
    clock: str = "real",
    *,
    progress: Callable[[str], None] | None = None,
    on_stage: Callable[[StageEvent], None] | None = None,
    llm: LLM | None = None,
    tts: TTS | None = None,
    robot: Robot | None = None,
) -> TurnRunner:
    """A TurnRunner on the configured robot; ``clock`` real, or virtual (the simulator only)."""
    from resinhr.pipeline.turn import TurnRunner

    if clock not in ("real", "virtual"):
        raise ResinError(f"--clock {clock!r} is unknown", "use real or virtual")
    if clock == "virtual" and cfg.robot.backend != "sim":
        raise ResinError("a virtual clock only drives the simulator", "drop --clock virtual with --robot naoqi")
    return TurnRunner(
        cfg,
        clock=VirtualClock() if clock == "virtual" else RealClock(),
        robot=robot,
        tts=tts,
        llm=llm,
        progress=progress,
        on_stage=on_stage,
    )


def text_turn(text: str, config: ResinConfig, hint: str = "give what the person said") -> UserTurn:
    """A UserTurn for typed text: emotion, valence and arousal from the words alone."""
    from resinhr.core.emotion import Emotion
    from resinhr.perception.fusion import fuse
    from resinhr.perception.text_affect import analyze_text

    if not text.strip():
        raise ResinError("the user's text is empty", hint)
    fused = fuse(None, analyze_text(text, config.perception.fusion), config.perception.fusion)
    return UserTurn.stated(
        " ".join(text.split()),
        Emotion(fused.emotion.value),
        float(fused.valence),
        float(fused.arousal),
        confidence=float(fused.confidence),
        backend="text",
        evidence=fused.evidence,
    )


TRACE_FILE = "trace.sqlite"


def trace_path(cfg: ResinConfig, root: str | Path | None) -> Path:
    """Where the trace database is: ``pipeline.trace_path``, else ``trace.sqlite`` in ``root``, the
    output folder that holds the turn folders (``out/`` for ``say --out out/turn``), so that each
    project's turns are found beside their folders and two projects never share a "last" turn."""
    from resinhr.pipeline.trace import default_trace_path

    if cfg.pipeline.trace_path:
        return Path(cfg.pipeline.trace_path)
    return Path(root) / TRACE_FILE if root is not None else default_trace_path()


def trace_store(cfg: ResinConfig, root: str | Path | None = None) -> TraceStore:
    from resinhr.pipeline.trace import TraceStore

    return TraceStore(trace_path(cfg, root))


def save_turn(
    result: TurnResult,
    cfg: ResinConfig,
    out: Path,
    on_stage: Callable[[StageEvent], None] | None = None,
    *,
    figures: bool = True,
) -> dict[str, Path]:
    """Write the turn folder to ``out`` and record the turn in the trace (unless ``pipeline.trace`` is off):
    ``pipeline.trace_path``, else ``trace.sqlite`` beside the turn folder (``trace_path``).

    ``figures``: also the paper figures (about 0.7 s of matplotlib), see ``write_turn``."""
    import time

    from resinhr.pipeline.files import write_turn

    t = time.perf_counter()
    paths = write_turn(result, out, cfg.nao.url, figures=figures)
    if on_stage is not None:
        on_stage(
            StageEvent(
                stage="written",
                state="done",
                segment=None,
                message=f"turn folder {out}",
                ms=(time.perf_counter() - t) * 1000,
                detail={"files": sorted(p.name for p in paths.values())},
            )
        )
    if cfg.pipeline.trace:
        t = time.perf_counter()
        store = trace_store(cfg, Path(out).resolve().parent)
        try:
            store.record(result)
        finally:
            store.close()
        if on_stage is not None:
            on_stage(
                StageEvent(
                    stage="recorded",
                    state="done",
                    segment=None,
                    message=f"trace {store.path}",
                    ms=(time.perf_counter() - t) * 1000,
                )
            )
    return paths
