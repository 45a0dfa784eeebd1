"""Clearance between characters (core/plan/clearance.py): body radius, the exact centre
track from the footprints, and the refusal of two bodies passing through each other, on
real plans of the single-character pipeline."""
import bisect
import math
import re

import numpy as np
import pytest

from walkscript_addon.core.errors import ScriptError
from walkscript_addon.core.figure import Figure
from walkscript_addon.core.pipeline import generate
from walkscript_addon.core.plan import clearance
from walkscript_addon.core.plan.clearance import (SHOULDER_WIDTH, body_radius, centre_track,
                                                   check_clearance, closest_approach)

ALONG_X = "walk from(-5,0,0) to(5,0,0) during 10"
ALONG_Z = "walk from(0,0,-5) to(0,0,5) during 10"


def plan(text, height=1.70):
    return generate(text, height=height, with_motion=False).plan


def refusal(*members):
    with pytest.raises(ScriptError) as info:
        check_clearance(members)
    return info.value


def numbers(message):
    """(distance, closest time, entry time) the message states."""
    m = re.search(r"come (\S+) m apart at (\S+) s, .* from (\S+) s on", message)
    assert m, message
    return tuple(float(v) for v in m.groups())


# --- an independent reference: one foot's ground position by the footprints.py rule ---

def foot_at(prints, t):
    """Planted on a footprint over [t_strike, t_off], linear from one t_off to the
    foot's next t_strike, standing before the first and after the last."""
    offs = [f.t_off for f in prints]
    k = bisect.bisect_left(offs, t)
    if k == len(prints):
        return np.array(prints[-1].position)[[0, 2]]
    f = prints[k]
    if t >= f.t_strike or k == 0:
        return np.array(f.position)[[0, 2]]
    p = prints[k - 1]
    s = (t - p.t_off) / (f.t_strike - p.t_off)
    return (1 - s) * np.array(p.position)[[0, 2]] + s * np.array(f.position)[[0, 2]]


def centre_at(pl, t):
    left = sorted(pl.for_foot("left"), key=lambda f: f.t_strike)
    right = sorted(pl.for_foot("right"), key=lambda f: f.t_strike)
    return 0.5 * (foot_at(left, t) + foot_at(right, t))


def brute_closest(a, b, end, samples=40001):
    """The closest approach by dense sampling of the reference centres, then a
    golden-section search around the best sample (a sample alone is off by the square
    of the sampling step, far more than 1e-9)."""
    dist = lambda t: float(np.linalg.norm(centre_at(a, t) - centre_at(b, t)))
    ts = np.linspace(0.0, end, samples)
    ds = [dist(t) for t in ts]
    k = int(np.argmin(ds))
    lo, hi = ts[max(k - 1, 0)], ts[min(k + 1, samples - 1)]
    g = (math.sqrt(5) - 1) / 2
    for _ in range(200):
        m1, m2 = hi - g * (hi - lo), lo + g * (hi - lo)
        if dist(m1) <= dist(m2):
            hi = m2
        else:
            lo = m1
    return min(ds[k], dist(0.5 * (lo + hi)))


# --- body_radius ---

def test_body_radius_is_half_the_shoulder_width_of_docs_gait():
    assert SHOULDER_WIDTH == 0.259
    assert body_radius(Figure(1.70)) == pytest.approx(0.5 * 0.259 * 1.70, rel=1e-12)
    assert body_radius(Figure(1.5)) == pytest.approx(0.19425, rel=1e-12)


# --- centre_track ---

def test_centre_track_matches_the_footprint_rule_everywhere():
    pl = plan(ALONG_X)
    times, xz = centre_track(pl)
    assert np.all(np.diff(times) > 0)
    assert len(times) <= 2 * len(pl.footprints)
    for t in np.linspace(-1.0, 11.0, 1201):
        got = [np.interp(t, times, xz[:, 0]), np.interp(t, times, xz[:, 1])]
        assert np.allclose(got, centre_at(pl, t), atol=1e-12), t


def test_centre_starts_between_the_initial_pair_and_holds_in_double_stance():
    pl = plan("wait 2\n" + ALONG_X)
    times, xz = centre_track(pl)
    initial = [f for f in pl.footprints if f.command == -1]
    assert len(initial) == 2 and all(f.t_strike == 0.0 for f in initial)
    mid = 0.5 * (np.array(initial[0].position) + np.array(initial[1].position))[[0, 2]]
    assert times[0] == 0.0 and np.allclose(xz[0], mid, atol=1e-12)
    both_planted = min(f.t_off for f in initial)   # > 2: the wait stands on them
    assert both_planted > 2.0
    for t in np.linspace(0.0, both_planted, 50):
        assert np.allclose([np.interp(t, times, xz[:, 0]), np.interp(t, times, xz[:, 1])],
                           mid, atol=1e-12)
    final = [f for f in pl.footprints if f.t_off == pl.timeline.end]
    assert len(final) == 2
    end_mid = 0.5 * (np.array(final[0].position) + np.array(final[1].position))[[0, 2]]
    assert np.allclose(xz[-1], end_mid, atol=1e-12)


