"""Fuzzing the parser: whatever the text, parse() returns a Script or raises ScriptError,
and every ScriptError points inside the text.

Lines are the pieces of ``text.split("\\n")`` (what the parser counts); a column may be one
past the end of its line (an error about something missing at the end of the line).
"""
from hypothesis import HealthCheck, given, settings, strategies as st

from walkscript_addon.core.errors import ScriptError
from walkscript_addon.core.lang.script import Script, parse

VALID = [
    "walk from(-5,0,0) to(5,0,0) during10.0 rightfirst\nturn.to(0,0,1)\n",
    '# stroll\nwalk to(1,0,2) at marker("cue") + 0.5 until strip("music") leftfirst\n'
    "turn.to(-1,0,0)\nwait 2.5\nturn.to(0,0,1) during 1.5\n",
    'walk from(0,0,0) to(4,0,0) during strip("narration") steps on markers("beat*")\n'
    'wait until marker("door \\"slam\\"") # hold\n'
    'wait at strip("music").end until strip("next").start - 0.5\n',
    "WALK TO(1e1,0,-.5) AT 1 DURING 2.\nwait during 3\nwalk to(0,0,0) until 20 during 4\n",
    'walk from(0,0,0) via(4,0,0) via(4,0,4) at marker("door") to(0,0,4) during 20\n'
    'walk along curve("Path") reversed during 9 leftfirst\nturn.to(0,0,1)\n',
    'walk from(0,0,0) to(4,0,0) during 240f\nwait 12F\nwait at marker("cue") + 6f until 380s\n'
    'walk to(1,0,0) at 2.5s until 300f\n',
    'walk to(0,0,8) during 6.5 style("tired") arms 0.8 lean -2\n'
    'walk to(4,0,8) during 5 stride 1.1 cadence 0.95 bounce 1.5 head -4 leftfirst\n'
    'walk via(6,0,8) to(6,0,2) during 9 style("proud")\n',
    'run from(0,0,0) to(30,0,0) during 9 leftfirst\nturn.to(0,0,1)\n'
    'walk to(30,0,4) during 4\nRUN TO(0,0,4) at marker("go") + 0.5 until strip("s")\n'
    'run to(0,0,-20) during 168f rightfirst # sprint\n',
    # several characters (core/lang/cast.py): declarations, 'NAME:' lines, cues
    'character alice height 1.62 leftfirst\ncharacter bob\n'
    'alice: walk from(-5,0,0) to(5,0,0) during 10\n'
    'bob: walk from(0,0,-5) to(0,0,5) at alice.end during 10\n'
    'bob: wave at alice.line(3).end - 2 during 2\ncamera follow alice during 5\n'
    'camera at(0,1.6,8) look.at bob\n',
    'CHARACTER bob RIGHTFIRST HEIGHT 1.8\ncharacter Ann Performer("Ann rig")\n# bob first\n'
    'Ann: walk from(0,0,3) via(2,0,3) at bob.line(7).start + 12f to(4,0,3) during 6\n'
    'Ann: turn.to(0,0,1)\nAnn :nod during bob.line(7)\n'
    '  bob:  wait until Ann.start + 0.5s # hold\n'
    'bob: run to(9,0,0) at Ann.line(4).end - 1 during 3 leftfirst\n'
    'bob: talk left to strip("s") at Ann.end during 1\ncamera follow Ann offset(1,2,-4) blend 6f\n',
    'nod\nwalk from(-4,0,0) to(4,0,0) during 9\nwave right at 1 during 3\n'
    'look.at(0,1.6,3) at marker("hi") + 6f during 3\npoint.at object("Lamp") left until 8\n'
    'wait 4\nbow during strip("line01")\nnod during 0.6\nLOOK.AT object("a \\"b\\"") until 12\n',
    'wait 9\ntalk during strip("line01")\ntalk left to strip("line02") at 5 during 2\n'
    'TALK right To strip("x") at marker("hi") + 6f until 9\n',
    'camera follow\nwalk from(0,0,0) via(0,0,6) to(6,0,6) during 11\ncamera follow offset(1,2,-4) '
    'during 4\ncamera at(9,1.4,9) at marker("cut") until 10\nwait 3\n'
    'CAMERA AT(1,2,3) LOOK.AT object("Lamp") during strip("s")\n'
    'camera at(-3,1,0.5) look.at(0,1,0) until 14 blend 12f\n',
]

