"""The footprint planner: the seed example, short/long walks, turns, multi-command scripts,
feasibility errors, beats, figure height and the plan JSON."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from walkscript_addon.core.errors import ScriptError
from walkscript_addon.core.figure import Figure
from walkscript_addon.core.io.plan_json import footprints_from_json, plan_to_json
from walkscript_addon.core.plan.planner import (INIT_WEIGHT, SOLE_CLEARANCE, STOP_WEIGHT, TURN_LIMIT, double_support_fraction, feasible_duration_range, normative_step_length, plan_footsteps, step_time_range)
from walkscript_addon.core.lang.script import parse
from walkscript_addon.core.lang.timeline import fmt_time, resolve

from _plan_checks import (final_pair, plan_violations, planted_together, polygon_gap,
                          right_of, sole_corners, swing_violations)

SEED = "walk from(-5,0,0) to(5,0,0) during10.0 rightfirst\nturn.to(0,0,1)\n"
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def plan_of(text, height=1.70, **kw):
    fig = Figure(height)
    return plan_footsteps(resolve(parse(text), fig, **kw), fig)


def walking_steps(plan, command=0):
    """(footprints, step lengths, step times) of the steps that move the body forward."""
    tc = plan.timeline.commands[command]
    placed = [f for f in plan.footprints if f.command == command]
    out = []
    prev_land = tc.start
    for f in placed:
        if f.speed > 0:
            out.append((f, f.t_land - prev_land))
        prev_land = f.t_land
    return out


# -- the seed ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def seed():
    return plan_of(SEED)


def test_seed_satisfies_every_invariant(seed):
    assert plan_violations(seed) == []


def test_seed_alternates_starting_right(seed):
    feet = [f.foot for f in seed.footprints if f.command == 0]
    assert feet[0] == "right"
    assert all(a != b for a, b in zip(feet, feet[1:]))


def test_seed_first_and_last_pairs_side_by_side(seed):
    w = seed.figure.step_width
    r0, l0 = seed.footprints[0], seed.footprints[1]
    assert (r0.foot, l0.foot) == ("right", "left")
    assert r0.position == pytest.approx((-5.0, 0.0, w / 2), abs=1e-12)   # facing +X: right is +Z
    assert l0.position == pytest.approx((-5.0, 0.0, -w / 2), abs=1e-12)
    assert r0.t_land == l0.t_land == 0.0
    r, l = final_pair(seed, 0)
    assert {r.index, l.index} == {len(seed.footprints) - 1, len(seed.footprints) - 2}
    centre = np.add(r.position, l.position) / 2
    assert np.max(np.abs(centre - (5.0, 0.0, 0.0))) < 1e-6
    assert r.direction == pytest.approx((0.0, 0.0, 1.0), abs=1e-12)
    assert l.direction == pytest.approx((0.0, 0.0, 1.0), abs=1e-12)
    # facing +Z the figure's right is -X
    assert r.position == pytest.approx((5.0 - w / 2, 0.0, 0.0), abs=1e-9)
    assert l.position == pytest.approx((5.0 + w / 2, 0.0, 0.0), abs=1e-9)


def test_seed_ends_exactly_at_ten_seconds_at_rest(seed):
    tc = seed.timeline.commands[0]
    assert abs(tc.end - 10.0) < 1e-9 and seed.timeline.end == tc.end
    r, l = final_pair(seed, 0)
    assert r.t_lift == l.t_lift == r.t_off == l.t_off == tc.end
    last = max(seed.footprints, key=lambda f: f.t_land)
    assert last.t_land < tc.end
    # room for the final double support at the steady speed (Boulic)
    v = max(f.speed for f in seed.footprints)
    rv = v / seed.figure.hip_height
    dc = 1.346 / math.sqrt(rv)
    dds = (0.752 * dc - 0.143) - dc / 2
    assert tc.end - last.t_strike >= dds
    assert tc.end - last.t_land > 0.1


def test_seed_steady_steps_follow_the_normative_step_length(seed):
    p = seed.figure.hip_height
    steps = walking_steps(seed)
    v_steady = max(f.speed for f, _ in steps)
    steady = [f for f, _ in steps if abs(f.speed - v_steady) < 1e-9]
    assert len(steady) >= 5
    placed = [f for f in seed.footprints if f.command == 0]
    xs = {f.index: f.position[0] for f in seed.footprints}
    prev = {f.index: (seed.footprints[f.index - 1]) for f in placed}
    # the normative step length at that speed (Schwartz et al. 2008's classes, issue 17):
    # p 1.085 (v / sqrt(g p))^0.428, the step count being whole
    expected = normative_step_length(v_steady, p)
    assert expected == pytest.approx(1.085 * p * (v_steady / math.sqrt(9.81 * p)) ** 0.428)
    for f in steady:
        length = xs[f.index] - xs[prev[f.index].index]
        assert abs(length - expected) <= 0.05 * expected
    # and the steps are a believable size for 1.70 m at this speed
    assert 0.6 < expected < 0.9 and 1.0 < v_steady < 1.6


def test_step_count_is_the_best_match_to_the_normative_length():
    """The closed-form candidates of _choose_step_count hold the count an exhaustive
    search over every count picks (the step whose length is nearest, in ratio, to the
    normative length at its own speed), over random distances, times, turns and sizes."""
    from walkscript_addon.core.plan.planner import _choose_step_count, _ramp_sums_of, step_match_error
    rng = np.random.default_rng(17)
    n = np.arange(1, 2000)
    for _ in range(300):
        L, T = rng.uniform(0.1, 200.0), rng.uniform(0.5, 250.0)
        extra, p = rng.uniform(1.2, 6.0), rng.uniform(0.3, 1.1)
        extra1 = extra + rng.integers(0, 3)
        sr, sw = _ramp_sums_of(n)
        err = step_match_error(L / sr, T / (sw + np.where(n == 1, extra1, extra)), p)
        got = _choose_step_count(L, T, extra, p, extra1)
        assert err[got - 1] <= err.min() + 1e-9, (L, T, extra, p, got, int(n[np.argmin(err)]))


def test_seed_speed_rises_holds_falls(seed):
    speeds = [f.speed for f, _ in walking_steps(seed)]
    peak = max(speeds)
    i0 = speeds.index(peak)
    i1 = len(speeds) - 1 - speeds[::-1].index(peak)
    assert i0 >= 2 and i1 <= len(speeds) - 3 and i1 - i0 >= 4
    assert all(a < b for a, b in zip(speeds[:i0 + 1], speeds[1:i0 + 1]))
    assert all(abs(s - peak) < 1e-9 for s in speeds[i0:i1 + 1])
    assert all(a > b for a, b in zip(speeds[i1:], speeds[i1 + 1:]))


def centre_of(f, w):
    """The path point a footprint was placed from: its position minus the foot's offset."""
    side = 1.0 if f.foot == "right" else -1.0
    return np.subtract(f.position, side * 0.5 * w * right_of(f.direction))


