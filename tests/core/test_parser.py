"""The walk-script parser and formatter: the seed, every construct, locations, round trip.

Error cases live in test_parser_errors.py, fuzzing in test_fuzz.py.
"""
import math

import pytest
from hypothesis import assume, given, settings, strategies as st

from walkscript_addon.core.lang.script import (Anchor, BeatSteps, Loc, Quantity, Script, Timing, Turn, Wait, Walk, WalkStyle, format_script, parse)
from walkscript_addon.core.lang import style as style_mod

SEED = "walk from(-5,0,0) to(5,0,0) during10.0 rightfirst\nturn.to(0,0,1)\n"
SEED_SCRIPT = Script((Walk(to=(5.0, 0.0, 0.0), start=(-5.0, 0.0, 0.0),
                           timing=Timing(during=10.0), first_foot="right",
                           end_facing=(0.0, 0.0, 1.0)),))


def one(text):
    """The single command of ``text``."""
    script = parse(text)
    assert len(script.commands) == 1, script
    return script.commands[0]


# -- the seed --------------------------------------------------------------------------

def test_seed_parses_exactly():
    assert parse(SEED) == SEED_SCRIPT


def test_seed_values_are_floats():
    walk = parse(SEED).commands[0]
    assert all(type(c) is float for c in walk.to + walk.start + walk.end_facing)
    assert type(walk.timing.during) is float


@pytest.mark.parametrize("text", [
    SEED.replace("during10.0", "during 10.0"),
    SEED.upper(),
    "WALK From(-5,0,0) TO(5,0,0) During10.0 RightFirst\nTurn.To(0,0,1)\n",
    "walk from (-5, 0, 0) to (5, 0, 0) during 10.0 rightfirst\nturn . to ( 0 , 0 , 1 )",
    "\twalk  from(-5.0,0.,0)to(5,0,0)during10rightfirst   \r\n  turn.to(0,0,1)  \r\n",
    "walk from(-5,0,0) to(5,0,0) during10.0 rightfirst # the seed\nturn.to(0,0,1) # face us\n",
    "walk from(-5,+0,0) to(5e0,0,0) during 1e1 rightfirst\nturn.to(0,-0,1)",
    "walk from(-5,0,0) to(5,0,0) rightfirst during10.0\nturn.to(0,0,1)\n",
])
def test_seed_variants_parse_to_the_seed(text):
    assert parse(text) == SEED_SCRIPT


def test_seed_locations():
    walk = parse(SEED).commands[0]
    assert walk.loc == Loc(1, 1)
    assert walk.loc_from == Loc(1, 6)
    assert walk.loc_to == Loc(1, 19)
    assert walk.timing.loc_during == Loc(1, 29)
    assert walk.loc_facing == Loc(2, 1)


def test_comments_and_blank_lines():
    text = "# a stroll\n\n   # indented comment\nwalk to(1,0,0) during 2 # go\n\n\nwait 1\n#end"
    script = parse(text)
    assert script == Script((Walk(to=(1.0, 0.0, 0.0), timing=Timing(during=2.0)),
                             Wait(Timing(during=2.0 - 1.0))))
    assert [c.loc.line for c in script.commands] == [4, 7]


def test_empty_and_comment_only_scripts():
    assert parse("") == Script(())
    assert parse("\n\n# nothing\n   \n") == Script(())


def test_hash_inside_a_name_is_not_a_comment():
    walk = one('walk to(1,0,0) at marker("#1") # cue')
    assert walk.timing.at == Anchor("marker", "#1")


# -- numbers ---------------------------------------------------------------------------

@pytest.mark.parametrize("text,value", [
    ("3", 3.0), ("3.", 3.0), (".5", 0.5), ("0.25", 0.25), ("+2", 2.0), ("1e1", 10.0),
    ("1E+1", 10.0), ("2.5e-1", 0.25), (".5e1", 5.0), ("007", 7.0), ("5.e0", 5.0),
])
def test_number_forms(text, value):
    assert one(f"wait {text}").timing.during == value


def test_negative_and_signed_coordinates():
    walk = one("walk from(-5,0,-2.5) to(+5,-0,.5)")
    assert walk.start == (-5.0, 0.0, -2.5) and walk.to == (5.0, 0.0, 0.5)


def test_negative_zero_time_is_zero():
    t = one("walk to(1,0,0) at -0").timing.at
    assert t == 0.0 and math.copysign(1.0, t) == 1.0


def test_limits_inclusive():
    walk = one("walk from(-10000,0,10000) to(1e4,0,-1e4) during 1e-9 at 1e7")
    assert walk.start == (-10000.0, 0.0, 10000.0)
    assert walk.timing.during == 1e-9 and walk.timing.at == 1e7
    assert one('wait 1e7 at marker("m") - 1e7').timing.at.offset == -1e7


