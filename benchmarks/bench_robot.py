"""Plan ready → speech and motion start together, on the simulator with the real clock.

Each repeat calls ``perform(timeline, clip)`` with a verified 3 s wave and an espeak-ng clip, and
measures (perf_counter) the delay from the call to

- the first motion command: the handler receiving cycle 0's MotionProgress, and
- the first speech sample: the audio sink receiving the clip's samples (a sink that records the
  instant instead of opening a sound device, which this machine lacks),

and their skew. The delay includes the final safety gate (a full re-verification of the timeline
from the current pose) and compiling the commanded curves on the cycle grid. The performance is
stopped at its first cycle, so each repeat costs one more cycle of braking.

Run: ``.venv/bin/python benchmarks/bench_robot.py [--repeats N]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import resinhr.motion.examples as examples
from _common import machine, report
from resinhr.core.clock import RealClock
from resinhr.motion.formats import load_motion
from resinhr.robot.protocol import MotionProgress
from resinhr.robot.safety import SafetyGate
from resinhr.robot.simulated import SimulatedNao
from resinhr.speech.espeak import EspeakTTS


class InstantSink:
    """Records when audio is handed over; plays nothing."""

    def __init__(self) -> None:
        self.played_at: float | None = None

    def play(self, pcm: np.ndarray, sample_rate: int) -> None:
        self.played_at = time.perf_counter()

    def stop(self) -> None:
        pass


def stats(samples_ms: list[float]) -> dict[str, float]:
    s = sorted(samples_ms)
    return {"p50_ms": statistics.median(s), "p90_ms": s[int(0.9 * (len(s) - 1))], "min_ms": s[0]}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--cycle", type=float, default=0.02)
    args = ap.parse_args()

    print(machine())
    tl = load_motion(Path(examples.__file__).with_name("wave_hello.json"))
    clip = EspeakTTS().synthesize("Hello there! It is really nice to meet you today.")
    sink = InstantSink()
    nao = SimulatedNao(RealClock(), args.cycle, audio_sink=sink)
    nao.wake()
    print(
        f"timeline: {len(tl.names)} joints, {tl.key_count} keys, {tl.duration:.1f} s; clip {clip.duration:.2f} s, "
        f"{len(clip.words)} words; motion cycle {args.cycle * 1000:g} ms"
    )

    motion_ms, speech_ms, skew_ms, word_skew_ms = [], [], [], []
    first: dict[str, float] = {}

    def handler(ev: object) -> None:
        if isinstance(ev, MotionProgress) and ev.cycle == 0:
            first["motion"] = time.perf_counter()
            nao.stop()
        elif not isinstance(ev, MotionProgress) and "word" not in first:
            first["word"] = time.perf_counter()

    for i in range(args.repeats + 10):
        first.clear()
        sink.played_at = None
        t_call = time.perf_counter()
        r = nao.perform(tl, clip, on_event=handler)
        assert r.stop_reason == "stopped" and sink.played_at is not None
        if i < 10:
            continue  # warm-up
        motion_ms.append((first["motion"] - t_call) * 1000)
        speech_ms.append((sink.played_at - t_call) * 1000)
        skew_ms.append(abs(first["motion"] - sink.played_at) * 1000)
        word_skew_ms.append(abs(first["word"] - first["motion"]) * 1000)

    ok = report("perform() → first motion command (sim)", stats(motion_ms), 15.0)
    ok &= report("perform() → first speech sample to the sink", stats(speech_ms), 15.0)
    report("  skew: motion command vs speech sample", stats(skew_ms))
    report("  skew: motion command vs word-0 event", stats(word_skew_ms))

    gate = SafetyGate()
    pose = nao.angles()
    gate_ms = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        gate.check(tl, pose)
        gate_ms.append((time.perf_counter() - t) * 1000)
    report("  of which: safety gate (re-verify)", stats(gate_ms))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
