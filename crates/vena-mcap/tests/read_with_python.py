"""`vena trials export --mcap` read back with the official Python reader (PyPI `mcap`).

Records a closed-loop run, a small cohort and an imported trace (its clock starting before 0)
into a fresh database, exports them as MCAP (one trial, and `--all`), and checks that every
sample and every event is in the file with the values of `vena trials export --json` and
`vena trials show --json`, at the log time of its `t_s`, with the trial's metadata; and the robot
for Foxglove's 3D panel: the URDF on `/robot_description`, the chain's frames at every sample.

    python read_with_python.py path/to/vena
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from mcap.reader import make_reader


def vena(binary, *args, cwd):
    out = subprocess.run([binary, *args], cwd=cwd, check=True, capture_output=True)
    return out.stdout


def read(path):
    """The file's messages by topic, (log_time, message) in log-time order, and metadata."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        by_topic = {}
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            assert schema.encoding == "jsonschema", schema.encoding
            assert json.loads(schema.data)["type"] == "object"
            assert channel.message_encoding == "json"
            by_topic.setdefault(channel.topic, []).append(
                (message.log_time, json.loads(message.data))
            )
        metadata = [m.metadata for m in reader.iter_metadata() if m.name == "vena.trial"]
    return by_topic, metadata


WRENCH = ["t_s", "fx_n", "fy_n", "fz_n", "tx_nmm", "ty_nmm", "tz_nmm"]
FEED = ["t_s", "depth_mm", "axis_mm", "command_mm_s"]
FRAMES = {"x_carriage", "y_carriage", "z_carriage", "yaw_link", "end_effector", "feed_carriage",
          "ft_sensor", "needle_tip"}


def check_robot_description(by_topic):
    """The URDF, once, at log time 0."""
    description = by_topic.get("/robot_description", [])
    assert len(description) == 1 and description[0][0] == 0, description
    assert '<robot name="paper-robot">' in description[0][1]["data"]


def present(sample, keys):
    """The fields of an exported sample a channel carries, those it has a value for."""
    return {k: sample[k] for k in keys if sample.get(k) is not None}


def ns(t_s, offset_s):
    return max(0, round((t_s + offset_s) * 1e9))


def check_trial(by_topic, meta, prefix, exported, shown):
    """One trial's channels and metadata against `trials export --json` and `trials show --json`."""
    samples = exported["samples"]
    offset = float(meta["log_time_offset_s"])
    assert offset == max(0.0, -min([s["t_s"] for s in samples] + [e["t_s"] for e in shown["events"]] + [0.0]))
    wrench = by_topic.get(prefix + "/wrench", [])
    assert len(wrench) == len(samples), (prefix, len(wrench), len(samples))
    for (log_time, m), s in zip(wrench, samples):
        assert m == present(s, WRENCH), (m, s)
        assert log_time == ns(s["t_s"], offset), (log_time, s)
    feed = by_topic.get(prefix + "/feed", [])
    expected_feed = [present(s, FEED) for s in samples]
    assert [m for _, m in feed] == [m for m in expected_feed if len(m) > 1]
    # The phase channel holds each change; replayed, it gives every sample's phase.
    changes = [m for _, m in by_topic.get(prefix + "/phase", [])]
    replayed, current, i = [], None, 0
    for s in samples:
        if i < len(changes) and changes[i]["t_s"] == s["t_s"] and s["phase"] is not None:
            current = changes[i]["phase"]
            i += 1
        replayed.append(current if s["phase"] is not None else None)
    assert i == len(changes), (i, len(changes))
    assert replayed == [s["phase"] for s in samples]
    events = by_topic.get(prefix + "/events", [])
    # Each message is the record's event, as `trials show --json` lists it.
    key = lambda e: (e["t_s"], json.dumps(e, sort_keys=True))
    assert sorted(key(m) for _, m in events) == sorted(key(e) for e in shown["events"])
    for log_time, m in events:
        assert log_time == ns(m["t_s"], offset)
    # The robot's frames (foxglove.FrameTransforms) at every sample, the feed at its axis.
    tf = by_topic.get(prefix + "/tf", [])
    assert len(tf) == len(samples), (prefix, len(tf), len(samples))
    feed_m = 0.0
    for (log_time, m), s in zip(tf, samples):
        assert log_time == ns(s["t_s"], offset), (log_time, s)
        edges = {t["child_frame_id"]: t for t in m["transforms"]}
        assert set(edges) == FRAMES, edges.keys()
        if s.get("axis_mm") is not None:
            feed_m = s["axis_mm"] * 1e-3
        assert abs(edges["feed_carriage"]["translation"]["x"] - feed_m) < 1e-12, (m, s)
    assert meta["id"] == str(shown["id"])
    assert meta["kind"] == shown["kind"]
    assert meta["samples"] == str(len(samples))
    assert json.loads(meta["config"]) == shown["config"]
    if shown["outcome"] is not None:
        assert meta["outcome"] == shown["outcome"]
    if shown["metrics"] is not None:
        assert json.loads(meta["metrics"]) == shown["metrics"]
    return len(samples), len(events)


