"""The page as an elderly person or a carer uses it, in headless Chromium (issue 19).

- one source of truth: the page renders only the server's present state (msg.view); a
  page opened later shows the same; nothing of an earlier command stays on screen;
- plain words: no object id, no sub-command notation, no seconds-since-start in the simple
  view; the technical view one click away;
- one screen at 1280x800 and 390x844: camera view, what was understood, the question, the
  progress and STOP together without scrolling; text >= 18 px; every object's tap area and
  list button >= 48x48 CSS px; no overlapping labels; a tap between two objects asks which;
- axe-core (npm, `make test` installs it into .cache/npm) on every state: no serious or
  critical violation.

One server for the module; the tests run in file order and share its world (the first
moves the red cup onto the plate, the second the blue cup into the yellow bowl, the last
stops the arm mid-motion). Nothing here is timed.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from .conftest import PageWatch, Served, launch, open_page

ROOT = Path(__file__).resolve().parents[2]
AXE = Path(os.environ.get("NMM_HRI_AXE",
                          ROOT / ".cache" / "npm" / "node_modules" / "axe-core" / "axe.min.js"))
DESKTOP = {"width": 1280, "height": 800}
PHONE = {"width": 390, "height": 844}
MIN_TARGET_PX = 48
MIN_TEXT_PX = 18

# what the simple view must never show
NOTATION = [
    (re.compile(r"\b[a-z]+_[a-z0-9_]+\b"), "an object id or a code name"),
    (re.compile(r"\bC\d+\b|\u03c9|\bomega\b", re.IGNORECASE), "sub-command notation"),
    (re.compile(r"\bt\s*=\s*\d|\d+(\.\d+)?\s*s\b|@\s*\d|\d+\.\d+"),
     "seconds since the start"),
    (re.compile(r"\[\w+\]"), "a skill name in brackets"),
]

# the simple view's visible texts (innerText skips hidden elements), one per element
SIMPLE_TEXTS = """(() => {
  const out = [];
  const walk = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  const tech = document.getElementById('tech');
  while (walk.nextNode()) {
    const n = walk.currentNode, e = n.parentElement, t = n.textContent.trim();
    if (!t || !e || tech.contains(e) || e.closest('script, style, .sr')) continue;
    const r = e.getBoundingClientRect(), cs = getComputedStyle(e);
    if (r.width === 0 || r.height === 0 || cs.visibility === 'hidden') continue;
    out.push({text: t, px: parseFloat(cs.fontSize), id: e.id || e.className || e.tagName});
  }
  return out;
})()"""


def simple_texts(page: Any) -> list[dict[str, Any]]:
    return list(page.evaluate(SIMPLE_TEXTS))


def assert_plain(page: Any, where: str) -> None:
    """No object id, no sub-command notation, no seconds-since-start, base text >= 18 px."""
    ids = [o["id"] for o in page.evaluate("nmm.info.objects")]
    texts = simple_texts(page)
    assert texts, "nothing is shown"
    for item in texts:
        text = item["text"]
        for pattern, what in NOTATION:
            assert not pattern.search(text), f"{where}: {what} in {text!r} ({item['id']})"
        for oid in ids:
            if not oid.isalpha():
                assert oid not in text, f"{where}: the id {oid} in {text!r}"
        assert item["px"] >= MIN_TEXT_PX, f"{where}: {item['px']} px text {text!r}"


def wait_phase(ui: PageWatch, *phases: str, timeout_s: float = 60.0) -> str:
    ui.page.wait_for_function(
        f"nmm.view && {json.dumps(list(phases))}.indexOf(nmm.phase) >= 0",
        timeout=timeout_s * 1000)
    return str(ui.page.evaluate("nmm.phase"))


def tap(page: Any, object_id: str) -> None:
    """A click in the middle of the object's outline on the camera view."""
    box = page.evaluate(f"nmm.tapAreas().find(a => a.id === {json.dumps(object_id)}).box")
    page.mouse.click((box["left"] + box["right"]) / 2, (box["top"] + box["bottom"]) / 2)


