"""Several characters in one script (core/lang/cast.py, the cast grammar of
core/lang/script.py, the cameras naming their subject, pipeline.generate_cast and the
room check of core/plan/clearance.py): the parsed Script and Character values, the
canonical text keeping line numbers, cross-character anchors resolved exactly, the
resolve order, each character's height and first foot, the refusals at line:col."""
from fractions import Fraction

import numpy as np
import pytest

from walkscript_addon.core.errors import InputError, ScriptError
from walkscript_addon.core.figure import Figure
from walkscript_addon.core.lang.cast import CueTimes, order, references, resolve_cast
from walkscript_addon.core.lang.gestures import Gesture
from walkscript_addon.core.lang.script import (Anchor, Character, Quantity, Script, Timing,
                                               Wait, Walk, format_script, parse)
from walkscript_addon.core.pipeline import generate, generate_cast

EXAMPLE = """character alice height 1.62 leftfirst
character bob
alice: walk from(-5,0,0) to(5,0,0) during 10
bob: walk from(0,0,-5) to(0,0,5) at alice.end during 10
bob: wave at alice.line(3).end - 2 during 2
camera follow alice during 5
camera at(0,1.6,8) look.at bob
"""

HEAD = "character alice\ncharacter bob\n"
# alice along +X from 0 to 10 s (line 3); bob across her path on line 4 and later lines
ALICE = "alice: walk from(-5,0,0) to(5,0,0) during 10\n"


def cast(text, **fields):
    return generate_cast(text, with_motion=False, **fields)


def times(gen, name):
    """[(line, start, end)] of a member's commands."""
    return [(c.line, c.start, c.end) for c in gen.member(name).timeline.commands]


def refused(text, **fields):
    with pytest.raises(ScriptError) as info:
        cast(text, **fields)
    return info.value


# ----------------------------------------------------------------------------- parsing

def test_the_example_parses_into_two_characters_and_two_cameras():
    s = parse(EXAMPLE)
    assert s.commands == () and s.gestures == ()
    assert [c.name for c in s.cast] == ["alice", "bob"]
    alice, bob = s.cast
    assert (alice.height, alice.first_foot) == (1.62, "left")
    assert (bob.height, bob.first_foot) == (None, None)
    assert alice.script == Script((Walk(to=(5.0, 0.0, 0.0), start=(-5.0, 0.0, 0.0),
                                        timing=Timing(during=10.0)),))
    assert bob.script.commands == (
        Walk(to=(0.0, 0.0, 5.0), start=(0.0, 0.0, -5.0),
             timing=Timing(at=Anchor("character", "alice", "end"), during=10.0)),)
    assert bob.script.gestures == (
        Gesture("wave", Timing(at=Anchor("character", "alice", "end", -2.0, line=3),
                               during=2.0), after=1),)
    assert [(c.mode, c.subject, c.after) for c in s.cameras] == \
        [("follow", "alice", 0), ("fixed", "bob", 0)]
    assert s.member("bob") is bob
    with pytest.raises(KeyError):
        s.member("carol")


def test_declaration_locations():
    alice, bob = parse(EXAMPLE).cast
    assert (alice.loc.line, alice.loc.col) == (1, 1)
    assert (alice.loc_name.line, alice.loc_name.col) == (1, 11)
    assert (alice.loc_height.line, alice.loc_height.col) == (1, 17)
    assert bob.loc_height is None and (bob.loc_name.line, bob.loc_name.col) == (2, 11)


@pytest.mark.parametrize("decl,height,foot", [
    ("character zoe", None, None),
    ("character zoe height 1.8", 1.8, None),
    ("character zoe rightfirst", None, "right"),
    ("character zoe leftfirst height 0.5", 0.5, "left"),
    ("character zoe height 2.5 rightfirst", 2.5, "right"),
    ("CHARACTER Zoe HEIGHT 1.7 LEFTFIRST", 1.7, "left"),
])
def test_declarations(decl, height, foot):
    name = decl.split()[1]
    c = parse(f"{decl}\n{name}: wait 2").cast[0]
    assert (c.name, c.height, c.first_foot) == (name, height, foot)


def test_names_are_case_sensitive():
    s = parse("character Ann\ncharacter ann\nAnn: wait 2\nann: wait 3")
    assert [(c.name, c.script.commands[0].timing.during) for c in s.cast] == \
        [("Ann", 2.0), ("ann", 3.0)]


