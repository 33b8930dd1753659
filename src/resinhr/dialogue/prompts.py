"""Prompt templates: Jinja2 files in ``prompts/``, versioned in their first line, printable.

A template renders a system part, then user (and, for worked examples, assistant) messages, each
opened by a ``--- user ---`` or ``--- assistant ---`` line. Whatever a
person said reaches a template only through ``tojson`` inside a tagged data block, so it can never
close the block or pose as an instruction; the constraints come from the configuration alone.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from resinhr.core.errors import ResinError

PROMPTS = ("reply", "gesture", "backtrack", "scratch", "reply_small", "select")
_SPLIT = "--- user ---"
_TURN = re.compile(r"^--- (user|assistant) ---$", re.M)
_VERSION = re.compile(r"resinhr prompt: (\w+), version (\d+)")


def prompt_dir() -> Path:
    return Path(str(resources.files("resinhr.dialogue").joinpath("prompts")))


@dataclass(frozen=True)
class PromptInfo:
    name: str
    version: int
    path: Path
    source: str


def _env() -> Any:
    try:
        import jinja2
    except ImportError:
        raise ResinError("jinja2 is not installed", "install resinhr[llm] (scripts/setup.sh)") from None
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(prompt_dir())),
        undefined=jinja2.StrictUndefined,
        autoescape=False,
        keep_trailing_newline=False,
        trim_blocks=False,
    )
    # library and configuration data only: compact (numbers tokenize one digit at a time, so every
    # byte costs) and in the order written; anything a person said still goes through tojson
    env.filters["compact"] = lambda v: json.dumps(v, separators=(",", ":"), ensure_ascii=False)
    return env


@cache
def _environment() -> Any:
    return _env()


def info(name: str) -> PromptInfo:
    if name not in PROMPTS:
        raise ResinError(f"no prompt named {name!r}", f"use one of {', '.join(PROMPTS)}")
    path = prompt_dir() / f"{name}.j2"
    source = path.read_text(encoding="utf-8")
    m = _VERSION.search(source.splitlines()[0] if source else "")
    return PromptInfo(name, int(m.group(2)) if m else 0, path, source)


def version_tag(name: str) -> str:
    return f"{name}@v{info(name).version}"


@cache
def _template(name: str) -> Any:
    return _environment().get_template(f"{name}.j2")


def render(name: str, **context: Any) -> list[dict[str, str]]:
    """The chat messages (system, user) of a prompt rendered with ``context``."""
    if name not in PROMPTS:
        raise ResinError(f"no prompt named {name!r}", f"use one of {', '.join(PROMPTS)}")
    text = _template(name).render(**context)
    if _SPLIT not in text:
        raise ResinError(f"prompt template {name} has no '{_SPLIT}' line", "fix the template file")
    parts = _TURN.split(text)  # system, role, content, role, content, …
    messages = [{"role": "system", "content": parts[0].strip()}]
    for role, content in zip(parts[1::2], parts[2::2], strict=True):
        messages.append({"role": role, "content": content.strip()})
    return messages
