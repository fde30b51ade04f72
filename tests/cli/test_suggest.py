"""The nearest valid names to a typed one (contracts/suggest.py)."""
from __future__ import annotations

from contracts.suggest import close_names, did_you_mean


def test_nearest_first_ties_in_the_given_order_and_none_when_nothing_is_close():
    names = ["ATT_C1_R", "ATT_C1_P", "ATT_C1_Y", "TRIG_LAMBDA", "TRIG_LAMBDA_Y"]
    assert close_names("ATT_C1", names) == ["ATT_C1_R", "ATT_C1_P", "ATT_C1_Y"]
    assert did_you_mean("TRIG_LAMDA", names) == " (did you mean TRIG_LAMBDA?)"           # the far ones dropped
    assert did_you_mean("uplaod", ["upload", "download", "land"]) == " (did you mean upload?)"
    assert did_you_mean("att_c1_r", names) == " (did you mean ATT_C1_R?)"      # case only: the one answer
    assert did_you_mean("ZZZ", names) == ""
    assert did_you_mean("sede", ["seed", "seed", "name"]) == " (did you mean seed?)"   # no repeats
