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
    assert "footprints (18):" in text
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
def test_bad_options_exit_2(args, message):
    out = run("plan", str(SEED), *args)
    assert out.returncode == 2 and message in out.stderr


def test_missing_file_exits_2():
    out = run("plan", "no/such.walk")
    assert out.returncode == 2 and "cannot read no/such.walk" in out.stderr