def test_each_character_has_its_own_commands_and_gestures_after_in_its_own_script():
    s = parse(HEAD +
              "bob: nod during 1\n"                        # 3: bob, before any command
              "alice: walk to(1,0,0) during 2\n"           # 4
              "alice: turn.to(0,0,1)\n"                    # 5: alice's walk's end facing
              "bob: wait 3\n"                              # 6
              "alice: wave during 1\n"                     # 7: after 1 of alice's commands
              "bob: wait 2\n"                              # 8
              "alice: wait 4\n"                            # 9
              "bob: bow during 2\n"                        # 10: after 2 of bob's
              "alice: look.at(0,1.6,3) during 1\n")        # 11: after 2 of alice's
    alice, bob = s.cast
    assert [type(c).__name__ for c in alice.script.commands] == ["Walk", "Wait"]
    assert alice.script.commands[0].end_facing == (0.0, 0.0, 1.0)
    assert [(g.kind, g.after) for g in alice.script.gestures] == [("wave", 1), ("look", 2)]
    assert [c.timing.during for c in bob.script.commands] == [3.0, 2.0]
    assert [(g.kind, g.after) for g in bob.script.gestures] == [("nod", 0), ("bow", 2)]
    assert [c.loc.line for c in alice.script.commands] == [4, 9]
    assert [g.loc.line for g in bob.script.gestures] == [3, 10]


def test_a_turn_to_after_another_characters_walk_is_no_end_facing():
    with pytest.raises(ScriptError) as info:
        parse(HEAD + "alice: walk to(1,0,0) during 2\nbob: turn.to(1,0,0)")
    assert (info.value.line, info.value.col) == (4, 20)


def test_the_cameras_subjects():
    s = parse(HEAD + "alice: wait 9\nbob: wait 9\ncamera follow bob during 2\n"
                     "camera at(0,1.6,8) look.at alice during 2\n"
                     "camera at(0,1.6,8) look.at(0,1,0) during 2\n"
                     'camera at(0,1.6,8) look.at object("Lamp")\n')
    assert [(c.mode, c.subject) for c in s.cameras] == \
        [("follow", "bob"), ("fixed", "alice"), ("fixed", None), ("fixed", None)]
    assert s.cameras[0].loc_subject.line == 5 and s.cameras[0].loc_subject.col == 15


def test_a_one_character_casts_camera_gets_its_subject():
    s = parse("character alice\nalice: wait 5\ncamera follow during 2\n"
              "camera at(0,1.6,8) during 2\ncamera at(0,1.6,8) look.at(0,1,0)")
    assert [c.subject for c in s.cameras] == ["alice", "alice", None]
    # written back with the name: the round trip holds
    assert parse(format_script(s)) == s
    assert "camera follow alice during 2.0" in format_script(s)


# ----------------------------------------------------------------------- canonical form

ROUND_TRIP = [
    EXAMPLE,
    HEAD + "bob: nod during 1\nalice: walk to(1,0,0) during 2\nalice: turn.to(0,0,1)\n\n"
           "# a comment\nbob: wait 3 at alice.line(4).start + 12f\nalice: wave during 1\n"
           "bob: walk to(0,0,4) until alice.end + 0.5\ncamera follow bob\n",
    "character bob rightfirst\ncharacter alice height 1.8\n"
    "bob: walk from(0,0,5) via(1,0,5) at alice.end via(2,0,5) to(9,0,5) during 14\n"
    "alice: wait during 3\nbob: wave during bob2.line(1)\n".replace("bob2", "alice"),
    "character alice\n  alice:   run to(9,0,0) during 4 leftfirst\n"
    "alice: walk to(0,0,0) during 9 style(\"tired\") arms 0.8\n"
    "alice: talk left to strip(\"s\") at alice2.start during 2\n".replace(
        "alice2.start", "3"),
    HEAD + "alice: wait 10\nbob: wait at alice.line(3).end - 2s until alice.line(3).end + 4\n"
           "bob: wait during alice.line(3)\nbob: point.at(0,1,0) until alice.line(3).start + 1\n",
]


@pytest.mark.parametrize("text", ROUND_TRIP)
def test_format_script_round_trips(text):
    s = parse(text)
    out = format_script(s)
    assert parse(out) == s
    assert format_script(parse(out)) == out           # canonical: a fixed point


@pytest.mark.parametrize("text", ROUND_TRIP)
def test_the_canonical_text_keeps_every_line_number(text):
    """Each item of the formatted text stands on the line it was read from, so that
    'alice.line(N)' names the same command (and the resolved times are the same)."""
    s = parse(text)
    back = parse(format_script(s))
    for a, b in zip(s.cast, back.cast):
        assert [c.loc.line for c in a.script.commands] == \
            [c.loc.line for c in b.script.commands]
        assert [g.loc.line for g in a.script.gestures] == \
            [g.loc.line for g in b.script.gestures]
        assert (a.loc.line, a.loc_name.col) == (b.loc.line, b.loc_name.col)
    assert [c.loc.line for c in s.cameras] == [c.loc.line for c in back.cameras]


