"""Every command, run with a bad value of each of its options, ends with one `resinhr: error:` line.

The commands and options are read from the CLI itself, so a new option must be given a bad value
here (or be named as free text, where no value is wrong): a newcomer's typo never meets a
traceback, a typer box or a silent exit 0, and is refused before anything is loaded or performed.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from pathlib import Path

import pytest
import typer

from resinhr.cli.main import app, main
from resinhr.motion.examples import example_path

REAL_WAV = Path("/usr/share/sounds/alsa/Front_Center.wav")  # a real voice clip (Debian alsa-utils)

# a bad value for each option, by its name; {file} is a regular file, so "{file}/x" can be neither
# read nor created, and {missing} does not exist
BAD: dict[str, list[str]] = {
    "--config": ["{missing}.toml", "{dir}"],
    "--out": ["{file}/x"],
    "--turns-dir": ["{file}/x"],
    "--repair": ["{file}/x/fixed.json", "{dir}"],
    "--session": ["{file}/x/session.json"],
    "--eval-dir": ["{missing}"],
    "--audio": ["{missing}.wav", "{dir}", "{file}"],  # {file}: text, not audio
    "--corpus": ["{missing}.json"],
    "--library": ["{missing}"],
    "--emotion": ["excited"],
    "--normalisation": ["loudness"],
    "--classes": ["happy,bored", "happy"],
    "--c": ["0", "x"],
    "--valence": ["x", "11"],
    "--arousal": ["x", "-11"],
    "--llm": ["gpt"],
    "--robot": ["pepper"],
    "--clock": ["fast"],
    "--backend": ["nope"],
    "--planner": ["nope"],
    "--configs": ["Nope"],
    "--category": ["nope"],
    "--previous-pose": ["Crouch"],
    "--limit": ["x", "0"],
    "--port": ["x", "70000"],
    "--jobs": ["x", "0"],
    "--turns": ["x", "0"],
    "--utterances": ["nope"],
    "--participants": ["x"],
    "--seed": ["x"],
    "--max-upload-mb": ["x", "0"],
    "--nao-ip": ["not an address"],
    "--nao": ["not an address"],
    "--nao-mic": ["not an address"],
    "--host": ["not a host"],
    "--device": ["no-such-device-xyz"],
    "--gesture": ["nope@nowhere"],
    "--ids": ["nope"],
    "--say": [""],
    "--text": [""],
    "--box": ["no-such-box"],
    "--repeats": ["x", "0"],
    "--id": ["Not An Id!"],
    "--description": ["short"],
    "--example": ["x"],
    "--stroke": ["x"],
    # export's box name: empty, a control character, or given for a file that is not a .xar
    "--name": ["", "tab\there", "wave"],
}
# options where every value is acceptable (free text shown to people)
FREE = {"--title", "--consent"}

# the command's required arguments, valid, so that the bad option is what is refused; a turn that
# were started anyway would be cheap (no LLM, virtual clock)
BASE: dict[str, list[str]] = {
    "check": [str(example_path("wave_hello_bezier.py"))],
    "export": [str(example_path("wave_hello_bezier.py")), "{tmp}/exported.json"],
    "calibrate-audio": ["--nao-ip", "127.0.0.1:9"],
    "perceive": [str(REAL_WAV)],
    "speak": ["Hello there.", "--out", "{tmp}/speak"],
    "align": ["Hello there.", "--out", "{tmp}/align"],
    "plan": ["Hello there."],
    "reply": ["Hello there."],
    "say": ["Hello there.", "--clock", "virtual", "--out", "{tmp}/say"],
    "respond": ["--text", "Hi!", "--say", "Hello there.", "--clock", "virtual", "--out", "{tmp}/respond"],
    "show": ["last"],
    "report": ["{turn}"],
    "library show": ["wave"],
    "library add": ["{missing}.json"],
    "eval ser": ["{missing}.csv"],
    "speech predict": ["Hello there."],
    "prompt show": ["reply"],
    "study build": ["--eval-dir", "{missing}", "--configs", "Full", "--out", "{tmp}/study"],
    "study serve": ["{missing}"],
    "study analyze": ["{missing}"],
    "study export": ["{missing}", "--out", "{tmp}/export.csv"],
    "study status": ["{missing}"],
}


def _commands() -> Iterator[tuple[str, object]]:
    def walk(cmd: object, path: list[str]) -> Iterator[tuple[str, object]]:
        own = [p for p in getattr(cmd, "params", []) if p.param_type_name == "option" and not p.is_flag]
        if path and own:
            yield " ".join(path), cmd
        for name, sub in getattr(cmd, "commands", {}).items():
            if getattr(sub, "commands", None):
                yield from walk(sub, [*path, name])
            else:
                yield " ".join([*path, name]), sub

    yield from walk(typer.main.get_command(app), [])


def _cases() -> list[tuple[str, str, str]]:
    cases = []
    for path, cmd in _commands():
        for p in cmd.params:  # type: ignore[attr-defined]
            if p.param_type_name != "option" or p.is_flag or p.name == "help":
                continue
            flag = max(p.opts, key=len)
            if flag in FREE:
                continue
            for value in BAD.get(flag, ["<unclassified>"]):
                cases.append((path, flag, value))
    return cases


@pytest.fixture(scope="module")
def turn_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real turn folder (for `report`), from a cheap say."""
    out = tmp_path_factory.mktemp("turn") / "turn"
    mp = pytest.MonkeyPatch()
    mp.setenv("RESINHR_LLM__BACKEND", "none")
    try:
        assert main(["say", "Hello there.", "--clock", "virtual", "--out", str(out)]) == 0
    finally:
        mp.undo()
    return out