# -- walk --------------------------------------------------------------------------------

def test_walk_without_from_or_timing():
    assert one("walk to(1,0,2)") == Walk(to=(1.0, 0.0, 2.0))


@pytest.mark.parametrize("word,foot", [("leftfirst", "left"), ("rightfirst", "right"),
                                       ("LEFTFIRST", "left")])
def test_first_foot(word, foot):
    assert one(f"walk to(1,0,0) during 2 {word}").first_foot == foot


def test_sequence_later_walks_leave_out_from():
    script = parse("walk from(0,0,0) to(1,0,0) during 2\nwalk to(1,0,3) during 3\n"
                   "walk from(1,0,3) to(0,0,0) during 4 leftfirst\n")
    assert [c.start for c in script.commands] == [(0.0, 0.0, 0.0), None, (1.0, 0.0, 3.0)]
    assert [c.loc.line for c in script.commands] == [1, 2, 3]


@pytest.mark.parametrize("clauses,timing", [
    ("during 2", Timing(during=2.0)),
    ("at 1.5", Timing(at=1.5)),
    ("until 4", Timing(until=4.0)),
    ("at 1 during 2", Timing(at=1.0, during=2.0)),
    ("during 2 at 1", Timing(at=1.0, during=2.0)),
    ("at 1 until 4", Timing(at=1.0, until=4.0)),
    ("until 4 during 3", Timing(until=4.0, during=3.0)),
    ("until 3 during 3", Timing(until=3.0, during=3.0)),
    ("at 0 during 1", Timing(at=0.0, during=1.0)),
    ("at0during1", Timing(at=0.0, during=1.0)),
])
def test_walk_timing_combinations(clauses, timing):
    assert one(f"walk to(1,0,0) {clauses}").timing == timing


def test_timing_locations():
    t = one("walk to(1,0,0) at 1  until   4").timing
    assert (t.loc_at, t.loc_until, t.loc_during) == (Loc(1, 16), Loc(1, 22), None)


# -- anchors -----------------------------------------------------------------------------

@pytest.mark.parametrize("clause,field,anchor", [
    ('at marker("cue")', "at", Anchor("marker", "cue", "time", 0.0)),
    ('until marker("door")', "until", Anchor("marker", "door", "time", 0.0)),
    ('during strip("narration")', "during", Anchor("strip", "narration", "span", 0.0)),
    ('at strip("music")', "at", Anchor("strip", "music", "start", 0.0)),
    ('until strip("music")', "until", Anchor("strip", "music", "end", 0.0)),
    ('at marker("cue") + 0.5', "at", Anchor("marker", "cue", "time", 0.5)),
    ('at marker("cue")+0.5', "at", Anchor("marker", "cue", "time", 0.5)),
    ('at marker("cue") - 1.25', "at", Anchor("marker", "cue", "time", -1.25)),
    ('until marker("cue")-.5', "until", Anchor("marker", "cue", "time", -0.5)),
    ('at strip("s") + 0.5', "at", Anchor("strip", "s", "start", 0.5)),
    ('until strip("s") - 2', "until", Anchor("strip", "s", "end", -2.0)),
    ('at marker("cue") + 0', "at", Anchor("marker", "cue", "time", 0.0)),
    ('at strip("s").end', "at", Anchor("strip", "s", "end", 0.0)),
    ('at strip("s").START', "at", Anchor("strip", "s", "start", 0.0)),
    ('until strip("s").start - 1', "until", Anchor("strip", "s", "start", -1.0)),
    ('until strip ( "s" ) . end', "until", Anchor("strip", "s", "end", 0.0)),
    ('at strip("s").end+2', "at", Anchor("strip", "s", "end", 2.0)),
    ('AT MARKER("Cue")', "at", Anchor("marker", "Cue", "time", 0.0)),
])
def test_anchors(clause, field, anchor):
    timing = one(f"walk to(1,0,0) {clause}").timing
    assert getattr(timing, field) == anchor


def test_anchor_names_keep_case_spaces_and_escapes():
    t = one(r'walk to(1,0,0) at marker("Door \"slam\" \\ 2") until strip("  ü  ")').timing
    assert t.at.name == 'Door "slam" \\ 2'
    assert t.until.name == "  ü  "


def test_anchor_with_numeric_duration_or_end():
    t = one('walk to(1,0,0) at marker("cue") during 3').timing
    assert t == Timing(at=Anchor("marker", "cue"), during=3.0)
    t = one('walk to(1,0,0) at 1 until marker("door") + 0.5').timing
    assert t == Timing(at=1.0, until=Anchor("marker", "door", offset=0.5))
    t = one('walk to(1,0,0) until strip("s") during 2').timing
    assert t == Timing(until=Anchor("strip", "s", "end"), during=2.0)


