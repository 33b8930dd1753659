"""A NAOqi stand-in for tests: ALTextToSpeech + ALMemory served over the real qi protocol.

Run as ``python speech_naoqi_standin.py PORT [SECONDS_PER_WORD]``; it prints ``ready`` once both
services are registered. ``say`` walks the tagged text, raising CurrentBookMark at each ``\\mrk=N\\``
after the words before it have been "spoken" (a fixed time per word, scaled by ``\\rspd=``), then
TextDone. Like the robot, ``say`` blocks until the text is done and ``stopAll`` interrupts it.
"""

from __future__ import annotations

import re
import sys
import threading
import time

import qi

TAG_RE = re.compile(r"\\(\w+)=?(\d*)\\")


class Subscriber:
    def __init__(self) -> None:
        self.signal = qi.Signal("(m)")


class Memory:
    def __init__(self) -> None:
        self._subs: dict[str, Subscriber] = {}
        self._lock = threading.Lock()

    @qi.bind(qi.Object, [qi.String])
    def subscriber(self, key):
        with self._lock:
            return self._subs.setdefault(key, Subscriber())

    @qi.nobind
    def raise_event(self, key, value):
        with self._lock:
            sub = self._subs.get(key)
        if sub is not None:
            sub.signal(value)


@qi.multiThreaded()
class TextToSpeech:
    def __init__(self, memory: Memory, seconds_per_word: float) -> None:
        self._memory = memory
        self._spw = seconds_per_word
        self._stop = threading.Event()
        self.texts: list[str] = []

    def say(self, text):
        self.texts.append(text)
        self._stop.clear()
        speed = 100.0
        pos = 0
        self._memory.raise_event("ALTextToSpeech/TextStarted", 1)
        for m in TAG_RE.finditer(text + "\\end\\"):
            spoken = text[pos : m.start()]
            pos = m.end()
            for _ in re.findall(r"\w+", spoken):
                if self._stop.wait(self._spw * 100.0 / speed):
                    self._memory.raise_event("ALTextToSpeech/TextInterrupted", 1)
                    return
            tag, value = m.group(1), m.group(2)
            if tag == "rspd" and value:
                speed = float(value)
            elif tag == "pau" and value:
                time.sleep(float(value) / 1000.0 * 0.1)
            elif tag == "mrk" and value:
                self._memory.raise_event("ALTextToSpeech/CurrentBookMark", int(value))
        self._memory.raise_event("ALTextToSpeech/TextDone", 1)

    def stopAll(self):  # noqa: N802 (NAOqi's name)
        self._stop.set()

    def lastText(self):  # noqa: N802 (NAOqi style)
        return self.texts[-1] if self.texts else ""


def main() -> None:
    port = int(sys.argv[1])
    spw = float(sys.argv[2]) if len(sys.argv) > 2 else 0.03
    session = qi.Session()
    session.listenStandalone(f"tcp://127.0.0.1:{port}")
    memory = Memory()
    session.registerService("ALMemory", memory)
    session.registerService("ALTextToSpeech", TextToSpeech(memory, spw))
    print("ready", flush=True)
    # Lives until the test closes stdin or kills it, whichever comes first.
    sys.stdin.read()


if __name__ == "__main__":
    main()
