#!/usr/bin/env python3
"""A stand-in console script for the graph runner tests: prints its argv,
then behaves as told by --mode: 'run' (until SIGINT/SIGTERM, exit 0),
'fail' (exit 3 after 0.3 s), 'stubborn' (ignores SIGINT)."""
import signal
import sys
import time

mode = "run"
for i, a in enumerate(sys.argv):
    if a == "--mode":
        mode = sys.argv[i + 1]
print("argv:", " ".join(sys.argv[1:]), flush=True)
stop = False


def handler(signum, _f):
    global stop
    print(f"got signal {signum}", flush=True)
    stop = True


signal.signal(signal.SIGTERM, handler)
signal.signal(signal.SIGINT, signal.SIG_IGN if mode == "stubborn" else handler)
t0 = time.monotonic()
while not stop:
    if mode == "fail" and time.monotonic() - t0 > 0.3:
        print("failing on purpose", flush=True)
        sys.exit(3)
    time.sleep(0.01)
print("clean exit", flush=True)
