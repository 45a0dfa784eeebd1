"""The walk-script parser: the seed and every construct of the language."""
from walkscript_addon.core.script import Script, Timing, Walk, parse

SEED = "walk from(-5,0,0) to(5,0,0) during10.0 rightfirst\nturn.to(0,0,1)\n"
SEED_SCRIPT = Script((Walk(to=(5.0, 0.0, 0.0), start=(-5.0, 0.0, 0.0),
                           timing=Timing(during=10.0), first_foot="right",
                           end_facing=(0.0, 0.0, 1.0)),))


def test_seed_parses_exactly():
    assert parse(SEED) == SEED_SCRIPT


def test_seed_with_space_after_during():
    assert parse(SEED.replace("during10.0", "during 10.0")) == SEED_SCRIPT