def test_line_n_names_the_same_command_after_formatting():
    text = (HEAD + "\n\n# alice first\nalice: walk from(-5,0,-3) to(5,0,-3) during 10\n"
            "alice: wait 2\nbob: wait at alice.line(6).start + 1 during 1\n"
            "bob: wait 1 at alice.line(7).end\n")
    formatted = format_script(parse(text))
    lines = formatted.split("\n")
    assert lines[5].startswith("alice: walk") and lines[6] == "alice: wait 2.0"
    a, b = cast(text), cast(formatted)
    assert times(a, "bob") == times(b, "bob") == [(8, 1.0, 2.0), (9, 12.0, 13.0)]


def test_a_hand_built_cast_formats_in_order():
    s = Script(cast=(
        Character("alice", 1.6, "left", Script((Walk((0.0, 0.0, -3.0), (0.0, 0.0, -4.0),
                                                     Timing(during=2.0)),))),
        Character("bob", None, None, Script((Wait(Timing(at=Anchor("character", "alice",
                                                                   "end", 0.5),
                                                         during=1.0)),
                                             Wait(Timing(during=Quantity(12, "f")))),
                                            (Gesture("nod", Timing(during=1.0), after=1),))),
    ))
    out = format_script(s)
    assert out == ("character alice height 1.6 leftfirst\ncharacter bob\n"
                   "alice: walk from(0.0, 0.0, -4.0) to(0.0, 0.0, -3.0) during 2.0\n"
                   "bob: wait at alice.end + 0.5 during 1.0\n"
                   "bob: nod during 1.0\nbob: wait 12.0f\n")
    assert parse(out) == s
    # and it resolves: bob waits from alice's end + 0.5
    assert times(cast(out), "bob") == [(4, 2.5, 3.5), (6, 3.5, 4.0)]


def test_a_cast_with_lone_commands_cannot_be_formatted():
    s = Script(commands=(Wait(Timing(during=2.0)),),
               cast=(Character("alice", script=Script((Wait(Timing(during=2.0)),))),))
    with pytest.raises(ValueError):
        format_script(s)


# ------------------------------------------------------------- cross-character anchors

def test_the_example_resolves():
    g = cast(EXAMPLE)
    assert g.names == ("alice", "bob")
    assert times(g, "alice") == [(3, 0.0, 10.0)]
    assert times(g, "bob") == [(4, 10.0, 20.0)]
    wave, = g.member("bob").timeline.gestures
    assert (wave.line, wave.start, wave.end) == (5, 8.0, 10.0)
    assert [(c.start, c.end, c.subject) for c in g.timeline.cameras] == \
        [(0.0, 5.0, "alice"), (5.0, 20.0, "bob")]
    assert g.timeline.end == 20.0


def test_at_alice_end_is_exactly_her_end():
    text = HEAD + "alice: walk from(-5,0,0) to(5,0,0) during 9.7\n" \
                  "bob: walk from(0,0,-5) to(0,0,5) at alice.end during 10\n"
    g = cast(text)
    assert g.member("bob").timeline.commands[0].start == g.member("alice").timeline.end


@pytest.mark.parametrize("cue,start", [
    ("alice.end + 0.5", 10.5),
    ("alice.end - 2", 8.0),
    ("alice.end + 12f", 10.5),
    ("alice.end - 36f", 8.5),
    ("alice.end + 1s", 11.0),
    ("alice.start + 0.25", 0.25),
    ("alice.start", 0.0),
    ("alice.line(4)", 4.0),              # with 'at': that line's start
    ("alice.line(4).start", 4.0),
    ("alice.line(4).end + 0.5", 10.5),
    ("alice.line(3).end", 4.0),
    ("alice.line(3).end - 6f", 3.75),
])
def test_offsets_resolve_exactly(cue, start):
    text = (HEAD + "alice: walk from(-5,0,-3) to(-1,0,-3) during 4\n"
            "alice: walk to(4,0,-3) during 6\n" + f"bob: wait 1 at {cue}\n")
    g = cast(text, fps=24)
    assert times(g, "bob") == [(5, start, start + 1.0)]