def test_anchor_locations():
    t = one('walk to(1,0,0) at marker("a") until strip("b")').timing
    assert t.at.loc == Loc(1, 19) and t.loc_at == Loc(1, 16)
    assert t.until.loc == Loc(1, 37) and t.loc_until == Loc(1, 31)


def test_beat_steps():
    walk = one('walk to(4,0,0) during 4 steps on markers("beat*")')
    assert walk.beats == BeatSteps("beat*")
    assert walk.beats.loc == Loc(1, 25)
    walk = one('walk to(4,0,0) STEPS ON MARKERS ( "Beat [0-9]?" ) at 1')
    assert walk.beats == BeatSteps("Beat [0-9]?") and walk.timing == Timing(at=1.0)


# -- turn --------------------------------------------------------------------------------

def test_turn_right_after_walk_sets_end_facing():
    script = parse("walk to(1,0,0) during 2\nturn.to(-1,0,0.5)\nwait 1")
    assert script.commands[0].end_facing == (-1.0, 0.0, 0.5)
    assert script.commands[0].loc_facing == Loc(2, 1)
    assert isinstance(script.commands[1], Wait)


@pytest.mark.parametrize("clauses,timing,foot", [
    ("during1.5", Timing(during=1.5), None),
    ("during 1.5 leftfirst", Timing(during=1.5), "left"),
    ("at 3 during 1", Timing(at=3.0, during=1.0), None),
    ("until 12", Timing(until=12.0), None),
    ("at 3 until 4 rightfirst", Timing(at=3.0, until=4.0), "right"),
    ('during strip("turn")', Timing(during=Anchor("strip", "turn", "span")), None),
    ('until marker("look")', Timing(until=Anchor("marker", "look")), None),
])
def test_turn_with_clauses_is_a_standalone_turn(clauses, timing, foot):
    script = parse(f"walk to(1,0,0) during 2\nturn.to(0,0,1) {clauses}")
    assert script.commands[0].end_facing is None
    assert script.commands[1] == Turn((0.0, 0.0, 1.0), timing, foot)
    assert script.commands[1].loc == Loc(2, 1)
    assert script.commands[1].loc_facing == Loc(2, 8)


def test_standalone_turns_not_after_a_walk():
    script = parse("turn.to(1,0,0) during 1\nwait 1\nturn.to(0,0,-1) during 2")
    assert script.commands == (Turn((1.0, 0.0, 0.0), Timing(during=1.0)),
                               Wait(Timing(during=1.0)),
                               Turn((0.0, 0.0, -1.0), Timing(during=2.0)))


def test_turn_after_attached_turn_is_standalone():
    script = parse("walk to(1,0,0) during 2\nturn.to(0,0,1)\nturn.to(1,0,0) during 1")
    assert script.commands[0].end_facing == (0.0, 0.0, 1.0)
    assert script.commands[1] == Turn((1.0, 0.0, 0.0), Timing(during=1.0))


def test_facing_is_kept_as_written():
    assert parse("walk to(1,0,0)\nturn.to(0,0,5)").commands[0].end_facing == (0.0, 0.0, 5.0)


# -- wait --------------------------------------------------------------------------------

@pytest.mark.parametrize("text,timing", [
    ("wait 2", Timing(during=2.0)),
    ("wait2.5", Timing(during=2.5)),
    ("wait during 2", Timing(during=2.0)),
    ('wait during strip("x")', Timing(during=Anchor("strip", "x", "span"))),
    ('wait until marker("x")', Timing(until=Anchor("marker", "x"))),
    ("wait until 7", Timing(until=7.0)),
    ('wait at marker("x") during 2', Timing(at=Anchor("marker", "x"), during=2.0)),
    ("wait at 1 until 2", Timing(at=1.0, until=2.0)),
    ("wait 1 until 2", Timing(until=2.0, during=1.0)),
    ("WAIT 3", Timing(during=3.0)),
])
def test_wait_forms(text, timing):
    wait = one(text)
    assert wait == Wait(timing) and wait.loc == Loc(1, 1)


# -- formatter ---------------------------------------------------------------------------

def test_format_seed_is_canonical():
    assert format_script(SEED_SCRIPT) == (
        "walk from(-5.0, 0.0, 0.0) to(5.0, 0.0, 0.0) during 10.0 rightfirst\n"
        "turn.to(0.0, 0.0, 1.0)\n")


