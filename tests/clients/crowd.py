#!/usr/bin/env python3
"""A crowd of outside consumers of a strapnav run's solution, with the official iceoryx2 binding.

Opens N subscribers of `strapnav/nav/solution` (the C layout and settings of docs/clients.md,
nothing of strapnav), reads until every one of them has COUNT solutions, prints `ready` and
reads on until its standard input closes (so another consumer can try to join meanwhile), then
prints one line per subscriber: `sub K: n N, first_seq A, last_seq B, gaps G` (G: solutions
missing between the first and the last it received).

    python3 tests/clients/crowd.py PREFIX --subscribers N --count COUNT [--root DIR]

A subscriber the service refuses ends it with `refused K: <the binding's error>` and exit 3.
"""

import argparse
import ctypes
import sys
import threading

import iceoryx2 as iox2

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2] / "docs" / "examples"))
from follow import NavSolution  # noqa: E402  the documented layout, not a second copy

MARKERS = 1 | 2 | 4  # END, HEARTBEAT, HELLO carry no data


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("prefix")
    ap.add_argument("--root")
    ap.add_argument("--subscribers", type=int, required=True)
    ap.add_argument("--count", type=int, required=True)
    a = ap.parse_args()
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(a.prefix)
    config.global_cfg.root_path = iox2.Path.new(a.root or f"/tmp/strapnav/{a.prefix}/")
    node = iox2.NodeBuilder.new().config(config).create(iox2.ServiceType.Ipc)
    name = iox2.ServiceName.new("strapnav/nav/solution")
    service = node.service_builder(name).publish_subscribe(NavSolution).open()
    wake = node.service_builder(name).event().open().listener_builder().create()
    subs = []
    for k in range(a.subscribers):
        try:
            subs.append(service.subscriber_builder().create())
        except Exception as e:  # the binding raises its own error types
            print(f"refused {k}: {type(e).__name__}: {e}", flush=True)
            return 3
    seqs = [[] for _ in subs]

    def drain():
        for k, s in enumerate(subs):
            while (m := s.receive()) is not None:
                c = m.payload().contents
                if not c.flags & MARKERS:
                    seqs[k].append(c.seq)

    while min(len(s) for s in seqs) < a.count:
        wake.timed_wait(iox2.Duration.from_millis(200))  # a deadline: a wake-up can be lost
        drain()
    print("ready", flush=True)
    closed = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), closed.set()), daemon=True).start()
    while not closed.is_set():  # reading on until the caller closes the standard input
        wake.timed_wait(iox2.Duration.from_millis(200))
        drain()
    for k, s in enumerate(seqs):
        gaps = sum(b - a - 1 for a, b in zip(s, s[1:]) if b > a + 1)
        print(f"sub {k}: n {len(s)}, first_seq {s[0]}, last_seq {s[-1]}, gaps {gaps}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
