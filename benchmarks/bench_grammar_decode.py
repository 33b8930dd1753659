"""The embedded model's decoding speed under the reply's JSON grammar: the grammar checked on the
sampled token only (``llm.grammar_check = "sampled"``) against the grammar masking the whole
vocabulary before every token (``"full"``, llama-cpp-python's way), and one decoding thread
against two (``llm.n_threads``; the prompt is evaluated with both cores either way).

Each round sends the small reply prompt for several real-sounding lines (the prefix restored, the
person's words evaluated), settings interleaved round by round so that the machine's load falls
on all of them alike. Greedy decoding (temperature 0): both grammar modes must write the same
tokens, which is checked.

Reported per setting: decode tokens/s (the tokens after the first over the time after the first,
median over calls), time to the first token, and tokens written.

Without ``--steer`` the reply steer is off (every token sampled, none forced in batches), so that
the speeds are the sampler's and the grammar's alone.

Run: .venv/bin/python benchmarks/bench_grammar_decode.py [--rounds 3] [--settings sampled:1,full:1,sampled:2,full:2] [--steer]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from _common import machine
from resinhr.core.config import load_config
from resinhr.core.turn import Emotion, UserTurn
from resinhr.dialogue.llamacpp_backend import LlamaCppLLM
from resinhr.dialogue.reply import reply_messages
from resinhr.dialogue.types import reply_schema
from resinhr.dialogue.warmup import warm_up

LINES = [
    ("I finally passed my driving test today, I am so happy!", Emotion.HAPPY, 7.0, 6.0),
    ("My dog died last week and I still cannot stop crying.", Emotion.SAD, -6.0, 3.0),
    ("Could you tell me where the station is?", Emotion.NEUTRAL, 0.0, 3.0),
    ("I am a little worried about the exam tomorrow.", Emotion.SAD, -3.0, 5.0),
]


def turn(text: str, emotion: Emotion, valence: float, arousal: float) -> UserTurn:
    return UserTurn.stated(
        text,
        emotion,
        valence,
        arousal,
        confidence=0.8,
        backend="bench",
        speech_start=0.2,
        duration=2.5,
        audio_duration=3.0,
    )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--settings", default="sampled:1,full:1,sampled:2,full:2")
    ap.add_argument(
        "--steer", action="store_true", help="keep the reply steer (forced JSON in batches, the first phrase cut)"
    )
    args = ap.parse_args()
    print(machine())
    if not args.steer:
        # every token sampled, so that tokens/s is the sampler's and the grammar's speed alone
        from resinhr.dialogue import llamacpp_backend

        llamacpp_backend.ReplySteer.for_schema = classmethod(lambda cls, *a: None)  # type: ignore[method-assign,assignment]
    settings = [(m, int(n)) for m, n in (s.split(":") for s in args.settings.split(","))]
    cfg = load_config(overrides={"llm": {"backend": "llamacpp", "prefix_cache_dir": None}}, environ={})
    d = cfg.dialogue
    schema = reply_schema(min(d.max_segments, 3), emotion_words=False, affect=d.small_reply_affect == "model")
    llms = {}
    for mode, threads in settings:
        c = cfg.model_copy(update={"llm": cfg.llm.model_copy(update={"grammar_check": mode, "n_threads": threads})})
        llms[(mode, threads)] = LlamaCppLLM(c.llm)
        warm_up(llms[(mode, threads)], c)
    rows: dict[tuple[str, int], list] = defaultdict(list)
    texts: dict[tuple[str, int, int], str] = {}
    for _ in range(args.rounds):
        for key in settings:
            llm = llms[key]
            for i, line in enumerate(LINES):
                llm.load().reset()  # the person's words evaluated each time, the prefix restored
                r = llm.chat(reply_messages(turn(*line), None, cfg), schema=schema, max_tokens=120, temperature=0.0)
                rows[key].append(r)
                texts.setdefault((*key, i), r.text)
                if texts[(*key, i)] != r.text:
                    print(f"  {key} line {i}: not deterministic: {r.text!r}")
    load = os.getloadavg()[0]
    for key in settings:
        rs = rows[key]
        tps = [r.tokens_per_s for r in rs if r.tokens_per_s]
        print(
            f"grammar {key[0]:7s} n_threads {key[1]}: decode p50 {statistics.median(tps):5.1f} tok/s "
            f"(min {min(tps):5.1f}, max {max(tps):5.1f}); first token p50 {statistics.median(r.ttft_s for r in rs):.3f} s; "
            f"written p50 {statistics.median(r.completion_tokens for r in rs):.0f}; calls {len(rs)}"
        )
    same = all(
        texts[(m, n, i)] == texts[(settings[0][0], n, i)]
        for m, n in settings
        for i in range(len(LINES))
        if (settings[0][0], n, i) in texts
    )
    print(f"the same text in both grammar modes (greedy): {same}; load {load:.1f}")
    for i in range(len(LINES)):
        print(f"  {LINES[i][0][:30]!r} → {texts[(*settings[0], i)]}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