def test_format_every_construct():
    text = ('walk to(1,0,0) at marker("a \\"b\\"") - 0.5 until strip("s") leftfirst '
            'steps on markers("beat*")\n'
            'turn.to(0,0,1) during strip("t")\n'
            'wait at strip("m").end until strip("n").start\n'
            "wait 2\n"
            "wait at 1 until 3\n")
    out = format_script(parse(text))
    assert out == ('walk to(1.0, 0.0, 0.0) at marker("a \\"b\\"") - 0.5 until strip("s") '
                   'leftfirst steps on markers("beat*")\n'
                   'turn.to(0.0, 0.0, 1.0) during strip("t")\n'
                   'wait at strip("m").end until strip("n").start\n'
                   "wait 2.0\n"
                   "wait at 1.0 until 3.0\n")
    assert parse(out) == parse(text)


def test_format_empty_script():
    assert format_script(Script(())) == ""


@pytest.mark.parametrize("script", [
    Script((Turn((0.0, 0.0, 1.0)),)),
    Script((Wait(),)),
    Script((Walk(to=(math.nan, 0.0, 0.0)),)),
    Script((Walk(to=(1.0, 0.0, 0.0), timing=Timing(at=Anchor("marker", "a\nb"))),)),
    Script((Walk(to=(1.0, 0.0, 0.0), timing=Timing(during=Anchor("marker", "a"))),)),
    Script((Walk(to=(1.0, 0.0, 0.0), timing=Timing(at=Anchor("strip", "a", "span"))),)),
    Script((Walk(to=(1.0, 0.0, 0.0), timing=Timing(until=Anchor("marker", "a", "end"))),)),
    Script((Walk(to=(1.0, 0.0, 0.0),
                 timing=Timing(during=Anchor("strip", "a", "span", 1.0))),)),
    Script((Walk(to=(1.0, 0.0, 0.0), first_foot="middle"),)),
])
def test_format_refuses_what_cannot_be_written(script):
    with pytest.raises(ValueError):
        format_script(script)


# Strategies that build valid Scripts (what parse() accepts).
coord = st.floats(-10000, 10000, allow_nan=False)
seconds = st.floats(0, 1e6, allow_nan=False)
positive = st.floats(1e-6, 1e6, allow_nan=False)     # 'until' may be moved up by 1 s
offset = st.floats(-100, 100, allow_nan=False)
name = st.text(st.characters(exclude_characters="\n", exclude_categories=("Cs",)),
               min_size=1, max_size=12)
position = st.tuples(coord, st.just(0.0), coord)
direction = st.tuples(coord, st.just(0.0), coord).filter(lambda v: math.hypot(v[0], v[2]) > 0)
foot = st.sampled_from([None, "left", "right"])


def anchor(edge):
    kind = "strip" if edge in ("start", "end", "span") else "marker"
    offs = st.just(0.0) if edge == "span" else st.one_of(offset, with_unit(offset))
    return st.builds(Anchor, st.just(kind), name, st.just(edge), offs)


def with_unit(numbers):
    """Numbers as written with a unit: frames ('240f') or seconds ('10s')."""
    return st.builds(Quantity, numbers, st.sampled_from(["f", "s"]))


def time():
    return st.one_of(seconds, with_unit(seconds), anchor("time"), anchor("start"),
                     anchor("end"))


@st.composite
def timings(draw, need_end=False):
    during = st.one_of(positive, with_unit(positive), anchor("span"))
    shape = draw(st.sampled_from(
        (["d"], ["u"], ["a", "d"], ["a", "u"], ["u", "d"])
        + (() if need_end else ([], ["a"]))))
    kw = {}
    if "a" in shape:
        kw["at"] = draw(time())
    if "u" in shape:
        kw["until"] = draw(time())
    if "d" in shape:
        kw["during"] = draw(during if len(shape) == 1 else st.one_of(positive,
                                                                      with_unit(positive)))
    at, until, d = kw.get("at"), kw.get("until"), kw.get("during")
    a, u, dd = (unit_of(v) for v in (at, until, d))
    if a and u and a[0] == u[0] and u[1] <= a[1]:
        kw["until"] = a[2](a[1] + 1.0)
    u = unit_of(kw.get("until"))
    if u and dd and u[0] == dd[0] and u[1] < dd[1]:
        kw["until"] = u[2](dd[1])
    return Timing(**kw)


def unit_of(v):
    """(unit the parser compares in: 's' or 'f', the number, a maker of the same kind of
    value) of a bare number or a Quantity; None for an anchor."""
    if isinstance(v, Quantity):
        return v.unit, v.value, lambda x, unit=v.unit: Quantity(x, unit)
    return ("s", v, float) if isinstance(v, float) else None