def test_an_offset_in_frames_at_an_inexact_rate_is_exact_arithmetic():
    """At 24000/1001 fps (23.976...), 12 frames are 0.5005 s: the start is the exact sum,
    rounded once."""
    g = cast(HEAD + "alice: walk from(-5,0,-3) to(5,0,-3) during 10\n"
                    "bob: wait 1 at alice.end + 12f\n", fps=24000 / 1001)
    assert g.member("bob").timeline.commands[0].start == float(10 + Fraction(12 * 1001,
                                                                              24000))


def test_until_another_characters_line():
    text = (HEAD + "alice: walk from(-5,0,-3) to(-1,0,-3) during 4\n"
            "bob: wait until alice.line(3).end\n")
    assert times(cast(text), "bob") == [(4, 0.0, 4.0)]
    # 'until alice.line(N)' is that line's end
    g = cast(HEAD + "alice: walk from(-3,0,-4) to(-1.5,0,-4) during 3\nalice: wait 5\n"
                    "bob: wait 1\nbob: wait until alice.line(4)\n")
    assert times(g, "bob") == [(5, 0.0, 1.0), (6, 1.0, 8.0)]
    # a contradiction with one's own lines is refused as for markers
    err = refused(text + "bob: wait 1 until alice.line(3).end - 1\n")
    assert (err.line, err.col) == (5, 11)
    assert err.message.startswith("overlapping times: this wait starts at 2 s but the "
                                  "command on line 4 runs until 4 s")


def test_during_a_line_is_that_lines_span():
    text = (HEAD + "alice: wait 2\nalice: walk from(-5,0,-3) to(-1,0,-3) during 4.5\n"
            "bob: wait during alice.line(4)\n")
    g = cast(text)
    alice_line = g.member("alice").timeline.commands[1]
    assert times(g, "bob") == [(5, alice_line.start, alice_line.end)] == [(5, 2.0, 6.5)]


def test_during_a_gestures_line():
    text = (HEAD + "alice: walk from(-3,0,-4) to(0,0,-4) during 6\nalice: wave at 1.5 during 2\n"
            "bob: wait during alice.line(4)\n"
            "bob: wait 1\n")
    g = cast(text)
    assert times(g, "bob") == [(5, 1.5, 3.5), (6, 3.5, 4.5)]


def test_a_gesture_anchored_to_another_character():
    text = (HEAD + "alice: walk from(-5,0,-3) to(-1,0,-3) during 4\nalice: wait 4\n"
            "bob: wait 10\nbob: wave at alice.line(4).start - 0.5 until alice.end\n"
            "bob: look.at(0,1.6,3) during alice.line(3)\n")
    g = cast(text)
    assert [(x.kind, x.line, x.start, x.end) for x in g.member("bob").timeline.gestures] == \
        [("wave", 6, 3.5, 8.0), ("look", 7, 0.0, 4.0)]


def test_a_via_pinned_at_another_characters_end():
    text = (HEAD + "alice: wait 4\n"
            "bob: walk from(0,0,5) via(4,0,5) at alice.end to(8,0,5) during 8\n")
    g = cast(text)
    walk = g.member("bob").timeline.commands[0]
    assert times(g, "bob") == [(4, 0.0, 8.0)]
    assert walk.via_times == (4.0,)          # the waypoint is passed at alice's end
    assert walk.anchors == ("at alice.end",)


def test_resolve_order_does_not_follow_the_declarations():
    """bob, declared first, refers to alice: alice is resolved first."""
    text = ("character bob\ncharacter alice\nbob: wait 2 at alice.end\n"
            "alice: walk from(-5,0,-3) to(5,0,-3) during 10\n")
    s = parse(text)
    assert [c.name for c in order(s)] == ["alice", "bob"]
    g = cast(text)
    assert g.names == ("bob", "alice")                   # the declarations' order
    assert times(g, "bob") == [(3, 10.0, 12.0)]
    assert [c.name for c, _ in g.timeline.members] == ["bob", "alice"]


def test_a_chain_of_three_resolves_in_order():
    text = ("character c\ncharacter b\ncharacter a\nc: wait 1 at b.end\n"
            "b: walk from(-3,0,4) to(-2,0,4) at a.end during 2\n"
            "a: walk from(-3,0,-4) to(-1.5,0,-4) during 3\n")
    s = parse(text)
    assert [c.name for c in order(s)] == ["a", "b", "c"]
    assert [r.name for r in references(s.member("c").script)] == ["b"]
    g = cast(text)
    assert times(g, "c") == [(4, 5.0, 6.0)] and g.timeline.end == 6.0


def test_order_keeps_the_declarations_where_there_is_a_choice():
    s = parse("character z\ncharacter y\ncharacter x\nz: wait 1\ny: wait 1 at x.end\n"
              "x: wait 1\n")
    assert [c.name for c in order(s)] == ["z", "x", "y"]