def test_seed_step_time_times_length_is_constant(seed):
    """The seed's rule t_step * l_step = const holds for every walking step; the first
    step's time also holds the initial weight shift (INIT_WEIGHT steady step times). The
    arrival, which already turns into the end facing, is placed for sole clearance (its
    length in the model, speed * time, keeps the rule; its footprint is moved 5 cm along
    the path, checked in test_turning_arrival_is_moved_only_for_the_soles)."""
    w = seed.figure.step_width
    xs = [centre_of(f, w)[0] for f in seed.footprints]
    steps = walking_steps(seed)
    v = max(f.speed for f, _ in steps)
    steady_time = [tau for f, tau in steps if f.speed == v][0]
    products = []
    for k, (f, tau) in enumerate(steps):
        length = xs[f.index] - xs[f.index - 1]
        if f.direction != (1.0, 0.0, 0.0):          # the turned arrival: its model length
            length = f.speed * tau
        if k == 0:
            tau -= INIT_WEIGHT * steady_time
        products.append(tau * length)
    assert len(products) >= 10
    assert max(products) - min(products) < 1e-9 * max(products)


def test_seed_contact_windows_and_boulic_split(seed):
    p = seed.figure.hip_height
    for f in seed.footprints:
        assert f.t_strike <= f.t_land < f.t_lift <= f.t_off
    # a steady step's double support matches Boulic's fraction at its true speed
    steps = walking_steps(seed)
    v = max(f.speed for f, _ in steps)
    mid = [f for f, _ in steps if f.speed == v][2]
    nxt = seed.footprints[mid.index + 1]
    prev = seed.footprints[mid.index - 1]
    tau = nxt.t_land - mid.t_land
    ds = prev.t_off - mid.t_strike        # from this heel strike to the trailing toe-off
    phi = float(double_support_fraction(v / p))
    assert ds == pytest.approx(phi * tau, rel=1e-9)
    cycle = 2 * tau
    stance = mid.t_off - mid.t_strike
    assert 0.58 <= stance / cycle <= 0.68


# -- distances and durations ---------------------------------------------------------------

@pytest.mark.parametrize("text", [
    "walk from(0,0,0) to(0.3,0,0) during 2.0",
    "walk from(0,0,0) to(0,0,1.5) during 2.5 leftfirst",
    "walk from(2,0,3) to(-1,0,-1) during 6.0\nturn.to(1,0,1)",
    "walk from(0,0,0) to(500,0,0) during 600",
    "walk from(0,0,0) to(10,0,0) during 10\nturn.to(-1,0,0)",           # 180 deg end facing
])
def test_walks_short_and_long_arrive_exactly(text):
    plan = plan_of(text)
    assert plan_violations(plan) == []
    tc = plan.timeline.commands[-1]
    r, l = final_pair(plan, tc.index)
    assert r.t_lift == tc.end and max(f.t_land for f in plan.footprints) < tc.end


