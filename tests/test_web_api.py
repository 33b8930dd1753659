"""The studio's HTTP API against the real app (FastAPI TestClient): turns on the simulator on a virtual
clock, their stage events, history, downloads, uploads, and every kind of bad request."""

from __future__ import annotations

import io
import itertools
import json
import shutil
import threading
import wave
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from resinhr.body.body import default_body
from resinhr.core.config import load_config
from resinhr.motion.formats import load_motion
from resinhr.motion.verifier import VerifyContext, verify
from resinhr.web import StudioSettings, create_app
from web_support import iter_sse, sse_events, write_config

LINE = "That is wonderful news! I am really proud of you today."
SPEECH = Path("/usr/share/sounds/alsa/Front_Center.wav")  # Debian alsa-utils: a real voice, "front center"


def make_client(folder: Path, **sections: dict[str, Any]) -> TestClient:
    cfg = load_config(write_config(folder, **sections), environ={})
    return TestClient(create_app(StudioSettings.from_config(cfg)), base_url="http://127.0.0.1")


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    folder = tmp_path_factory.mktemp("studio")
    with make_client(folder) as client:
        yield client, folder


def run_job(client: TestClient, url: str, payload: dict[str, Any]) -> tuple[dict, list[dict], dict]:
    r = client.post(url, json=payload)
    assert r.status_code == 202, r.text
    job = r.json()
    with client.stream("GET", job["events_url"]) as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        events = sse_events(stream.iter_lines())
    assert events[-1]["event"] == "end"
    return job, events[:-1], events[-1]