def test_a_planted_foot_stays_on_its_footprint_through_its_stance():
    pl = plan(ALONG_X)
    times, xz = centre_track(pl)
    for foot, other in (("left", "right"), ("right", "left")):
        others = sorted(pl.for_foot(other), key=lambda f: f.t_strike)
        for f in pl.for_foot(foot):
            for t in np.linspace(f.t_strike, f.t_off, 7):
                centre = [np.interp(t, times, xz[:, 0]), np.interp(t, times, xz[:, 1])]
                planted = 2 * np.array(centre) - foot_at(others, t)
                assert np.allclose(planted, np.array(f.position)[[0, 2]], atol=1e-9), (f, t)


# --- check_clearance ---

def test_crossing_walks_at_the_same_time_are_refused_naming_both():
    alice = plan("# alice\n" + ALONG_X)                 # line 2, col 1
    bob = plan("# bob\n\n\n  " + ALONG_Z)                # line 4, col 3
    err = refusal(("alice", alice), ("bob", bob))
    msg = err.message
    assert "\n" not in msg
    assert "alice's walk on line 2" in msg and "bob's walk on line 4" in msg
    assert (err.line, err.col) == (4, 3)
    dist, t_close, t_enter = numbers(msg)
    assert dist < 0.01 and abs(t_close - 5.0) < 0.5 and t_enter < t_close
    # the overlap begins exactly when the centres are the bodies' need apart
    gap = lambda t: np.linalg.norm(centre_at(alice, t) - centre_at(bob, t))
    need = 2 * body_radius(Figure(1.70))
    assert gap(t_enter) == pytest.approx(need, abs=1e-5) and gap(t_enter - 0.01) > need
    assert "their bodies need 0.440 m" in msg
    assert "start one after the other (e.g. 'at alice.line(2).end')" in msg


@pytest.mark.parametrize("second", ["walk from(0,0,-5) to(0,0,5) at 10 during 10",
                                    "wait 10\nwalk from(0,0,-5) to(0,0,5) during 10"])
def test_the_same_walks_one_after_the_other_are_fine(second):
    alice, bob = plan(ALONG_X), plan(second)
    check_clearance([("alice", alice), ("bob", bob)])
    # bob stood at his start, 5 m off alice's path, while she walked
    dist, _ = closest_approach(alice, bob)
    assert dist == pytest.approx(5.0, abs=0.06)


def test_standing_before_the_first_command_still_takes_up_room():
    alice = plan(ALONG_X)
    bob = plan("walk from(2,0,0) to(2,0,5) at 10 during 10")    # waits on alice's path
    err = refusal(("alice", alice), ("bob", bob))
    assert "bob standing before the walk on line 1" in err.message
    assert "part their paths (bob stands there)" in err.message


@pytest.mark.parametrize("gap, ok", [(1.0, True), (0.3, False)])
def test_parallel_walks(gap, ok):
    alice, bob = plan(ALONG_X), plan(f"walk from(-5,0,{gap}) to(5,0,{gap}) during 10")
    if ok:
        check_clearance([("alice", alice), ("bob", bob)])
    else:
        assert numbers(refusal(("alice", alice), ("bob", bob)).message)[0] == 0.3


def test_a_character_standing_in_the_path_is_refused():
    alice = plan(ALONG_X)
    err = refusal(("alice", alice), ("bob", plan("wait 20")))          # at the origin
    assert "bob standing through the wait on line 1" in err.message
    err = refusal(("bob", plan("wait 2")), ("alice", alice))           # done by then
    assert "bob standing after the wait on line 1" in err.message
    assert err.message.startswith("bob standing")


