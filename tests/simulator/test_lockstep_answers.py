"""Pure classification of lockstep answers (no sockets)."""
from contracts.lockstep_codec import ActuatorAnswer
from simulator.lockstep_answers import AnswerTracker, Verdict

OK = (0.5,) * 6


def ans(t, flags=1, controls=OK):
    return ActuatorAnswer(t, controls, 128, flags)


def test_sequence_of_verdicts():
    tr = AnswerTracker(t0_us=0, t0_sent=3)  # tick 0 sent three times (free-wheel)
    assert tr.classify(ans(0), 0) is Verdict.ACCEPT
    assert tr.classify(ans(0), 0) is Verdict.ECHO
    assert tr.classify(ans(0), 1000) is Verdict.ECHO
    assert tr.classify(ans(0), 1000) is Verdict.DUPLICATE  # a 4th answer to 3 copies
    assert tr.classify(ans(1000), 1000) is Verdict.ACCEPT
    assert tr.classify(ans(1000), 2000) is Verdict.DUPLICATE
    assert tr.classify(ans(2000), 2000) is Verdict.ACCEPT
    assert tr.classify(ans(1000), 3000) is Verdict.STALE
    assert tr.classify(ans(4000), 3000) is Verdict.FUTURE


def test_faults():
    tr = AnswerTracker(t0_us=0, t0_sent=1)
    assert tr.classify(ans(0, flags=0), 0) is Verdict.NO_LOCKSTEP
    assert tr.classify(ans(0, controls=(0.5,) * 5 + (float("nan"),)), 0) is Verdict.NON_FINITE
    assert tr.classify(ans(0, controls=(float("inf"),) + (0.5,) * 5), 0) is Verdict.NON_FINITE
    assert not tr.answered_once
    assert all(v.is_fault for v in (Verdict.FUTURE, Verdict.NO_LOCKSTEP, Verdict.NON_FINITE))
    assert not any(v.is_fault for v in (Verdict.ACCEPT, Verdict.ECHO, Verdict.DUPLICATE, Verdict.STALE))