def shown(page: Any) -> dict[str, Any]:
    """What the simple view shows now, element by element (for comparing two pages)."""
    return dict(page.evaluate("""(() => {
      const ids = ['statebadge', 'status', 'heard', 'program', 'question', 'candidates',
                   'progress', 'outcome', 'confirmrow'];
      const o = {};
      ids.forEach((id) => { const e = document.getElementById(id);
        o[id] = e.offsetParent === null ? null : e.innerText.trim(); });
      return o; })()"""))


def same_moment(a: Any, b: Any) -> None:
    """Wait until two pages have rendered the same state (the same phase and step)."""
    key = "JSON.stringify([nmm.view && nmm.view.phase, nmm.view && nmm.view.step])"
    for _ in range(100):
        if a.evaluate(key) == b.evaluate(key):
            return
        a.wait_for_timeout(50)
    raise AssertionError(f"the pages differ: {a.evaluate(key)} vs {b.evaluate(key)}")


@pytest.fixture(scope="module")
def context(playwright: Any) -> Iterator[Any]:
    with launch(playwright, None) as ctx:
        yield ctx


@pytest.fixture()
def page(served: Served, context: Any, screenshots: Path) -> Iterator[PageWatch]:
    watch = open_page(context, served, screenshots)
    watch.page.wait_for_function("nmm.view !== null", timeout=10000)
    yield watch
    watch.page.close()


def axe_check(page: Any, where: str) -> list[str]:
    """axe-core's serious and critical violations on the page now (WCAG 2.0-2.2 A/AA)."""
    if not page.evaluate("typeof window.axe !== 'undefined'"):
        page.add_script_tag(content=AXE.read_text())
    result = page.evaluate("""axe.run(document, {runOnly: {type: 'tag', values:
        ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa', 'wcag22aa', 'best-practice']}})
        .then(r => r.violations.filter(v => v.impact === 'serious' || v.impact === 'critical')
        .map(v => v.id + ' (' + v.impact + '): ' + v.nodes.slice(0, 3).map(
            n => n.target.join(' ')).join(', ')))""")
    return [f"{where}: {v}" for v in result]


def require_axe() -> None:
    if not AXE.exists():
        pytest.skip(f"axe-core is not installed at {AXE}: `make test` installs it "
                    "(npm install --prefix .cache/npm axe-core)")


