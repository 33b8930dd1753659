"""Headless Chromium for the browser tests: Debian's /usr/bin/chromium driven by Playwright.

``playwright install`` is never run (offline-stack.md); the flags keep Chromium off the closed
network (background networking, component updates and sync each try to reach Google's hosts).
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    # the report plays speech.wav; without a user gesture Chromium would refuse to start audio
    "--autoplay-policy=no-user-gesture-required",
]


def chromium_available() -> bool:
    return Path(CHROMIUM).exists()


@contextmanager
def chromium_page(viewport: tuple[int, int] = (1280, 900), extra_args: Sequence[str] = ()) -> Iterator[Any]:
    """A fresh page in a fresh headless Chromium with an empty profile; closed on exit. ``extra_args``
    are added to Chromium's command line (e.g. a fake microphone)."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="resinhr-chromium-") as profile, sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile,
            executable_path=CHROMIUM,
            args=[*CHROMIUM_ARGS, *extra_args],
            headless=True,
            viewport={"width": viewport[0], "height": viewport[1]},
        )
        try:
            page = context.new_page()
            yield page
        finally:
            context.close()
