"""The participant's pages: consent, participant id, one clip with three scales, thank-you.

Plain server-rendered HTML with inline CSS and a few lines of inline JS (nothing from a CDN: the
study runs offline). The forms work without JS; the script only keeps "Next" disabled until all
three scales are answered. Nothing here knows a clip's configuration.
"""

from __future__ import annotations

from html import escape

from resinhr.evaluation.study.design import ANCHORS, CRITERIA, SCALE_MAX, SCALE_MIN

CSS = """
*{box-sizing:border-box}
body{margin:0;font:16px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:#1d232b;background:#f3f5f8}
header{background:#1f3b57;color:#fff;padding:.7rem 1.2rem;display:flex;gap:1rem;align-items:center;flex-wrap:wrap}
header h1{font-size:1.05rem;margin:0;font-weight:600;flex:1}
header .who{font-size:.9rem;opacity:.85}
main{max-width:860px;margin:1.2rem auto;padding:0 1rem}
.card{background:#fff;border-radius:10px;box-shadow:0 1px 3px rgba(0,0,0,.12);padding:1.2rem 1.4rem;margin-bottom:1rem}
.progress{display:flex;align-items:center;gap:.8rem;margin-bottom:.8rem;font-weight:600}
.bar{flex:1;height:8px;background:#dde3ea;border-radius:4px;overflow:hidden}
.bar span{display:block;height:100%;background:#2f7dd1}
.clip{width:100%;aspect-ratio:16/10;border:1px solid #cfd6de;border-radius:8px;background:#fff;display:block}
fieldset{border:0;margin:0 0 1rem;padding:0}
legend{font-weight:600;padding:0;margin-bottom:.15rem}
.q{margin:0 0 .45rem;color:#4a5563;font-size:.95rem}
.scale{display:grid;grid-template-columns:repeat(7,1fr);gap:.35rem}
.scale label{display:flex;flex-direction:column;align-items:center;padding:.35rem .2rem;border:1px solid #cfd6de;
  border-radius:8px;cursor:pointer;background:#fafbfc;min-height:4.2rem}
.scale label:hover{border-color:#2f7dd1}
.scale input{margin:0 0 .15rem}
.scale .n{font-weight:600}
.scale .a{font-size:.72rem;color:#59636e;text-align:center;line-height:1.15}
.scale label:has(input:checked){background:#e3effb;border-color:#2f7dd1}
button{font:inherit;font-weight:600;padding:.6rem 1.4rem;border-radius:8px;border:0;background:#2f7dd1;color:#fff;cursor:pointer}
button:disabled{background:#a9b6c4;cursor:not-allowed}
.row{display:flex;align-items:center;gap:1rem;flex-wrap:wrap}
.hint{color:#59636e;font-size:.9rem;margin:0}
.error{background:#fdecea;color:#8a1c13;border:1px solid #f3b8b1;border-radius:8px;padding:.6rem .9rem;margin-bottom:1rem}
.notice{background:#eef7e9;color:#22501a;border:1px solid #bfe0b0;border-radius:8px;padding:.6rem .9rem;margin-bottom:1rem}
input[type=text]{font:inherit;padding:.45rem .6rem;border:1px solid #b7c1cc;border-radius:6px;width:16rem}
.consent{font-size:1.02rem}
"""

RATE_JS = """
(function(){
  var f=document.getElementById('rate'),b=document.getElementById('next'),h=document.getElementById('need');
  var keys=%s;
  function update(){
    var ok=keys.every(function(k){return f.querySelector('input[name="'+k+'"]:checked')!==null;});
    b.disabled=!ok; h.hidden=ok;
  }
  f.addEventListener('change',update);
  f.addEventListener('submit',function(){setTimeout(function(){b.disabled=true;},0);});
  update();
})();
"""


def page(title: str, body: str, *, who: str | None = None, script: str = "") -> str:
    who_html = f'<span class="who">participant {escape(who)}</span>' if who else ""
    js = f"<script>{script}</script>" if script else ""
    return (
        '<!doctype html><html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width,initial-scale=1">'
        f"<title>{escape(title)}</title><style>{CSS}</style></head>"
        f"<body><header><h1>{escape(title)}</h1>{who_html}</header><main>{body}</main>{js}</body></html>"
    )