def one_screen(page: Any, where: str) -> None:
    """Camera view, what was understood, the question, the progress and STOP on screen
    together, nothing wider than the screen; every object's tap area, list button and
    question button at least 48x48 CSS px; object labels that never overlap."""
    size = page.viewport_size
    page.evaluate("window.scrollTo(0, 0)")
    geo = page.evaluate("""(() => {
      const r = (id) => { const e = document.getElementById(id);
        if (!e || e.offsetParent === null) return null;
        const b = e.getBoundingClientRect();
        return {left: b.left, top: b.top, right: b.right, bottom: b.bottom,
                width: b.width, height: b.height}; };
      const boxes = (sel) => Array.from(document.querySelectorAll(sel))
        .filter((e) => e.offsetParent !== null).map((e) => { const b = e.getBoundingClientRect();
          return {left: b.left, top: b.top, right: b.right, bottom: b.bottom,
                  width: b.width, height: b.height, text: e.innerText}; });
      return {scrollWidth: document.documentElement.scrollWidth,
              parts: {stop: r('stop'), camera: r('camera'), status: r('nowpanel'),
                      understood: r('understoodpanel'), question: r('questionpanel'),
                      progress: r('progresspanel'), confirm: r('confirmrow')},
              list: boxes('#objects button'), choices: boxes('#candidates button'),
              buttons: boxes('#confirmrow button'),
              areas: nmm.tapAreas().map((a) => a.area)};
    })()""")
    assert geo["scrollWidth"] <= size["width"] + 1, f"{where}: {geo['scrollWidth']} px wide"
    for name, box in geo["parts"].items():
        if box is None:
            assert name not in ("stop", "camera", "status"), f"{where}: no {name}"
            continue
        assert box["top"] >= 0 and box["bottom"] <= size["height"] + 0.5, \
            f"{where}: the {name} is off screen ({box['top']:.0f}-{box['bottom']:.0f} px)"
        assert box["right"] <= size["width"] + 0.5, f"{where}: the {name} sticks out"
    assert geo["parts"]["camera"]["width"] >= 0.45 * min(size["width"], 800) - 60, \
        f"{where}: the camera view is {geo['parts']['camera']['width']:.0f} px wide"
    assert len(geo["areas"]) >= 5, f"{where}: objects missing from the camera view"
    for area in geo["areas"]:
        assert area["width"] >= MIN_TARGET_PX and area["height"] >= MIN_TARGET_PX, area
    for group in ("list", "choices", "buttons"):
        for b in geo[group]:
            assert b["width"] >= MIN_TARGET_PX and b["height"] >= MIN_TARGET_PX, \
                f"{where}: {b['text']!r} is {b['width']:.0f}x{b['height']:.0f} px"
    labels = geo["list"]
    for i, a in enumerate(labels):  # the object labels (swatch + name) never overlap
        for b in labels[i + 1:]:
            overlap = min(a["right"], b["right"]) - max(a["left"], b["left"]) > 0.5 and \
                min(a["bottom"], b["bottom"]) - max(a["top"], b["top"]) > 0.5
            assert not overlap, f"{where}: {a['text']!r} overlaps {b['text']!r}"


def every_check(ui: PageWatch, where: str, axe: list[str]) -> None:
    ui.page.wait_for_timeout(250)  # a camera frame drawn with this state
    one_screen(ui.page, where)
    assert_plain(ui.page, where)
    axe.extend(axe_check(ui.page, where))


def test_the_page_renders_the_present_state_and_a_later_page_shows_the_same(
        page: PageWatch, context: Any, served: Served, screenshots: Path) -> None:
    ui = page
    p = ui.page
    p.set_viewport_size(DESKTOP)
    wait_phase(ui, "idle", "stopped", "done")
    p.fill("#text", "pick the cup")
    p.press("#text", "Enter")
    assert wait_phase(ui, "question") == "question"
    assert "which cup" in p.inner_text("#question").lower()
    assert p.locator("#candidates button.cand").count() == 2
    p.click("#candidates button.cancel")
    wait_phase(ui, "idle")
    # nothing of the cancelled command stays on screen
    now = shown(p)
    assert now["question"] is None and now["candidates"] is None, now
    assert now["heard"] is None and now["program"] is None and now["progress"] is None, now
    assert "Cancelled" in now["status"]
    tap(p, "cup_red")
    wait_phase(ui, "listening")
    tap(p, "plate")
    p.wait_for_function("nmm.view.selected.length === 2")
    p.fill("#text", "pick this and put it there")
    p.press("#text", "Enter")
    wait_phase(ui, "confirm")
    assert "I will pick up the red cup and put it on the white plate." in p.inner_text("#program")
    late = open_page(context, served, screenshots)  # a page opened now shows the present
    late.page.wait_for_function("nmm.phase === 'confirm'", timeout=10000)
    same_moment(late.page, p)
    assert shown(late.page) == shown(p)
    late.page.close()
    p.click("#confirm")
    p.wait_for_function("nmm.phase === 'moving' && nmm.view.step === 2", timeout=90000)
    assert "Step 2 of 2" in p.inner_text("#status")
    late = open_page(context, served, screenshots)  # opened mid-motion
    same_moment(late.page, p)
    assert shown(late.page) == shown(p)
    assert late.page.is_visible("#progresspanel") and not late.page.is_visible("#questionpanel")
    late.page.close()
    wait_phase(ui, "done", timeout_s=120)
    assert p.locator("#progress li.done").count() == 2
    assert p.inner_text("#outcome").startswith("Done")
    assert ui.errors == []