@st.composite
def walk_styles(draw):
    """A valid WalkStyle: a preset or none, and each factor absent or inside its range,
    with stride / cadence inside STEP_FACTOR_RANGE."""
    kw = {"preset": draw(st.none() | st.sampled_from(sorted(style_mod.PRESETS)))}
    for k in style_mod.FACTORS:
        lo, hi = style_mod.RANGES[k]
        kw[k] = draw(st.none() | st.floats(lo, hi).map(lambda x: x + 0.0))
    ws = WalkStyle(**kw)
    assume(ws.explicit() or ws.preset is not None)
    assume(style_mod.step_factor_problem(ws.values()) is None)
    return ws


walks = st.builds(Walk, to=position, start=st.none() | position, timing=timings(),
                  first_foot=foot, end_facing=st.none() | direction,
                  beats=st.none() | st.builds(BeatSteps, name),
                  style=st.none() | walk_styles()).filter(
    lambda w: w.beats is None or w.style is None
    or (w.style.stride is None and w.style.cadence is None))
runs = st.builds(Walk, to=position, start=st.none() | position, timing=timings(),
                 first_foot=foot, end_facing=st.none() | direction, gait=st.just("run"))
turns = st.builds(Turn, facing=direction, timing=timings(need_end=True), first_foot=foot)
waits = st.builds(Wait, timing=timings(need_end=True))
scripts = st.lists(st.one_of(walks, runs, turns, waits), max_size=6).map(
    lambda cs: Script(tuple(cs)))


@settings(max_examples=60, deadline=None)
@given(scripts)
def test_format_parse_round_trip(script):
    text = format_script(script)
    assert parse(text) == script
    assert format_script(parse(text)) == text


@settings(max_examples=30, deadline=None)
@given(scripts)
def test_round_trip_keeps_command_lines(script):
    parsed = parse(format_script(script))
    lines = [c.loc.line for c in parsed.commands]
    assert lines == sorted(set(lines)) and all(line >= 1 for line in lines)


# -- details -----------------------------------------------------------------------------

def test_byte_order_mark_and_tabs_are_spaces():
    assert parse("\ufeffwalk\tfrom(-5,0,0)\tto(5,0,0) during10.0 rightfirst\n"
                 "turn.to(0,0,1)") == SEED_SCRIPT


def test_wait_number_location_is_the_number():
    wait = one("wait   2.5")
    assert wait.timing.loc_during == Loc(1, 8)


def test_comment_line_between_walk_and_turn_makes_a_standalone_turn():
    script = parse("walk to(1,0,0) during 2\n# then\nturn.to(0,0,1) during 1")
    assert script.commands[0].end_facing is None
    assert script.commands[1] == Turn((0.0, 0.0, 1.0), Timing(during=1.0))
    assert script.commands[1].loc.line == 3


def test_many_commands_keep_their_lines():
    text = "".join(f"walk to({i % 7},0,{i % 5}) during 1\n# note {i}\n" for i in range(300))
    script = parse(text)
    assert len(script.commands) == 300
    assert [c.loc.line for c in script.commands] == list(range(1, 601, 2))


def test_non_ascii_lookalike_is_not_a_keyword():
    from walkscript_addon.core.errors import ScriptError
    with pytest.raises(ScriptError) as info:
        parse("wal\u212a to(1,0,0)")          # KELVIN SIGN, lower() == 'k'
    assert (info.value.line, info.value.col) == (1, 1)


def test_examples_parse_and_round_trip():
    from pathlib import Path
    examples = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.walk"))
    assert examples, "examples/*.walk missing"
    for path in examples:
        script = parse(path.read_text(encoding="utf-8"))
        assert all(part.commands for part in script.parts()[:len(script.cast) or 1]), path
        assert parse(format_script(script)) == script, path


# -- walk styles (docs/language.md "Walk styles") ----------------------------------------

def test_style_preset_and_factors_parse_with_their_locations():
    walk = one('walk to(0,0,5) during 5 style("tired") arms 0.8 lean -2 head 4')
    assert walk.style == WalkStyle(preset="tired", arms=0.8, lean=-2.0, head=4.0)
    assert walk.style.loc == Loc(1, 25)
    assert dict(walk.style.locs) == {"style": Loc(1, 25), "arms": Loc(1, 40),
                                     "lean": Loc(1, 49), "head": Loc(1, 57)}
    # explicit factors override the preset's, whatever their order on the line
    tired = style_mod.PRESETS["tired"]
    assert walk.style.values() == tired._replace(arms=0.8, lean=-2.0, head=4.0)
    assert one('walk to(0,0,5) during 5 arms 0.8 lean -2 head 4 style("tired")'
               ).style.values() == walk.style.values()