def test_references_in_text_order():
    s = parse(HEAD + "alice: wait 1\nbob: walk from(0,0,0) via(1,0,0) at alice.line(3) to(2,0,0) "
                     "during alice.line(3)\nbob: wave until alice.end\n")
    refs = references(s.member("bob").script)
    assert [(r.edge, r.line) for r in refs] == [("span", 3), ("start", 3), ("end", None)]


def test_cue_times_span():
    ct = CueTimes("alice", 0.0, 10.0, {3: (0.0, 4.0), 5: (4.0, 10.0)})
    assert ct.span(None, (1, 1)) == (0, 10)
    assert ct.span(5, (1, 1)) == (4, 10)
    with pytest.raises(ScriptError) as info:
        ct.span(4, (7, 9))
    assert (info.value.line, info.value.col) == (7, 9)
    assert info.value.message.endswith("(they are on lines 3, 5)")


def test_resolve_cast_directly():
    s = parse(EXAMPLE)
    figures = {"alice": Figure(1.62), "bob": Figure(1.7)}
    ct = resolve_cast(s, figures)
    assert ct.end == 20.0 and ct.timeline("bob").commands[0].start == 10.0
    assert ct.timeline("alice").commands[0].first_foot == "left"
    assert ct.timeline("bob").commands[0].first_foot == "right"
    assert resolve_cast(s, figures, default_first_foot="left").timeline("bob") \
        .commands[0].first_foot == "left"
    with pytest.raises(KeyError):
        ct.timeline("carol")
    with pytest.raises(ValueError):
        resolve_cast(parse("wait 2"), {})


# ------------------------------------------------------------ heights and first feet

def test_each_characters_height_is_its_own_else_the_inputs():
    g = cast(EXAMPLE, height=1.9)
    assert g.member("alice").plan.figure.height == 1.62
    assert g.member("bob").plan.figure.height == 1.9
    assert cast(EXAMPLE).member("bob").plan.figure.height == Figure(1.7).height


def test_each_characters_first_foot_is_its_own_else_the_inputs():
    text = ("character alice leftfirst\ncharacter bob\ncharacter carol rightfirst\n"
            "alice: walk from(-5,0,0) to(5,0,0) during 10\n"
            "bob: walk from(-5,0,4) to(5,0,4) during 10\n"
            "carol: walk from(-5,0,8) to(5,0,8) during 10\n"
            "carol: walk to(5,0,12) during 4 leftfirst\n")
    for default in ("left", "right"):
        g = cast(text, first_foot=default)
        feet = {n: [c.first_foot for c in g.member(n).timeline.commands] for n in g.names}
        assert feet == {"alice": ["left"], "bob": [default], "carol": ["right", "left"]}
        first = {n: g.member(n).plan.footprints[2].foot for n in g.names}
        assert first == {"alice": "left", "bob": default, "carol": "right"}


# ------------------------------------------------------------------------- clearance

CROSSING = HEAD + ALICE + "bob: walk from(0,0,-5) to(0,0,5) during 10\n"


def test_two_crossing_at_the_same_time_are_refused_naming_both_lines():
    err = refused(CROSSING)
    assert (err.line, err.col) == (4, 6)
    assert err.message.startswith("alice's walk on line 3 and bob's walk on line 4 come ")
    assert "closer than their bodies allow" in err.message
    assert "their bodies need 0.440 m (two characters cannot pass through each other)" \
        in err.message
    assert "'at alice.line(3).end'" in err.message or "'at bob.line(4).end'" in err.message


@pytest.mark.parametrize("cue", ["alice.end", "alice.line(3).end", "alice.end + 0.5"])
def test_one_after_the_other_are_fine(cue):
    g = cast(HEAD + ALICE + f"bob: walk from(0,0,-5) to(0,0,5) at {cue} during 10\n")
    assert times(g, "bob")[0][1] >= 10.0
    assert g.timeline.end == times(g, "bob")[0][2]


def test_the_hint_names_the_earlier_line():
    """The later-starting one could start when the other ends: the hint names the line
    that starts first."""
    late = "alice: walk from(-5,0,0) to(5,0,0) at 0.5 during 10\n"
    err = refused(HEAD + late + "bob: walk from(0,0,-5) to(0,0,5) during 10\n")
    assert "start one after the other (e.g. 'at bob.line(4).end')" in err.message
    assert cast(HEAD + late.replace("at 0.5", "at bob.line(4).end")
                + "bob: walk from(0,0,-5) to(0,0,5) during 10\n")


