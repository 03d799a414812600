"""The module against the `vena` CLI: the same inputs give the same numbers, bad input the
same message (as ValueError), and the work runs with the GIL released."""

import csv
import math
import re
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import vena

POSES = [
    {},
    {"profile": "pork-phantom", "pitch_deg": 20.0, "speed_mm_s": 5.0, "rate_hz": 1000.0, "seed": 3},
    {"profile": "rabbit-ear", "yaw_deg": 10.0, "roll_deg": 45.0, "seed": 7},
]

FLAGS = {"pitch_deg": "--pitch", "yaw_deg": "--yaw", "roll_deg": "--roll", "speed_mm_s": "--speed",
         "rate_hz": "--rate", "profile": "--profile", "seed": "--seed"}


def flags(pose):
    return [x for k, v in pose.items() for x in (FLAGS[k], v)]


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_profiles_are_the_clis(cli):
    lines = [f"{p['name']:<14} {p['description']}" for p in vena.profiles()]
    assert len(lines) == 3
    assert "\n".join(lines) + "\n" == cli.run("profiles").stdout


@pytest.mark.parametrize("pose", POSES)
def test_simulate_gives_the_clis_report_and_trace(cli, pose):
    report = cli.json("simulate", "--json", "--out", "sim", *flags(pose))
    result = vena.simulate(**pose)
    trace = result.pop("trace")
    del report["trace_csv"], report["force_svg"]
    assert result == report
    rows = read_csv(cli.cwd / "sim" / "trace.csv")
    assert len(rows) == report["samples"] == len(trace["t_s"])
    # trace.csv rounds (t_s to 6 decimals, forces to 4, torques to 3, impedance to 1); the arrays do not.
    for column, decimals in [("t_s", 6), ("depth_mm", 4), ("fx_n", 4), ("fy_n", 4), ("fz_n", 4),
                             ("tx_nmm", 3), ("ty_nmm", 3), ("tz_nmm", 3), ("feed_mm", 4), ("true_fz_n", 5),
                             ("impedance_ohm", 1)]:
        values = trace[column]
        assert isinstance(values, np.ndarray) and values.dtype == np.float64
        np.testing.assert_allclose(values, [float(r[column]) for r in rows], rtol=0, atol=0.51 * 10**-decimals,
                                   err_msg=column)
    assert trace["stage"] == [r["stage"] for r in rows]
    assert trace["layer"] == [r["layer"] for r in rows]


@pytest.mark.parametrize("detector", ["default", "paper", "sudden-drop"])
@pytest.mark.parametrize("vein_depth_mm", [None, 2.0])
def test_detect_finds_the_clis_events(cli, detector, vein_depth_mm):
    cli.run("simulate", "--out", "sim", "--profile", "pork-phantom", "--rate", "1000", "--seed", "2")
    trace = cli.cwd / "sim" / "trace.csv"
    args = ["detect", trace, "--json", "--detector", detector]
    if vein_depth_mm is not None:
        args += ["--vein-depth-mm", vein_depth_mm]
    expected = cli.json(*args)["events"]
    rows = read_csv(trace)
    t_s = np.array([float(r["t_s"]) for r in rows])
    events = vena.detect(t_s, [float(r["fz_n"]) for r in rows], detector=detector,
                         depth_mm=[float(r["depth_mm"]) for r in rows], vein_depth_mm=vein_depth_mm)
    assert expected, "the phantom's entry is detected"
    assert [e.pop("kind") for e in events] == ["detection"] * len(events)
    assert events == expected


def test_evaluate_gives_the_clis_numbers(cli):
    args = dict(profile="rabbit-ear", trials=40, seed=5, detectors=["paper", "sudden-drop"], rate_hz=500.0)
    expected = cli.json("evaluate", "--json", "--profile", "rabbit-ear", "--trials", 40, "--seed", 5,
                        "--detector", "paper", "--detector", "sudden-drop", "--rate", 500)
    assert vena.evaluate(**args) == expected


