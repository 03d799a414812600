"""Load held: `vena run` trials against `vena rig-sim` on the real wire (Net F/T RDT over UDP on
loopback, the LAS actuator on a pty) while a CPU hog keeps every core busy. Each trial must end
as on an idle host: success (a clean rig), or the fault a case injects; never a spurious
`axis_fault` or `sensor_timeout`. Prints one line per trial and a summary with the worst cycle
gap (the runner's `max_cycle_gap_ms`) and what the loop got of real-time priority.

Usage: python3 load_trials.py PATH/TO/vena [--trials 50] [--rate HZ] [--no-hog] [--no-rt]
(--rate: the sensor's and the controller's; default: the profile's, rabbit-ear's 20 Hz)
Every wait is bounded; rig-sim and the hog are stopped at the end, also on a failure. Exit 0
when every trial ended as expected.
"""

import argparse
import json
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time

# (rig-sim's fault flags, the stop reason it must cause; None: a clean trial, success)
CASES = [
    ([], None),
    ([], None),
    ([], None),
    ([], None),
    (["--stall-after-s", "0.3"], "sensor_timeout"),
]


def hog(quit_event):
    x = 1
    while not quit_event.is_set():
        for _ in range(10000):
            x = (x * 6364136223846793005) & 0xFFFFFFFFFFFFFFFF


def start_hog():
    quit_event = multiprocessing.Event()
    procs = [multiprocessing.Process(target=hog, args=(quit_event,), daemon=True)
             for _ in range(os.cpu_count() or 2)]
    for p in procs:
        p.start()
    return quit_event, procs


def rig_sim(vena, rate, faults):
    """rig-sim on free ports: the process and its three addresses (read within 20 s)."""
    rate = ["--rate", str(rate)] if rate else []
    rig = subprocess.Popen([vena, "rig-sim", "--netft", "127.0.0.1:0", "--http", "127.0.0.1:0",
                            *rate, *faults],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    found = {}
    deadline = time.monotonic() + 20
    while len(found) < 3 and time.monotonic() < deadline:
        line = rig.stdout.readline()
        if not line:
            break
        key, _, value = line.strip().partition(": ")
        found[key] = value
    if len(found) < 3:
        rig.kill()
        raise RuntimeError(f"rig-sim did not start: {found} {rig.stderr.read()}")
    return rig, found


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("vena")
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--rate", type=int)
    ap.add_argument("--no-hog", action="store_true")
    ap.add_argument("--no-rt", action="store_true")
    args = ap.parse_args()
    load = None if args.no_hog else start_hog()
    failures, gaps, late, priority = [], [], 0, set()
    try:
        time.sleep(0.5)
        for i in range(args.trials):
            faults, expected = CASES[i % len(CASES)]
            rig, addr = rig_sim(args.vena, args.rate, faults)
            try:
                out = tempfile.mkdtemp()
                cmd = [args.vena, "run", "--sensor", addr["netft"].replace("udp://", "netft://"),
                       "--feed", "las://" + addr["feed"],
                       "--no-record", "--json", "--out", os.path.join(out, "run")]
                if args.rate:
                    cmd += ["--rate", str(args.rate)]
                if args.no_rt:
                    cmd.append("--no-rt")
                t0 = time.monotonic()
                run = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
                took = time.monotonic() - t0
            finally:
                rig.kill()
                rig.wait(timeout=10)
            report = json.loads(run.stdout) if run.stdout.strip() else {}
            reason, abort = report.get("stop_reason"), report.get("abort")
            gap = report.get("max_cycle_gap_ms")
            rt = report.get("realtime") or {}
            priority.add("SCHED_FIFO %s" % rt["requested"] if rt.get("fifo") else "none")
            if gap is not None:
                gaps.append(gap)
            late += report.get("late_cycles") or 0
            if expected is None:
                ok = run.returncode == 0 and report.get("outcome") == "success" and abort is None
            else:
                ok = reason == expected or abort == expected
            print(f"{'ok  ' if ok else 'FAIL'} {i + 1:2}: {' '.join(faults) or 'clean':24} "
                  f"{report.get('outcome')} stop {reason} abort {abort}; "
                  f"gap {gap if gap is None else round(gap, 2)} ms, "
                  f"{report.get('late_cycles')} late of {report.get('cycles')}, {took:.1f} s",
                  flush=True)
            if not ok:
                failures.append((i + 1, faults, report.get("outcome"), reason, abort,
                                 run.stderr[-400:]))
    finally:
        if load is not None:
            load[0].set()
            for p in load[1]:
                p.join(timeout=5)
    worst = max(gaps) if gaps else None
    print(f"load: {'hog on %d cores' % (os.cpu_count() or 2) if load else 'none'}; "
          f"real-time priority: {', '.join(sorted(priority))}; "
          f"{args.trials - len(failures)} of {args.trials} as expected; "
          f"worst cycle gap {worst if worst is None else round(worst, 2)} ms; "
          f"{late} late cycles in all", flush=True)
    for f in failures:
        print("failed:", f, flush=True)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
