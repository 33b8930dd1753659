"""Run the ablation: each corpus utterance in each configuration, one turn on the simulated NAO.

``perform`` runs one (utterance, configuration) turn on a virtual clock and writes its turn folder
(``resinhr.pipeline.files.write_turn``) plus ``eval.json`` (the measures of ``metrics.turn_metrics``
and the cache key). ``run`` runs the matrix into ``OUT/turns/<utterance>/<configuration>/``,
reusing every folder whose ``eval.json`` carries the same key, so an interrupted run resumes where
it stopped; the key hashes the corpus entry, the configuration, the planner and the resolved
pipeline configuration, so changing any of them re-runs exactly the turns it affects (``fresh``
re-runs everything, e.g. after changing the code).

Every turn starts from StandInit on its own virtual clock and plans from the same pose, so a turn's
result does not depend on which turns ran before it, and the configurations of one utterance are
paired. One ``Evaluator`` per process holds the backends all configurations share (espeak-ng, the
retrieval model, the LLM): models load once, not per turn. The trace database is off.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from resinhr.core.config import ResinConfig, load_config
from resinhr.core.errors import InputFileError, ResinError
from resinhr.evaluation.configs import CONFIGURATIONS, Configuration, check_planner, get_configuration
from resinhr.evaluation.corpus import CorpusUtterance

#: bump when what eval.json holds changes, so old caches are not read as new ones
METRICS_VERSION = 4
EVAL_FILE = "eval.json"

Progress = Callable[[int, int, str, bool], None]


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


#: what every evaluation turn shares: the simulator, no trace, nothing on the speakers
_BASE = {
    "robot": {"backend": "sim", "play_audio": False},
    "speech": {"play_audio": False},
    "pipeline": {"trace": False},
}


def resolved_config(
    configuration: Configuration, planner: str = "composer", config_path: str | Path | None = None
) -> ResinConfig:
    """The pipeline configuration one configuration runs with: the defaults, or a TOML file (and the
    environment) when ``config_path`` is given, under the configuration's switches. Without a file
    neither the user's config file nor RESINHR_* variables apply, so a run is reproducible."""
    over = _merge(_BASE, configuration.overrides(planner))
    if config_path is None:
        return ResinConfig.model_validate(over)
    return load_config(config_path, overrides=over)


def cache_key(utterance: CorpusUtterance, configuration: Configuration, planner: str, config: ResinConfig) -> str:
    from resinhr import __version__

    parts = [
        str(METRICS_VERSION),
        __version__,
        utterance.fingerprint(),
        configuration.fingerprint(),
        planner,
        config.model_dump_json(),
    ]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:24]


def turn_dir(out: Path, utterance_id: str, configuration: str) -> Path:
    return out / "turns" / utterance_id / configuration


class _SameSpeech:
    """The TTS, returning one clip per (text, voice) in a process: espeak-ng's timings of one text
    vary by a few per cent between calls, and the configurations of an utterance should be compared
    on the same speech (the NoEmotion voice differs, so it has clips of its own). Every call still
    synthesizes, so the pipeline's speech latency is the engine's, not a lookup's."""

    def __init__(self, tts: Any) -> None:
        self._tts = tts
        self._clips: dict[tuple[str, str], Any] = {}

    def __getattr__(self, name: str) -> Any:
        return getattr(self._tts, name)

    def synthesize(self, text: str, voice: Any = None, marks: Sequence[Any] = ()) -> Any:
        if marks:
            return self._tts.synthesize(text, voice, marks)
        key = (text, json.dumps(voice.to_dict() if voice is not None else None, sort_keys=True))
        fresh = self._tts.synthesize(text, voice)
        if len(self._clips) > 2048:
            self._clips.clear()
        return self._clips.setdefault(key, fresh)


