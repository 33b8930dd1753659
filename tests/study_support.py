"""User-study test support: an evaluation folder made of real turns, a clip renderer, a study server.

``eval_dir()`` runs real `say` turns on the simulated NAO (virtual clock, composer gestures) and lays
them out as the evaluation writes them: ``turns/<utterance>/<configuration>/`` with turn.json,
motion.json, executed.json and speech.wav. "NoEmotion" is the line performed in a neutral voice and
style, the other configurations share the emotional performance (the study kit does not care how a
turn was made); each turn.json also names its configuration, as an evaluation run may, so that the
blindness checks have something to find if a clip leaked it.
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import functools
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx

from resinhr.evaluation.study.design import CONFIGURATIONS

LINES = {
    "u01-happy": ("That is wonderful news! I am so happy for you.", "HAPPY"),
    "u02-sad": ("I am sorry to hear that. It must be hard.", "SAD"),
    "u03-surprised": ("Really? I did not expect that at all!", "SURPRISED"),
}


@functools.cache
def eval_dir() -> Path:
    """A fake EVAL_DIR (module docstring), built once per test process."""
    from resinhr.core.clock import VirtualClock
    from resinhr.core.config import load_config
    from resinhr.pipeline import TurnRunner, write_turn

    root = Path(tempfile.mkdtemp(prefix="resinhr-study-eval-"))
    atexit.register(shutil.rmtree, root, True)
    cfg = load_config(overrides={"llm": {"backend": "none"}, "pipeline": {"trace": False}}, environ={})
    runner = TurnRunner(cfg, clock=VirtualClock())
    for utt, (text, emotion) in LINES.items():
        made: dict[str, Path] = {}
        for style in (emotion, "NEUTRAL"):
            d = root / "runs" / utt / style
            write_turn(runner.say(text, style), d)
            made[style] = d
        for name in CONFIGURATIONS:
            dst = root / "turns" / utt / name
            shutil.copytree(made["NEUTRAL" if name == "NoEmotion" else emotion], dst)
            doc = json.loads((dst / "turn.json").read_text())
            doc["configuration"] = name
            (dst / "turn.json").write_text(json.dumps(doc))
    shutil.rmtree(root / "runs")
    return root


def standin_clip(turn_dir: Path, out: Path | None = None, *, clip: bool = False, title: str | None = None) -> Path:
    """Stands in for resinhr.pipeline.report.write_report(clip=True) where that module is absent
    (it is built on another branch): a self-contained page with the turn's voice and a stick figure
    whose arms and head follow executed.json in time with the audio."""
    assert clip, "the study renders clips only"
    turn_dir = Path(turn_dir)
    out = Path(out) if out is not None else turn_dir / "clip.html"
    executed = json.loads((turn_dir / "executed.json").read_text())
    names = executed["names"]
    cols = [names.index(j) for j in ("HeadYaw", "LShoulderPitch", "LShoulderRoll", "RShoulderPitch", "RShoulderRoll")]
    track = [[round(row[c], 3) for c in cols] for row in executed["angles"]]
    audio = base64.b64encode((turn_dir / "speech.wav").read_bytes()).decode()
    out.write_text(
        f"""<!doctype html><html><head><meta charset="utf-8"><title>{title or ""}</title>
<style>body{{margin:0;display:flex;flex-direction:column;align-items:center;background:#fff}}</style></head>
<body><canvas id="c" width="360" height="300"></canvas>
<audio id="a" controls autoplay src="data:audio/wav;base64,{audio}"></audio>
<script>
const T={json.dumps(track)},dt={executed["dt"]},c=document.getElementById('c').getContext('2d'),a=document.getElementById('a');
function arm(x,y,pitch,roll,s){{const l=80,ang=Math.PI/2-pitch;const ex=x+s*Math.sin(roll)*l+Math.cos(ang)*20*s,
ey=y+Math.sin(ang)*l*0.9;c.beginPath();c.moveTo(x,y);c.lineTo(ex,ey);c.stroke();}}
function draw(){{const i=Math.min(T.length-1,Math.floor(a.currentTime/dt)),r=T[i];c.clearRect(0,0,360,300);
c.lineWidth=10;c.lineCap='round';c.strokeStyle='#555';c.fillStyle='#ddd';
c.beginPath();c.arc(180+40*Math.sin(r[0]),60,32,0,7);c.fill();c.stroke();c.strokeRect(140,100,80,110);
arm(140,110,r[1],r[2],1);arm(220,110,r[3],r[4],-1);requestAnimationFrame(draw);}}
draw();
</script></body></html>""",
        encoding="utf-8",
    )
    return out


def clip_renderer() -> Any:
    """The turn report's clip mode where it is installed, else the stand-in above."""
    try:
        from resinhr.pipeline.report import write_report
    except ImportError:
        return standin_clip
    return write_report


def leaky_clip(turn_dir: Path, out: Path | None = None, *, clip: bool = False, title: str | None = None) -> Path:
    """A renderer that embeds the whole turn.json (configuration included): a build must refuse it."""
    path = standin_clip(turn_dir, out, clip=clip, title=title)
    doc = (Path(turn_dir) / "turn.json").read_text()
    path.write_text(path.read_text() + f"<script>const TURN={doc};</script>")
    return path


def build(out: Path, configs: list[str], **kw: Any) -> Any:
    from resinhr.evaluation.study import build_study

    return build_study(eval_dir(), configs, out, renderer=kw.pop("renderer", clip_renderer()), **kw)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(study_dir: Path, port: int) -> subprocess.Popen[bytes]:
    """`resinhr study serve` as its own process (the real CLI and uvicorn), once it answers."""
    src = str(Path(__file__).parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "resinhr.cli.main", "study", "serve", str(study_dir), "--port", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
    )
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"study server exited: {proc.stderr.read().decode() if proc.stderr else ''}")
        with contextlib.suppress(httpx.HTTPError):
            if httpx.get(f"http://127.0.0.1:{port}/api/study", timeout=1).status_code == 200:
                return proc
        time.sleep(0.1)
    proc.kill()
    raise RuntimeError("study server did not answer within 30 s")


def stop_server(proc: subprocess.Popen[bytes], sig: int = signal.SIGTERM) -> None:
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    if proc.stderr is not None:
        proc.stderr.close()


@contextlib.contextmanager
def server(study_dir: Path) -> Iterator[tuple[str, subprocess.Popen[bytes]]]:
    port = free_port()
    proc = start_server(study_dir, port)
    try:
        yield f"http://127.0.0.1:{port}", proc
    finally:
        stop_server(proc)