# Characters the language uses, so mutations often land near-valid text.
ALPHABET = st.sampled_from(list("walktofrmduingsp().,+-\"\\#e0123456789 \n\t\r") +
                           ["turn.to", "during", "marker(", "strip(", "nan", "1e999",
                            "\u0663", "\u00e9", "\x00", "\u2028", "via(", "along", "curve(",
                            "reversed", "f", "s", "240f", "12s", "1e3f", "-6f",
                            "style(", '"brisk"', '"sneak"', "stride", "cadence", "arms",
                            "bounce", "lean", "head", "1.1", "0.5", "-5",
                            "wave", "bow", "nod", "point.at", "look.at", "object(",
                            '"Lamp"', "left", "right", ".at", "(0,1.6,3)", "run", "run ",
                            "run to(", "rightfirst", "camera", "follow", "offset(", "at(",
                            "look.at", "talk", " to ", 'strip("s")', "to strip(",
                            "character", "character ", "alice", "bob", "alice:", ":", "bob: ",
                            "height", ".line(", ".end", ".start", "alice.end", "bob.line(3)",
                            ".line(3).end", "leftfirst", "look.at bob", "follow alice"])


def check(text):
    try:
        result = parse(text)
    except ScriptError as err:
        lines = text.split("\n")
        assert 1 <= err.line <= len(lines), (err, len(lines))
        assert 1 <= err.col <= len(lines[err.line - 1]) + 1, (err, lines[err.line - 1])
        assert str(err).startswith(f"line {err.line}, col {err.col}: ")
        assert err.message
    else:
        assert isinstance(result, Script)


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text(text):
    check(text)


@settings(max_examples=60, deadline=None)
@given(st.lists(ALPHABET, max_size=60).map("".join))
def test_text_from_the_language_alphabet(text):
    check(text)


@st.composite
def mutated(draw):
    text = draw(st.sampled_from(VALID))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["insert", "delete", "replace"]))
        piece = draw(st.one_of(ALPHABET, st.characters()))
        if op == "insert":
            text = text[:i] + piece + text[i:]
        elif op == "delete":
            text = text[:i] + text[i + 1:]
        else:
            text = text[:i] + piece + text[i + 1:]
    return text


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_valid_scripts(text):
    check(text)


def test_valid_scripts_parse():
    for text in VALID:
        assert isinstance(parse(text), Script)
    assert len(parse(VALID[-3]).gestures) == 7          # the gestures' grammar is covered
    assert [g.audio for g in parse(VALID[-2]).gestures] == [None, "line02", "x"]   # talk's
    assert len(parse(VALID[-1]).cameras) == 5           # ... and the camera's


GESTURE_LINES = st.sampled_from([
    "wave", "wave left", "wave right", "bow", "nod", "point.at(1,1.5,2)",
    'point.at object("Lamp") right', "look.at(0,1.6,3)", 'look.at object("L")', "look.at",
    "point.at", "wave up", "bow left", "nod nod", "talk", "talk left", 'talk to strip("s")',
    'talk right to strip("s")', 'talk to strip("t")', "talk to", 'talk strip("s")',
    "talk to marker(\"m\")", "talk up"])
