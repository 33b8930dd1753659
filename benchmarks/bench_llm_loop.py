"""The real-time loop while the embedded LLM writes: motion cycle times with and without a bounded,
lower-priority model thread.

Each setting performs ``say`` of a three-phrase line on the simulated NAO on the real clock (20 ms
motion cycles in wall time, speech events at their audio instants, the SyncMonitor fed by the
robot's events) while another thread of the same process keeps the embedded SmolLM2 writing
replies (the reply prompt, as a turn's next phrase would be written), for the whole performance.
Settings: ``llm.n_threads`` 1 or 2 and ``llm.nice`` 0 or 10 (the model's own thread that many steps
below the loop, ``resinhr.dialogue.worker``). Reported per setting: how late each motion cycle
reached the event handler, the interval between consecutive cycles of one performance (20 ms when
on time), TSA,
degradations, and how fast the model wrote meanwhile (tokens/s) — lowering its priority must not
starve it either. ``--busy N`` adds N spinning processes for the whole run (stopped at its end).

Run: .venv/bin/python benchmarks/bench_llm_loop.py [--rounds 3] [--turns 1] [--settings none,2:0,1:0,1:10] [--busy 0]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from _common import machine
from bench_live_sync import LINE, Busy
from resinhr.core.clock import RealClock
from resinhr.core.config import load_config
from resinhr.core.turn import Emotion, UserTurn
from resinhr.dialogue.llamacpp_backend import LlamaCppLLM
from resinhr.dialogue.reply import reply_messages
from resinhr.pipeline import TurnRunner
from resinhr.robot.protocol import MotionProgress

USER = UserTurn.stated(
    "I finally passed my driving test today. I am so happy.",
    Emotion.HAPPY,
    6.0,
    5.0,
    confidence=0.8,
    backend="bench",
    speech_start=0.2,
    duration=2.7,
    audio_duration=3.0,
)


class Cycles:
    """Delivery instants of the motion cycles, and how late each was."""

    def __init__(self) -> None:
        self.late: list[float] = []
        self.gaps: list[float] = []
        self._last: float | None = None

    def on_event(self, ev: object) -> None:
        if isinstance(ev, MotionProgress):
            now = time.monotonic()
            self.late.append(now - ev.time)
            if ev.cycle > 0 and self._last is not None:  # within one performance, not across phrases
                self.gaps.append(now - self._last)
            self._last = now

    def reset(self) -> None:
        self.late.clear()
        self.gaps.clear()
        self._last = None


class Writer:
    """Keeps the model writing replies until stopped; counts the tokens and the time."""

    def __init__(self, llm: LlamaCppLLM, messages: list[dict[str, str]]) -> None:
        self.llm, self.messages = llm, messages
        self.tokens = 0
        self.seconds = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            t = time.perf_counter()
            r = self.llm.chat(self.messages, max_tokens=120, temperature=0.7)
            self.tokens += r.completion_tokens or 0
            self.seconds += time.perf_counter() - t

    def __enter__(self) -> Writer:
        self._thread.start()
        time.sleep(0.5)  # writing before the performance starts
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=120)


def q(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(p * (len(xs) - 1)))]


def run_setting(runner: TurnRunner, cycles: Cycles, threads: int, nice: int | None, turns: int) -> dict:
    degr, tsa = [], []
    writer = None
    cycles.reset()
    if nice is None:  # the loop alone, nothing writing
        ctx: object = _Null()
    else:
        cfg = load_config(overrides={"llm": {"backend": "llamacpp", "n_threads": threads, "nice": nice}}, environ={})
        llm = LlamaCppLLM(cfg.llm)
        llm.chat(reply_messages(USER, None, cfg), max_tokens=4)  # loaded, its prefix kept
        writer = ctx = Writer(llm, reply_messages(USER, None, cfg))
    with ctx:  # type: ignore[attr-defined]
        for _ in range(turns):
            r = runner.say(LINE, "HAPPY")
            degr.append(len(r.decisions))
            if r.metrics.get("tsa_ms") is not None:
                tsa.append(r.metrics["tsa_ms"])
    out = {
        "late": list(cycles.late),
        "gaps": list(cycles.gaps),
        "degr": degr,
        "tsa": tsa,
        "tok_s": writer.tokens / writer.seconds if writer and writer.seconds else None,
        "load": os.getloadavg()[0],
    }
    return out


class _Null:
    def __enter__(self) -> _Null:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def show(label: str, r: dict) -> None:
    late, gaps = r["late"], r["gaps"]
    ms = 1000.0
    tok = f"{r['tok_s']:5.1f} tok/s" if r["tok_s"] else "   no LLM  "
    print(
        f"{label:<26} cycle interval p50 {q(gaps, 0.5) * ms:5.1f} p95 {q(gaps, 0.95) * ms:5.1f} "
        f"max {max(gaps) * ms:6.1f} ms | late p50 {q(late, 0.5) * ms:5.1f} p95 {q(late, 0.95) * ms:5.1f} "
        f"max {max(late) * ms:6.1f} ms | TSA mean {statistics.mean(r['tsa']):5.1f} ms, degradations {r['degr']} "
        f"| LLM {tok} | load {r['load']:.1f} ({len(gaps)} cycles)",
        flush=True,
    )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--turns", type=int, default=1, help="turns per setting and round")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--settings", default="none,2:0,1:0,2:10,1:10", help="threads:nice, comma-separated; none: no LLM")
    ap.add_argument("--busy", type=int, default=0)
    ap.add_argument("--busy-max-s", type=float, default=600.0)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    cfg = load_config(overrides={"llm": {"backend": "none"}, "pipeline": {"trace": False}}, environ={})
    cycles = Cycles()
    runner = TurnRunner(cfg, clock=RealClock(), on_event=cycles.on_event)
    runner.say("Hello there.", "NEUTRAL")  # models loaded, kernels compiled
    settings = []
    for s in args.settings.split(","):
        if s == "none":
            settings.append((0, None))
        else:
            t, n = s.split(":")
            settings.append((int(t), int(n)))
    pooled: dict[tuple[int, int | None], dict] = {}
    with Busy(args.busy, args.busy_max_s) if args.busy else _Null():
        # settings take turns, round after round, so that the others' load on a shared machine
        # falls on all of them alike
        for _ in range(args.rounds):
            for threads, nice in settings:
                r = run_setting(runner, cycles, threads, nice, args.turns)
                p = pooled.setdefault(
                    (threads, nice), {"late": [], "gaps": [], "degr": [], "tsa": [], "tok": [], "load": []}
                )
                for k in ("late", "gaps", "degr", "tsa"):
                    p[k] += r[k]
                p["tok"].append(r["tok_s"])
                p["load"].append(r["load"])
    for (threads, nice), p in pooled.items():
        label = "no LLM" if nice is None else f"LLM n_threads {threads}, nice {nice}"
        toks = [t for t in p["tok"] if t]
        show(
            label + (f" +{args.busy} busy" if args.busy else ""),
            {**p, "tok_s": statistics.median(toks) if toks else None, "load": statistics.mean(p["load"])},
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