def test_a_0_3_m_walk_is_one_step_and_a_close():
    plan = plan_of("walk from(0,0,0) to(0.3,0,0) during 2.0")
    placed = [f for f in plan.footprints if f.command == 0]
    assert [f.foot for f in placed] == ["right", "left"]
    assert placed[0].position[0] == pytest.approx(0.3, abs=1e-12)


def test_500_m_walk_in_600_s():
    plan = plan_of("walk from(0,0,0) to(500,0,0) during 600")
    steps = walking_steps(plan)
    assert 600 < len(steps) < 900
    v = max(f.speed for f, _ in steps)
    assert 0.8 < v < 0.9   # a slow, steady 0.83 m/s average walk


def test_180_degree_end_facing_turns_in_steps_within_the_limit():
    plan = plan_of("walk from(0,0,0) to(10,0,0) during 10\nturn.to(-1,0,0)")
    assert plan_violations(plan) == []
    r, l = final_pair(plan, 0)
    assert r.direction == pytest.approx((-1.0, 0.0, 0.0), abs=1e-12)
    turning = [f for f in plan.footprints if f.command == 0 and f.speed == 0]
    assert len(turning) >= 4       # 180 deg at <= 45 deg per step, plus the close


def test_standalone_turn_steps_on_the_spot():
    plan = plan_of("walk from(1,0,1) to(1,0,4) during 4\nturn.to(0,0,-1) during 3 leftfirst")
    assert plan_violations(plan) == []
    placed = [f for f in plan.footprints if f.command == 1]
    assert placed[0].foot == "left"
    w = plan.figure.step_width
    for f in placed[-2:]:          # the final pair about the spot
        assert math.dist(f.position, (1.0, 0.0, 4.0)) == pytest.approx(w / 2, abs=1e-12)
    for f in placed[:-2]:          # the others step out as far as their soles need
        assert w / 2 <= math.dist(f.position, (1.0, 0.0, 4.0)) < 0.25
    assert all(f.speed == 0.0 for f in placed)
    assert len(placed) == 5        # ceil(180/45) turning steps and the close


def test_long_standalone_turn_adds_steps_but_keeps_steps_walkable():
    plan = plan_of("turn.to(1,0,0) during 6")
    placed = [f for f in plan.footprints if f.command == 0]
    _, slow = step_time_range(plan.figure.hip_height)
    assert len(placed) >= math.ceil(6 / slow - INIT_WEIGHT - STOP_WEIGHT)
    lands = [0.0] + [f.t_land for f in placed]
    assert max(np.diff(lands)[1:]) <= slow + 1e-12     # the first also holds the weight shift
    assert plan_violations(plan) == []


def test_walk_whose_start_facing_differs_turns_into_its_first_steps():
    """Issue 12 changed this (it was: 180 deg on the spot first, four steps of 45 deg, then
    a walk from rest): an about-face that has no room for a step turn's lead-in arc is a
    spin turn of three quick steps (60 deg each at most from rest, TURN_LIMIT_REST), and
    the walk goes on from there without starting over (its first step the second ramp
    step), so it needs less time than before."""
    plan = plan_of("walk from(0,0,0) to(3,0,0) during 4\nwalk to(0,0,0) during 5")
    assert plan_violations(plan) == []
    second = [f for f in plan.footprints if f.command == 1]
    assert [f.speed for f in second[:3]] == [0.0] * 3
    heads = [math.degrees(math.atan2(f.direction[0], f.direction[2])) for f in second[:3]]
    assert heads == pytest.approx([30.0, -30.0, -90.0])
    assert second[3].speed > 0
    old_min = 6.5          # what the turn on the spot of 4 x 45 deg needed for 6 m
    lo, _ = feasible_duration_range(6.0, Figure(), math.pi, 0.0)
    assert lo < 6.0 < old_min


# -- multi-command scripts -------------------------------------------------------------------

STROLL = (EXAMPLES / "stroll.walk").read_text()


def _example_inputs(name):
    """The scene inputs an example needs: talk.walk's sound strip "line01" with the
    synthetic voice of scripts/talk_demo.py, placed as the demo places it."""
    if name != "talk.walk":
        return {}
    import sys
    sys.path.insert(0, str(EXAMPLES.parent / "scripts"))
    import talk_demo
    from walkscript_addon.core.audio.envelope import rms_envelope
    start = (talk_demo.STRIP_FRAME - 1) / 24.0
    return {"strips": {"line01": (start, start + 5.0)},
            "audio": {"line01": rms_envelope(talk_demo.synthetic_voice(), talk_demo.RATE,
                                             start)}}


def test_examples_plan_cleanly():
    from walkscript_addon.core.pipeline import generate_cast
    for path in sorted(EXAMPLES.glob("*.walk")):
        text = path.read_text()
        if parse(text).cast:              # each character's plan (examples/cast.walk)
            plans = [g.plan for g in generate_cast(text, with_motion=False).members]
        else:
            plans = [plan_of(text, **_example_inputs(path.name))]
        for plan in plans:
            assert plan_violations(plan) == [], path.name