class _StartedError(Exception):
    """A server or an ablation was started with a value that should have been refused."""


@pytest.fixture()
def guarded(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Iterator[None]:
    """No LLM, a test-local trace; servers and long runs that start at all fail the test, and nothing
    runs past 60 s."""
    monkeypatch.setenv("RESINHR_LLM__BACKEND", "none")
    monkeypatch.setenv("RESINHR_PIPELINE__TRACE_PATH", str(tmp_path / "trace.sqlite"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))

    def started(*_a: object, **_k: object) -> None:
        raise _StartedError("started with a bad value instead of refusing it")

    import resinhr.evaluation.harness as harness
    import resinhr.evaluation.study.server as study_server
    import resinhr.web as web

    monkeypatch.setattr(web, "serve", started)
    monkeypatch.setattr(study_server, "serve", started)
    monkeypatch.setattr(harness, "run", started)

    def too_long(_sig: int, _frame: object) -> None:
        raise TimeoutError("the command ran past 60 s with a bad option value")

    previous = signal.signal(signal.SIGALRM, too_long)
    signal.alarm(60)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _fill(arg: str, tmp: Path, turn: Path) -> str:
    (tmp / "afile").write_text("not a folder\n")
    (tmp / "adir").mkdir(exist_ok=True)
    return arg.format(file=tmp / "afile", dir=tmp / "adir", missing=tmp / "missing", tmp=tmp, turn=turn)


@pytest.mark.parametrize(("command", "flag", "value"), _cases(), ids=lambda v: v or '""')
def test_a_bad_option_value_is_one_error_line(
    command: str, flag: str, value: str, guarded: None, turn_folder: Path, tmp_path: Path, capsys
) -> None:  # type: ignore[no-untyped-def]
    assert value != "<unclassified>", f"give `{command} {flag}` a bad value in BAD (or name it in FREE)"
    base = [_fill(a, tmp_path, turn_folder) for a in BASE.get(command, [])]
    bad = _fill(value, tmp_path, turn_folder)
    if flag in base:  # a required option: its value is the bad one
        i = base.index(flag)
        base[i + 1] = bad
        argv = [*command.split(), *base]
    else:
        argv = [*command.split(), *base, flag, bad]
    code = main(argv)  # an exception escaping here is the traceback a user would see
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, f"{argv} exited {code}: {err}"
    assert len(lines) == 1 and lines[0].startswith("resinhr: error: "), f"{argv}:\n{err}"
    assert "Traceback" not in err


def test_every_command_is_covered() -> None:
    names = {c for c, _ in _commands()}
    assert {"say", "respond", "check", "serve", "eval", "study build", "speech calibrate"} <= names
    assert len(_cases()) > 80


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["sya", "Hello"], "no such command 'sya'. Did you mean 'say'?"),
        (["say", "Hello", "--emotio", "happy"], "--emotion"),
        (["say"], "missing argument 'text'"),
        (["history", "--limit", "many"], "invalid value for '--limit'"),
    ],
)
def test_usage_errors_are_one_line_with_the_suggestion(argv: list[str], says: str, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("resinhr: error: ") and says in err
    assert f"(see `resinhr {argv[0] if argv[0] != 'sya' else ''}".rstrip() in err and "╭" not in err


@pytest.mark.parametrize(
    ("argv", "hint", "not_hint"),
    [
        (["say", ""], 'resinhr say "Hello there"', "--say"),
        (["respond", "--text", "", "--say", "Hi."], "resinhr respond --text", "resinhr plan"),
        (["respond", "--text", "Hi", "--say", ""], "--say", "resinhr plan"),
        (["reply", ""], 'resinhr reply "hello"', "resinhr plan"),
        (["plan", ""], 'resinhr plan "hello"', "resinhr reply"),
        (["reply"], "resinhr reply --audio", "resinhr plan"),
    ],
)
def test_hints_name_the_command_that_was_run(argv: list[str], hint: str, not_hint: str, guarded: None, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert hint in err and not_hint not in err.replace(hint, ""), err


def test_version(capsys) -> None:  # type: ignore[no-untyped-def]
    from resinhr import __version__

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"resinhr {__version__}\n"


@pytest.mark.parametrize("name", ["", "   ", "a\nb"])
def test_export_refuses_a_box_name_choregraphe_cannot_show(name: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "wave.xar"
    assert main(["export", str(example_path("wave_hello_bezier.py")), str(out), "--name", name]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a box name Choregraphe can show" in err and not out.exists()
    assert main(["export", str(example_path("wave_hello_bezier.py")), str(out), "--name", "wave"]) == 0
    assert '<Box name="wave"' in out.read_text()


def test_listen_and_chat_check_the_device_before_loading_the_models(monkeypatch: pytest.MonkeyPatch, capsys) -> None:  # type: ignore[no-untyped-def]
    import resinhr.perception as perception

    def loading(*_a: object, **_k: object) -> None:
        raise _StartedError("the perception models were loaded before the device was checked")

    monkeypatch.setattr(perception, "get_perceiver", loading)
    monkeypatch.setattr("resinhr.cli.chat._runner", loading)
    for argv in (["listen"], ["chat", "--llm", "llamacpp"]):
        assert main([*argv, "--device", "no-such-device-xyz"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("resinhr: error: ") and "device" in err, err


def test_export_refuses_an_out_it_cannot_write_and_creates_its_folder(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    motion = str(example_path("wave_hello_bezier.py"))
    (tmp_path / "afile").write_text("x")
    for out, says in [
        (tmp_path / "out.txt", "its suffix chooses the format, and '.txt' is not one"),
        (tmp_path / "out", "its suffix chooses the format, and 'none' is not one"),
        (tmp_path / "afile" / "out.json", "is a file, not a folder"),
    ]:
        assert main(["export", motion, str(out)]) == 2, out
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("resinhr: error: ") and says in err, err
    nested = tmp_path / "new" / "folder" / "wave.xar"  # folders are created, as --out's are
    assert main(["export", motion, str(nested)]) == 0 and nested.is_file()


def test_respond_refuses_a_file_that_is_not_audio_before_the_turn_starts(guarded: None, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    text = tmp_path / "notes.wav"
    text.write_text("not audio\n")
    out = tmp_path / "turn"
    assert main(["respond", "--audio", str(text), "--say", "Hi.", "--clock", "virtual", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not an audio file" in err and "the turn is kept" not in err
    assert not (out / "turn.json").exists()  # no turn was started, so none is kept
