"""Choregraphe's Python exports, read with ``ast`` and never executed.

Real exports wrap the motion lists in boilerplate (``from naoqi import ALProxy``, ``try:`` ...
``except BaseException, err:`` in Python 2, or inside a box's ``onInput_onStart``). Only the
statements that build the lists are read: ``names = list()`` / ``[]`` or a literal list, and
``names.append(...)``, ``times.append(...)``, ``keys.append(...)`` with literal arguments. The call
that plays them (``angleInterpolationBezier(names, times, keys)`` or
``angleInterpolation(names, keys, times, True)``) tells which form the keys are in. Anything else
is ignored and listed in the parse notes; a statement that is not a plain literal (a call, a name,
an expression) is an error, never evaluated.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from dataclasses import dataclass, field
from typing import Any

from resinhr.core.errors import MotionFormatError
from resinhr.motion.timeline import Timeline

_LIST_NAMES = ("names", "times", "keys")
_STATEMENT = re.compile(r"^\s*(?:self\.)?(names|times|keys)\s*(=|\.append\s*\()")
_PLAY = re.compile(r"angleInterpolation(Bezier|WithSpeed)?\s*\(([^)]*)\)")


@dataclass
class ChoregrapheParse:
    timeline: Timeline
    form: str  # "bezier" or "simplified"
    notes: list[str] = field(default_factory=list)


def _logical_statements(source: str) -> list[tuple[int, str]]:
    """(line, text) of each statement that builds a motion list, across continuation lines.

    Tokenizing tolerates Python 2 syntax elsewhere in the file, where ``ast.parse`` of the whole file
    would fail; a statement spans lines until its brackets close.
    """
    out: list[tuple[int, str]] = []
    lines = source.splitlines()
    i = 0
    while i < len(lines):
        if _STATEMENT.match(lines[i]):
            start = i
            text = lines[i].strip()
            depth = _bracket_depth(text)
            while depth > 0 and i + 1 < len(lines):
                i += 1
                text += "\n" + lines[i].strip()
                depth = _bracket_depth(text)
            out.append((start + 1, re.sub(r"^self\.", "", text).rstrip(";")))
        i += 1
    return out


def _bracket_depth(text: str) -> int:
    depth = 0
    try:
        for tok in tokenize.generate_tokens(io.StringIO(text + "\n").readline):
            if tok.type == tokenize.OP and tok.string in "([{":
                depth += 1
            elif tok.type == tokenize.OP and tok.string in ")]}":
                depth -= 1
    except tokenize.TokenError:
        # EOF in a multi-line statement: the brackets are still open
        depth = max(depth, 1)
    except (IndentationError, SyntaxError):
        pass
    return depth


def _literal(node: ast.AST, line: int, what: str) -> Any:
    try:
        return ast.literal_eval(node)
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        raise MotionFormatError(
            f"line {line}: {what} is not a plain literal (it would have to be run to be read)",
            "Choregraphe exports contain only numbers and strings in their lists; nothing is executed",
        ) from None


def parse_choregraphe(source: str, source_name: str = "<script>") -> ChoregrapheParse:
    """Read a Choregraphe export (Bezier or simplified; Python 2 or 3) into a Timeline."""
    lists: dict[str, list[Any]] = {}
    notes: list[str] = []
    for line, text in _logical_statements(source):
        try:
            tree = ast.parse(text, mode="exec")
        except SyntaxError as e:
            raise MotionFormatError(
                f"{source_name} line {line}: cannot read the statement ({e.msg})", "fix or re-export the file"
            ) from None
        if len(tree.body) != 1:
            raise MotionFormatError(f"{source_name} line {line}: expected one statement", "re-export the file")
        stmt = tree.body[0]
        if isinstance(stmt, ast.Assign) and len(stmt.targets) == 1 and isinstance(stmt.targets[0], ast.Name):
            name = stmt.targets[0].id
            value = stmt.value
            if (
                isinstance(value, ast.Call)
                and isinstance(value.func, ast.Name)
                and value.func.id == "list"
                and not value.args
                and not value.keywords
            ):
                lists[name] = []
            else:
                lit = _literal(value, line, f"the value of {name}")
                if not isinstance(lit, list | tuple):
                    raise MotionFormatError(f"{source_name} line {line}: {name} must be a list", "re-export")
                lists[name] = list(lit)
        elif (
            isinstance(stmt, ast.Expr)
            and isinstance(stmt.value, ast.Call)
            and isinstance(stmt.value.func, ast.Attribute)
            and stmt.value.func.attr == "append"
            and isinstance(stmt.value.func.value, ast.Name)
        ):
            name = stmt.value.func.value.id
            call = stmt.value
            if len(call.args) != 1 or call.keywords:
                raise MotionFormatError(f"{source_name} line {line}: {name}.append takes one list", "re-export")
            if name not in lists:
                raise MotionFormatError(
                    f"{source_name} line {line}: {name}.append before {name} is created", "re-export the file"
                )
            lists[name].append(_literal(call.args[0], line, f"the argument of {name}.append"))
        else:
            notes.append(f"line {line}: ignored statement {text.splitlines()[0][:60]!r}")
    missing = [n for n in _LIST_NAMES if n not in lists]
    if missing:
        raise MotionFormatError(
            f"{source_name} has no {', '.join(missing)} list: it is not a Choregraphe motion export",
            "export the timeline from Choregraphe (File > Export > Python) or give motion JSON",
        )
    form, order = _play_form(source)
    keys, times = lists["keys"], lists["times"]
    if order == "keys-times":  # angleInterpolation(names, angleLists, timeLists, isAbsolute)
        notes.append("simplified export: angleInterpolation(names, keys, times, True)")
    tl = Timeline.from_naoqi(lists["names"], times, keys, interpolation="bezier")
    if form == "simplified" and any(t.is_bezier for t in tl.tracks):
        form = "bezier"
    if not any(t.is_bezier for t in tl.tracks):
        form = "simplified"
    return ChoregrapheParse(tl, form, notes)


def _play_form(source: str) -> tuple[str, str]:
    """Which ALMotion call plays the lists; relative (isAbsolute False) motions are refused."""
    for m in _PLAY.finditer(source):
        args = [a.strip() for a in m.group(2).split(",")]
        if m.group(1) == "Bezier":
            return "bezier", "times-keys"
        if m.group(1) is None and len(args) >= 4:
            if args[3] not in ("True", "1", "true"):
                raise MotionFormatError(
                    "the script plays the keys as relative angles (isAbsolute False)",
                    "re-export with absolute angles; resinhr reads absolute keys only",
                )
            return "simplified", "keys-times"
    return "bezier", "times-keys"


def _exact(x: float) -> str:
    """Times and angles: the shortest text that reads back as the same float."""
    return repr(float(x) + 0.0)


def _fmt(x: float) -> str:
    """Handles are computed (thirds of intervals): ten significant digits read like an export and
    keep the curve equal to 1e-10 rad after a round trip."""
    return format(float(x) + 0.0, ".10g")


def dump_choregraphe(timeline: Timeline, form: str = "bezier", python: int = 3) -> str:
    """A script in Choregraphe's export layout (``bezier`` or ``simplified``) for Python 2 or 3.

    Times and angles are written exactly; handles to ten significant digits (the same curve to 1e-10).
    """
    if form not in ("bezier", "simplified"):
        raise MotionFormatError(f"unknown Choregraphe form {form!r}", "use 'bezier' or 'simplified'")
    names, times, keys = timeline.to_naoqi("bezier" if form == "bezier" else "plain")
    out = [
        f"# Choregraphe {'bezier' if form == 'bezier' else 'simplified'} export in Python.",
        "# Written by resinhr; NAO V6 (NAOqi 2.8).",
        "from naoqi import ALProxy",
        "names = list()",
        "times = list()",
        "keys = list()",
        "",
    ]
    for n, t, k in zip(names, times, keys, strict=True):
        out.append(f'names.append("{n}")')
        out.append("times.append([" + ", ".join(_exact(x) for x in t) + "])")
        if form == "bezier":
            parts = [
                f"[{_exact(a)}, [3, {_fmt(l1)}, {_fmt(l2)}], [3, {_fmt(r1)}, {_fmt(r2)}]]"
                for a, (_, l1, l2), (_, r1, r2) in k
            ]
        else:
            parts = [_exact(a) for a in k]
        out.append("keys.append([" + ", ".join(parts) + "])")
        out.append("")
    call = (
        "motion.angleInterpolationBezier(names, times, keys)"
        if form == "bezier"
        else "motion.angleInterpolation(names, keys, times, True)"
    )
    out += [
        "try:",
        "  # uncomment the following line and modify the IP if you use this script outside Choregraphe.",
        '  # motion = ALProxy("ALMotion", IP, 9559)',
        '  motion = ALProxy("ALMotion")',
        f"  {call}",
    ]
    out += (
        ["except BaseException, err:", "  print err"]
        if python == 2
        else ["except BaseException as err:", "  print(err)"]
    )
    return "\n".join(out) + "\n"