def check_impedance(binary):
    """A run with the confirmation channel: its readings on `/vena/impedance`, about 100 a
    second, in time order; each verdict change the record lists (a `confirmation` event) is one
    of them, with the same impedance and verdict, at the log time of its `t_s`. A trial without
    the channel has no such topic (checked in main)."""
    with tempfile.TemporaryDirectory() as d:
        vena(binary, "run", "--confirm", "gate", "--db", "t.db", "--out", "run", cwd=d)
        (trial,) = json.loads(vena(binary, "trials", "list", "--json", "--db", "t.db", cwd=d))["trials"]
        shown = json.loads(vena(binary, "trials", "show", str(trial["id"]), "--json", "--db", "t.db", cwd=d))
        vena(binary, "trials", "export", str(trial["id"]), "--mcap", "--out", "t.mcap", "--db", "t.db", cwd=d)
        by_topic, _ = read(Path(d, "t.mcap"))
        readings = by_topic["/vena/impedance"]
        times = [m["t_s"] for _, m in readings]
        assert times == sorted(times)
        span = times[-1] - times[0]
        assert abs(len(readings) / span - 100) < 5, (len(readings), span)
        for log_time, m in readings:
            assert log_time == ns(m["t_s"], 0.0), (log_time, m)
            assert m["verdict"] in ("blood", "tissue", "unknown"), m
            assert m["verdict"] == "unknown" or m["impedance_ohm"] > 0, m
        changes = [e for e in shown["events"] if e["kind"] == "confirmation"]
        assert [c["verdict"] for c in changes][:3] == ["unknown", "tissue", "blood"], changes
        by_t = {m["t_s"]: m for _, m in readings}
        for c in changes:
            m = by_t[c["t_s"]]
            assert m["verdict"] == c["verdict"] and m.get("impedance_ohm") == c.get("impedance_ohm"), (m, c)
        return len(readings)


def main():
    binary = str(Path(sys.argv[1]).resolve())
    with tempfile.TemporaryDirectory() as d:
        vena(binary, "run", "--db", "t.db", "--out", "run", cwd=d)
        vena(binary, "cohort", "--db", "t.db", "--trials", "3", "--seed", "4", cwd=d)
        trace = Path(d, "bench.csv")
        trace.write_text("t_s,fz_n,depth_mm\n-0.5,0.1,0.2\n-0.25,0.3,0.4\n0.125,0.05,\n")
        vena(binary, "trials", "import", "bench.csv", "--label", "bench", "--db", "t.db", cwd=d)
        ids = [r["id"] for r in json.loads(vena(binary, "trials", "list", "--json", "--db", "t.db", cwd=d))["trials"]]
        ids.reverse()  # oldest first, as --all writes them
        assert len(ids) >= 5, ids
        exported = {i: json.loads(vena(binary, "trials", "export", str(i), "--json", "--db", "t.db", cwd=d)) for i in ids}
        shown = {i: json.loads(vena(binary, "trials", "show", str(i), "--json", "--db", "t.db", cwd=d)) for i in ids}

        run = exported[ids[0]]["samples"]
        assert all(s.get("fx_n") is not None and s.get("command_mm_s") is not None for s in run), "a run records it all"
        counts = [0, 0]
        for i in (ids[0], ids[-1]):  # the run, the import
            vena(binary, "trials", "export", str(i), "--mcap", "--out", f"{i}.mcap", "--db", "t.db", cwd=d)
            by_topic, metadata = read(Path(d, f"{i}.mcap"))
            assert set(by_topic) <= {"/vena/wrench", "/vena/feed", "/vena/phase", "/vena/events",
                                     "/vena/tf", "/robot_description"}, by_topic.keys()
            check_robot_description(by_topic)
            assert len(metadata) == 1
            n, e = check_trial(by_topic, metadata[0], "/vena", exported[i], shown[i])
            counts[0] += n
            counts[1] += e
        assert float(read(Path(d, f"{ids[-1]}.mcap"))[1][0]["log_time_offset_s"]) == 0.5

        vena(binary, "trials", "export", "--all", "--mcap", "--out", "all.mcap", "--db", "t.db", cwd=d)
        by_topic, metadata = read(Path(d, "all.mcap"))
        assert [m["id"] for m in metadata] == [str(i) for i in ids]
        check_robot_description(by_topic)
        for i, meta in zip(ids, metadata):
            n, e = check_trial(by_topic, meta, f"/vena/trial/{i}", exported[i], shown[i])
            counts[0] += n
            counts[1] += e
        readings = check_impedance(binary)
        print(
            f"mcap: {len(ids)} trials, {counts[0]} samples and {counts[1]} events read back with the Python reader; "
            f"{readings} impedance readings of a gated run"
        )


if __name__ == "__main__":
    main()
