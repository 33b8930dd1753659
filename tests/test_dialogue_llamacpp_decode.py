"""The embedded model's own decoding loop (resinhr.dialogue.llamacpp_decode), on the real SmolLM2:
the grammar judged on the sampled token only, and prompts held in the context reused or rewound."""

from __future__ import annotations

import json

import pytest

llama_cpp = pytest.importorskip("llama_cpp", reason="llama-cpp-python is not installed (resinhr[llm])")

from resinhr.core.config import LLMConfig  # noqa: E402
from resinhr.dialogue.llamacpp_backend import _LOCK, LlamaCppLLM, compact_gbnf  # noqa: E402
from resinhr.dialogue.llamacpp_decode import DecodeStats, GrammarSampler, decode, load_prompt  # noqa: E402
from resinhr.dialogue.types import reply_schema  # noqa: E402

pytestmark = pytest.mark.slow

PROMPT = [
    {"role": "system", "content": "You are a friendly robot. Answer with JSON only."},
    {"role": "user", "content": "I passed my driving test today!"},
]


def _llm(mode: str, first_phrase_words: int | None = 2) -> LlamaCppLLM:
    # one model for both modes (the same file, n_ctx and threads), its own n_ctx apart from other files'
    return LlamaCppLLM(
        LLMConfig(
            n_ctx=896,
            deadline_s=600,
            prefix_cache_dir=None,
            grammar_check=mode,  # type: ignore[arg-type]
            first_phrase_words=first_phrase_words,
        )
    )


@pytest.fixture(scope="module")
def gbnf() -> str:
    from llama_cpp.llama_grammar import json_schema_to_gbnf

    return compact_gbnf(json_schema_to_gbnf(json.dumps(reply_schema(2, emotion_words=False))))


def test_grammar_on_the_sampled_token_writes_what_the_full_mask_writes():
    schema = reply_schema(2, emotion_words=False)
    full = _llm("full", None).chat(PROMPT, schema=schema, max_tokens=160, temperature=0.0)
    sampled = _llm("sampled", None).chat(PROMPT, schema=schema, max_tokens=160, temperature=0.0)
    # greedy: the mask only removes candidates, so the best allowed token is the same one
    assert sampled.text == full.text
    assert sampled.completion_tokens == full.completion_tokens and sampled.finish_reason == "stop"
    json.loads(sampled.text)


def test_grammar_after_sampling_yields_only_valid_json_when_sampling(gbnf):
    llm = _llm("sampled")
    model = llm.load()
    fmt = llm._extras(model)[0]
    tokens = fmt.tokens(PROMPT)
    masked = 0
    with _LOCK:
        for seed in range(4):
            # a high temperature makes the model stray, so the grammar has to refuse tokens
            sampler = GrammarSampler(model, gbnf, temperature=1.5, seed=seed)
            stats = DecodeStats(prompt_tokens=len(tokens), reused=0)
            text = "".join(decode(model, tokens, sampler, 120, stats))
            sampler.close()
            assert stats.finish_reason == "stop", text  # the grammar closed the object and allowed only the end
            data = json.loads(text)
            assert 1 <= len(data["segments"]) <= 2 and all(s["text"] for s in data["segments"])
            assert 0 < stats.counts.masked < stats.counts.sampled
            masked += stats.counts.masked
    assert masked >= 4


def test_the_grammar_refuses_a_token_it_does_not_allow(gbnf):
    llm = _llm("sampled")
    model = llm.load()
    with _LOCK:
        sampler = GrammarSampler(model, gbnf, temperature=0.0)
        brace = model.tokenize(b"{", add_bos=False, special=False)
        word = model.tokenize(b"Hello", add_bos=False, special=False)
        assert sampler.allowed(brace[0]) and not sampler.allowed(word[0])
        assert not sampler.allowed(model.token_eos())  # nothing written yet: no end
        sampler.close()


def test_a_held_prompt_is_used_at_once_and_a_changed_one_is_rewound_to_the_common_prefix():
    llm = _llm("sampled")
    model = llm.load()
    fmt = llm._extras(model)[0]
    a = fmt.tokens(PROMPT)
    b = fmt.tokens([PROMPT[0], {"role": "user", "content": "I failed my driving test today."}])
    common = next(i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y)
    with _LOCK:
        model.reset()
        assert load_prompt(model, a) == 0 and model.n_tokens == len(a)
        assert load_prompt(model, a) == len(a)  # evaluated ahead, logits live: nothing to do
        assert load_prompt(model, b) == common  # the rest dropped from the KV cache, b's evaluated
        assert model.n_tokens == len(b) and model._input_ids.tolist() == b
        greedy = GrammarSampler(model, None, temperature=0.0)
        after_rewind = model._model.token_to_piece(greedy.sample())
        greedy.close()
        model.reset()
        load_prompt(model, b)
        fresh = GrammarSampler(model, None, temperature=0.0)
        assert model._model.token_to_piece(fresh.sample()) == after_rewind  # the same state as evaluated anew
        fresh.close()