def test_the_store_reads_as_vena_trials(cli):
    cli.run("run", "--db", "t.db", "--out", "run")
    (cli.cwd / "bench.csv").write_text("t_s,fz_n\n0.0,0.1\n0.5,0.3\n")
    cli.run("trials", "import", "bench.csv", "--label", "bench", "--db", "t.db")
    store = vena.Store(str(cli.cwd / "t.db"))
    assert store.trials() == cli.json("trials", "list", "--json", "--db", "t.db")["trials"]
    for filters, flags in [({"kind": "import"}, ["--kind", "import"]), ({"outcome": "success"}, ["--outcome", "success"]),
                           ({"label": "bench"}, ["--label", "bench"]), ({"profile": "rabbit-ear", "kind": "run"},
                                                                         ["--profile", "rabbit-ear", "--kind", "run"])]:
        listed = cli.json("trials", "list", "--json", "--db", "t.db", *flags)["trials"]
        assert store.trials(**filters) == listed, filters
    assert len(store.trials(kind="import")) == 1
    with pytest.raises(ValueError, match="unknown outcome 'great'"):
        store.trials(outcome="great")
    for trial in store.trials():
        i = trial["id"]
        assert store.show(i) == cli.json("trials", "show", i, "--json", "--db", "t.db")
        expected = cli.json("trials", "export", i, "--json", "--db", "t.db")["samples"]
        samples = store.samples(i)
        assert samples["t_s"].tolist() == [s["t_s"] for s in expected]
        assert samples["fz_n"].tolist() == [s["fz_n"] for s in expected]
        for key in ["depth_mm", "fx_n", "fy_n", "tx_nmm", "ty_nmm", "tz_nmm", "axis_mm", "command_mm_s"]:
            assert [None if math.isnan(x) else x for x in samples[key]] == [s.get(key) for s in expected], key
        assert samples["phase"] == [s["phase"] for s in expected]


def test_bad_input_raises_value_error_with_the_clis_message(cli):
    (cli.cwd / "nan.csv").write_text("t_s,fz_n\n0,0.1\n0.001,NaN\n")
    cases = [
        (lambda: vena.simulate(pitch_deg=99.0), ["simulate", "--pitch", 99, "--out", "x"]),
        (lambda: vena.simulate(speed_mm_s=0.0), ["simulate", "--speed", 0, "--out", "x"]),
        (lambda: vena.simulate(profile="no-such"), ["simulate", "--profile", "no-such", "--out", "x"]),
        (lambda: vena.detect([0.0], [0.1], detector="psychic"), ["detect", "nan.csv", "--detector", "psychic"]),
        (lambda: vena.detect([0.0], [0.1], vein_depth_mm=1e9), ["detect", "nan.csv", "--vein-depth-mm", 1e9]),
        (lambda: vena.evaluate(trials=0), ["evaluate", "--trials", 0]),
        (lambda: vena.evaluate(depth_bias_mm=11.0), ["evaluate", "--depth-bias-mm", 11]),
        (lambda: vena.Store(str(cli.cwd / "none.db")), ["trials", "list", "--db", cli.cwd / "none.db"]),
    ]
    for call, args in cases:
        with pytest.raises(ValueError) as e:
            call()
        assert str(e.value) == cli.error(*args), args
    # Whole numbers out of range (a negative seed) are ValueError too, as documented, not
    # OverflowError; a float is still a TypeError.
    for call, says in [
        (lambda: vena.simulate(seed=-1), "--seed -1 is out of range: must be 0..18446744073709551615"),
        (lambda: vena.simulate(seed=2**64), "--seed 18446744073709551616 is out of range"),
        (lambda: vena.evaluate(trials=-5), "--trials -5 is out of range"),
        (lambda: vena.evaluate(seed=-2), "--seed -2 is out of range"),
    ]:
        with pytest.raises(ValueError, match=re.escape(says)):
            call()
    with pytest.raises(TypeError):
        vena.simulate(seed=1.5)
    # A trace's own checks, said as for the file (row i is line i + 2), prefixed there by its name.
    with pytest.raises(ValueError) as e:
        vena.detect([0.0, 0.001], [0.1, float("nan")])
    assert cli.error("detect", "nan.csv") == f"trace nan.csv: {e.value}"
    with pytest.raises(ValueError, match="the columns must be as long"):
        vena.detect([0.0, 1.0], [0.1])
    (cli.cwd / "ok.csv").write_text("t_s,fz_n\n0,0.1\n")
    cli.run("trials", "import", "ok.csv", "--label", "x", "--db", "t.db")
    with pytest.raises(ValueError) as e:
        vena.Store(str(cli.cwd / "t.db")).samples(99)
    assert str(e.value) == cli.error("trials", "export", 99, "--db", "t.db")