GESTURE_CLAUSES = st.lists(st.sampled_from([
    " during 2", " during 0.1", " during 40", " at 1", " until 3", " during 24f",
    ' at marker("m")', ' during strip("s")', " leftfirst", " left", " during", " at -1",
    ' until marker("m") - 2']), max_size=3).map("".join)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(GESTURE_LINES, GESTURE_CLAUSES).map("".join)
                | st.just("walk to(1,0,0) during 2"), max_size=5).map("\n".join))
def test_gesture_lines_from_their_grammar(text):
    check(text)


def _speech():
    """The envelope of strip "s" (0.5 s to 2 s): four syllable bursts."""
    from walkscript_addon.core.audio.envelope import rms_envelope
    import numpy as np
    t = np.arange(24000) / 16000.0
    x = sum(a * np.sin(2 * np.pi * 180 * t) * np.exp(-0.5 * ((t - c) / 0.04) ** 2)
            for c, a in ((0.3, 0.5), (0.7, 0.3), (1.0, 0.6), (1.3, 0.2)))
    return rms_envelope(x, 16000.0, 0.5)


SPEECH = _speech()


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(GESTURE_LINES, GESTURE_CLAUSES).map("".join)
                | st.just("walk to(1,0,0) during 2") | st.just("wait 4"), max_size=5)
       .map("\n".join))
def test_gesture_lines_resolve_or_fail_inside_the_text(text):
    """Parsed and timed (timeline.resolve, the gestures' rules): a Timeline or a
    ScriptError that points inside the text."""
    from walkscript_addon.core.lang.timeline import Timeline, resolve
    try:
        result = resolve(parse(text), markers={"m": 1.0}, strips={"s": (0.5, 2.0),
                                                                   "t": (0.0, 9.0)},
                         fps=24.0, objects={"Lamp": (1.0, 2.0, 3.0)},
                         audio={"s": SPEECH, "t": "its sound file t.wav is missing"})
    except ScriptError as err:
        lines = text.split("\n")
        assert 1 <= err.line <= len(lines), (err, len(lines))
        assert 1 <= err.col <= len(lines[err.line - 1]) + 1, (err, lines[err.line - 1])
    else:
        assert isinstance(result, Timeline)
        for g in result.gestures:
            assert 0.0 <= g.start < g.end <= result.end + 1e-9
            if g.kind == "talk":        # every nod and beat inside it, on one of the bursts
                assert g.nods and all(g.start < t < g.end for t, _ in g.nods + g.beats)
                assert {t for t, _ in g.beats} <= {t for t, _ in g.nods}


CAMERA_LINES = st.sampled_from([
    "camera follow", "camera follow offset(-1.2,1.6,-4.2)", "camera follow offset(0,0.2,0.5)",
    "camera at(4,1.5,4)", "camera at(0.2,1.5,0.2)", "camera at(4,1.5,4) look.at(0,1,0)",
    'camera at(4,1.5,4) look.at object("Lamp")', 'camera at(1,2,3) look.at object("Nope")',
    "camera at(4,1.5,4) look.at(4,1.5,4)", "camera", "camera follow alice",
    "camera at(4,0,4)", "camera at(4,1.5,4) look.at"])
CAMERA_CLAUSES = st.lists(st.sampled_from([
    " during 2", " during 0.1", " during 40", " at 1", " until 3", " during 24f",
    ' at marker("m")', ' during strip("s")', " leftfirst", " during", " at -1",
    ' until marker("m") - 2', " at 5", " blend 1", " blend 0", " blend 24f", " blend"]),
    max_size=3).map("".join)
CAMERA_SCRIPTS = st.lists(st.tuples(CAMERA_LINES, CAMERA_CLAUSES).map("".join)
                          | st.just("walk to(0,0,3) during 3") | st.just("wait 4")
                          | st.just("wave during 2"), max_size=6).map("\n".join)


@settings(max_examples=80, deadline=None)
@given(CAMERA_SCRIPTS)
def test_camera_lines_from_their_grammar(text):
    check(text)