def wav_bytes(samples: np.ndarray, rate: int = 16000) -> bytes:
    buf = io.BytesIO()
    with wave.open(buf, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes((np.clip(samples, -1, 1) * 32767).astype("<i2").tobytes())
    return buf.getvalue()


# -- a say turn, end to end -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def said(studio):  # type: ignore[no-untyped-def]
    client, _folder = studio
    job, events, end = run_job(client, "/api/turns", {"mode": "say", "text": LINE, "emotion": "HAPPY"})
    return job, events, end


def test_say_turn_streams_its_stages_in_order(said) -> None:  # type: ignore[no-untyped-def]
    _job, events, end = said
    assert end["state"] == "done" and end["error"] is None
    assert [e["seq"] for e in events] == list(range(len(events)))
    assert [int(e["id"]) for e in events] == [e["seq"] for e in events]
    steps = [(e["stage"], e["state"], e["segment"]) for e in events]
    # the studio's first turn on this robot connects it first
    assert steps[:3] == [("reply", "done", None), ("connect", "started", None), ("connect", "done", None)]
    assert events[0]["detail"]["segments"] == ["That is wonderful news!", "I am really proud of you today."]
    assert steps[-3:] == [("result", "done", None), ("written", "done", None), ("recorded", "done", None)]
    for i in (0, 1):
        mine = [s for s in steps if s[2] == i]
        assert mine == [
            ("plan", "done", i),
            ("speech", "done", i),
            ("align", "done", i),
            ("perform", "started", i),
            ("perform", "done", i),
        ]
    # segment 1 is performed after segment 0 has finished, and planned before it is performed
    assert steps.index(("perform", "done", 0)) < steps.index(("perform", "started", 1))
    assert steps.index(("align", "done", 1)) < steps.index(("perform", "started", 1))
    assert all(e["ms"] >= 0 for e in events if e["state"] == "done" and e["ms"] is not None)
    assert all(b["t"] >= a["t"] for a, b in itertools.pairwise(events))
    result = end["result"]
    assert result["status"] == "completed" and result["robot"] == "sim" and result["reply"] == LINE
    assert events[-3]["detail"]["id"] == result["turn_id"]
    assert {"turn.json", "motion.json", "motion.py", "speech.wav", "executed.json"} <= set(result["files"])


def test_the_turn_is_in_the_history_and_its_record(studio, said) -> None:  # type: ignore[no-untyped-def]
    client, folder = studio
    tid = said[2]["result"]["turn_id"]
    rows = client.get("/api/turns").json()["turns"]
    row = next(r for r in rows if r["id"] == tid)
    record = json.loads((folder / "turns" / tid / "turn.json").read_text())
    assert row["kind"] == "say" and row["status"] == "completed" and row["files"] is True
    assert row["reply_text"] == LINE and row["tsa_ms"] == record["metrics"]["tsa_ms"]
    got = client.get(f"/api/turns/{tid}").json()
    assert got["record"] == record
    assert got["summary"]["metrics"]["tsa_ms"] == record["metrics"]["tsa_ms"]
    assert [s["emotion"] for s in got["record"]["segments"]] == ["HAPPY", "HAPPY"]


def test_download_is_a_zip_of_the_turn_folder(studio, said) -> None:  # type: ignore[no-untyped-def]
    client, folder = studio
    tid = said[2]["result"]["turn_id"]
    r = client.get(f"/api/turns/{tid}/download")
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    assert f"resinhr-turn-{tid}.zip" in r.headers["content-disposition"]
    z = zipfile.ZipFile(io.BytesIO(r.content))
    assert z.testzip() is None
    names = set(z.namelist())
    root = f"resinhr-turn-{tid}"
    assert {f"{root}/turn.json", f"{root}/motion.json", f"{root}/speech.wav", f"{root}/executed.json"} <= names
    turn_dir = folder / "turns" / tid
    for name in ("turn.json", "motion.json", "speech.wav", "motion.py"):
        assert z.read(f"{root}/{name}") == (turn_dir / name).read_bytes()
    # what was downloaded is the performed motion: it verifies from the pose the turn started in
    tl = load_motion(turn_dir / "motion.json")
    assert verify(tl, VerifyContext(previous_pose=default_body().posture("StandInit"))) == []
    with wave.open(io.BytesIO(z.read(f"{root}/speech.wav"))) as w:
        assert w.getnframes() / w.getframerate() == pytest.approx(said[2]["result"]["duration"], abs=0.05)


def test_turn_files_are_served_with_their_types(studio, said) -> None:  # type: ignore[no-untyped-def]
    client, folder = studio
    tid = said[2]["result"]["turn_id"]
    r = client.get(f"/turns/{tid}/speech.wav")
    assert r.status_code == 200 and r.headers["content-type"] == "audio/wav"
    assert r.content == (folder / "turns" / tid / "speech.wav").read_bytes()
    part = client.get(f"/turns/{tid}/speech.wav", headers={"Range": "bytes=0-99"})
    assert part.status_code == 206 and len(part.content) == 100  # the audio element can seek
    r = client.get(f"/turns/{tid}/turn.json")
    assert r.json()["id"] == tid
    assert "frame-ancestors 'self'" in r.headers["content-security-policy"]
    page = client.get("/")
    assert page.status_code == 200 and "resinhr studio" in page.text
    assert "frame-ancestors 'none'" in page.headers["content-security-policy"]
    assert client.get("/static/studio.js").headers["content-type"].startswith("text/javascript")


def test_a_finished_job_replays_from_last_event_id_and_then_stops_the_browser(studio, said) -> None:  # type: ignore[no-untyped-def]
    client, _ = studio
    job, events, _end = said
    with client.stream("GET", job["events_url"], headers={"Last-Event-ID": str(len(events) - 2)}) as s:
        tail = sse_events(s.iter_lines())
    assert [e["seq"] for e in tail] == [len(events) - 1, len(events)] and tail[-1]["event"] == "end"
    # an EventSource that already has the end event is told to stop reconnecting (204)
    assert client.get(job["events_url"], headers={"Last-Event-ID": str(len(events))}).status_code == 204
    state = client.get(f"/api/jobs/{job['id']}").json()
    assert state["state"] == "done" and len(state["log"]) == len(events) + 1


# -- other kinds of turn ----------------------------------------------------------------------------


def test_text_turn_with_the_robots_line_and_an_emotion_override(studio) -> None:  # type: ignore[no-untyped-def]
    client, folder = studio
    _, events, end = run_job(
        client,
        "/api/turns",
        {"mode": "text", "text": "I am so happy, this is wonderful news!", "say": "Congratulations!", "emotion": "SAD"},
    )
    assert end["state"] == "done", end
    assert [(e["stage"], e["state"]) for e in events[:2]] == [("perception", "started"), ("perception", "done")]
    rec = json.loads((folder / "turns" / end["result"]["turn_id"] / "turn.json").read_text())
    assert rec["kind"] == "text" and rec["user_turn"]["transcript"] == "I am so happy, this is wonderful news!"
    assert rec["user_turn"]["emotion"] == "SAD" and rec["inputs"]["emotion"] == "SAD"
    assert rec["user_turn"]["valence"] < 0  # the override's, not the happy words'
    assert rec["user_turn"]["evidence"]["overridden"]["valence"] > 0  # what the words gave
    assert rec["reply"]["text"] == "Congratulations!" and rec["segments"][0]["emotion"] == "SAD"


def test_audio_upload_then_a_turn_from_it(studio) -> None:  # type: ignore[no-untyped-def]
    if not SPEECH.is_file():
        pytest.skip("needs /usr/share/sounds/alsa (Debian alsa-utils)")
    client, folder = studio
    data = SPEECH.read_bytes()
    r = client.post("/api/audio?filename=Front_Center.wav", content=data, headers={"Content-Type": "audio/wav"})
    assert r.status_code == 201, r.text
    up = r.json()
    with wave.open(str(SPEECH)) as w:
        assert up["duration"] == pytest.approx(w.getnframes() / w.getframerate(), abs=1e-3)
        assert up["sample_rate"] == w.getframerate() and up["channels"] == w.getnchannels()
    assert up["bytes"] == len(data) and up["filename"] == "Front_Center.wav"
    _, events, end = run_job(
        client,
        "/api/turns",
        {"mode": "audio", "audio_id": up["audio_id"], "say": "Front centre, got it.", "emotion": "SAD"},
    )
    assert end["state"] == "done", end
    heard = next(e for e in events if e["stage"] == "perception" and e["state"] == "done")
    assert "front" in heard["detail"]["transcript"].lower()
    turn_dir = folder / "turns" / end["result"]["turn_id"]
    rec = json.loads((turn_dir / "turn.json").read_text())
    assert rec["kind"] == "respond" and rec["user_turn"]["emotion"] == "SAD"
    # the recording is kept with the turn, and the record points at it
    assert rec["inputs"]["audio"] == "user.wav" and rec["inputs"]["upload"] == "Front_Center.wav"
    assert (turn_dir / "user.wav").read_bytes() == data


def test_a_recording_s_turn_with_a_line_too_long_is_refused_before_it_starts(studio) -> None:  # type: ignore[no-untyped-def]
    if not SPEECH.is_file():
        pytest.skip("needs /usr/share/sounds/alsa (Debian alsa-utils)")
    client, folder = studio
    r = client.post("/api/audio?filename=a.wav", content=SPEECH.read_bytes(), headers={"Content-Type": "audio/wav"})
    assert r.status_code == 201, r.text
    turns = folder / "turns"
    before = sorted(turns.iterdir()) if turns.exists() else []
    r = client.post("/api/turns", json={"mode": "audio", "audio_id": r.json()["audio_id"], "say": "and so on " * 190})
    assert r.status_code == 400 and "too long to perform" in r.text  # no job: nothing was heard or performed
    assert (sorted(turns.iterdir()) if turns.exists() else []) == before


def test_audio_turns_read_each_speaker_against_their_earlier_recordings(studio) -> None:  # type: ignore[no-untyped-def]
    clips = [Path(f"/usr/share/sounds/alsa/{n}.wav") for n in ("Front_Left", "Front_Right", "Rear_Left")]
    if not all(c.is_file() for c in clips):
        pytest.skip("needs /usr/share/sounds/alsa (Debian alsa-utils)")
    client, _folder = studio

    def heard(clip: Path, speaker: str) -> dict[str, Any]:
        r = client.post("/api/audio", content=clip.read_bytes(), headers={"Content-Type": "audio/wav"})
        assert r.status_code == 201, r.text
        payload = {"mode": "audio", "audio_id": r.json()["audio_id"], "say": "I see.", "speaker": speaker}
        _, _, end = run_job(client, "/api/turns", payload)
        assert end["state"] == "done", end
        record = client.get(f"/api/turns/{end['result']['turn_id']}").json()["record"]
        return record["user_turn"]["evidence"]

    first, second = heard(clips[0], "ana"), heard(clips[1], "ana")
    other = heard(clips[2], "bo")
    # the profile each recording was read against is in the trace: none of ana's before her first,
    # her first one before her second (its F0 pulls her mean off the population's); bo starts afresh
    assert first["baseline"]["speaker"] == "ana" and first["baseline"]["utterances"] == 0
    assert second["baseline"]["utterances"] == 1 and second["voice"]["baseline_knowledge"] > 0
    assert second["baseline"]["mean"]["f0_level"] != first["baseline"]["mean"]["f0_level"]
    assert other["baseline"]["speaker"] == "bo" and other["baseline"]["utterances"] == 0
    known = {b["speaker"]: b["utterances"] for b in client.get("/api/speakers").json()["speakers"]}
    assert known["ana"] == 2 and known["bo"] == 1
    assert client.post("/api/speakers/ana/forget").json() == {"speaker": "ana", "forgotten": True}
    assert "ana" not in {b["speaker"] for b in client.get("/api/speakers").json()["speakers"]}
    r = client.post("/api/speakers/ana/forget")
    assert r.status_code == 404 and "no voice baseline" in r.json()["error"]
    r = client.post("/api/turns", json={"mode": "audio", "audio_id": "feedbeef", "speaker": "a b/c"})
    assert r.status_code == 422 and "speaker" in r.text


# -- bad requests -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("method", "url", "kwargs", "status", "words"),
    [
        (
            "post",
            "/api/turns",
            {"content": b"{not json", "headers": {"Content-Type": "application/json"}},
            400,
            "not valid JSON",
        ),
        (
            "post",
            "/api/turns",
            {"content": b"", "headers": {"Content-Type": "application/json"}},
            400,
            "not valid JSON",
        ),
        ("post", "/api/turns", {"json": {"mode": "sing", "text": "hi"}}, 422, "mode"),
        ("post", "/api/turns", {"json": {"mode": "say"}}, 422, "needs the robot's line"),
        ("post", "/api/turns", {"json": {"mode": "say", "text": "   "}}, 422, "needs the robot's line"),
        ("post", "/api/turns", {"json": {"mode": "say", "text": "hi", "volume": 11}}, 422, "volume: is not a field"),
        ("post", "/api/turns", {"json": {"mode": "say", "text": "hi", "emotion": "JOLLY"}}, 422, "emotion"),
        # refused before it starts, as `resinhr say` refuses it (pipeline.admission)
        ("post", "/api/turns", {"json": {"mode": "say", "text": "and so on " * 190}}, 400, "too long to perform"),
        # the robot's typed line in the other modes too, before the turn starts
        (
            "post",
            "/api/turns",
            {"json": {"mode": "text", "text": "hello", "say": "and so on " * 190}},
            400,
            "too long to perform",
        ),
        (
            "post",
            "/api/turns",
            {"json": {"mode": "text", "text": "hello", "say": "and so on " * 190, "emotion": "SAD"}},
            400,
            "too long to perform",
        ),
        ("post", "/api/turns", {"json": {"mode": "say", "text": "x" * 2001}}, 422, "text"),
        ("post", "/api/turns", {"json": {"mode": "audio"}}, 422, "audio_id"),
        (
            "post",
            "/api/turns",
            {"json": {"mode": "audio", "audio_id": "feedbeef", "say": "hi"}},
            404,
            "no uploaded audio",
        ),
        ("post", "/api/turns", {"json": {"mode": "say", "text": "hi", "robot": {"kind": "nao"}}}, 422, "address"),
        (
            "post",
            "/api/turns",
            {"json": {"mode": "say", "text": "hi", "robot": {"kind": "nao", "address": "a b"}}},
            400,
            "not a NAO address",
        ),
        (
            "post",
            "/api/turns",
            {"json": {"mode": "say", "text": "hi", "robot": {"kind": "nao", "address": "h:99999"}}},
            400,
            "port",
        ),
        ("post", "/api/turns", {"json": {"mode": "text", "text": "hello"}}, 400, "no model to write the reply"),
        ("post", "/api/turns", {"data": {"mode": "say", "text": "hi"}}, 415, "not JSON"),
        ("post", "/api/turns", {"json": {"mode": "say", "text": "hi", "pad": "x" * 300_000}}, 413, "larger than"),
        ("get", "/api/turns?limit=0", {}, 422, "limit"),
        ("get", "/api/turns?limit=lots", {}, 422, "limit"),
        ("get", "/api/turns/20990101-000000-abcdef", {}, 404, "no turn"),
        ("get", "/api/turns/bad%20id!", {}, 404, "not a turn id"),
        ("get", "/api/jobs/nope", {}, 404, "no job"),
        ("post", "/api/jobs/nope/stop", {}, 404, "no job"),
        ("post", "/api/turns/20990101-000000-abcdef/send", {"json": {"address": "127.0.0.1"}}, 404, "no turn"),
        ("get", "/static/secret.py", {}, 404, "no studio file"),
        ("get", "/api/nothing", {}, 404, "nothing at"),
        ("delete", "/api/turns", {}, 405, "not allowed"),
    ],
)
def test_bad_requests_get_json_errors_and_the_server_keeps_serving(studio, method, url, kwargs, status, words) -> None:  # type: ignore[no-untyped-def]
    client, _ = studio
    r = getattr(client, method)(url, **kwargs)
    assert r.status_code == status, r.text
    body = r.json()
    said = " ".join([body["error"], body["hint"] or "", *body.get("problems", [])])
    assert words in said, body
    assert body["status"] == status and body["hint"]
    assert client.get("/api/options").status_code == 200