def test_fast_runs_crossing_are_refused_between_coarse_samples_exactly():
    a = plan("run from(-10,0,0) to(10,0,0) during 8")
    b = plan("run from(0.3,0,-10) to(0.3,0,10) during 8")
    need = 2 * body_radius(Figure(1.70))
    # a check sampling every 0.5 s (from 0, 0.05 or 0.1 s) sees them step past each other
    ta, xa = centre_track(a)
    tb, xb = centre_track(b)
    for phase in (0.0, 0.05, 0.1):
        t = np.arange(phase, 8.0, 0.5)
        gap = np.hypot(np.interp(t, ta, xa[:, 0]) - np.interp(t, tb, xb[:, 0]),
                       np.interp(t, ta, xa[:, 1]) - np.interp(t, tb, xb[:, 1]))
        assert gap.min() > need
    dist, t_close = closest_approach(a, b)
    brute = brute_closest(a, b, 8.0)
    assert dist <= brute * (1 + 1e-9)
    assert dist == pytest.approx(brute, rel=1e-9)
    assert dist < need
    err = refusal(("a", a), ("b", b))
    shown, shown_t, _ = numbers(err.message)
    assert shown == pytest.approx(dist, abs=5e-4) and shown_t == pytest.approx(t_close, abs=1e-6)


def test_the_exact_minimum_matches_brute_force_for_crossing_walks():
    a, b = plan(ALONG_X), plan("walk from(0.2,0,-5) to(0.7,0,5) during 9")
    dist, _ = closest_approach(a, b)
    assert dist == pytest.approx(brute_closest(a, b, 10.0), rel=1e-9)


@pytest.mark.parametrize("order", [(1.5, 1.9), (1.9, 1.5)])
def test_the_threshold_adds_both_heights(order):
    h1, h2 = order
    need = 0.5 * 0.259 * (1.5 + 1.9)            # 0.4403: the sum of both radii
    for gap, ok in ((0.42, False), (0.46, True)):
        a = plan(ALONG_X, height=h1)
        b = plan(f"walk from(-5,0,{gap}) to(5,0,{gap}) during 10", height=h2)
        if ok:      # a rule on the taller (0.49 m) would refuse this
            check_clearance([("a", a), ("b", b)])
        else:       # a rule on the shorter (0.39 m) or on the first would pass this
            msg = refusal(("a", a), ("b", b)).message
            assert f"their bodies need {need:.3f} m" in msg


def test_the_first_conflict_in_time_is_reported_not_the_deepest():
    # alice passes bob, who stands 0.38 m off her path (shallow, ~3 s); bob then steps
    # onto it and alice walks back through him (deep, ~17 s)
    alice = plan(ALONG_X + "\nwalk to(-5,0,0) during 10")
    bob = plan("walk from(-2,0,-3) to(-2,0,-0.38) during 3\nwait 2\nwalk to(-2,0,0) during 2")
    assert closest_approach(alice, bob)[0] < 0.01
    err = refusal(("alice", alice), ("bob", bob))
    dist, t_close, t_enter = numbers(err.message)
    assert dist == pytest.approx(0.38, abs=1e-3) and t_enter < t_close < 5.0
    assert "bob standing through the wait on line 2" in err.message
    assert err.line == 2


@pytest.mark.parametrize("carol_x, pair", [(-3, ("alice", "carol")), (3, ("alice", "bob"))])
def test_the_pair_whose_conflict_comes_first_is_reported(carol_x, pair):
    alice, bob = plan(ALONG_X), plan(ALONG_Z)                   # cross at ~4.9 s
    # carol stands on alice's path until 12 s: alice reaches her at ~2 s (x = -3) or
    # ~8 s (x = 3)
    carol = plan(f"walk from({carol_x},0,0) to({carol_x},0,-4) at 12 during 4")
    msg = refusal(("alice", alice), ("bob", bob), ("carol", carol)).message
    named = {n for n in ("alice", "bob", "carol") if re.search(rf"\b{n}\b", msg.split(":")[0])}
    assert named == set(pair), msg


def test_cost_is_linear_in_the_footprints():
    a = plan("walk from(-300,0,0) to(300,0,0) during 600")
    b = plan("walk from(-300,0,2) to(300,0,2) during 600")
    check_clearance([("a", a), ("b", b)])
    ta, tb = centre_track(a)[0], centre_track(b)[0]
    assert len(ta) <= 2 * len(a.footprints) and len(tb) <= 2 * len(b.footprints)
    merged = clearance._Approach(centre_track(a), centre_track(b), 600.0)
    assert len(merged.t) <= 2 * (len(a.footprints) + len(b.footprints)) + 2
    assert len(a.footprints) > 900          # a long walk: a quadratic pass would show


def test_the_module_does_not_need_bpy():
    import subprocess
    import sys
    code = ("import sys; sys.modules['bpy'] = None\n"
            "import walkscript_addon.core.plan.clearance as c; print(c.SHOULDER_WIDTH)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=__file__.rsplit("/tests/", 1)[0])
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "0.259"