def test_clearance_uses_each_characters_height():
    # 0.4 m apart, standing: 1.5 m tall bodies need 0.3885 m, 1.62 m ones 0.41958 m
    text = "character a height {h}\ncharacter b height {h}\n" \
           "a: walk from(0,0,0) to(0,0,0.5) during 2\na: wait 1\n" \
           "b: walk from(0.4,0,0) to(0.4,0,0.5) during 2\nb: wait 1\n"
    assert cast(text.format(h=1.5))
    err = refused(text.format(h=1.62))
    assert "their bodies need 0.420 m" in err.message


def test_clearance_is_checked_before_any_motion():
    err = refused(CROSSING)
    with pytest.raises(ScriptError) as info:
        generate_cast(CROSSING)                      # with motion: the same refusal
    assert str(info.value) == str(err)


# ------------------------------------------------------------ generate one character

@pytest.mark.parametrize("name", ["alice", "bob"])
def test_generate_one_character_equals_that_member_of_the_cast(name):
    one = generate(EXAMPLE, character=name)
    member = generate_cast(EXAMPLE).member(name)
    assert one.inputs.character == name
    assert [(f.foot, f.position, f.t_strike, f.t_off) for f in one.plan.footprints] == \
        [(f.foot, f.position, f.t_strike, f.t_off) for f in member.plan.footprints]
    assert one.plan.footprints == member.plan.footprints
    for field in ("times", "root_position", "root_rotation", "angles", "com", "zmp"):
        assert np.array_equal(getattr(one.motion, field), getattr(member.motion, field)), field


def test_generate_cast_only_makes_one_motion():
    g = generate_cast(EXAMPLE, only="bob")
    assert g.member("alice").motion is None and g.member("bob").motion is not None


def test_generate_of_a_cast_without_a_character_is_a_value_error():
    with pytest.raises(ValueError) as info:
        generate(EXAMPLE)
    assert not isinstance(info.value, ScriptError)
    with pytest.raises(ValueError):
        generate_cast("walk to(1,0,0) during 2")


def test_a_character_the_script_lacks_is_an_input_error():
    """(not a script error: the name comes from the front end, not from a script line)"""
    with pytest.raises(InputError) as info:
        generate(EXAMPLE, character="carol")
    assert str(info.value) == "the script has no character 'carol': its cast is alice, bob"
    with pytest.raises(InputError, match="declares no characters"):
        generate("walk to(1,0,0) during 2", character="carol")


# --------------------------------------------------------------------------- cameras

def test_a_casts_cameras_run_one_after_the_other_from_0():
    text = (HEAD + "alice: walk from(-5,0,-3) to(5,0,-3) during 10\nbob: wait 14 at 1\n"
            "camera follow alice during 3\ncamera at(0,1.6,8) look.at bob during 4\n"
            "camera follow bob at 9\ncamera at(0,1.6,-8) look.at alice at bob.line(4).start "
            "- 0.5 during 2\n")
    # the latest character's end: bob, 15 s; the open-ended camera holds until the next
    g = cast(text.replace("bob.line(4).start - 0.5", "bob.end - 2"))
    assert [(c.start, c.end, c.subject) for c in g.timeline.cameras] == [
        (0.0, 3.0, "alice"), (3.0, 7.0, "bob"), (9.0, 13.0, "bob"), (13.0, 15.0, "alice")]
    assert g.timeline.end == 15.0


def test_a_camera_may_not_pass_the_latest_characters_end():
    base = HEAD + "alice: walk from(-3,0,-4) to(-1,0,-4) during 4\nbob: wait 6\n"
    assert cast(base + "camera follow alice during 6\n").timeline.cameras[0].end == 6.0
    err = refused(base + "camera follow alice during 4\ncamera follow bob during 2.5\n")
    assert (err.line, err.col) == (6, 19)
    assert err.message == ("this camera ends at 6.5 s, after the script's end at 6 s (the "
                           "latest character's end): a camera command cannot be longer than "
                           "the script; end it sooner or add a 'wait'")
    err = refused(base + "camera follow bob at 6\n")
    assert (err.line, err.col) == (5, 19)
    assert err.message.startswith("this camera starts at 6 s, at or after the script's end "
                                  "at 6 s (the latest character's end): ")


# ------------------------------------------------------------- resolve-time refusals