def test_final_pair_of_one_command_starts_the_next_without_duplicates():
    plan = plan_of(STROLL)
    tl = plan.timeline
    placed = {tc.index: [f for f in plan.footprints if f.command == tc.index]
              for tc in tl.commands}
    assert len(plan.footprints) == 2 + sum(len(v) for v in placed.values())
    moving = [tc for tc in tl.commands if tc.kind != "wait"]
    for a, b in zip(moving, moving[1:]):
        r, l = final_pair(plan, a.index)
        # the same footprints stand through any wait and lift only in the next command
        for f in (r, l):
            assert f.t_off > b.start and f.t_lift > b.start
            assert f.t_off <= b.end
        first_next = placed[b.index][0]
        assert first_next.t_strike > min(r.t_off, l.t_off)


def test_waits_keep_the_feet_planted():
    plan = plan_of("walk from(0,0,0) to(2,0,0) during 3\nwait 2\nwalk to(4,0,0) at 6 during 3")
    r, l = final_pair(plan, 0)
    assert r.t_lift > 6.0 and l.t_lift > 6.0     # through the wait and the gap
    assert not [f for f in plan.footprints if f.command == 1]
    assert plan_violations(plan) == []


def test_script_of_only_waits_stands_on_the_initial_pair():
    plan = plan_of("wait 2\nwait until 5")
    assert len(plan.footprints) == 2
    assert all(f.t_lift == f.t_off == 5.0 for f in plan.footprints)


# -- feasibility ---------------------------------------------------------------------------

def test_too_fast_names_the_feasible_range():
    with pytest.raises(ScriptError) as info:
        plan_of("walk from(0,0,0) to(10,0,0) during 2.0")
    e = info.value
    assert (e.line, e.col) == (1, 29)
    lo, hi = feasible_duration_range(10.0)
    assert e.message.startswith(f"walk of 10.00 m needs between {math.ceil(lo * 100) / 100:.2f} s "
                                f"and {math.floor(hi * 100) / 100:.2f} s; got 2 s")
    assert "Froude number" in e.message and "running" in e.message


def test_too_slow_names_the_feasible_range():
    with pytest.raises(ScriptError) as info:
        plan_of("walk from(0,0,0) to(10,0,0) until 400s")
    e = info.value
    assert (e.line, e.col) == (1, 29)
    assert "walk of 10.00 m needs between" in e.message and "got 400 s" in e.message
    assert "below the slowest walk" in e.message


@pytest.mark.parametrize("distance", [0.3, 1.5, 10.0, 123.4])
def test_the_feasible_range_is_truthful(distance):
    lo, hi = feasible_duration_range(distance)
    assert lo < hi
    text = "walk from(0,0,0) to({},0,0) during {!r}"
    for t in (lo * (1 + 1e-6), math.sqrt(lo * hi), hi * (1 - 1e-6)):
        assert plan_violations(plan_of(text.format(distance, t))) == []
    for t in (lo * (1 - 1e-3), hi * (1 + 1e-3)):
        with pytest.raises(ScriptError, match="needs between"):
            plan_of(text.format(distance, t))


def test_turns_narrow_the_range():
    lo0, hi0 = feasible_duration_range(5.0)
    lo1, hi1 = feasible_duration_range(5.0, Figure(), math.pi, 0.0)
    lo2, hi2 = feasible_duration_range(5.0, Figure(), math.pi, math.pi / 2)
    assert lo2 > lo1 > lo0 and hi2 > hi1 > hi0
    with pytest.raises(ScriptError, match=r"walk of 5.00 m with its turns needs between"):
        plan_of(f"walk from(0,0,0) to(0,0,5) during 5\nwalk to(0,0,0) during {lo1 * 0.99!r}")


def test_turn_on_the_spot_too_fast():
    with pytest.raises(ScriptError) as info:
        plan_of("turn.to(0,0,-1) during 0.8")
    e = info.value
    assert (e.line, e.col) == (1, 17)
    assert e.message.startswith("turn on the spot of 180 deg needs at least ")
    assert "5 steps" in e.message and "got 0.8 s" in e.message


# -- figure height ------------------------------------------------------------------------

@pytest.mark.parametrize("h", [0.4, 2.6, float("nan"), float("inf"), -1.7])
def test_height_outside_the_human_range_is_rejected(h):
    with pytest.raises(ValueError, match="figure height must be between 0.5 m and 2.5 m"):
        Figure(h)


def test_height_scales_the_steps():
    text = "walk from(0,0,0) to(12,0,0) during 10"
    short, tall = plan_of(text, 1.5), plan_of(text, 2.0)
    assert plan_violations(short) == [] and plan_violations(tall) == []
    assert len(walking_steps(tall)) < len(walking_steps(short))
    assert tall.figure.hip_height == pytest.approx(0.53 * 2.0)
    r, l = final_pair(tall, 0)
    assert math.dist(r.position, l.position) == pytest.approx(0.10 * 2.0 / 1.70)