@settings(max_examples=40, deadline=None)
@given(CAMERA_SCRIPTS)
def test_camera_lines_resolve_solve_or_fail_inside_the_text(text):
    """Parsed, timed and, when timed, the camera track solved over the motion (the camera's
    rules: lang/camera.py, core/body/camera_path.py): a track with one camera at a time
    inside the script's time, or a ScriptError that points inside the text."""
    import numpy as np
    from walkscript_addon.core.body import camera_path
    from walkscript_addon.core.body.rig import load_rig
    from walkscript_addon.core.pipeline import generate
    try:
        gen = generate(text, markers={"m": 1.0}, strips={"s": (0.5, 2.0)}, fps=12.0,
                       objects={"Lamp": (1.0, 2.0, 3.0)})
        track = camera_path.solve(gen.timeline, gen.motion, load_rig(1.7), 1.7)
    except ScriptError as err:
        lines = text.split("\n")
        assert 1 <= err.line <= len(lines), (err, len(lines))
        assert 1 <= err.col <= len(lines[err.line - 1]) + 1, (err, lines[err.line - 1])
    else:
        cams = gen.timeline.cameras
        spans = sorted((c.start, c.end) for c in cams)
        assert all(a[1] <= b[0] + 1e-9 for a, b in zip(spans, spans[1:]))
        assert all(0.0 <= s < e <= gen.timeline.end + 1e-9 for s, e in spans)
        if cams:
            assert np.all(np.isfinite(track.position)) and np.all(np.isfinite(track.target))
            assert set(np.unique(track.shot)) <= {-1} | {c.index for c in cams}
        else:
            assert track is None


# several characters (core/lang/cast.py): declarations, lines given to a character and
# other characters' times, from their grammar; each piece mostly from the good choices,
# now and then (one in eight) from the bad ones
def _mostly(good, bad):
    @st.composite
    def pick(draw):
        pool = bad if draw(st.integers(0, 7)) == 5 else good     # (not an end value:
        # hypothesis draws those often)
        return pool[draw(st.integers(0, len(pool) - 1))]
    return pick()


CAST_MODIFIERS = _mostly(["", "", " height 1.62 leftfirst", " rightfirst", " height 1.8",
                          ' performer("Hero") leftfirst', " at(0,0,{z}) facing(1,0,0)",
                          " at(-5,0,{z})"],
                         [" height 9", " tall", " leftfirst rightfirst", " height",
                          " height 1.8 height 1.7", " height 1.6s", ' performer(Hero)',
                          ' performer("Hero") height 1.7', ' performer("")',
                          ' performer("A") performer("B")', " performer", " at(0,1,0)",
                          " facing(0,0,0)", " at 3", " at(1,0,0) at(1,0,0)"])
CAST_BAD_DECLS = st.sampled_from(["character walk", "character", "character 3",
                                  "alice: character bob", "character alice"])
CAST_CUES = _mostly(
    ["alice.end", "alice.start", "bob.end", "alice.line(3)", "alice.line(3).end",
     "alice.line(4).start", "bob.line(5)", "bob.line(4).end", "carol.start", "carol.line(6)"],
    ["alice.line(0)", "alice.line(x)", "alice.", "alice.line(3).", "dave.end",
     "alice.middle", "bob.line(2.5)", "alice.line(3", "alice.line(9)"])
CAST_OFFSETS = _mostly(["", "", " + 0.5", " - 2", " + 12f", " - 1s"], [" +", " + - 1", " + x"])
CAST_BODIES = _mostly(
    ["walk from(-5,0,{z}) to(5,0,{z}) during 10", "walk to(1,0,{z}) at {cue}",
     "walk from(0,0,{z}) to(4,0,{z}) at {cue} during 6", "wait 2", "wait at {cue} during 2",
     "wait until {cue}", "wait during {cue}", "run from(0,0,{z}) to(9,0,{z}) at {cue} during 4",
     "walk from(0,0,{z}) via(2,0,{z}) at {cue} to(4,0,{z}) during 8", "turn.to(0,0,1)",
     "wave at {cue} during 2", "nod during {cue}", "look.at(0,1.6,3) until {cue}",
     "walk from({z},0,-6) to({z},0,6) during 9", "wait 3 at {cue}"],
    ["", "character bob", "camera follow", "wlak to(1,0,0)", "wait", "walk to(1,0,{z}) at"])