@pytest.mark.parametrize("id_,text,line,col,message", [
    ("self_reference", HEAD + "alice: wait 2\nalice: wait 2 at alice.end\nbob: wait 1\n", 4, 18,
     "'alice.' is alice's own time: a character's lines follow each other by themselves "
     "(leave out 'at', or use a marker)"),
    ("self_reference_line", HEAD + "alice: wait 2\nbob: wait 1\nbob: wave during bob.line(4)\n",
     5, 18,
     "'bob.' is bob's own time: a character's lines follow each other by themselves "
     "(leave out 'at', or use a marker)"),
    ("circle_of_two", HEAD + "alice: wait 2 at bob.end\nbob: wait 2 at alice.end\n", 3, 18,
     "'bob.' closes a circle: alice, bob wait on each other (alice on bob here); time one "
     "of them without the others"),
    ("circle_of_three", "character a\ncharacter b\ncharacter c\na: wait 2 at b.end\n"
                        "b: wait 2 at c.end\nc: wait 2 at a.line(4).end\n", 4, 14,
     "'b.' closes a circle: a, b, c wait on each other (a on b here); time one of them "
     "without the others"),
    ("circle_behind_a_free_one", "character a\ncharacter b\ncharacter c\na: wait 2\n"
                                 "b: wait 2 at c.end\nc: wait 2 at b.end\n", 5, 14,
     "'c.' closes a circle: b, c wait on each other (b on c here); time one of them "
     "without the others"),
    ("line_of_nothing", HEAD + "alice: wait 2\nbob: wait 2 at alice.line(4)\n", 4, 16,
     "line 4 holds none of alice's commands or gestures (they are on line 3)"),
    ("line_of_the_other", HEAD + "alice: wait 2\nalice: nod during 1\nbob: wait 1\n"
                                 "bob: wait 1 until alice.line(5).end\n", 6, 19,
     "line 5 holds none of alice's commands or gestures (they are on lines 3, 4)"),
    ("line_of_a_declaration", HEAD + "alice: wait 2\nbob: wait during alice.line(1)\n", 4, 18,
     "line 1 holds none of alice's commands or gestures (they are on line 3)"),
    ("no_commands", HEAD + "alice: wait 2\nbob: wave during 2\n", 2, 11,
     "character bob has no commands: give it a walk, run, turn.to or wait "
     "(e.g. 'bob: wait 5' to stand)"),
    ("no_lines", HEAD + "alice: wait 2\n", 2, 11,
     "character bob has no commands: give it a walk, run, turn.to or wait "
     "(e.g. 'bob: wait 5' to stand)"),
    ("gesture_after_its_own_end", HEAD + "alice: wait 9\nbob: wait 2\nbob: wave at 1 during 3\n",
     5, 16,
     "this wave ends at 4 s, after bob's end at 2 s (bob's last command's): a gesture "
     "happens while the figure walks, turns or waits; end it sooner or add a 'wait'"),
    ("gesture_after_its_end_by_a_cue", HEAD + "alice: wait 9\nbob: wait 2\n"
                                              "bob: wave until alice.end\n", 5, 11,
     "this wave ends at 9 s, after bob's end at 2 s (bob's last command's): a gesture "
     "happens while the figure walks, turns or waits; end it sooner or add a 'wait'"),
    ("cue_before_zero", HEAD + "alice: wait 2\nbob: wait 1 at alice.end - 3\n", 4, 16,
     "'at' resolves to -1 s: expected a time >= 0 s (t = 0 is the scene's first frame)"),
])
def test_resolve_time_refusals(id_, text, line, col, message):
    err = refused(text)
    assert (err.line, err.col, err.message) == (line, col, message)
    assert str(err) == f"line {line}, col {col}: {message}"


# ------------------------------------------------------------------------------ docs

def _blocks(path, start=None, stop=None):
    import pathlib
    import re
    text = (pathlib.Path(__file__).resolve().parents[2] / path).read_text()
    if start is not None:
        text = text[text.index(start):text.index(stop)]
    return re.findall(r"```\n(.*?)```", text, re.S)


def _doc_scripts():
    out = []
    for path, start, stop in (("docs/language.md", "## Several characters", "## Errors"),
                              ("docs/language.md", "## Canonical form", "## Grammar"),
                              ("README.md", "Several characters share", "## Headless")):
        for block in _blocks(path, start, stop):
            if "character" in block and "NAME" not in block and not block.startswith("line"):
                out.append(block)
    return out