def test_plain_words_in_the_simple_view_and_the_technical_view_one_click_away(
        page: PageWatch) -> None:
    ui = page
    p = ui.page
    p.set_viewport_size(DESKTOP)
    p.click("#techtoggle")  # the simulated person's examples are in the technical view
    p.select_option("#example", "pick_cup")
    p.click("#act")
    p.wait_for_function("nmm.phase === 'listening' && nmm.view.heard !== ''", timeout=30000)
    p.click("#techtoggle")
    assert_plain(p, "while the person speaks")
    wait_phase(ui, "confirm", "question", "refused", timeout_s=60)
    assert_plain(p, nmm_phase := str(p.evaluate("nmm.phase")))
    assert p.inner_text("#program") == "I will pick up the red cup." or nmm_phase != "confirm"
    p.click("#techtoggle")  # one click: the researchers' notation, ids and times
    assert p.get_attribute("#techtoggle", "aria-expanded") == "true"
    tech = p.inner_text("#tech")
    assert "C1: pick cup_red" in tech and "omega" in tech and "@" in tech, tech
    assert p.is_visible("#view3d")
    p.click("#techtoggle")
    assert not p.is_visible("#tech")
    p.click("#cancel")
    wait_phase(ui, "idle")
    assert_plain(p, "cancelled")
    assert ui.errors == []


@pytest.mark.parametrize("size", ["desktop", "phone"])
def test_one_screen_big_targets_and_no_serious_axe_violation_in_any_state(
        page: PageWatch, size: str) -> None:
    require_axe()
    ui = page
    p = ui.page
    p.set_viewport_size(DESKTOP if size == "desktop" else PHONE)
    p.wait_for_timeout(300)
    wait_phase(ui, "idle", "done", "stopped")
    axe: list[str] = []
    every_check(ui, f"{size} idle", axe)
    p.fill("#text", "pick the cup")
    p.press("#text", "Enter")
    wait_phase(ui, "question")
    every_check(ui, f"{size} question", axe)
    # a tap between two close objects asks which, with two big buttons
    point = p.evaluate("""(() => {
      const r = document.getElementById('camera').getBoundingClientRect();
      // whole pixels: a mouse event's clientX and clientY are
      for (let y = Math.ceil(r.top) + 2; y < r.bottom; y += 2)
        for (let x = Math.ceil(r.left) + 2; x < r.right; x += 2)
          if (nmm.hitTest(x, y).kind === 'ask') return [x, y];
      return null; })()""")
    assert point is not None, "no place on the view is between two objects' tap areas"
    p.mouse.click(point[0], point[1])
    p.wait_for_selector("#between", state="visible", timeout=5000)
    choices = p.locator("#betweenbtns button")
    assert choices.count() == 3  # two objects and "Neither"
    for i in range(2):
        b = choices.nth(i).bounding_box()
        assert b["width"] >= MIN_TARGET_PX and b["height"] >= MIN_TARGET_PX, b
    axe.extend(axe_check(p, f"{size} tap between two objects"))
    assert_plain(p, f"{size} tap between two objects")
    choices.nth(2).click()
    assert not p.is_visible("#between")
    p.click("#candidates button.cancel")
    wait_phase(ui, "idle")
    # the first test put the red cup on the plate; each size moves a cup of its own
    cup, target = ("cup_red", "bowl_green") if size == "desktop" else ("cup_blue",
                                                                       "bowl_yellow")
    p.click(f"#objects button[data-id={json.dumps(cup)}]")  # the list beside the view
    wait_phase(ui, "listening")
    every_check(ui, f"{size} listening", axe)
    tap(p, target)
    p.wait_for_function("nmm.view.selected.length === 2")
    p.fill("#text", "pick this and put it there")
    p.press("#text", "Enter")
    wait_phase(ui, "confirm")
    every_check(ui, f"{size} confirm", axe)
    p.click("#confirm")
    p.wait_for_function("nmm.phase === 'moving' && nmm.view.step >= 1", timeout=60000)
    every_check(ui, f"{size} moving", axe)
    wait_phase(ui, "done", timeout_s=120)
    every_check(ui, f"{size} done", axe)
    assert axe == [], "\n".join(axe)
    assert ui.errors == []