CAST_PREFIXES = _mostly(["{name}: ", "{name}:", "  {name} : "],
                        ["", "dave: ", "{name} ", "walk: "])
CAST_CAMERAS = _mostly(
    ["camera follow alice during 3", "camera follow bob", "camera at(0,1.6,8) look.at bob",
     "camera follow alice at {cue}", "camera at(0,1.6,8) look.at(0,1,0) during 2",
     "camera at(0,1.6,8) look.at carol until {cue}"],
    ["camera follow", "camera at(0,1.6,8)", "camera at(0,1.6,8) look.at dave",
     "camera follow alice during {cue}"])


@st.composite
def cast_scripts(draw):
    names = draw(st.lists(st.sampled_from(["alice", "bob", "carol"]), min_size=1,
                          max_size=3, unique=True))
    lines = [f"character {n}{draw(CAST_MODIFIERS)}" for n in names]
    if draw(st.integers(0, 9)) == 5:
        lines.append(draw(CAST_BAD_DECLS))
    for _ in range(draw(st.integers(0, 6))):
        cue = draw(CAST_CUES) + draw(CAST_OFFSETS)
        if draw(st.integers(0, 5)) == 0:
            line = draw(CAST_CAMERAS)
        else:
            line = draw(CAST_PREFIXES) + draw(CAST_BODIES)
        lines.append(line.format(cue=cue, z=draw(st.sampled_from([-4, 0, 4])),
                                 name=draw(st.sampled_from(names))))
    if draw(st.integers(0, 9)) == 5:
        lines = draw(st.permutations(lines))
    return "\n".join(lines)


@settings(max_examples=120, deadline=None)
@given(cast_scripts())
def test_cast_lines_from_their_grammar(text):
    """Parsed: a Script or a ScriptError inside the text; a parsed cast writes back to a
    text that parses to the same Script with every item on its line."""
    from walkscript_addon.core.lang.script import format_script
    check(text)
    try:
        s = parse(text)
    except ScriptError:
        return
    back = parse(format_script(s))
    assert back == s
    for a, b in zip(s.cast, back.cast):
        assert [c.loc.line for c in a.script.commands] == \
            [c.loc.line for c in b.script.commands]
        assert [g.loc.line for g in a.script.gestures] == \
            [g.loc.line for g in b.script.gestures]


@settings(max_examples=60, deadline=None)
@given(cast_scripts())
def test_cast_lines_resolve_or_fail_inside_the_text(text):
    """Parsed, resolved in the order of its references, planned and checked for room
    (pipeline.generate_cast without motion): every character's timeline, or a ScriptError
    that points inside the text."""
    from walkscript_addon.core.pipeline import generate_cast
    try:
        s = parse(text)
        if not s.cast:
            return
        gen = generate_cast(text, with_motion=False, fps=24.0, strips={"s": (0.5, 2.0)},
                            audio={"s": SPEECH})
    except ScriptError as err:
        lines = text.split("\n")
        assert 1 <= err.line <= len(lines), (err, len(lines))
        assert 1 <= err.col <= len(lines[err.line - 1]) + 1, (err, lines[err.line - 1])
    else:
        assert gen.names == tuple(c.name for c in s.cast)
        for m in gen.members:
            assert 0.0 <= m.timeline.end <= gen.timeline.end
        assert gen.timeline.end == max(m.timeline.end for m in gen.members)
        for c in gen.timeline.cameras:
            assert 0.0 <= c.start < c.end <= gen.timeline.end + 1e-9
            assert c.subject is None or c.subject in gen.names