def test_the_gil_is_released_while_it_works():
    """Another Python thread runs while an evaluation is in Rust."""
    times = {}

    def work():
        times["start"] = time.perf_counter()
        vena.evaluate(trials=400, seed=2)
        times["end"] = time.perf_counter()

    worker = threading.Thread(target=work)
    ticks = []
    worker.start()
    while worker.is_alive() and len(ticks) < 5_000_000:
        ticks.append(time.perf_counter())
    worker.join()
    start, end = times["start"], times["end"]
    inside = [t for t in ticks if start + 0.1 * (end - start) < t < end - 0.1 * (end - start)]
    assert end - start > 0.01, "the evaluation took time"
    assert len(inside) > 100, f"{len(inside)} ticks of the main thread during {end - start:.3f} s in Rust"


def test_the_readmes_example_runs(tmp_path, monkeypatch):
    """The README's matplotlib example, as written there, draws its figure."""
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    section = readme[readme.index("## Use from Python"):]
    code = section[section.index("```python\n") + len("```python\n"):]
    code = code[:code.index("```")]
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "insertion.png").stat().st_size > 10_000


RUNS = [
    {},
    {"profile": "rabbit-ear", "seed": 1},
    {"profile": "pork-phantom", "pitch_deg": 20.0, "speed_mm_s": 5.0, "rate_hz": 1000.0, "detector": "sudden-drop"},
]

RUN_FLAGS = {**FLAGS, "detector": "--detector"}


@pytest.mark.parametrize("request_", RUNS)
def test_run_is_the_clis_closed_loop_trial_in_the_records_shape(cli, request_):
    """`vena.run` goes through the CLI's trial session: its metrics are `vena run --json`'s, and
    recorded with `db`, it is the record `Store.show` reads back."""
    args = [x for k, v in request_.items() for x in (RUN_FLAGS[k], v)]
    report = cli.json("run", "--json", "--no-record", "--out", "run", *args)
    result = vena.run(**request_)
    assert result["id"] is None and result["kind"] == "run"
    assert result["outcome"] == report["outcome"]
    metrics = result["metrics"]
    for key, value in metrics.items():
        assert report[key] == value, key
    assert result["config"]["detector"] == report["detector"]
    assert result["config"]["rate_hz"] == report["rate_hz"]
    kinds = [e["kind"] for e in result["events"]]
    assert kinds[:1] == ["contact"] and "phase" not in kinds, kinds
    assert all("t_s" in e for e in result["events"])
    db = cli.cwd / "py.db"
    recorded = vena.run(**request_, db=str(db), label="from python")
    shown = vena.Store(str(db)).show(recorded["id"])
    assert shown["label"] == "from python" == recorded["label"]
    for key in ["kind", "profile", "outcome", "config", "metrics", "events"]:
        assert shown[key] == recorded[key], key


@pytest.mark.parametrize("kwargs, message", [
    ({"pitch_deg": 45.0}, "pitch_deg 45 is out of range: must be 1..30 deg (the robot's range)"),
    ({"speed_mm_s": 0.01}, "speed_mm_s 0.01 is out of range"),
    ({"rate_hz": 0.0}, "rate_hz 0 is out of range"),
    ({"max_force_n": 50.0}, "max_force_n 50 is out of range: must be 0.1..20 N"),
    ({"detector": "nope"}, "detector:"),
])
def test_run_refuses_bad_values_naming_the_field_and_its_range(kwargs, message):
    with pytest.raises(ValueError) as e:
        vena.run(**kwargs)
    assert str(e.value).startswith(message), str(e.value)