def test_uploads_that_are_not_usable_audio_are_refused(studio) -> None:  # type: ignore[no-untyped-def]
    client, _ = studio
    store_dir = client.app.state.studio.uploads.dir  # type: ignore[attr-defined]
    before = set(store_dir.iterdir())
    rng = np.random.default_rng(0)
    cases = [
        ({"content": b"hello", "headers": {"Content-Type": "text/plain"}}, 415, "not audio"),
        ({"files": {"file": ("a.wav", b"RIFF....")}}, 415, "not a form"),
        ({"content": b"", "headers": {"Content-Type": "audio/wav"}}, 415, "empty"),
        ({"content": rng.bytes(5000), "headers": {"Content-Type": "audio/wav"}}, 422, ""),
        ({"content": wav_bytes(np.zeros(16000)), "headers": {"Content-Type": "audio/wav"}}, 422, "silent"),
        (
            {"content": wav_bytes(0.3 * np.sin(np.arange(800) / 3.0)), "headers": {"Content-Type": "audio/wav"}},
            422,
            "recording is only 50 ms long",
        ),
        # the declared length is past the 1 MB limit: refused before a byte is read
        ({"content": b"\0" * 1_000_001, "headers": {"Content-Type": "audio/wav"}}, 413, "larger than"),
    ]
    for kwargs, status, words in cases:
        r = client.post("/api/audio", **kwargs)
        assert r.status_code == status, (kwargs.get("headers"), r.text)
        body = r.json()
        assert words in f"{body['error']} {body['hint']}" and body["hint"], body
    assert set(store_dir.iterdir()) == before  # nothing refused is left behind