# -- beats -------------------------------------------------------------------------------

def natural_beats(text):
    """t_land of every footfall but the closing one, as planned without beats."""
    plan = plan_of(text)
    placed = [f for f in plan.footprints if f.command == 0]
    return plan, [f.t_land for f in placed[:-1]]


def beat_script(text, times):
    markers = {f"beat{i:02d}": t for i, t in enumerate(times)}
    return plan_of(text + ' steps on markers("beat*")', markers=markers), markers


def test_natural_beats_reproduce_the_plan():
    text = "walk from(0,0,0) to(6,0,0) during 6"
    plain, beats = natural_beats(text)
    plan, _ = beat_script(text, beats)
    assert plan_violations(plan) == []
    a = [f for f in plain.footprints if f.command == 0]
    b = [f for f in plan.footprints if f.command == 0]
    assert np.allclose([f.position for f in a], [f.position for f in b], atol=1e-9, rtol=0)
    assert [f.t_land for f in b[:-1]] == beats


def test_footfalls_land_exactly_on_irregular_beats():
    text = "walk from(0,0,0) to(4,0,0) during 6"
    beats = [0.9, 1.55, 2.1, 2.6, 3.15, 3.7, 4.3, 5.0]
    plan, _ = beat_script(text, beats)
    assert plan_violations(plan) == []
    placed = [f for f in plan.footprints if f.command == 0]
    assert len(placed) == len(beats) + 1
    assert all(abs(f.t_land - t) <= 1e-9 for f, t in zip(placed, beats))
    r, l = final_pair(plan, 0)
    assert np.max(np.abs(np.add(r.position, l.position) / 2 - (4, 0, 0))) < 1e-6
    assert r.t_lift == 6.0


def test_beats_with_turns_count_the_turning_steps():
    text = "walk from(0,0,0) to(4,0,0) during 7\nturn.to(0,0,1)"
    plain, beats = natural_beats(text)
    plan, _ = beat_script(text.split("\n")[0], beats)
    # without the end turn the same beats mean more walking steps; still valid
    assert plan_violations(plan) == []
    text2 = text.replace("\n", ' steps on markers("b*")\n')
    plan2 = plan_of(text2, markers={f"b{i}": t for i, t in enumerate(beats)})
    assert plan_violations(plan2) == []
    assert [f.t_land for f in plan2.footprints if f.command == 0][:-1] == beats


def test_a_beat_too_soon_is_named():
    text = "walk from(0,0,0) to(6,0,0) during 6"
    _, beats = natural_beats(text)
    beats[4] = beats[3] + 0.12
    with pytest.raises(ScriptError) as info:
        beat_script(text, beats)
    assert (info.value.line, info.value.col) == (1, 37)
    assert info.value.message.startswith(f"beat 5 at {fmt_time(beats[4])} s comes too soon")
    assert "comes too soon" in info.value.message and "Froude" in info.value.message


def test_a_beat_too_late_is_named():
    text = "walk from(0,0,0) to(3,0,0) during 12"
    beats = [1.0, 1.7, 2.3, 10.0]
    with pytest.raises(ScriptError) as info:
        beat_script(text, beats)
    assert "beat 4 at 10 s comes too late" in info.value.message


def test_the_last_beat_must_leave_time_to_close():
    text = "walk from(0,0,0) to(3,0,0) during 4"
    with pytest.raises(ScriptError) as info:
        beat_script(text, [1.0, 1.7, 2.4, 3.1, 3.9])
    assert "the last beat at 3.9 s leaves 0.100 s to bring the feet together" in \
        info.value.message


def test_too_few_beats_for_the_turns():
    text = "walk from(0,0,0) to(3,0,0) during 6\nwalk to(0,0,0) during 6"
    with pytest.raises(ScriptError) as info:
        plan_of(text + ' steps on markers("b*")', markers={"b1": 7.0, "b2": 8.0})
    assert "2 beat(s) inside this walk" in info.value.message
    assert "at least 5 steps on beats" in info.value.message


# -- JSON ----------------------------------------------------------------------------------

def test_plan_json_contract(seed):
    data = plan_to_json(seed, 24.0)
    assert data["format"] == "walkscript-plan" and data["version"] == 2   # 2: paths, headings
    assert data["fps"] == 24.0
    assert data["figure"] == {"height": 1.7, "hip_height": 0.53 * 1.7, "step_width": 0.1}
    assert data["start"] == 0.0 and data["end"] == 10.0
    (c,) = data["commands"]
    assert c["kind"] == "walk" and c["line"] == 1 and c["start_frame"] == 0.0
    assert c["end_frame"] == 240.0 and c["from"] == [-5.0, 0.0, 0.0] and c["to"] == [5.0, 0, 0]
    assert c["end_facing"] == [0.0, 0.0, 1.0] and c["first_foot"] == "right"
    assert c["footprints"] == list(range(2, len(seed.footprints)))
    f = data["footprints"][0]
    assert list(f) == ["index", "foot", "position", "direction", "heading", "t_strike",
                       "t_land", "t_lift", "t_off", "command", "speed", "gait"]
    assert c["path"]["kind"] == "straight" and c["path"]["points"] == [[-5.0, 0.0, 0.0],
                                                                      [5.0, 0.0, 0.0]]
    assert c["path"]["s"] == [0.0, 10.0] and c["path"]["t"][0] == 0.0
    assert footprints_from_json(json.loads(json.dumps(data))) == seed.footprints


