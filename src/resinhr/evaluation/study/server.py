"""`resinhr study serve`: the rating form over HTTP (FastAPI), answers in SQLite.

Pages for people (``/``, ``/consent``, ``/participants``, ``/p/{id}``) and the same flow as JSON
(``/api/...``), both through :class:`StudyService`, which checks every answer against the
participant's own clip sequence before it is stored. Only study.json, orders.json and the clip
files are read: the server cannot leak the manifest, because it never opens it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fastapi import Body, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, RedirectResponse
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException

from resinhr.evaluation.study import pages
from resinhr.evaluation.study.design import CRITERIA, SCALE_MAX, SCALE_MIN
from resinhr.evaluation.study.errors import StudyError
from resinhr.evaluation.study.files import CLIP_ID, StudyDir
from resinhr.evaluation.study.store import AnswerStore, Participant, SequenceError, StudyFullError

NO_STORE = {"Cache-Control": "no-store", "Referrer-Policy": "no-referrer", "X-Content-Type-Options": "nosniff"}


class InvalidAnswerError(StudyError):
    status = 422


class ConsentRequiredError(StudyError):
    status = 400


@dataclass(frozen=True)
class Ratings:
    position: int
    clip_id: str
    scores: dict[str, int]  # ga, ec, on


def _int(value: Any) -> int | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value
    if isinstance(value, str) and value.strip().isdigit():
        return int(value.strip())
    return None


def parse_ratings(data: Mapping[str, Any]) -> Ratings:
    """position, clip_id and the three scores from a form or a JSON object, every problem in one message."""
    problems: list[str] = []
    position = _int(data.get("position"))
    if position is None or position < 1:
        problems.append("position must be a clip number from 1 on")
    clip_id = data.get("clip_id")
    if not isinstance(clip_id, str) or not clip_id:
        problems.append("clip_id is missing")
    scores: dict[str, int] = {}
    for c in CRITERIA:
        raw = data.get(c.key)
        v = _int(raw)
        if raw is None or raw == "":
            problems.append(f"{c.key} ({c.name}) is not answered")
        elif v is None or not SCALE_MIN <= v <= SCALE_MAX:
            problems.append(f"{c.key} ({c.name}) must be a whole number from {SCALE_MIN} to {SCALE_MAX}, not {raw!r}")
        else:
            scores[c.key] = v
    if problems:
        raise InvalidAnswerError("; ".join(problems), f"answer all three scales with {SCALE_MIN}–{SCALE_MAX}")
    assert position is not None and isinstance(clip_id, str)
    return Ratings(position, clip_id, scores)


class StudyService:
    """One study's participants, sequences and answers."""

    def __init__(self, study: StudyDir, db_path: Path | None = None) -> None:
        self.study = study
        self.store = AnswerStore(db_path or study.db_path, study.info.study_id)

    @property
    def total(self) -> int:
        return self.study.info.clips_per_participant

    def register(self, participant_id: str | None, consent: bool) -> Participant:
        if not consent:
            raise ConsentRequiredError("consent is required to take part", "tick 'I agree' on the first page")
        return self.store.register(participant_id, self.study.info.participants)

    def state(self, participant_id: str) -> dict[str, Any]:
        p = self.store.participant(participant_id)
        n = self.store.answered(participant_id)
        order = self.study.orders[p.slot]
        nxt = None
        if n < len(order):
            nxt = {"position": n + 1, "clip_id": order[n], "clip_url": f"/clips/{order[n]}.html"}
        return {
            "participant_id": p.participant_id,
            "assigned": p.assigned,
            "total": len(order),
            "answered": n,
            "done": nxt is None,
            "next": nxt,
        }

    def submit(self, participant_id: str, ratings: Ratings) -> dict[str, Any]:
        p = self.store.participant(participant_id)
        order = self.study.orders[p.slot]
        if ratings.clip_id not in self.study.clip_ids:
            raise InvalidAnswerError(f"clip {ratings.clip_id!r} is not a clip of this study", "rate the clip shown")
        if ratings.position > len(order):
            raise InvalidAnswerError(
                f"position {ratings.position} is past the end of the sequence ({len(order)} clips)",
                "rate the clip shown",
            )
        if order[ratings.position - 1] != ratings.clip_id:
            raise SequenceError(
                f"clip {ratings.clip_id} is not clip {ratings.position} of participant {participant_id}'s sequence",
                "rate the clip shown on the page",
            )
        s = ratings.scores
        self.store.add_answer(participant_id, ratings.position, ratings.clip_id, s["ga"], s["ec"], s["on"])
        return self.state(participant_id)