def test_every_factor_alone_and_keywords_in_any_case():
    walk = one("WALK to(0,0,5) STRIDE 1.1 Cadence 0.9 arms 0 bounce 2 lean 15 head -15 during 5")
    assert walk.style == WalkStyle(stride=1.1, cadence=0.9, arms=0.0, bounce=2.0, lean=15.0,
                                   head=-15.0)
    assert walk.timing == Timing(during=5.0)
    assert walk.style.values().step_factor == pytest.approx(1.1 / 0.9)


def test_a_walk_without_style_has_none_and_the_neutral_values():
    assert one("walk to(0,0,5) during 5").style is None
    assert style_mod.NEUTRAL == style_mod.StyleValues(1, 1, 1, 1, 0, 0)


def test_style_on_path_walks_and_curve_walks():
    assert one('walk via(2,0,0) to(2,0,2) during 6 style("proud")').style.preset == "proud"
    assert one('walk along curve("P") reversed during 6 bounce 0.5').style == WalkStyle(bounce=0.5)


def test_range_ends_are_inclusive():
    walk = one("walk to(0,0,5) during 5 stride 0.75 arms 2 lean -10 head 20")
    assert (walk.style.stride, walk.style.arms, walk.style.lean, walk.style.head) == (
        0.75, 2.0, -10.0, 20.0)


def test_format_writes_the_style_canonically():
    text = 'walk to(0,0,5) during 5 lean 3 style("sneak") stride 0.9\n'
    assert format_script(parse(text)) == (
        'walk to(0.0, 0.0, 5.0) during 5.0 style("sneak") stride 0.9 lean 3.0\n')


def test_every_preset_of_the_json_file_is_complete_and_in_range(tmp_path):
    import json
    data = json.load(open(style_mod.PRESETS_FILE, encoding="utf-8"))
    assert set(data["presets"]) == {"brisk", "stroll", "tired", "proud", "sneak"}
    assert style_mod.load_presets() == style_mod.PRESETS
    bad = tmp_path / "styles.json"
    entry = dict(data["presets"]["brisk"], arms=5)
    bad.write_text(json.dumps({"presets": {"wild": entry}}))
    with pytest.raises(ValueError, match="preset 'wild': expected a factor from 0 to 2"):
        style_mod.load_presets(str(bad))
    del entry["arms"]
    bad.write_text(json.dumps({"presets": {"wild": entry}}))
    with pytest.raises(ValueError, match="must give exactly"):
        style_mod.load_presets(str(bad))


# -- gestures (core/lang/gestures.py, docs/language.md "Gestures") ----------------------

from walkscript_addon.core.lang.gestures import Gesture  # noqa: E402


def gestures_of(text):
    return parse(text).gestures


def test_every_gesture_keyword_parses():
    text = ("walk from(0,0,0) to(4,0,0) during 6\n"
            "wave during 2\n"
            "WAVE left at 1 until 3\n"
            "bow during strip(\"line01\")\n"
            "nod\n"
            "nod at marker(\"cue\") + 6f\n"
            "point.at(1, 1.5, -2) right during 2.5\n"
            "point.at object(\"Lamp\") until 5\n"
            "look.at(0,1.6,3) during 240f\n"
            "Look.At object(\"Bob \\\"B\\\"\") at 2 during 1\n")
    g = gestures_of(text)
    assert parse(text).commands[0].to == (4.0, 0.0, 0.0)
    assert [x.kind for x in g] == ["wave", "wave", "bow", "nod", "nod", "point", "point",
                                   "look", "look"]
    assert g[0] == Gesture("wave", Timing(during=2.0), after=1)
    assert g[1] == Gesture("wave", Timing(at=1.0, until=3.0), side="left", after=1)
    assert g[2].timing.during == Anchor("strip", "line01", "span")
    assert g[3] == Gesture("nod", Timing(), after=1)
    assert g[4].timing.at == Anchor("marker", "cue", "time", Quantity(6.0, "f"))
    assert g[5] == Gesture("point", Timing(during=2.5), side="right", target=(1.0, 1.5, -2.0),
                           after=1)
    assert g[6] == Gesture("point", Timing(until=5.0), target_object="Lamp", after=1)
    assert g[7] == Gesture("look", Timing(during=Quantity(240.0, "f")), target=(0.0, 1.6, 3.0),
                           after=1)
    assert g[8].target_object == 'Bob "B"' and g[8].target is None


def test_gesture_locations():
    g = gestures_of("wait 2\n  wave left  during 2\npoint.at (1,1,1) at 1 during 1\n"
                    'look.at object("L") until 2')
    assert g[0].loc == Loc(2, 3) and g[0].loc_side == Loc(2, 8)
    assert g[0].timing.loc_during == Loc(2, 14)
    assert g[1].loc == Loc(3, 1) and g[1].loc_target == Loc(3, 10)
    assert g[1].timing.loc_at == Loc(3, 18)
    assert g[2].loc_target == Loc(4, 9) and g[2].timing.loc_until == Loc(4, 21)