def test_plan_json_is_deterministic():
    a = json.dumps(plan_to_json(plan_of(STROLL), 30.0), indent=2)
    b = json.dumps(plan_to_json(plan_of(STROLL), 30.0), indent=2)
    assert a == b


def test_plan_json_frames_at_ntsc_rate():
    plan = plan_of('walk from(0,0,0) to(3,0,0) during strip("s")', strips={"s": (2.0, 5.0)})
    data = plan_to_json(plan, 30000 / 1001)
    c = data["commands"][0]
    assert c["start_frame"] == 2.0 * 30000 / 1001 and c["anchors"] == ['during strip("s")']


def test_plan_json_rejects_bad_input(seed):
    with pytest.raises(ValueError, match="fps must be a positive number"):
        plan_to_json(seed, 0)
    with pytest.raises(ValueError, match="not a WalkScript plan"):
        footprints_from_json({"format": "other"})
    with pytest.raises(ValueError, match="unsupported plan version 7"):
        footprints_from_json({"format": "walkscript-plan", "version": 7})


def test_zero_length_walk_with_a_turn_steps_on_the_spot():
    plan = plan_of("walk from(1,0,1) to(1,0,1) during 2.5\nturn.to(-1,0,0)")
    assert plan_violations(plan) == []
    placed = [f for f in plan.footprints if f.command == 0]
    assert len(placed) == 3 and all(f.speed == 0.0 for f in placed)   # 45, 90, close
    w = plan.figure.step_width
    assert all(math.dist(f.position, (1, 0, 1)) == pytest.approx(w / 2) for f in placed[1:])
    assert math.dist(placed[0].position, (1, 0, 1)) > w / 2     # stepped out for its sole


def test_a_short_walk_too_quick_for_any_cadence():
    with pytest.raises(ScriptError) as info:
        plan_of("walk from(0,0,0) to(0.3,0,0) during 0.9")
    e = info.value
    lo, hi = feasible_duration_range(0.3)
    assert e.message.startswith(f"walk of 0.30 m needs between {math.ceil(lo * 100) / 100:.2f} s "
                                f"and {math.floor(hi * 100) / 100:.2f} s; got 0.9 s: "
                                "its steps would take ")
    assert "quicker than walking allows (a steady step takes at least 0.401 s)" in e.message


def test_beats_with_a_start_turn():
    text = "walk from(0,0,0) to(3,0,0) during 4\nwalk to(3,0,3) at 5 during 5"
    plain = plan_of(text)
    beats = [f.t_land for f in plain.footprints if f.command == 1][:-1]
    markers = {f"b{i}": t for i, t in enumerate(beats)}
    plan = plan_of(text + ' steps on markers("b*")', markers=markers)
    assert plan_violations(plan) == []
    second = [f for f in plan.footprints if f.command == 1]
    assert second[0].speed == 0.0 and second[1].speed == 0.0       # 90 deg on the spot first
    assert [f.t_land for f in second[:-1]] == beats


@pytest.mark.parametrize("foot, sign", [("left", 1.0), ("right", -1.0)])
def test_an_about_face_turns_toward_the_first_foot(foot, sign):
    plan = plan_of(f"turn.to(0,0,-1) during 3 {foot}first")
    first = [f for f in plan.footprints if f.command == 0][0]
    # heading 0 (+Z) turning left (heading up) points the first footprint toward +X
    assert math.atan2(first.direction[0], first.direction[2]) == pytest.approx(sign * math.pi / 4)
    assert plan_violations(plan) == []


# -- sole clearance ---------------------------------------------------------------------------

def min_gaps(plan):
    """(turned, parallel): the smallest sole gaps of footprints planted together, for
    pairs at an angle and for parallel pairs."""
    fig = plan.figure
    turned, parallel = [], []
    for r in plan.for_foot("right"):
        for l in plan.for_foot("left"):
            if planted_together(r, l):
                gap = polygon_gap(sole_corners(r, fig), sole_corners(l, fig))
                (parallel if np.allclose(r.direction, l.direction, atol=1e-12)
                 else turned).append(gap)
    return min(turned, default=math.inf), min(parallel)