def test_the_docs_cast_examples_resolve_and_film():
    from walkscript_addon.core.body.camera_path import Subject, solve_cast
    from walkscript_addon.core.body.rig import load_rig
    scripts = _doc_scripts()
    assert len(scripts) == 4
    filmed = 0
    for text in scripts:
        g = generate_cast(text, fps=24)
        assert g.names and g.timeline.end > 0
        assert parse(format_script(parse(text))) == parse(text)
        if g.timeline.cameras:        # the cameras can film it (camera_path's refusals)
            subjects = {m.inputs.character: Subject(m.motion, load_rig(m.plan.figure.height),
                                                    m.plan.figure.height) for m in g.members}
            track = solve_cast(g.timeline.cameras, g.timeline.end, subjects)
            assert len(track.times) == max(len(m.motion.times) for m in g.members)
            filmed += 1
    assert filmed == 4


def test_the_docs_room_message_is_the_real_one():
    block, = [b for b in _blocks("docs/language.md", "### Room", "### Example")
              if b.startswith("line ")]
    assert str(refused(CROSSING)) == block.strip()


def test_the_docs_canonical_cast_text_is_what_format_script_writes():
    written, canonical = [b for b in _blocks("docs/language.md", "## Canonical form",
                                             "## Grammar") if "character" in b]
    assert format_script(parse(written)) == canonical


def test_the_docs_full_example_times_as_told():
    block, = [b for b in _blocks("docs/language.md", "### Example", "## Errors")
              if "character" in b]
    g = generate_cast(block, with_motion=False)
    assert times(g, "alice") == [(5, 0.0, 10.0), (7, 10.0, 18.0)]
    assert times(g, "bob") == [(9, 0.0, 3.0), (11, 10.0, 18.0)]
    assert [(x.kind, x.start, x.end) for x in g.member("alice").timeline.gestures] == \
        [("look", 10.0, 16.0)]
    assert [(x.kind, x.start, x.end) for x in g.member("bob").timeline.gestures] == \
        [("wave", 4.0, 6.0)]
    assert [(c.start, c.end, c.blend, c.subject) for c in g.timeline.cameras] == \
        [(0.0, 5.0, 0.0, "alice"), (5.0, 18.0, 0.0, "bob")]
    assert g.member("alice").plan.figure.height == 1.62
    assert [g.member(n).timeline.commands[0].first_foot for n in g.names] == ["left", "right"]


# ------------------------------------------------------------- where a character stands

def test_a_character_declared_at_a_place_stands_there_facing_its_way():
    text = ("character alice\ncharacter bob at(2,0,0) facing(-1,0,0)\n"
            "alice: walk from(-5,0,3) to(5,0,3) during 10\n"
            "bob: wait 4\nbob: wave during 2\nbob: walk to(2,0,-3) during 5\n")
    bob = generate_cast(text, fps=24).member("bob")
    tl = bob.timeline
    assert tl.initial_pos == (2.0, 0.0, 0.0) and tl.initial_facing == (-1.0, 0.0, 0.0)
    first = [f for f in bob.plan.footprints if f.command == -1]
    assert len(first) == 2
    centre = np.mean([f.position for f in first], axis=0)
    assert np.allclose(centre, (2.0, 0.0, 0.0)) and all(
        np.allclose(f.direction, (-1.0, 0.0, 0.0)) for f in first)
    # standing through the wait and the wave: the root does not move before the walk
    m = bob.motion
    still = m.times < 4.0 - 1e-9
    assert np.ptp(m.root_position[still][:, [0, 2]], axis=0).max() < 1e-9
    assert tl.commands[-1].end_pos == (2.0, 0.0, -3.0)


def test_a_declared_place_with_a_first_walk_from_elsewhere_is_refused():
    err = refused("character alice at(1,0,0)\nalice: walk from(0,0,0) to(3,0,0) during 3\n")
    assert (err.line, err.col) == (2, 13)
    assert "it stands at (1, 0, 0)" in err.message
    # a first walk from the declared place (or with no from) is fine, facing its way
    for walk in ("walk from(1,0,0) to(4,0,0) during 3", "walk to(4,0,0) during 3"):
        g = generate_cast(f"character alice at(1,0,0)\nalice: {walk}\n", with_motion=False)
        tl = g.member("alice").timeline
        assert tl.initial_pos == (1.0, 0.0, 0.0) and tl.initial_facing == (1.0, 0.0, 0.0)


def test_two_characters_only_standing_are_placed_apart_by_their_declarations():
    text = ("character alice at(-1,0,0)\ncharacter bob at(1,0,0) facing(-1,0,0)\n"
            "alice: wait 3\nbob: wait 3\nbob: nod at 1\n")
    g = generate_cast(text, with_motion=False)
    assert g.member("bob").timeline.initial_pos == (1.0, 0.0, 0.0)
    together = text.replace("at(1,0,0)", "at(-1.2,0,0)")
    err = refused(together)
    assert "standing" in err.message and "alice" in err.message and "bob" in err.message