def create_app(study_dir: Path, db_path: Path | None = None) -> FastAPI:
    """The FastAPI application for one built study folder."""
    service = StudyService(StudyDir(Path(study_dir)), db_path)
    info = service.study.info
    app = FastAPI(title="resinhr user study", docs_url=None, redoc_url=None, openapi_url=None)

    def html(text: str, status: int = 200) -> HTMLResponse:
        return HTMLResponse(text, status_code=status, headers=NO_STORE)

    def api_error(e: StudyError) -> JSONResponse:
        return JSONResponse({"error": e.message, "hint": e.hint}, status_code=e.status, headers=NO_STORE)

    @app.exception_handler(StudyError)
    async def _study_error(request: Request, e: StudyError) -> Any:
        if request.url.path.startswith("/api/"):
            return api_error(e)
        return html(pages.error_page(info.title, e.message, e.hint), e.status)

    @app.exception_handler(RequestValidationError)
    async def _bad_request(request: Request, e: RequestValidationError) -> Any:
        if request.url.path.startswith("/api/"):
            return JSONResponse(
                {"error": "the request body must be a JSON object", "hint": "send Content-Type: application/json"},
                status_code=422,
            )
        return html(pages.error_page(info.title, "the request is malformed", "start again from the first page"), 422)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, e: StarletteHTTPException) -> Any:
        msg = "no such page" if e.status_code == 404 else str(e.detail)
        if request.url.path.startswith("/api/"):
            return JSONResponse({"error": msg, "hint": None}, status_code=e.status_code)
        return html(pages.error_page(info.title, msg), e.status_code)

    # -- pages ------------------------------------------------------------------------------------

    @app.get("/", response_class=HTMLResponse)
    def consent() -> Any:
        return html(pages.consent_page(info.title, info.consent, info.clips_per_participant))

    @app.post("/consent", response_class=HTMLResponse)
    async def consent_given(request: Request) -> Any:
        form = await request.form()
        if form.get("agree") != "yes":
            msg = "Please tick “I agree” to take part, or close this page."
            return html(pages.consent_page(info.title, info.consent, info.clips_per_participant, msg), 400)
        return html(pages.id_page(info.title))

    @app.post("/participants", response_class=HTMLResponse)
    async def start(request: Request) -> Any:
        form = await request.form()
        pid = str(form.get("participant_id") or "")
        if form.get("consent") != "yes":
            msg = "Please give your consent first."
            return html(pages.consent_page(info.title, info.consent, info.clips_per_participant, msg), 400)
        try:
            p = await run_in_threadpool(service.register, pid, True)
        except StudyFullError as e:
            return html(pages.error_page(info.title, e.message), e.status)
        except StudyError as e:
            return html(pages.id_page(info.title, e.message, pid), e.status)
        suffix = "?new=1" if p.new and p.assigned else ("" if p.new else "?resumed=1")
        return RedirectResponse(f"/p/{p.participant_id}{suffix}", status_code=303, headers=NO_STORE)

    def rating(pid: str, st: dict[str, Any], **kw: Any) -> str:
        nxt = st["next"]
        return pages.rate_page(info.title, pid, nxt["position"], st["total"], nxt["clip_url"], nxt["clip_id"], **kw)

    @app.get("/p/{pid}", response_class=HTMLResponse)
    def current(pid: str, new: int = 0, resumed: int = 0) -> Any:
        st = service.state(pid)
        if st["done"]:
            return html(pages.thanks_page(info.title, pid, st["total"]))
        notice = None
        if new and st["answered"] == 0:
            notice = f"Your participant id is {pid}. Please note it: with it you can continue later."
        elif resumed and st["answered"]:
            notice = f"Welcome back: you continue with clip {st['answered'] + 1} of {st['total']}."
        return html(rating(pid, st, notice=notice))

    @app.post("/p/{pid}", response_class=HTMLResponse)
    async def rate(pid: str, request: Request) -> Any:
        form = await request.form()
        data = {k: str(v) for k, v in form.items()}
        try:
            ratings = parse_ratings(data)
            await run_in_threadpool(service.submit, pid, ratings)
        except (InvalidAnswerError, SequenceError) as e:
            st = await run_in_threadpool(service.state, pid)
            if st["done"]:
                return RedirectResponse(f"/p/{pid}", status_code=303, headers=NO_STORE)
            chosen = {c.key: int(data[c.key]) for c in CRITERIA if data.get(c.key, "").isdigit()}
            same = st["next"]["clip_id"] == data.get("clip_id")
            return html(rating(pid, st, error=e.message, chosen=chosen if same else None), e.status)
        return RedirectResponse(f"/p/{pid}", status_code=303, headers=NO_STORE)

    @app.get("/clips/{name}")
    def clip(name: str) -> Any:
        cid = name.removesuffix(".html")
        if not name.endswith(".html") or not CLIP_ID.match(cid) or cid not in service.study.clip_ids:
            raise StarletteHTTPException(404)
        return FileResponse(service.study.clip_path(cid), media_type="text/html", headers=NO_STORE)

    # -- JSON API ---------------------------------------------------------------------------------

    @app.get("/api/study")
    def api_study() -> Any:
        return {
            "title": info.title,
            "consent": info.consent,
            "clips": info.clips_per_participant,
            "scale": [SCALE_MIN, SCALE_MAX],
            "criteria": [{"key": c.key, "name": c.name, "question": c.question} for c in CRITERIA],
        }

    @app.post("/api/participants")
    def api_register(body: dict[str, Any] = Body(...)) -> Any:
        pid = body.get("participant_id")
        if pid is not None and not isinstance(pid, str):
            raise InvalidAnswerError("participant_id must be a string", "or leave it out to be given one")
        p = service.register(pid, body.get("consent") is True)
        return JSONResponse(service.state(p.participant_id), status_code=201 if p.new else 200)

    @app.get("/api/participants/{pid}")
    def api_state(pid: str) -> Any:
        return service.state(pid)

    @app.post("/api/participants/{pid}/answers")
    def api_answer(pid: str, body: dict[str, Any] = Body(...)) -> Any:
        return JSONResponse(service.submit(pid, parse_ratings(body)), status_code=201)

    return app


def check_port(host: str, port: int) -> None:
    """Fail with a clear error before the server starts if it could not bind (uvicorn would log and exit)."""
    import socket

    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as e:
        raise StudyError(f"--host {host!r} is not an address of this machine: {e}", "use 127.0.0.1") from None
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn does: TIME_WAIT is no obstacle
        try:
            s.bind(addr)
        except OSError as e:
            raise StudyError(f"cannot listen on {host}:{port}: {e.strerror}", "choose another --port") from None


def serve(study_dir: Path, host: str = "127.0.0.1", port: int = 8765, db_path: Path | None = None) -> None:
    import uvicorn

    app = create_app(study_dir, db_path)
    check_port(host, port)
    uvicorn.run(app, host=host, port=port, log_level="warning")