@pytest.mark.parametrize("text", [
    (EXAMPLES / "turn.walk").read_text(),
    SEED,
    "walk from(0,0,0) to(10,0,0) during 10\nturn.to(-1,0,0)",
    "walk from(0,0,0) to(10,0,0) during 10 leftfirst\nturn.to(-1,0,0)",
    "walk from(0,0,0) to(3,0,0) during 4\nwalk to(0,0,0) during 5",
    "turn.to(0,0,-1) during 2.5 rightfirst",
    "turn.to(1,0,1) during 2",
    STROLL,
])
def test_soles_planted_together_keep_clear(text):
    """Turned pairs are exactly SOLE_CLEARANCE apart where the geometry needed a move (the
    planner adds no more than that along the pair's bisector normal, so the nearest points
    are at least that far), never less; parallel pairs keep the standing gap."""
    plan = plan_of(text)
    assert plan_violations(plan) == []
    assert swing_violations(plan) == []
    turned, parallel = min_gaps(plan)
    fig = plan.figure
    assert turned >= SOLE_CLEARANCE - 1e-9
    assert parallel == pytest.approx(fig.step_width - fig.foot_width, abs=1e-9)


def test_turning_soles_are_moved_by_exactly_what_they_need():
    """About-face on the spot: a turning pair that had to move is left with exactly
    SOLE_CLEARANCE between the soles' extents along its bisector normal; the tightest pair
    is exactly that far apart, no pair nearer, none moved far beyond need (< 3 cm)."""
    plan = plan_of("turn.to(0,0,-1) during 2.5 leftfirst")
    turned, _ = min_gaps(plan)
    assert turned == pytest.approx(SOLE_CLEARANCE, abs=1e-9)
    fig = plan.figure
    placed = [f for f in plan.footprints if f.command == 0]
    before = {"right": plan.footprints[0], "left": plan.footprints[1]}
    gaps = []
    for f in placed[:-1]:
        other = before["left" if f.foot == "right" else "right"]
        gaps.append(polygon_gap(sole_corners(f, fig), sole_corners(other, fig)))
        before[f.foot] = f
    assert len(gaps) == 4 and all(SOLE_CLEARANCE - 1e-9 <= g for g in gaps), gaps
    assert sorted(gaps)[2] < 0.03, gaps      # the toe-in pairs and the tight toe-out one


def test_the_old_turn_about_the_spot_is_caught():
    """The invariant is not vacuous: the turning pair of a 45 deg turn placed about the
    spot (ankles at +-w/2 along each foot's right, as before the sole clearance) overlaps."""
    from walkscript_addon.core.plan.footprints import Footprint
    fig = Figure()
    w = fig.step_width
    h = math.radians(45.0)
    left = Footprint(1, "left", (w / 2 * math.cos(h), 0.0, -w / 2 * math.sin(h)),
                     (math.sin(h), 0.0, math.cos(h)), 1.0, 1.1, 1.5, 1.6, 0, 0.0)
    right = Footprint(0, "right", (-w / 2, 0.0, 0.0), (0.0, 0.0, 1.0), 0.0, 0.0, 2.0, 2.0,
                      -1, 0.0)
    assert planted_together(left, right)
    assert polygon_gap(sole_corners(left, fig), sole_corners(right, fig)) == 0.0


def test_a_45_degree_turn_takes_two_turning_steps():
    """One turning step would leave the start pair's standing foot and the end pair's
    turned foot planted together, both fixed, overlapping: two steps of 22.5 deg."""
    plan = plan_of("turn.to(1,0,1) during 2")
    placed = [f for f in plan.footprints if f.command == 0]
    assert len(placed) == 3
    heads = [math.degrees(math.atan2(f.direction[0], f.direction[2])) for f in placed]
    assert heads == pytest.approx([22.5, 45.0, 45.0])
    with pytest.raises(ScriptError) as info:
        plan_of("turn.to(1,0,1) during 1.2")
    assert info.value.message.startswith("turn on the spot of 45 deg needs at least 1.31 s "
                                         "(3 steps of at least 0.40 s")


def test_a_one_step_walk_ending_turned_turns_on_the_spot():
    """A one-step walk keeps its arrival square and turns on the spot (its arrival and the
    standing foot would otherwise both be fixed); longer walks turn with the arrival."""
    plan = plan_of("walk from(0,0,0) to(0.2,0,0) during 3\nturn.to(1,0,1)")
    assert plan_violations(plan) == []
    placed = [f for f in plan.footprints if f.command == 0]
    assert [f.speed > 0 for f in placed] == [True, False, False]
    assert placed[0].direction == (1.0, 0.0, 0.0)
    lo, hi = feasible_duration_range(0.2, Figure(), 0.0, -math.pi / 4)
    for T in (lo * 1.0001, hi * 0.9999):
        assert plan_violations(plan_of(f"walk from(0,0,0) to(0.2,0,0) during {T!r}\n"
                                       f"turn.to(1,0,1)")) == []


