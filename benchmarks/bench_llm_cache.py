"""The embedded LLM's prefix cache (resinhr.dialogue.prefix_cache): what it saves per call and turn.

1. Per call kind (reply_small, select): the static prefix's tokens, the time to evaluate it, the
   time to restore it (KV cells copied back), and the memory kept.
2. Whole turns planned by SmolLM2 (reply + gestures of every phrase, plan_turn_sync, the small
   prompt profile), first without the cache (llama-cpp-python reuses only the prefix shared with
   the call just before, as before this cache) and then with it, warmed up as chat/serve/demo do:
   prompt tokens evaluated per call, time to the first planned segment, whole-turn time.

Run: .venv/bin/python benchmarks/bench_llm_cache.py [--turns N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from _common import machine
from resinhr.core.config import LLMConfig, load_config
from resinhr.core.turn import Emotion, UserTurn
from resinhr.dialogue import make_retriever, plan_turn_sync
from resinhr.dialogue.llamacpp_backend import _LOCK, LlamaCppLLM
from resinhr.dialogue.warmup import warm_prompts, warm_up

LINES = [
    ("I finally passed my driving test!", Emotion.HAPPY, 7.0, 6.0),
    ("My cat has been sick all week and I am worried.", Emotion.SAD, -5.0, 3.0),
    ("They cancelled my flight again, this is ridiculous.", Emotion.ANGRY, -6.0, 7.0),
    ("We are going to the mountains this weekend.", Emotion.HAPPY, 6.0, 5.0),
]


def p(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(q * (len(xs) - 1)))]


def per_kind(llm: LlamaCppLLM, cfg) -> None:  # type: ignore[no-untyped-def]
    model = llm.load()
    fmt, cache, _ = llm._extras(model)
    prompts = warm_prompts(cfg)
    cache.clear()
    with _LOCK:
        model.reset()
    for name, messages in prompts.items():
        tokens = fmt.tokens(messages)
        static = fmt.static_length(messages, tokens)
        t = time.perf_counter()
        with _LOCK:
            model.reset()
            cache.prepare(model, tokens, static)
        print(f"{name:<12} static prefix {static:4d} tokens: evaluated in {time.perf_counter() - t:6.2f} s")
    restores = []
    kinds = list(prompts.values())
    for i in range(20):
        messages = kinds[i % len(kinds)]
        tokens = fmt.tokens(messages)
        with _LOCK:
            model.reset()  # as after another kind of call: the saved prefix must be copied back
            s = cache.prepare(model, tokens, fmt.static_length(messages, tokens))
        if s.restored:
            restores.append(s.restore_s * 1000)
    print(
        f"restore of a saved prefix ({len(restores)} restores): p50 {statistics.median(restores):.2f} ms, "
        f"max {max(restores):.2f} ms; cache {len(cache)} prefixes, {cache.nbytes / 2**20:.1f} MiB"
    )


def turns(llm: LlamaCppLLM, cfg, n: int, cached: bool) -> dict[str, list[float]]:  # type: ignore[no-untyped-def]
    model = llm.load()
    cache = llm.prefix_cache
    cache.clear()
    cache.max_entries = 4 if cached else 0  # 0: nothing kept, the library's own prefix reuse only
    with _LOCK:
        model.reset()
    if cached:
        w = warm_up(llm, cfg)
        print(f"  {w.line() if w else 'no warm-up'}")
    retriever = make_retriever("lexical")
    out: dict[str, list[float]] = {"first": [], "total": [], "evaluated": [], "reused": [], "reply_ttft": []}
    for k in range(n):
        text, emo, val, aro = LINES[k % len(LINES)]
        turn = UserTurn.stated(
            text, emo, val, aro, confidence=0.8, backend="bench", speech_start=0.1, duration=1.8, audio_duration=2.0
        )
        try:
            plan = plan_turn_sync(turn, None, cfg, llm=llm, retriever=retriever)
        except Exception as e:  # a malformed reply from a 135M model is a real outcome; count it
            print(f"  turn failed: {type(e).__name__}: {e}")
            continue
        out["first"].append(plan.time_to_first_segment_s)
        out["total"].append(plan.total_s)
        calls = list(plan.reply.calls) + [a.call for s in plan.segments for a in s.gesture.attempts if a.call]
        for c in calls:
            if c.prompt_tokens is not None:
                out["evaluated"].append(c.prompt_tokens - (c.prompt_tokens_reused or 0))
                out["reused"].append(c.prompt_tokens_reused or 0)
        if plan.reply.calls and plan.reply.calls[0].ttft_s is not None:
            out["reply_ttft"].append(plan.reply.calls[0].ttft_s)
        print(
            f"  turn {k}: first segment {plan.time_to_first_segment_s:5.2f} s, whole {plan.total_s:5.2f} s; calls "
            + ", ".join(f"{c.prompt_tokens}/{c.prompt_tokens_reused}" for c in calls)
            + " (prompt tokens / reused)"
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--turns", type=int, default=3)
    args = ap.parse_args()
    print(machine())
    cfg = load_config(
        overrides={
            # memory only, where the tree has a store on disk: this measures evaluation
            "llm": {"backend": "llamacpp", "deadline_s": 600}
            | ({"prefix_cache_dir": None} if "prefix_cache_dir" in LLMConfig.model_fields else {}),
            "dialogue": {"retriever": "lexical", "segment_budget_s": 600},
        },
        environ={},
    )
    llm = LlamaCppLLM(cfg.llm)
    per_kind(llm, cfg)
    results = {}
    for cached in (False, True):
        print(f"whole turns, {'with' if cached else 'without'} the prefix cache:")
        results[cached] = turns(llm, cfg, args.turns, cached)
    for cached, r in results.items():
        if not r["first"]:
            continue
        print(
            f"{'cache' if cached else 'no cache':<9} first segment p50 {statistics.median(r['first']):6.2f} s "
            f"p95 {p(r['first'], 0.95):6.2f} s; whole turn p50 {statistics.median(r['total']):6.2f} s; "
            f"reply first token p50 {statistics.median(r['reply_ttft']):5.2f} s; prompt tokens evaluated per call "
            f"p50 {statistics.median(r['evaluated']):.0f} (mean {statistics.mean(r['evaluated']):.0f}), "
            f"reused p50 {statistics.median(r['reused']):.0f}"
        )
    import os

    print(f"load after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
