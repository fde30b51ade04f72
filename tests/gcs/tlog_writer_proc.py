"""Test helper process: writes HEARTBEAT records to a tlog forever (until killed), printing
"ready N" after every 50 records so the test knows how far it got."""
import sys

from contracts.ground.dialect import mavlink2
from gcs.tlog import TLOG_EPOCH_US, TlogWriter


def main(path: str) -> None:
    mav = mavlink2.MAVLink(None, srcSystem=3, srcComponent=1)
    with TlogWriter(path) as w:
        k = 0
        while True:
            msg = mavlink2.MAVLink_system_time_message(0, k)   # time_boot_ms = k
            w.write(TLOG_EPOCH_US + k * 1000, bytes(msg.pack(mav)), 1_000_000 + k)
            k += 1
            if k % 50 == 0:
                print(f"ready {k}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