def test_turning_arrival_is_moved_only_for_the_soles(seed):
    """The seed's arrival turns 45 deg into the end facing, planted together with the end
    pair's first foot (turned 90 deg on the spot), whose sole it would overlap: it steps
    out along the normal of the pair's bisector, by exactly what leaves SOLE_CLEARANCE
    between the soles. (Which foot arrives follows the step count: with the normative
    step length, issue 17, the seed walks 15 steps and the right foot arrives, behind and
    outside the end pair's left foot; with Boulic's 14 the left one did, 5 cm ahead.)"""
    arrival, turned = seed.footprints[-3], seed.footprints[-2]
    assert planted_together(arrival, turned)
    h = math.radians(45.0)
    w = seed.figure.step_width
    side = 1.0 if arrival.foot == "right" else -1.0
    plain = np.array([5.0, 0.0, 0.0]) + side * w / 2 * right_of((math.sin(h), 0.0, math.cos(h)))
    moved = np.subtract(arrival.position, plain)[[0, 2]]
    a = math.atan2(arrival.direction[0], arrival.direction[2])
    b = math.atan2(turned.direction[0], turned.direction[2])
    mid = 0.5 * (a + b)
    along = np.array([math.sin(mid), math.cos(mid)])
    assert abs(moved @ along) < 1e-9 and 0.03 < np.linalg.norm(moved) < 0.25
    gap = polygon_gap(sole_corners(arrival, seed.figure), sole_corners(turned, seed.figure))
    assert gap == pytest.approx(SOLE_CLEARANCE, abs=1e-6)


def test_beats_a_one_step_walk_cannot_end_turned():
    """With beats the walking steps are what is left after the turning steps; one walking
    step ending turned would need its turn on the spot (one more beat), so it asks for it."""
    text = 'walk from(0,0,0) to(0.4,0,0) during 3 steps on markers("b*")\nturn.to(0,0,1)'
    with pytest.raises(ScriptError) as info:
        plan_of(text, markers={"b1": 1.0, "b2": 1.8})
    assert info.value.message == ("2 beat(s) inside this walk, but walking 0.40 m with its "
                                  "turns takes at least 3 steps on beats")
    plan = plan_of(text, markers={"b1": 1.0, "b2": 1.8, "b3": 2.3})
    assert plan_violations(plan) == []
    assert [f.t_land for f in plan.footprints if f.command == 0][:-1] == [1.0, 1.8, 2.3]


def test_closing_swing_passes_a_turned_arrival():
    """A slow short walk ending 45 deg turned: the arrival toes in across the closing foot's
    way; the footprint it leaves steps out so the straight ankle path misses that sole."""
    text = "walk from(0,0,0) to(1.2,0,0) during 5.5\nturn.to(1,0,1)"
    plan = plan_of(text)
    assert plan_violations(plan) == [] and swing_violations(plan) == []
    trailing = plan.footprints[-3]
    w = plan.figure.step_width
    assert trailing.foot == "left" and trailing.position[2] < -w / 2 - 0.05   # stepped out
    arrival = plan.footprints[-2]        # its model step ends on `to`: progress unchanged
    length = arrival.speed * (arrival.t_land - trailing.t_land)
    assert trailing.position[0] == pytest.approx(1.2 - length, abs=1e-9)


def test_repeated_turns_replay_the_same_footprints_as_planned_afresh(monkeypatch):
    """A turn on the spot equal to an earlier one (same duration, facings, first foot and
    feet relative to it) reuses the earlier one's footprint places (planner._TurnReplay):
    the plan is the one planned turn by turn, away from the origin and after a walk too."""
    from walkscript_addon.core.plan import planner
    fig = Figure()
    text = ("walk from(3.7,0,-2.1) to(5.2,0,-2.1) during 3\n"
            + "turn.to(0,0,1) during 1.6\nturn.to(1,0,0) during 1.6\n" * 4
            + "turn.to(-1,0,0) during 2.5\nwait 1\nturn.to(1,0,0) during 2.5 leftfirst\n" * 2)
    tl = resolve(parse(text), fig)
    hits = []
    apply = planner._TurnReplay.apply
    monkeypatch.setattr(planner._TurnReplay, "apply",
                        lambda self, *a: hits.append(1) or apply(self, *a))
    replayed = plan_footsteps(tl, fig)
    assert len(hits) >= 4                    # (the repeated turns were replayed)
    calls = []
    monkeypatch.setattr(planner, "_TurnReplay", lambda *a: calls.append(a) or None)
    fresh = plan_footsteps(tl, fig)          # (no replay: every turn placed again)
    assert len(calls) == sum(tc.kind == "turn" for tc in tl.commands)
    assert len(replayed.footprints) == len(fresh.footprints)
    for a, b in zip(replayed.footprints, fresh.footprints):
        assert (a.foot, a.command) == (b.foot, b.command)
        assert np.allclose(a.position, b.position, rtol=0, atol=1e-12)
        assert a.direction == b.direction
        assert (a.t_strike, a.t_land, a.t_lift, a.t_off) == (b.t_strike, b.t_land,
                                                             b.t_lift, b.t_off)
    assert plan_violations(replayed) == []
