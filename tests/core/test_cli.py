"""The bpy-free command line: python -m walkscript_addon.core plan FILE ..."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SEED = ROOT / "examples" / "seed.walk"


def run(*args, stdin=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "walkscript_addon.core", *args],
                          input=stdin, capture_output=True, text=True, cwd=ROOT, env=env,
                          timeout=60)


def test_the_core_cli_does_not_need_bpy():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    code = ("import sys; sys.modules['bpy'] = None\n"
            "from walkscript_addon.core.__main__ import main\n"
            f"raise SystemExit(main(['plan', {str(SEED)!r}, '--json']))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["end"] == 10.0


def test_human_table():
    out = run("plan", str(SEED))
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert text.startswith("figure: height 1.70 m, hip height 0.901 m, step width 0.100 m; "
                           "24 fps; 0.000 s to 10.000 s")
    assert "0.00-240.00" in text                  # the walk's frames at 24 fps
    assert "footprints (19):" in text              # 15 walking steps (normative length, issue 17)
    rows = [line.split() for line in text.splitlines() if line[:4].strip().isdigit()
            and len(line.split()) == 11]
    assert [r[1] for r in rows[2:6]] == ["right", "left", "right", "left"]
    assert rows[-1][-2:] == ["0", "0.000"] and rows[-1][8] == "10.000"


def test_json_output_matches_the_contract_and_is_deterministic(tmp_path):
    a = run("plan", str(SEED), "--json", "--fps", "30")
    b = run("plan", str(SEED), "--json", "--fps", "30")
    assert a.returncode == 0 and a.stdout == b.stdout
    data = json.loads(a.stdout)
    assert data["format"] == "walkscript-plan" and data["fps"] == 30.0
    assert data["commands"][0]["end_frame"] == 300.0
    out = tmp_path / "plan.json"
    c = run("plan", str(SEED), "--json", "--fps", "30", "-o", str(out))
    assert c.returncode == 0 and c.stdout == "" and out.read_text() == a.stdout


def test_height_markers_strips_and_stdin(tmp_path):
    markers = tmp_path / "markers.json"
    markers.write_text(json.dumps({"cue": 1.5}))
    text = 'walk from(0,0,0) to(3,0,0) at marker("cue") during 4\n' \
           'walk to(6,0,0) during strip("vo")\n'
    out = run("plan", "-", "--json", "--height", "1.9", "--markers", str(markers),
              "--strips", '{"vo": [6.0, 10.0]}', stdin=text)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["figure"]["height"] == 1.9
    assert [(c["start"], c["end"]) for c in data["commands"]] == [(1.5, 5.5), (6.0, 10.0)]
    assert data["commands"][1]["anchors"] == ['during strip("vo")']


def test_script_error_exits_2_with_the_located_message(tmp_path):
    bad = tmp_path / "bad.walk"
    bad.write_text("walk from(0,0,0) to(5,0,0) during10.0\nwalk to(9,0,0) duringx\n")
    out = run("plan", str(bad))
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.startswith(f"{bad}: line 2, col 16: ")
    too_fast = tmp_path / "fast.walk"
    too_fast.write_text("walk from(0,0,0) to(10,0,0) during 2\n")
    out = run("plan", str(too_fast), "--json")
    assert out.returncode == 2
    assert "line 1, col 29: walk of 10.00 m needs between" in out.stderr


def test_unknown_marker_from_the_cli():
    out = run("plan", "-", "--markers", '{"a": 1, "b": 2}',
              stdin='walk from(0,0,0) to(3,0,0) at marker("c") during 4\n')
    assert out.returncode == 2
    assert 'line 1, col 31: unknown marker "c": known markers: "a", "b"' in out.stderr


@pytest.mark.parametrize("args, message", [
    (["--height", "3.1"], "figure height must be between 0.5 m and 2.5 m"),
    (["--fps", "0"], "--fps must be a positive number"),
    (["--markers", "{not json"], "--markers: expected JSON text or a .json file"),
    (["--strips", '{"s": 3}'], "--strips: 's' must map to [start, end] seconds"),
])
def test_bad_options_exit_1_with_one_line(args, message):
    # exit 2 is for a bad script only (docs: every front end's exit codes)
    out = run("plan", str(SEED), *args)
    assert out.returncode == 1 and message in out.stderr
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr


def test_missing_file_exits_1():
    out = run("plan", "no/such.walk")
    assert out.returncode == 1 and "cannot read no/such.walk" in out.stderr


# --------------------------------------------------------------------------- hardening (issue 10)

def _one_line(out):
    return out.stderr.count("\n") == 1 and "Traceback" not in out.stderr


def test_an_empty_script_is_a_script_error_at_line_1(tmp_path):
    for text in ("", "# only a comment\n\n"):
        f = tmp_path / "empty.walk"
        f.write_text(text)
        out = run("plan", str(f))
        assert out.returncode == 2 and _one_line(out), out.stderr
        assert out.stderr.startswith(f"{f}: line 1, col 1: the script has no commands")


def test_a_file_that_is_not_utf8_exits_1_with_one_line(tmp_path):
    f = tmp_path / "bad.walk"
    f.write_bytes(b"wait 1\n\xff\xfe\n")
    out = run("plan", str(f))
    assert out.returncode == 1 and _one_line(out)
    assert "not UTF-8 text (byte 0xff at offset 7)" in out.stderr


@pytest.mark.parametrize("target, message", [
    ("", "it is a folder"),
    ("missing/plan.txt", "does not exist (outputs never create folders)"),
])
def test_an_output_that_cannot_be_written_exits_1_before_any_work(tmp_path, target, message):
    out = run("plan", str(SEED), "-o", str(tmp_path / target) if target else str(tmp_path))
    assert out.returncode == 1 and _one_line(out) and message in out.stderr
    assert out.stdout == "" and os.listdir(tmp_path) == []


def test_a_read_only_output_is_refused_and_kept(tmp_path):
    target = tmp_path / "plan.txt"
    target.write_text("before")
    target.chmod(0o444)
    out = run("plan", str(SEED), "-o", str(target))
    assert out.returncode == 1 and _one_line(out) and "read-only" in out.stderr
    assert target.read_text() == "before" and sorted(os.listdir(tmp_path)) == ["plan.txt"]


def test_the_output_keeps_its_mode_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "plan.txt"
    target.write_text("before")
    target.chmod(0o640)
    out = run("plan", str(SEED), "-o", str(target))
    assert out.returncode == 0, out.stderr
    assert target.read_text().startswith("figure: height 1.70 m")
    assert (target.stat().st_mode & 0o777) == 0o640 and os.listdir(tmp_path) == ["plan.txt"]


def test_a_bad_option_exits_1_and_debug_is_accepted(tmp_path):
    out = run("plan", str(SEED), "--bogus")
    assert out.returncode == 1 and _one_line(out) and "unrecognized arguments" in out.stderr
    out = run("--debug", "plan", str(SEED), "--json")
    assert out.returncode == 0 and json.loads(out.stdout)["end"] == 10.0


def test_frames_convert_at_the_clis_fps(tmp_path):
    script = tmp_path / "f.walk"
    script.write_text("walk from(0,0,0) to(3,0,0) during 120f\nwait 12f\n")
    out = run("plan", str(script), "--json", "--fps", "30")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert [(c["start"], c["end"]) for c in doc["commands"]] == [(0.0, 4.0), (4.0, 4.4)]
    far = tmp_path / "far.walk"
    far.write_text("walk from(0,0,0) to(3,0,0) during 3\nwait until 400\n")
    out = run("plan", str(far))
    assert out.returncode == 2
    assert out.stderr.strip() == (f"{far}: line 2, col 6: 'until 400' is 400 s, more than 10 "
                                  "times this script's scale (10 s: docs/language.md, Frames "
                                  "and seconds): did you mean '400f' (16.666667 s at 24 fps)? "
                                  "write '400s' to keep seconds")


CAST = ROOT / "examples" / "cast.walk"


def test_a_cast_prints_the_plan_of_the_character_asked_for():
    out = run("plan", str(CAST), "--character", "bob", "--json")
    assert out.returncode == 0, out.stderr
    plan = json.loads(out.stdout)
    assert list(plan)[:5] == ["format", "version", "fps", "character", "figure"]
    assert plan["character"] == "bob" and plan["figure"]["height"] == 1.7
    assert [(c["line"], c["start"], c["end"]) for c in plan["commands"]] == \
        [(11, 0.0, 3.0), (13, 10.0, 18.0)]
    assert [(g["kind"], g["start"]) for g in plan["gestures"]] == [("wave", 4.0)]
    assert plan["cameras"] == []
    alice = json.loads(run("plan", str(CAST), "--character", "alice", "--json").stdout)
    assert alice["figure"]["height"] == 1.62 and alice["end"] == 18.0
    assert "character" not in json.loads(run("plan", str(SEED), "--json").stdout)


@pytest.mark.parametrize("args, message", [
    ((), "has several characters (alice, bob): choose one with --character NAME"),
    (("--character", "carol"), "the script has no character 'carol': its cast is alice, bob"),
])
def test_a_cast_without_a_known_character_exits_1(args, message):
    out = run("plan", str(CAST), *args)
    assert out.returncode == 1 and out.stdout == ""
    assert message in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_a_character_for_a_script_without_a_cast_exits_1():
    out = run("plan", str(SEED), "--character", "bob")
    assert out.returncode == 1 and "declares no characters" in out.stderr