# -- one job at a time ------------------------------------------------------------------------------


def test_a_second_turn_while_one_runs_is_409_and_stop_ends_the_first(tmp_path: Path) -> None:
    # the simulator on the real clock: the turn takes its speech's seconds, so it is surely running
    with make_client(tmp_path, studio={"sim_clock": "real"}) as client:
        r = client.post("/api/turns", json={"mode": "say", "text": LINE})
        assert r.status_code == 202
        job = r.json()
        done = threading.Event()
        events: list[dict] = []

        def read() -> None:
            with client.stream("GET", job["events_url"]) as s:
                for e in iter_sse(s.iter_lines()):
                    events.append(e)
            done.set()

        threading.Thread(target=read, daemon=True).start()
        busy = client.post("/api/turns", json={"mode": "say", "text": "Me too."})
        assert busy.status_code == 409
        assert job["id"] in busy.json()["error"] and "one job at a time" in busy.json()["hint"]
        # the page still answers while the turn runs, and stop brings the robot to rest mid-phrase
        for _ in range(200):
            if any(e.get("stage") == "perform" and e.get("state") == "started" for e in events):
                break
            threading.Event().wait(0.02)
        assert client.get("/api/turns").status_code == 200
        assert client.post(f"/api/jobs/{job['id']}/stop").json()["stopping"] is True
        assert done.wait(30)
        end = events[-1]
        assert end["event"] == "end" and end["state"] == "done", end
        assert end["result"]["status"] == "interrupted"
        record = client.get(f"/api/turns/{end['result']['turn_id']}").json()["record"]
        assert len(record["words_spoken"]) < len(LINE.split())
        # free again: the next turn runs
        _, _, end2 = run_job(client, "/api/turns", {"mode": "say", "text": "Alright."})
        assert end2["state"] == "done" and end2["result"]["status"] == "completed"