class Evaluator:
    """Performs evaluation turns; keeps one TurnRunner per configuration, all sharing one TTS, one
    retrieval model and one LLM."""

    def __init__(self, planner: str = "composer", config_path: str | Path | None = None) -> None:
        self.planner = check_planner(planner)
        self.config_path = config_path
        self._runners: dict[str, Any] = {}
        self._shared: dict[str, Any] = {}
        self.performed = 0

    def config_for(self, configuration: Configuration) -> ResinConfig:
        return resolved_config(configuration, self.planner, self.config_path)

    def _runner(self, configuration: Configuration) -> Any:
        r = self._runners.get(configuration.name)
        if r is not None:
            return r
        from resinhr.core.clock import VirtualClock
        from resinhr.dialogue.gestures import make_planner
        from resinhr.dialogue.llm import make_llm
        from resinhr.dialogue.retrieval import make_retriever
        from resinhr.pipeline import TurnRunner
        from resinhr.robot.simulated import SimulatedNao
        from resinhr.speech import make_tts

        cfg = self.config_for(configuration)
        sh = self._shared
        if "tts" not in sh:
            sh["tts"] = _SameSpeech(make_tts(cfg.speech, cfg.nao.url))
            sh["retriever"] = make_retriever(cfg.dialogue.retriever)
        llm_key = f"llm:{cfg.llm.backend}"
        if llm_key not in sh:
            sh[llm_key] = make_llm(cfg.llm)
        clock = VirtualClock()
        robot = SimulatedNao.from_config(cfg, clock)
        robot.wake()
        r = TurnRunner(cfg, clock=clock, robot=robot, tts=sh["tts"], llm=sh[llm_key])
        # one retrieval model for every configuration (TurnRunner would build its own)
        r.planner = make_planner(cfg, sh[llm_key], retriever=sh["retriever"], cancel=r.cancel)
        self._runners[configuration.name] = r
        if not configuration.uses_llm(self.planner):
            # one unrecorded turn first, so that no measured latency is a model loading or code
            # compiling (the retrieval encoder, espeak-ng, the verifier's compiled checks); an LLM
            # planner is not warmed: its first call would cost as much as a turn
            self.perform(_WARM_UP, configuration)
            self.performed -= 1
        return r

    def perform(self, utterance: CorpusUtterance, configuration: Configuration) -> tuple[Any, dict[str, Any]]:
        """One turn: (the TurnResult, its measures)."""
        from resinhr.core.emotion import Emotion
        from resinhr.core.turn import UserTurn
        from resinhr.dialogue.reply import voice_for
        from resinhr.dialogue.types import Reply, ReplySegment
        from resinhr.evaluation.metrics import turn_metrics

        runner = self._runner(configuration)
        cfg = runner.config
        runner.robot.go_to_posture("StandInit")  # every turn from the same pose: results are paired
        segs = [
            ReplySegment(
                index=i,
                text=p.text,
                emotion=Emotion.parse(p.emotion),
                valence=p.valence,
                arousal=p.arousal,
                voice=voice_for(
                    Emotion.parse(p.emotion), p.valence, p.arousal, cfg.speech.voice, cfg.speech.emotion_voice
                ),
            )
            for i, p in enumerate(utterance.reply)
        ]
        reply = Reply(segs, "given")
        user = UserTurn.stated(
            utterance.user_prompt,
            Emotion.parse(utterance.emotion),
            utterance.valence,
            utterance.arousal,
            backend="corpus",
        )
        inputs = {
            "utterance": utterance.id,
            "configuration": configuration.name,
            "planner": self.planner,
            "user_prompt": utterance.user_prompt,
        }
        t0 = time.perf_counter()
        result = runner.run(user, reply, "eval", inputs, {}, t0)
        self.performed += 1
        return result, turn_metrics(result, runner.ctx)

    def perform_to(self, utterance: CorpusUtterance, configuration: Configuration, folder: Path) -> dict[str, Any]:
        """Perform the turn and write its folder and eval.json; returns the eval record."""
        from resinhr.pipeline.files import write_turn

        cfg = self.config_for(configuration)
        key = cache_key(utterance, configuration, self.planner, cfg)
        if folder.exists():
            shutil.rmtree(folder)
        result, m = self.perform(utterance, configuration)
        # each turn keeps its report.html (~25 ms; the study kit's clips come from these folders); the
        # per-turn paper figures (~0.7 s of matplotlib each) would be most of the run, and the
        # evaluation's report draws its own
        write_turn(result, folder, cfg.nao.url, figures=False)
        record = {
            "key": key,
            "utterance": utterance.id,
            "utterance_emotion": utterance.emotion,
            "segments_n": len(utterance.reply),
            "configuration": configuration.name,
            "planner": self.planner,
            "metrics": m,
        }
        tmp = folder / f".{EVAL_FILE}.tmp"
        tmp.write_text(json.dumps(record, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        os.replace(tmp, folder / EVAL_FILE)  # written last: a folder without it is not a finished turn
        return record


_WARM_UP = CorpusUtterance(
    id="warm-up",
    user_prompt="Hello.",
    emotion="NEUTRAL",
    valence=0.0,
    arousal=0.0,
    reply=({"text": "Hello, nice to see you again.", "emotion": "HAPPY", "valence": 5.0, "arousal": 3.0},),  # type: ignore[arg-type]
)

_EVALUATORS: dict[tuple[str, str | None], Evaluator] = {}


def _evaluator(planner: str, config_path: str | Path | None = None) -> Evaluator:
    key = (planner, None if config_path is None else str(config_path))
    ev = _EVALUATORS.get(key)
    if ev is None:
        ev = _EVALUATORS[key] = Evaluator(planner, config_path)
    return ev


def _as_configuration(configuration: Configuration | str) -> Configuration:
    return configuration if isinstance(configuration, Configuration) else get_configuration(configuration)


def perform(
    utterance: CorpusUtterance,
    configuration: Configuration | str,
    out_dir: Path,
    *,
    planner: str = "composer",
    config_path: str | Path | None = None,
) -> Path:
    """Perform ``utterance`` in ``configuration`` on the simulator and write the turn folder (and its
    eval.json) to ``out_dir``; returns ``out_dir``."""
    conf = _as_configuration(configuration)
    _evaluator(check_planner(planner), config_path).perform_to(utterance, conf, Path(out_dir))
    return Path(out_dir)


def cached_record(folder: Path, key: str) -> dict[str, Any] | None:
    """The eval record in ``folder`` if it is a finished turn with this cache key."""
    p = folder / EVAL_FILE
    try:
        rec = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("key") != key:
        return None
    if not ((folder / "turn.json").is_file() and (folder / "executed.json").is_file()):
        return None
    return rec


@dataclass(kw_only=True)
class EvalRun:
    """What ``run`` did: every record (in utterance × configuration order) and how many turns were
    performed now or taken from the cache."""

    out: Path
    records: list[dict[str, Any]]
    performed: int
    cached: int
    wall_s: float
    planner: str
    configurations: list[str]
    utterances: list[str]
    jobs: int
    failures: list[dict[str, str]] = field(default_factory=list)


# -- worker processes ----------------------------------------------------------------------------

_WORKER: Evaluator | None = None


def _init_worker(planner: str, config_path: str | None) -> None:
    global _WORKER
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER = Evaluator(planner, config_path)


def _work(utt_json: str, conf_name: str, folder: str) -> dict[str, Any]:
    assert _WORKER is not None
    utt = CorpusUtterance.model_validate_json(utt_json)
    return _WORKER.perform_to(utt, CONFIGURATIONS[conf_name], Path(folder))


def run(
    utterances: Sequence[CorpusUtterance],
    configurations: Sequence[Configuration | str],
    out: Path,
    *,
    planner: str = "composer",
    jobs: int = 1,
    fresh: bool = False,
    config_path: str | Path | None = None,
    progress: Progress | None = None,
) -> EvalRun:
    """Run every utterance in every configuration into ``out/turns``, resuming from the cache.

    ``progress(done, total, label, cached)`` is called after each turn. The summary files and the
    report are written by ``resinhr.evaluation.report.write_outputs``.
    """
    check_planner(planner)
    if jobs < 1:
        raise ResinError(f"--jobs {jobs} is not a positive number", "use 1, or 2 on a 2-core machine")
    confs = [_as_configuration(c) for c in configurations]
    if not utterances or not confs:
        raise ResinError("nothing to evaluate", "choose at least one utterance and one configuration")
    out = Path(out)
    try:
        (out / "turns").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputFileError(f"cannot create the output folder {out}: {e}", "choose another --out") from None
    t0 = time.perf_counter()
    keys = {c.name: resolved_config(c, planner, config_path) for c in confs}
    tasks: list[tuple[CorpusUtterance, Configuration, Path]] = []
    records: dict[tuple[str, str], dict[str, Any]] = {}
    total = len(utterances) * len(confs)
    done = 0
    for u in utterances:
        for c in confs:
            folder = turn_dir(out, u.id, c.name)
            rec = None if fresh else cached_record(folder, cache_key(u, c, planner, keys[c.name]))
            if rec is None:
                tasks.append((u, c, folder))
            else:
                rec["cached"] = True
                records[(u.id, c.name)] = rec
                done += 1
                if progress is not None:
                    progress(done, total, f"{u.id} · {c.name}", True)
    cached = done

    def finished(rec: dict[str, Any], label: str) -> None:
        nonlocal done
        rec["cached"] = False
        records[(rec["utterance"], rec["configuration"])] = rec
        done += 1
        if progress is not None:
            progress(done, total, label, False)

    workers = min(jobs, len(tasks))
    if workers <= 1:
        ev = _evaluator(planner, config_path)
        for u, c, folder in tasks:
            finished(ev.perform_to(u, c, folder), f"{u.id} · {c.name}")
    else:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")  # no fork of a process that holds threads and models
        cp = None if config_path is None else str(config_path)
        with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker, initargs=(planner, cp)) as pool:
            futures = {
                pool.submit(_work, u.model_dump_json(), c.name, str(folder)): f"{u.id} · {c.name}"
                for u, c, folder in tasks
            }
            for fut in as_completed(futures):
                finished(fut.result(), futures[fut])
    ordered = [records[(u.id, c.name)] for u in utterances for c in confs]
    return EvalRun(
        out=out,
        records=ordered,
        performed=len(tasks),
        cached=cached,
        wall_s=time.perf_counter() - t0,
        planner=planner,
        configurations=[c.name for c in confs],
        utterances=[u.id for u in utterances],
        jobs=workers if tasks else jobs,
    )