def _reply_prompt(text: str, emotion: str = "HAPPY", valence: int = 7) -> list[dict[str, str]]:
    from resinhr.dialogue.prompts import render

    return render(
        "reply_small",
        persona="a friendly robot",
        max_segments=3,
        emotions=["HAPPY", "SAD", "NEUTRAL"],
        history=[],
        transcript=text,
        emotion=emotion,
        valence=valence,
        arousal=5,
        affect=True,
        duration=None,
    )


SCHEMA = reply_schema(3, emotion_words=False)


def _reset(llm: LlamaCppLLM) -> None:
    """Empty the model's context: the next call evaluates its whole prompt (or restores a prefix)."""
    model = llm.load()
    with _LOCK:
        model.reset()


def _fresh(llm: LlamaCppLLM, messages: list[dict[str, str]]) -> str:
    _reset(llm)
    return llm.chat(messages, schema=SCHEMA, max_tokens=40, temperature=0.0).text


def test_a_speculated_prompt_that_is_sent_samples_at_once_and_writes_the_same():
    llm = _llm("sampled")
    said = _reply_prompt("I passed my driving test today!")
    llm.warm([said])
    plain = _fresh(llm, said)
    _reset(llm)
    ahead = llm.prefill(said)
    assert ahead is not None and ahead["speculated"] > 10  # the person's words, the static part restored
    r = llm.chat(said, schema=SCHEMA, max_tokens=40, temperature=0.0)
    spec = r.speculation
    assert spec is not None and spec["hit"] is True
    assert spec["reused"] == spec["speculated"] == ahead["speculated"] and spec["discarded"] == 0
    assert r.prompt_tokens_reused == r.prompt_tokens  # nothing evaluated by the call itself
    assert r.text == plain  # the state evaluated ahead is the state the call would have evaluated
    # used up: the next call has no speculation
    assert llm.chat(said, schema=SCHEMA, max_tokens=4, temperature=0.0).speculation is None


def test_a_speculation_on_other_words_is_rewound_to_the_common_prefix():
    llm = _llm("sampled")
    early = _reply_prompt("I passed my driving test")
    final = _reply_prompt("I passed my driving test today, I am so happy!", valence=8)
    llm.warm([final])
    plain = _fresh(llm, final)
    _reset(llm)
    ahead = llm.prefill(early)
    assert ahead is not None
    r = llm.chat(final, schema=SCHEMA, max_tokens=40, temperature=0.0)
    spec = r.speculation
    assert spec is not None and spec["hit"] is False
    assert 0 < spec["reused"] < spec["speculated"] and spec["reused"] + spec["discarded"] == spec["speculated"]
    fmt = llm._extras(llm.load())[0]
    static = fmt.static_length(final, fmt.tokens(final))
    assert r.prompt_tokens_reused == static + spec["reused"]  # the common words kept, the rest evaluated
    assert r.text == plain


def test_a_speculation_is_skipped_while_another_call_holds_the_model():
    llm = _llm("sampled")
    llm.load()
    with _LOCK:
        assert llm.prefill(_reply_prompt("Hello there")) is None


def test_the_reply_steer_writes_the_forced_json_and_cuts_the_first_phrase(gbnf):
    from resinhr.dialogue.llamacpp_decode import ReplySteer

    llm = _llm("sampled")
    model = llm.load()
    assert ReplySteer.for_schema(model, {"type": "object", "properties": {"emotion": {"type": "string"}}}, 2) is None
    fmt = llm._extras(model)[0]
    tokens = fmt.tokens(_reply_prompt("My dog died last week and I still cannot stop crying.", "SAD", -6))
    texts = {}
    with _LOCK:
        for words in (None, 2):
            steer = ReplySteer.for_schema(model, reply_schema(2, emotion_words=False), words)
            assert steer is not None
            sampler = GrammarSampler(model, gbnf, temperature=0.0)
            stats = DecodeStats(prompt_tokens=len(tokens), reused=0)
            texts[words] = ("".join(decode(model, tokens, sampler, 240, stats, steer)), stats)
            sampler.close()
    uncut, cut = (json.loads(texts[w][0])["segments"] for w in (None, 2))
    for w in (None, 2):
        _text, stats = texts[w]
        assert stats.finish_reason == "stop" and 10 <= stats.forced < stats.completion_tokens
    first = cut[0]["text"]
    assert first.rstrip().endswith((",", ".", "!", "?", ";")) and 2 <= len(first.split()) < len(
        uncut[0]["text"].split()
    )
    assert len(cut) >= 2  # the model went on in the next phrase