def _error(message: str | None) -> str:
    return f'<div class="error" role="alert">{escape(message)}</div>' if message else ""


def consent_page(title: str, consent: str, clips: int, error: str | None = None) -> str:
    body = f"""{_error(error)}<div class="card">
<p>You will see and hear {clips} short clips of a robot speaking. After each clip you rate its movements
on three scales from {SCALE_MIN} to {SCALE_MAX}.</p>
<form method="post" action="/consent">
<p class="consent"><label><input type="checkbox" name="agree" value="yes" required> {escape(consent)}</label></p>
<button type="submit">Continue</button>
</form></div>"""
    return page(title, body)


def id_page(title: str, error: str | None = None, value: str = "") -> str:
    body = f"""{_error(error)}<div class="card">
<form method="post" action="/participants">
<input type="hidden" name="consent" value="yes">
<p><label for="pid"><b>Participant id</b></label></p>
<p class="row"><input type="text" id="pid" name="participant_id" value="{escape(value)}" maxlength="40"
 autocomplete="off" pattern="[A-Za-z0-9][A-Za-z0-9_-]*"> <button type="submit">Start</button></p>
<p class="hint">Enter the id you were given, or the id of an earlier session to continue where you left off.
Leave it empty to be given a new id.</p>
</form></div>"""
    return page(title, body)


def _scale(key: str, name: str, question: str, chosen: int | None) -> str:
    cells = []
    for v in range(SCALE_MIN, SCALE_MAX + 1):
        checked = " checked" if chosen == v else ""
        anchor = f'<span class="a">{escape(ANCHORS[v])}</span>' if v in ANCHORS else ""
        cells.append(
            f'<label><input type="radio" name="{key}" value="{v}"{checked} aria-label="{name}: {v}'
            f'{" (" + escape(ANCHORS[v]) + ")" if v in ANCHORS else ""}"><span class="n">{v}</span>{anchor}</label>'
        )
    return (
        f'<fieldset id="scale-{key}"><legend>{escape(name)} ({key.upper()})</legend>'
        f'<p class="q">{escape(question)}</p><div class="scale">{"".join(cells)}</div></fieldset>'
    )


def rate_page(
    title: str,
    participant_id: str,
    position: int,
    total: int,
    clip_url: str,
    clip_id: str,
    *,
    error: str | None = None,
    notice: str | None = None,
    chosen: dict[str, int] | None = None,
) -> str:
    chosen = chosen or {}
    pct = 100.0 * (position - 1) / total
    scales = "".join(_scale(c.key, c.name, c.question, chosen.get(c.key)) for c in CRITERIA)
    note = f'<div class="notice">{escape(notice)}</div>' if notice else ""
    last = position == total
    body = f"""{note}{_error(error)}<div class="card">
<div class="progress"><span id="progress">Clip {position} of {total}</span>
<div class="bar" aria-hidden="true"><span style="width:{pct:.1f}%"></span></div></div>
<iframe class="clip" src="{escape(clip_url)}" title="Clip {position}"></iframe>
<p class="hint">Watch and listen to the robot (you may replay the clip), then rate its movements.</p>
</div>
<form class="card" id="rate" method="post" action="/p/{escape(participant_id)}">
<input type="hidden" name="position" value="{position}">
<input type="hidden" name="clip_id" value="{escape(clip_id)}">
{scales}
<div class="row"><button type="submit" id="next">{"Finish" if last else "Next clip"}</button>
<p class="hint" id="need">Answer all three questions to continue.</p></div>
</form>"""
    keys = "[" + ",".join(f'"{c.key}"' for c in CRITERIA) + "]"
    return page(title, body, who=participant_id, script=RATE_JS % keys)


def thanks_page(title: str, participant_id: str, total: int) -> str:
    body = f"""<div class="card"><h2>Thank you!</h2>
<p>You rated all {total} clips. Your answers are saved; you can close this page.</p></div>"""
    return page(title, body, who=participant_id)


def error_page(title: str, message: str, hint: str | None = None) -> str:
    extra = f"<p>{escape(hint)}</p>" if hint else ""
    body = f"""{_error(message)}<div class="card">{extra}<p><a href="/">Back to the start</a></p></div>"""
    return page(title, body)
