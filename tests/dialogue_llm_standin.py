"""A loopback OpenAI-compatible chat server that replays scripted answers, over real HTTP.

Requests are routed to one of two scripts by their system prompt: gesture prompts (channel 2) and
everything else (channel 1, the reply). Each scripted step is a dict:

    {"content": "..."}                      a 200 answer (SSE when the request streams)
    {"status": 429, "headers": {...}}       an error status with an OpenAI-style error body
    {"delay": 2.0, ...}                     wait before the headers
    {"chunk_delay": 0.2, ...}               wait between streamed pieces

Every request body is kept in ``requests`` for assertions. An exhausted script answers 500 with
"script exhausted", so a test that expects fewer calls fails visibly.
"""

from __future__ import annotations

import contextlib
import json
import threading
import time
from collections import deque
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

#: a two-phrase happy reply and a small head gesture: a whole turn's answers for tests and
#: benchmarks that need the turn to run, not any particular content (``script_turn``)
HAPPY_SEGMENTS: list[dict[str, Any]] = [
    {"text": "That is fantastic news!", "emotion": "HAPPY", "emotion_words": ["fantastic"], "valence": 7, "arousal": 6},
    {"text": "You must be very proud.", "emotion": "HAPPY", "emotion_words": ["proud"], "valence": 6, "arousal": 4},
]
HEAD_GESTURE: dict[str, Any] = {
    "names": ["HeadPitch", "HeadYaw"],
    "times": [[0.5, 1.0, 1.5], [0.7, 1.5]],
    "keys": [[-0.15, 0.05, -0.05], [0.3, 0.0]],
}


def gesture_step(motion: dict[str, Any] = HEAD_GESTURE, **step: Any) -> dict[str, Any]:
    """One scripted gesture answer: ``motion`` as the LLM's keyframes (``step`` adds ``delay``, ...)."""
    return {"content": json.dumps(motion), **step}


class ScriptedLLMServer:
    def __init__(self) -> None:
        self.reply_script: deque[dict[str, Any]] = deque()
        self.gesture_script: deque[dict[str, Any]] = deque()
        self.requests: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args: Any) -> None:
                pass

            def do_POST(self) -> None:
                length = int(self.headers.get("content-length", 0))
                body = json.loads(self.rfile.read(length) or b"{}")
                step = server._next(body, self.path)
                # the client may give up (deadline, cancellation): expected in those tests
                with contextlib.suppress(BrokenPipeError, ConnectionResetError):
                    server._answer(self, body, step)

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.port = self.httpd.server_address[1]
        self.base_url = f"http://127.0.0.1:{self.port}/v1"
        self._thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()

    def _next(self, body: dict[str, Any], path: str) -> dict[str, Any]:
        with self._lock:
            self.requests.append({"path": path, **body})
            msgs = body.get("messages", [])
            system = msgs[0].get("content", "") if msgs else ""
            script = self.gesture_script if "co-speech gestures" in system else self.reply_script
            if not script:
                return {"status": 500, "message": "script exhausted"}
            return script.popleft()

    def script_turn(
        self,
        segments: list[dict[str, Any]] = HAPPY_SEGMENTS,
        motion: dict[str, Any] = HEAD_GESTURE,
        **reply_step: Any,
    ) -> None:
        """Script one turn: the reply with ``segments`` (``reply_step`` adds ``delay``,
        ``chunk_delay``), then ``motion`` as every phrase's gesture."""
        self.reply_script.append({"content": json.dumps({"segments": segments}), **reply_step})
        for _ in segments:
            self.gesture_script.append(gesture_step(motion))

    def gesture_requests(self) -> list[dict[str, Any]]:
        return [r for r in self.requests if "co-speech gestures" in r["messages"][0]["content"]]

    def reply_requests(self) -> list[dict[str, Any]]:
        return [r for r in self.requests if "co-speech gestures" not in r["messages"][0]["content"]]

    @staticmethod
    def _answer(h: BaseHTTPRequestHandler, body: dict[str, Any], step: dict[str, Any]) -> None:
        if step.get("delay"):
            time.sleep(step["delay"])
        status = step.get("status", 200)
        if status != 200:
            payload = json.dumps(
                {"error": {"message": step.get("message", f"scripted {status}"), "type": "scripted"}}
            ).encode()
            h.send_response(status)
            for k, v in step.get("headers", {}).items():
                h.send_header(k, v)
            h.send_header("content-type", "application/json")
            h.send_header("content-length", str(len(payload)))
            h.end_headers()
            h.wfile.write(payload)
            return
        content = step["content"]
        model = body.get("model", "scripted")
        if not body.get("stream"):
            payload = json.dumps(
                {
                    "id": "cmpl-1",
                    "object": "chat.completion",
                    "created": int(time.time()),
                    "model": model,
                    "choices": [
                        {"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}
                    ],
                    "usage": {"prompt_tokens": 10, "completion_tokens": max(1, len(content) // 4), "total_tokens": 0},
                }
            ).encode()
            h.send_response(200)
            h.send_header("content-type", "application/json")
            h.send_header("content-length", str(len(payload)))
            h.end_headers()
            h.wfile.write(payload)
            return
        h.send_response(200)
        h.send_header("content-type", "text/event-stream")
        h.send_header("cache-control", "no-cache")
        h.send_header("connection", "close")
        h.end_headers()
        size = step.get("chunk", 16)
        pieces = [content[i : i + size] for i in range(0, len(content), size)] or [""]
        for i, piece in enumerate(pieces):
            chunk = {
                "id": "cmpl-1",
                "object": "chat.completion.chunk",
                "created": int(time.time()),
                "model": model,
                "choices": [
                    {
                        "index": 0,
                        "delta": {"role": "assistant", "content": piece} if i == 0 else {"content": piece},
                        "finish_reason": None,
                    }
                ],
            }
            h.wfile.write(f"data: {json.dumps(chunk)}\n\n".encode())
            h.wfile.flush()
            if step.get("chunk_delay"):
                time.sleep(step["chunk_delay"])
        end = {
            "id": "cmpl-1",
            "object": "chat.completion.chunk",
            "created": int(time.time()),
            "model": model,
            "choices": [{"index": 0, "delta": {}, "finish_reason": "stop"}],
        }
        h.wfile.write(f"data: {json.dumps(end)}\n\ndata: [DONE]\n\n".encode())
        h.wfile.flush()
        h.close_connection = True