def test_questions_are_read_aloud_by_default_and_the_switch_turns_it_off(
        page: PageWatch) -> None:
    ui = page
    p = ui.page
    assert p.is_checked("#speak")  # on by default
    p.fill("#text", "pick the cup")
    p.press("#text", "Enter")
    wait_phase(ui, "question")
    p.wait_for_function("nmm.synth.length > 0", timeout=5000)
    said = p.evaluate("nmm.synth.slice(-1)[0]")
    assert said["text"] == p.inner_text("#question") and said["engine"] == "speechSynthesis"
    assert said["error"] is None, said  # the browser's speech synthesis took it
    tap(p, "cup_blue")
    wait_phase(ui, "confirm")
    p.wait_for_function("nmm.synth.length > 1", timeout=5000)
    assert p.evaluate("nmm.synth.slice(-1)[0].text") == \
        "I will pick up the blue cup. Shall I go ahead?"
    p.click("#cancel")
    wait_phase(ui, "idle")
    p.uncheck("#speak")
    n = p.evaluate("nmm.synth.length")
    p.fill("#text", "pick the bowl")
    p.press("#text", "Enter")
    wait_phase(ui, "question")
    p.wait_for_timeout(500)
    assert p.evaluate("nmm.synth.length") == n  # switched off: nothing said
    p.click("#candidates button.cancel")
    wait_phase(ui, "idle")
    assert ui.errors == []


def test_carer_settings_are_saved_for_each_person(page: PageWatch, context: Any,
                                                  served: Served, screenshots: Path) -> None:
    ui = page
    p = ui.page
    p.set_viewport_size(PHONE)
    p.click("#settingsbtn")
    assert p.is_visible("#settings")
    if AXE.exists():
        assert axe_check(p, "phone settings") == []
    p.fill("#setuser", "Mary")
    p.uncheck("#setspeak")
    p.select_option("#setrate", "0.8")
    p.select_option("#settext", "125")
    p.select_option("#setconfirm", "risky")
    p.select_option("#setarm", "left")
    p.click("#setsave")
    assert "Saved for Mary" in p.inner_text("#setstatus")
    p.wait_for_function("nmm.info.confirm_mode === 'risky'", timeout=10000)  # the robot's
    assert served.get("/api/info")["info"]["confirm_mode"] == "risky"
    p.wait_for_function("nmm.info.pointing_arm === 'left'", timeout=10000)
    root_px = "parseFloat(getComputedStyle(document.documentElement).fontSize)"
    assert p.evaluate(root_px) == 20 and not p.is_checked("#speak")
    later = open_page(context, served, screenshots)  # the same device, later
    lp = later.page
    assert lp.evaluate(root_px) == 20 and not lp.is_checked("#speak")
    assert lp.evaluate("nmm.settings.rate") == 0.8
    lp.click("#settingsbtn")
    assert lp.input_value("#setuser") == "Mary"
    lp.fill("#setuser", "Tom")  # another person starts from the defaults
    lp.dispatch_event("#setuser", "change")
    assert lp.is_checked("#setspeak") and lp.input_value("#settext") == "112.5"
    lp.click("#setsave")
    assert lp.evaluate(root_px) == 18 and lp.is_checked("#speak")
    lp.fill("#setuser", "Mary")  # and Mary's are still hers
    lp.dispatch_event("#setuser", "change")
    assert not lp.is_checked("#setspeak") and lp.input_value("#setrate") == "0.8"
    assert lp.input_value("#setconfirm") == "risky"
    assert lp.input_value("#setarm") == "left"
    lp.evaluate("localStorage.clear()")
    lp.evaluate("nmm.send({type: 'confirm_mode', mode: 'always'})")  # as the others expect
    lp.wait_for_function("nmm.info.confirm_mode === 'always'", timeout=10000)
    lp.evaluate("nmm.send({type: 'pointing_arm', arm: 'right'})")
    lp.wait_for_function("nmm.info.pointing_arm === 'right'", timeout=10000)
    later.page.close()
    assert ui.errors == [] and later.errors == []


