"""The turn folder: turn.json, motion.json, motion.py, speech.wav, executed.json (docs/turn-files.md)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from resinhr.core.errors import InputFileError
from resinhr.motion.formats.choregraphe import dump_choregraphe
from resinhr.motion.formats.jsonfmt import dump_json


def qi_script(result: Any, nao_url: str = "tcp://127.0.0.1:9559") -> str:
    """A Choregraphe-style script of the turn's motion with a qi block that also says the speech.

    The names/times/keys lists are ``dump_choregraphe``'s, so resinhr's Choregraphe reader parses
    the file back to the same timeline; the session block replaces the ALProxy one, because a NAO V6
    (NAOqi 2.8) is reached through libqi, and starts say and angleInterpolationBezier together.
    """
    body = dump_choregraphe(result.timeline, "bezier", python=3)
    # the lists only: the ALProxy import and call are NAOqi 2.1's Python 2 SDK, not on a V6's python3
    lists = body[: body.index("try:")].replace("from naoqi import ALProxy\n", "")
    text = json.dumps(result.clip.text, ensure_ascii=True)
    voice = result.segments[0].voice if result.segments else {}
    speed = round(100 * float(voice.get("rate", 1.0)))
    pitch = float(voice.get("pitch", 1.0))
    return (
        lists
        + f"""# Plays the motion and the speech from one instant on a NAO (python3 with the qi package):
#   python3 motion.py [tcp://NAO_IP:9559]
if __name__ == "__main__":
  import sys
  import qi
  app = qi.Application(["resinhr-turn", "--qi-url=" + (sys.argv[1] if len(sys.argv) > 1 else "{nao_url}")])
  app.start()
  speech = {text}  # inside the block: the lists above are all the reader takes from this file
  motion = app.session.service("ALMotion")
  tts = app.session.service("ALTextToSpeech")
  motion.wakeUp()
  said = tts.say("\\\\rspd={speed}\\\\ \\\\vct={round(100 * pitch)}\\\\ " + speech, _async=True)
  motion.angleInterpolationBezier(names, times, keys)
  said.value()
"""
    )


def write_turn(result: Any, out: Path, nao_url: str = "tcp://127.0.0.1:9559") -> dict[str, Path]:
    """Write the turn's files to ``out``; returns their paths by name."""
    from resinhr.cli.speech import write_wav

    try:
        out.mkdir(parents=True, exist_ok=True)
        paths = {
            "turn": out / "turn.json",
            "motion": out / "motion.json",
            "script": out / "motion.py",
            "speech": out / "speech.wav",
            "executed": out / "executed.json",
        }
        record = result.to_dict()
        paths["turn"].write_text(json.dumps(record, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        paths["motion"].write_text(dump_json(result.timeline, "bezier") + "\n", encoding="utf-8")
        paths["script"].write_text(qi_script(result, nao_url), encoding="utf-8")
        if result.clip.has_audio:
            write_wav(paths["speech"], result.clip.pcm, result.clip.sample_rate)
        else:
            del paths["speech"]  # a predicted clip has no audio
        paths["executed"].write_text(json.dumps(executed_doc(result)) + "\n", encoding="utf-8")
    except OSError as e:
        raise InputFileError(f"cannot write the turn files to {out}: {e}", "choose another --out") from None
    result.out_dir = out
    return paths


def executed_doc(result: Any) -> dict[str, Any]:
    tr = result.performance.trajectory
    dt = float(getattr(result.performance, "cycle", 0.0)) or (
        float(tr.times[1] - tr.times[0]) if len(tr.times) > 1 else 0.0
    )
    return {
        "dt": round(dt, 6),
        "names": list(tr.names),
        "angles": [[round(float(a), 6) for a in row] for row in tr.angles],
    }