def test_gestures_remember_the_commands_before_them():
    g = gestures_of("nod\nwalk to(1,0,0) during 2\nwave during 1\n# note\nbow during 2\n"
                    "wait 3\nnod\nturn.to(1,0,0) during 1\n")
    assert [x.after for x in g] == [0, 1, 1, 2]


def test_a_gesture_line_between_a_walk_and_its_turn_makes_the_turn_standalone():
    # turn.to(...) with no clauses belongs to the walk on the line right above it only
    from walkscript_addon.core.errors import ScriptError
    with pytest.raises(ScriptError) as info:
        parse("walk to(1,0,0) during 2\nnod\nturn.to(0,0,1)")
    assert (info.value.line, info.value.col) == (3, 15)


def test_talk_parses_with_its_hand_its_strip_and_every_timing_clause():
    g = gestures_of('wait 9\ntalk during strip("line01")\nTALK left to strip("l2") at 2 during 3\n'
                    'talk to strip("x") at marker("cue") + 6f until 8\n'
                    "talk right to strip(\"x\") during 48f\n")
    assert g[0] == Gesture("talk", Timing(during=Anchor("strip", "line01", "span")), after=1)
    assert g[1] == Gesture("talk", Timing(at=2.0, during=3.0), side="left", after=1,
                           audio="l2")
    assert g[2].audio == "x" and g[2].timing.at == Anchor("marker", "cue", "time",
                                                          Quantity(6.0, "f"))
    assert g[2].timing.until == 8.0
    assert (g[3].side, g[3].audio, g[3].timing.during) == ("right", "x", Quantity(48.0, "f"))


def test_talk_locations():
    g = gestures_of('wait 9\n  talk left to strip("a") at 1 during 2\n')
    assert g[0].loc == Loc(2, 3) and g[0].loc_side == Loc(2, 8)
    assert g[0].loc_audio == Loc(2, 16) and g[0].timing.loc_at == Loc(2, 27)


def test_talk_formats_and_round_trips():
    text = 'wait 9\ntalk left to strip("a \\"b\\"") at 1 during 2\ntalk during strip("c")\n'
    out = format_script(parse(text))
    assert out == ('wait 9.0\ntalk left to strip("a \\"b\\"") at 1.0 during 2.0\n'
                   'talk during strip("c")\n')
    assert parse(out) == parse(text)


def test_gesture_targets_may_leave_the_ground():
    g = gestures_of("look.at(0, 2.5, -3) during 1\npoint.at(-1, -0.5, 2) during 1")
    assert g[0].target == (0.0, 2.5, -3.0) and g[1].target == (-1.0, -0.5, 2.0)


def test_gestures_format_and_round_trip():
    text = ("nod\nwalk from(0,0,0) to(4,0,0) during 6\nturn.to(0,0,1)\nwave left during 2\n"
            "look.at object(\"Lamp\") at 1 until 3\nwait 2\n"
            "point.at(1, 2, 3) right at marker(\"m\") - 0.5 during 1\nbow during 1.5\n")
    script = parse(text)
    out = format_script(script)
    assert out == ("nod\nwalk from(0.0, 0.0, 0.0) to(4.0, 0.0, 0.0) during 6.0\n"
                   "turn.to(0.0, 0.0, 1.0)\nwave left during 2.0\n"
                   "look.at object(\"Lamp\") at 1.0 until 3.0\nwait 2.0\n"
                   "point.at(1.0, 2.0, 3.0) right at marker(\"m\") - 0.5 during 1.0\n"
                   "bow during 1.5\n")
    assert parse(out) == script


def test_formatting_refuses_gestures_it_cannot_write():
    for g in (Gesture("wave"), Gesture("look", Timing(during=1.0)),
              Gesture("bow", Timing(during=1.0), side="left"),
              Gesture("point", Timing(during=1.0), target=(0, 0, 1), target_object="x"),
              Gesture("jump", Timing(during=1.0)),
              Gesture("nod", Timing(), after=2),
              Gesture("wave", Timing(during=1.0), audio="line01"),
              Gesture("talk", Timing(during=1.0), audio="")):
        with pytest.raises(ValueError):
            format_script(Script((Wait(Timing(during=1.0)),), (g,)))


from walkscript_addon.core.lang import gestures as gesture_mod  # noqa: E402

target = st.tuples(coord, coord, coord)
gesture_names = st.text(st.characters(exclude_characters="\n", exclude_categories=("Cs",)),
                        min_size=1, max_size=12)