def test_stop_mid_motion_shows_stopped_everywhere_and_the_next_command_starts_clean(
        page: PageWatch, context: Any, served: Served, screenshots: Path) -> None:
    ui = page
    p = ui.page
    p.set_viewport_size(PHONE)
    wait_phase(ui, "idle", "done", "stopped")
    tap(p, "bottle")
    wait_phase(ui, "listening")
    p.fill("#text", "pick this")
    p.press("#text", "Enter")
    wait_phase(ui, "confirm")
    p.click("#confirm")
    p.wait_for_function("nmm.phase === 'moving' && nmm.header.arm_speed > 0.2",
                        timeout=60000)
    p.click("#stop")
    wait_phase(ui, "stopped", timeout_s=30)
    assert "Stopped" in p.inner_text("#status") and "Stopped" in p.inner_text("#outcome")
    if AXE.exists():
        assert axe_check(p, "stopped") == []
    one_screen(p, "phone stopped")
    assert_plain(p, "stopped")
    late = open_page(context, served, screenshots)
    late.page.set_viewport_size(PHONE)
    late.page.wait_for_function("nmm.phase === 'stopped'", timeout=10000)
    same_moment(late.page, p)
    assert shown(late.page) == shown(p)
    late.page.close()
    p.fill("#text", "pick the cup")
    p.press("#text", "Enter")
    wait_phase(ui, "question")
    now = shown(p)
    assert now["progress"] is None and now["outcome"] is None, now  # nothing of the last one
    assert "pick this" not in (now["heard"] or "")
    p.click("#candidates button.cancel")
    wait_phase(ui, "idle")
    assert ui.errors == []


def test_a_spoken_stop_halts_the_arm_mid_motion_with_no_button_held(
        page_hearing: Any, served: Served) -> None:
    """"Listen for stop" on, mid-motion: Chromium's fake microphone says "stop" (Piper's
    voice) and the keyword spotter halts the arm; the level meter moved."""
    spotter = served.get("/api/info")["stop_words"]
    if not spotter["available"]:
        pytest.skip(f"no stop-word spotter: {spotter['reason']}")
    ui, _ = page_hearing("stop")
    p = ui.page
    assert p.is_visible("#always") and not p.is_checked("#always")
    wait_phase(ui, "idle", "done", "stopped")
    tap(p, "cup_red")
    wait_phase(ui, "listening")
    tap(p, "plate")
    p.wait_for_function("nmm.view.selected.length === 2")
    p.fill("#text", "pick this and put it there")
    p.press("#text", "Enter")
    wait_phase(ui, "confirm")
    heard = len(spotter["heard"])
    p.click("#confirm")
    p.wait_for_function("nmm.phase === 'moving' && nmm.header.arm_speed > 0.2",
                        timeout=60000)
    p.check("#always")  # the microphone opens; its file says "stop" after a second
    wait_phase(ui, "stopped", timeout_s=30)
    assert served.get("/api/info")["stop_words"]["heard"][heard:] == ["stop"]
    assert "Stopped" in p.inner_text("#outcome")
    assert p.evaluate("nmm.levelMax") > 0.02, "the level meter never moved"
    p.uncheck("#always")
    assert ui.errors == []