# -- what may be served -----------------------------------------------------------------------------


def test_paths_outside_a_known_turn_folder_are_refused(studio, said) -> None:  # type: ignore[no-untyped-def]
    client, folder = studio
    tid = said[2]["result"]["turn_id"]
    turns = folder / "turns"
    secret = folder / "secret.txt"
    secret.write_text("not for the web")
    (turns / tid / "leak.txt").symlink_to(secret)
    (turns / tid / "up").symlink_to(folder, target_is_directory=True)
    # a folder that looks like a turn but is not in the trace database
    stray = turns / "20990101-000000-abcdef"
    stray.mkdir()
    (stray / "turn.json").write_text("{}")
    for url in [
        f"/turns/{tid}/..%2F..%2Fsecret.txt",
        f"/turns/{tid}/%2e%2e/%2e%2e/secret.txt",
        f"/turns/{tid}/....//....//secret.txt",
        f"/turns/{tid}/leak.txt",
        f"/turns/{tid}/up/secret.txt",
        f"/turns/{tid}/up/trace.sqlite",
        f"/turns/{tid}/%5C..%5Csecret.txt",
        f"/turns/{tid}/",
        "/turns/..%2F..%2Fsecret.txt/x",
        "/turns/%2e%2e/secret.txt",
        "/turns/20990101-000000-abcdef/turn.json",
        "/api/turns/20990101-000000-abcdef/download",
        "/api/turns/%2e%2e/download",
    ]:
        r = client.get(url)
        assert r.status_code == 404, (url, r.status_code, r.text[:200])
        assert "not for the web" not in r.text
    # the zip leaves out what links outside the folder
    z = zipfile.ZipFile(io.BytesIO(client.get(f"/api/turns/{tid}/download").content))
    assert not any(n.endswith(("leak.txt", "secret.txt", "trace.sqlite")) for n in z.namelist())
    (turns / tid / "leak.txt").unlink()
    (turns / tid / "up").unlink()
    shutil.rmtree(stray)


