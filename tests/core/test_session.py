import contextlib
import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nmm_hri.errors import SessionFormatError
from nmm_hri.session import json_schema, load_session, parse_session

ROOT = Path(__file__).resolve().parents[2]
GOOD = ROOT / "examples" / "pick_cup_pour_bowl_90.json"


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "nmm_hri.cli", *args],
                          capture_output=True, text=True, cwd=ROOT)


def test_replay_json_has_the_documented_keys() -> None:
    proc = run_cli("replay", str(GOOD), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert {"sequence", "intention", "program", "verdict", "reason"} <= set(out)
    assert out["verdict"] == "ok"
    assert out["program"][1] == {"skill": "pour", "target": "bowl_green", "angle_deg": 90.0,
                                 "hold_s": 2.0, "speed": 0.15}
    assert out["sequence"][1]["metric"] == {"angle_deg": 90.0}


def test_replay_exits_zero_for_clarify_and_rejected() -> None:
    for name in ("bad_ambiguous_cup", "bad_angle_out_of_range"):
        proc = run_cli("replay", str(ROOT / "examples" / "bad" / f"{name}.json"), "--json")
        assert proc.returncode == 0
        assert json.loads(proc.stdout)["verdict"] in ("clarify", "rejected")


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d["words"][0].pop("t_start"), "words[0].t_start"),
    (lambda d: d["scene"][1].update(position=[0.1, 0.2]), "scene[1].position"),
    (lambda d: d["rays"][0].update(direction=[0, 0, 0]), "rays[0].direction"),
    (lambda d: d.update(version=7), "version"),
    (lambda d: d["scene"][0].update(height=-1), "scene[0].height"),
    (lambda d: d.update(robot={"holding": "ghost"}), "robot.holding"),
    (lambda d: d["words"][2].update(confidence="high"), "words[2].confidence"),
    (lambda d: d.update(surprise=1), "surprise"),
])
def test_malformed_session_names_the_bad_field(tmp_path: Path, mutate, field: str) -> None:
    data = json.loads(GOOD.read_text())
    mutate(data)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(SessionFormatError, match=field.replace("[", r"\[").replace("]", r"\]")):
        load_session(bad)
    proc = run_cli("replay", str(bad), "--json")
    assert proc.returncode == 2 and field in proc.stderr and "Traceback" not in proc.stderr


def test_not_json_is_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "x.json"
    bad.write_text("{nope")
    proc = run_cli("replay", str(bad))
    assert proc.returncode == 2 and "not valid JSON" in proc.stderr


def test_committed_schema_matches_the_models() -> None:
    committed = json.loads((ROOT / "docs" / "session.schema.json").read_text())
    fresh = json.loads(json.dumps(json_schema()))
    assert committed == fresh, "run: nmm-hri schema > docs/session.schema.json"


def test_session_validates_against_the_json_schema() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(json.loads(GOOD.read_text()), json_schema())


def test_words_ending_before_they_start_are_rejected() -> None:
    data = json.loads(GOOD.read_text())
    data["words"][0]["t_end"] = 0.0
    data["words"][0]["t_start"] = 1.0
    with pytest.raises(SessionFormatError, match="words"):
        parse_session(data)


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d["words"][0].update(t_start=float("inf")), "words[0].t_start"),
    (lambda d: d["rays"][0].update(t=float("inf")), "rays[0].t"),
    (lambda d: d["scene"][0].update(position=[1e300, 0.0, 0.0]), "scene[0].position"),
    (lambda d: d["scene"][0].update(height=float("nan")), "scene[0].height"),
    (lambda d: d["words"][0].update(t_start="0.3"), "words[0].t_start"),
    (lambda d: d["words"][0].update(confidence=True), "words[0].confidence"),
    (lambda d: d["rays"][0].update(still="yes"), "rays[0].still"),
    (lambda d: d["scene"][0].update(id="cup\nred"), "scene[0].id"),
    (lambda d: d.update(taps=[{"t": 1.0, "object": "cup_red\x07"}]), "taps[0].object"),
])
def test_the_format_is_strict_as_documented(mutate, field: str) -> None:  # type: ignore[no-untyped-def]
    data = json.loads(GOOD.read_text())
    mutate(data)
    with pytest.raises(SessionFormatError) as info:
        parse_session(data)
    assert str(info.value).startswith(field), info.value
    # a NaN is not "should be less than 2": it says what a number must be
    assert "less than" not in str(info.value)


_json = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                max_size=4),
    max_leaves=12)


@settings(max_examples=150, deadline=None)
@given(path=st.lists(st.sampled_from(["scene", "words", "rays", "robot", "taps", 0, 1,
                                      "t", "t_start", "position", "id", "holding"]),
                     min_size=1, max_size=3),
       value=_json)
def test_no_input_gives_a_traceback(path: list, value: object) -> None:  # type: ignore[type-arg]
    data = json.loads(GOOD.read_text())
    node = data
    for key in path[:-1]:  # walk where the path exists, then put the value there
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            break
    try:
        node[path[-1]] = value
    except (IndexError, TypeError):
        return
    with contextlib.suppress(SessionFormatError):  # a clear error is fine; nothing else
        parse_session(data)


def test_replay_says_which_words_were_not_used(tmp_path: Path) -> None:
    data = json.loads(GOOD.read_text())
    last = data["words"][-1]
    data["words"].append({"text": "banana", "t_start": last["t_end"] + 0.05,
                          "t_end": last["t_end"] + 0.3})
    path = tmp_path / "extra.json"
    path.write_text(json.dumps(data))
    result = json.loads(run_cli("replay", str(path), "--json").stdout)
    proc = run_cli("replay", str(path))
    if result["ignored_words"]:
        assert "unused:" in proc.stderr and "banana" in proc.stderr, proc.stderr
    else:  # the word was read (asked about), so it is in what fusion said
        assert "banana" in result["reason"] or "banana" in proc.stdout
    proc = run_cli("replay", str(GOOD))
    assert "unused:" not in proc.stderr


def test_replay_warns_about_every_tap_that_no_pronoun_took(tmp_path: Path) -> None:
    """Taps are matched to the pronouns in order ("this", then "that"): a third tap is
    unused, and replay says so on standard error, as it does for unused words."""
    data = json.loads(GOOD.read_text())
    data["taps"] = [{"t": 0.7, "object": "cup_red"}, {"t": 3.3, "object": "bowl_green"},
                    {"t": 4.0, "object": "plate"}]
    path = tmp_path / "taps.json"
    path.write_text(json.dumps(data))
    result = json.loads(run_cli("replay", str(path), "--json").stdout)
    assert result["verdict"] == "ok"
    assert result["ignored_taps"] == [{"t": 4.0, "object": "plate"}]
    proc = run_cli("replay", str(path))
    assert proc.returncode == 0, proc.stderr
    assert "unused:   the tap on plate at t=4.00 s" in proc.stderr, proc.stderr
    assert "cup_red" not in proc.stderr and "bowl_green" not in proc.stderr
    assert json.loads(run_cli("replay", str(GOOD), "--json").stdout)["ignored_taps"] == []


def test_a_tap_without_a_pronoun_is_unused() -> None:
    from nmm_hri.pipeline import interpret

    session = parse_session(json.loads((ROOT / "examples" / "home.json").read_text()))
    outcome = interpret(session.words, session.rays, session.scene, taps=[(0.2, "cup_red")])
    assert outcome.verdict.value == "ok"
    assert outcome.ignored_taps == ((0.2, "cup_red"),)