@st.composite
def gesture_timings(draw, kind):
    """A valid gesture timing: like a command's, with a bare-seconds 'during' inside the
    gesture's range (the parser checks those), and none at all for a nod."""
    if kind == "nod" and draw(st.booleans()):
        return Timing(at=draw(st.none() | time()))
    tm = draw(timings(need_end=True))
    lo, hi = gesture_mod.DURATIONS[kind]
    if isinstance(tm.during, float) or (isinstance(tm.during, Quantity)
                                        and tm.during.unit == "s"):
        d = draw(st.floats(lo, hi if hi is not None else 1e6))
        d = d if isinstance(tm.during, float) else Quantity(d, "s")
        kw = {"at": tm.at, "until": tm.until, "during": d}
        u = unit_of(tm.until)
        if u and u[0] == "s" and u[1] < magnitude(d):
            kw["until"] = u[2](magnitude(d))
        tm = Timing(**kw)
    return tm


def magnitude(v):
    return v.value if isinstance(v, Quantity) else v


@st.composite
def gesture_values(draw, n_commands):
    kind = draw(st.sampled_from(gesture_mod.KINDS))
    side = draw(st.none() | st.sampled_from(["left", "right"])) if kind in (
        "wave", "point", "talk") else None
    audio = draw(st.none() | gesture_names) if kind == "talk" else None
    tgt = obj = None
    if kind in ("point", "look"):
        if draw(st.booleans()):
            tgt = draw(target)
        else:
            obj = draw(gesture_names)
    return Gesture(kind, draw(gesture_timings(kind)), side, tgt, obj,
                   draw(st.integers(0, n_commands)), audio)


@st.composite
def scripts_with_gestures(draw):
    commands = draw(st.lists(st.one_of(walks, turns, waits), max_size=4))
    gs = draw(st.lists(gesture_values(len(commands)), max_size=4))
    return Script(tuple(commands), tuple(sorted(gs, key=lambda g: g.after)))


@settings(max_examples=60, deadline=None)
@given(scripts_with_gestures())
def test_format_parse_round_trip_with_gestures(script):
    text = format_script(script)
    assert parse(text) == script
    assert format_script(parse(text)) == text


# -- run (the running gait, docs/language.md "Running") ------------------------------------

def test_run_parses_like_a_walk_with_gait_run():
    r = one("run from(0,0,0) to(30,0,0) during 9 leftfirst")
    assert r == Walk(to=(30.0, 0.0, 0.0), start=(0.0, 0.0, 0.0), timing=Timing(during=9.0),
                     first_foot="left", gait="run")
    assert r.gait == "run" and one("walk to(1,0,0) during 2").gait == "walk"
    assert r != one("walk from(0,0,0) to(30,0,0) during 9 leftfirst")


def test_run_locations():
    r = one("  RUN from(0,0,0) to(3,0,0) at 1 until 4")
    assert (r.loc, r.loc_from, r.loc_to) == (Loc(1, 3), Loc(1, 7), Loc(1, 19))
    assert (r.timing.loc_at, r.timing.loc_until) == (Loc(1, 29), Loc(1, 34))


@pytest.mark.parametrize("clauses,timing", [
    ("during 9", Timing(during=9.0)),
    ("during9.0", Timing(during=9.0)),
    ("at 2 during 9", Timing(at=2.0, during=9.0)),
    ("until 12", Timing(until=12.0)),
    ("at 1 until 8", Timing(at=1.0, until=8.0)),
    ("during 240f", Timing(during=Quantity(240.0, "f"))),
    ('at marker("go") + 0.5 until marker("stop")',
     Timing(at=Anchor("marker", "go", "time", 0.5), until=Anchor("marker", "stop"))),
    ('during strip("music")', Timing(during=Anchor("strip", "music", "span"))),
    ('until strip("line").start', Timing(until=Anchor("strip", "line", "start"))),
])
def test_run_takes_every_timing_clause(clauses, timing):
    assert one(f"run to(20,0,0) {clauses}").timing == timing


def test_turn_after_a_run_sets_its_end_facing_and_a_later_walk_continues():
    s = parse("run from(0,0,0) to(20,0,0) during 7\nturn.to(0,0,1)\nwalk to(20,0,4) during 4\n")
    run, walk = s.commands
    assert run.gait == "run" and run.end_facing == (0.0, 0.0, 1.0)
    assert walk.gait == "walk" and walk.start is None


def test_run_formats_and_round_trips():
    text = "run from(0.0, 0.0, 0.0) to(20.0, 0.0, 0.0) during 7.0 rightfirst\nturn.to(0.0, 0.0, 1.0)\n"
    assert format_script(parse(text)) == text
    assert parse(format_script(parse(text))) == parse(text)
