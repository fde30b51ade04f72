"""Ground-station link loss (autopilot/ground/link_loss.py): PX4's COM_DL_LOSS_T rule on the
link's wall clock, times passed in."""
from autopilot.ground.link_loss import GcsLinkMonitor, LinkLost, LinkRegained


def test_no_loss_before_the_first_heartbeat():
    m = GcsLinkMonitor()
    assert m.poll(1e6, 10.0) is None


def test_lost_once_at_the_timeout_and_regained_by_the_next_heartbeat():
    m = GcsLinkMonitor()
    assert m.heard(100.0) is None
    assert m.poll(109.99, 10.0) is None
    lost = m.poll(110.0, 10.0)
    assert isinstance(lost, LinkLost) and lost.silent_s == 10.0
    assert m.poll(120.0, 10.0) is None          # once
    assert isinstance(m.heard(125.0), LinkRegained)
    assert m.heard(126.0) is None
    assert m.poll(135.5, 10.0) is None          # measured from the last heartbeat: 9.5 s
    assert isinstance(m.poll(136.0, 10.0), LinkLost)


def test_a_shorter_timeout_set_meanwhile_applies_at_once():
    m = GcsLinkMonitor()
    m.heard(0.0)
    assert m.poll(3.0, 10.0) is None
    assert isinstance(m.poll(3.0, 2.0), LinkLost)   # COM_DL_LOSS_T changed by PARAM_SET