def test_a_turn_recorded_elsewhere_is_listed_but_its_files_are_not_served(studio, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from resinhr.core.clock import VirtualClock
    from resinhr.pipeline import TurnRunner
    from resinhr.pipeline.session import save_turn

    client, folder = studio
    cfg = load_config(folder / "config.toml", environ={})
    result = TurnRunner(cfg, clock=VirtualClock()).say("Hello.")
    save_turn(result, cfg, tmp_path / "elsewhere")  # as `resinhr say --out elsewhere` would
    row = next(r for r in client.get("/api/turns").json()["turns"] if r["id"] == result.id)
    assert row["files"] is False
    got = client.get(f"/api/turns/{result.id}")
    assert got.status_code == 200 and got.json()["summary"]["files"] == []
    r = client.get(f"/api/turns/{result.id}/download")
    assert r.status_code == 404 and "run elsewhere" in r.json()["hint"]


def test_foreign_hosts_and_cross_site_posts_are_refused(studio) -> None:  # type: ignore[no-untyped-def]
    client, _ = studio
    r = client.get("/api/options", headers={"Host": "attacker.example"})
    assert r.status_code == 421 and "loopback" in r.json()["error"]
    r = client.post("/api/turns", json={"mode": "say", "text": "hi"}, headers={"Origin": "http://attacker.example"})
    assert r.status_code == 403
    r = client.post("/api/audio", content=b"x", headers={"Origin": "null", "Content-Type": "audio/wav"})
    assert r.status_code == 403
    assert client.get("/api/options", headers={"Host": "localhost:8765"}).status_code == 200


def test_no_secret_reaches_a_page_a_response_or_the_log(tmp_path: Path, monkeypatch, caplog) -> None:  # type: ignore[no-untyped-def]
    secret = "sk-studio-test-7f3a9c0e55d1"
    monkeypatch.setenv("DASHSCOPE_API_KEY", secret)
    monkeypatch.setenv("OPENAI_API_KEY", secret)
    from robot_support import free_port

    llm = {"backend": "openai", "base_url": f"http://127.0.0.1:{free_port()}/v1", "max_retries": 0, "deadline_s": 3.0}
    caplog.set_level("DEBUG")
    with make_client(tmp_path, llm=llm) as client:
        texts = [client.get(u).text for u in ("/", "/static/studio.js", "/api/options", "/api/turns")]
        _, events, end = run_job(client, "/api/turns", {"mode": "text", "text": "Hello robot", "llm": "openai"})
        texts += [json.dumps(events), json.dumps(end), client.get("/api/turns").text]
    assert end["state"] == "failed" and end["error"]["error"] and end["error"]["hint"]
    assert "openai" in json.dumps(texts[2])
    for text in [*texts, caplog.text]:
        assert secret not in text


def test_a_bug_is_a_500_json_error_and_the_next_request_is_served(studio, monkeypatch, caplog) -> None:  # type: ignore[no-untyped-def]
    client, _ = studio
    app = client.app
    plain = TestClient(app, base_url="http://127.0.0.1", raise_server_exceptions=False)

    def broken(*_a: Any, **_k: Any) -> Any:
        raise RuntimeError("a bug")

    monkeypatch.setattr(app.state.studio, "history", broken)  # type: ignore[attr-defined]
    r = plain.get("/api/turns")
    assert r.status_code == 500
    assert r.json()["error"] == "internal error (RuntimeError)" and "log" in r.json()["hint"]
    # a bug inside a running turn fails that job, logged with its traceback, and frees the studio
    monkeypatch.setattr(app.state.studio, "_runner", broken)  # type: ignore[attr-defined]
    _, _, end = run_job(client, "/api/turns", {"mode": "say", "text": "Hi."})
    assert end["state"] == "failed" and end["error"]["error"] == "internal error (RuntimeError) while running the turn"
    assert "RuntimeError: a bug" in caplog.text
    monkeypatch.undo()
    _, _, end = run_job(client, "/api/turns", {"mode": "say", "text": "Hi."})
    assert end["state"] == "done"


def test_a_users_line_answered_by_an_llm(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from dialogue_llm_standin import HAPPY_SEGMENTS, ScriptedLLMServer

    monkeypatch.setenv("DASHSCOPE_API_KEY", "sk-test")
    server = ScriptedLLMServer()
    try:
        server.script_turn(HAPPY_SEGMENTS[:1])  # "That is fantastic news!" and a head gesture
        llm = {"base_url": server.base_url, "deadline_s": 5.0}
        with make_client(tmp_path, llm=llm, dialogue={"duration_tolerance": 1.5}) as client:
            _, events, end = run_job(client, "/api/turns", {"mode": "text", "text": "I got the job!", "llm": "openai"})
    finally:
        server.close()
    assert end["state"] == "done", end
    events = [e for e in events if e["stage"] != "connect"]
    # while the LLM streams, the reply stage reports its tokens (the page shows them on its line),
    # and so does the phrase whose gesture the LLM writes, between its plan's start and end
    live = [e for e in events if e["state"] == "progress"]
    assert {e["stage"] for e in live} == {"reply", "plan"}
    assert next(e for e in live if e["stage"] == "reply")["detail"]["tokens"] == 1
    phrase = [(e["state"], e["segment"]) for e in events if e["stage"] == "plan"]
    assert phrase[0] == ("started", 0) and phrase[-1] == ("done", 0) and ("progress", 0) in phrase
    events = [e for e in events if e["state"] not in ("progress", "started") or e["stage"] != "plan"]
    events = [e for e in events if e["state"] != "progress"]
    steps = [(e["stage"], e["state"]) for e in events]
    assert steps[:4] == [("perception", "started"), ("perception", "done"), ("reply", "started"), ("reply", "done")]
    reply = events[3]
    assert reply["detail"]["source"] == "llm" and reply["detail"]["segments"] == ["That is fantastic news!"]
    assert reply["ms"] > 0
    plan = next(e for e in events if e["stage"] == "plan")
    assert plan["detail"]["source"] == "llm"
    assert end["result"]["llm"] == "openai" and end["result"]["reply"] == "That is fantastic news!"
    assert len(server.requests) == 2
