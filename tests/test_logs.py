"""Log files (Parquet, CSV, MCAP): exact round trip, damaged files, atomic writes; run summary and
``trctl info``."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from trctl.analysis.summary import summarize, wheelie_events
from trctl.cli import main
from trctl.io import logs, mcap_io
from trctl.io import telemetry as tl

FORMATS = [".parquet", ".csv", ".mcap"]


def _random_table(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """Every telemetry field with random bit-pattern floats (all magnitudes, subnormals, +-0, NaN,
    +-inf), full-range ints and random bools, in a shuffled column order."""
    rng = np.random.default_rng(seed)
    cols: dict[str, np.ndarray] = {}
    for f in tl.FIELDS:
        if f.dtype == "float64":
            a = rng.integers(0, 2**64, size=n, dtype=np.uint64).view(np.float64)
            special = np.array([np.nan, np.inf, -np.inf, -0.0, 0.0, 5e-324, -1.7976931348623157e308])
            a[rng.random(n) < 0.2] = rng.choice(special)
        elif f.dtype == "int64":
            a = rng.integers(np.iinfo(np.int64).min, np.iinfo(np.int64).max, size=n, endpoint=True)
        else:
            a = rng.random(n) < 0.5
        cols[f.name] = a
    cols["time"] = np.arange(n) / 8.0
    names = list(cols)
    rng.shuffle(names)
    return {k: cols[k] for k in names}


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    if list(a) != list(b):
        return False
    for k in a:
        x, y = a[k], b[k]
        if x.dtype != y.dtype or not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
            return False
        if x.dtype.kind == "f":  # -0.0 stays -0.0 (NaN payloads are not kept by the text formats)
            ok = ~np.isnan(x)
            if not np.array_equal(np.signbit(x[ok]), np.signbit(y[ok])):
                return False
    return True


@pytest.mark.parametrize("ext", FORMATS)
def test_round_trip_is_exact_for_all_fields_nan_inf_extremes_and_order(tmp_path, ext):
    cols = _random_table(300, seed=FORMATS.index(ext))
    md = {"rover": "curiosity", "note": "multi\nline, ünïcode", "": ""}
    p = logs.write_table(tmp_path / f"run{ext}", cols, metadata=md, topic="tlm/8hz")
    t = logs.read_table(p)
    assert _same(cols, t.columns)
    assert t.metadata == md and t.topic == "tlm/8hz" and t.n_rows == 300


@pytest.mark.parametrize("ext", FORMATS)
def test_round_trip_of_empty_tables(tmp_path, ext):
    zero_rows = tl.records_to_columns([])
    logs.write_table(tmp_path / f"a{ext}", zero_rows)
    t = logs.read_table(tmp_path / f"a{ext}")
    assert _same(zero_rows, t.columns) and t.metadata == {} and t.topic == "telemetry"
    logs.write_table(tmp_path / f"b{ext}", {})
    assert logs.read_table(tmp_path / f"b{ext}").columns == {}


tables = st.integers(0, 6).flatmap(
    lambda n: st.fixed_dictionaries(
        {
            "x": hnp.arrays(np.float64, n, elements=st.floats(allow_nan=True, allow_infinity=True)),
            "k": hnp.arrays(np.int64, n),
            "flag": hnp.arrays(np.bool_, n),
            'a,b "quoted"': hnp.arrays(np.float64, n, elements=st.floats(width=64)),
        }
    )
)


@settings(max_examples=25)
@given(tables)
def test_round_trip_is_exact_for_random_small_tables(cols):
    with tempfile.TemporaryDirectory() as d:
        for ext in FORMATS:
            logs.write_table(Path(d) / f"t{ext}", cols)
            assert _same(cols, logs.read_table(Path(d) / f"t{ext}").columns), ext


def _damage_and_expect_logerror(p: Path, data: bytes) -> str:
    p.write_bytes(data)
    with pytest.raises(logs.LogError) as e:
        logs.read_table(p)
    msg = str(e.value)
    assert str(p) in msg and "\n" not in msg
    return msg


@pytest.mark.parametrize("ext", FORMATS)
def test_truncated_garbage_and_empty_files_raise_logerror(tmp_path, ext):
    p = tmp_path / f"run{ext}"
    logs.write_table(p, _random_table(200))
    raw = p.read_bytes()
    _damage_and_expect_logerror(p, raw[: len(raw) // 2])
    _damage_and_expect_logerror(p, raw[:-1])
    _damage_and_expect_logerror(p, b"")
    _damage_and_expect_logerror(p, np.random.default_rng(1).bytes(4000))
    assert issubclass(logs.LogError, ValueError)


def test_plain_csv_from_elsewhere_reads_as_float_and_bool_columns(tmp_path):
    """A rover's own CSV log (no trctl header lines) is read: floats, true/false as bool, empty = NaN."""
    p = tmp_path / "sensors.csv"
    p.write_text("time, beta ,ok\n0.0,0.01,true\n0.125,,False\n")
    t = logs.read_table(p)
    assert list(t.columns) == ["time", "beta", "ok"] and t.metadata == {}
    np.testing.assert_array_equal(t.columns["time"], [0.0, 0.125])
    assert t.columns["beta"].dtype == np.float64 and np.isnan(t.columns["beta"][1])
    np.testing.assert_array_equal(t.columns["ok"], [True, False])
    assert "line 3" in _damage_and_expect_logerror(p, b"time,beta\n0.0,0.1\n0.125\n")
    assert "column beta" in _damage_and_expect_logerror(p, b"time,beta\n0.0,abc\n")
    assert "duplicate" in _damage_and_expect_logerror(p, b"time,time\n0.0,1\n")


def test_csv_cut_at_a_line_boundary_is_caught_by_the_row_count(tmp_path):
    p = tmp_path / "run.csv"
    logs.write_table(p, _random_table(50))
    raw = p.read_bytes()
    cut = raw.index(b"\n", len(raw) // 2) + 1  # a file of whole lines, just fewer of them
    assert "truncated" in _damage_and_expect_logerror(p, raw[:cut])


def test_csv_with_a_bad_value_names_the_column(tmp_path):
    p = tmp_path / "run.csv"
    logs.write_table(p, {"a": np.array([1.5]), "f": np.array([True])})
    text = p.read_text().replace("1.5,1", "1.5,2")
    assert "column f" in _damage_and_expect_logerror(p, text.encode())


def test_unknown_extension_and_missing_file_raise_logerror(tmp_path):
    with pytest.raises(logs.LogError, match="unknown log format"):
        logs.write_table(tmp_path / "run.txt", {"a": np.zeros(2)})
    with pytest.raises(logs.LogError, match="unknown log format"):
        logs.read_table(tmp_path / "run")
    with pytest.raises(logs.LogError, match="no such file"):
        logs.read_table(tmp_path / "nope.parquet")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("ext", FORMATS)
def test_read_with_another_topic_raises_logerror(tmp_path, ext):
    p = logs.write_table(tmp_path / f"run{ext}", {"a": np.zeros(2)}, topic="telemetry")
    assert logs.read_table(p, topic="telemetry").topic == "telemetry"
    with pytest.raises(logs.LogError, match="other"):
        logs.read_table(p, topic="other")


@pytest.mark.parametrize(
    "cols",
    [
        {"a": np.zeros(3, dtype=np.float32)},
        {"a": np.array(["x", "y"])},
        {"a": np.zeros(3), "b": np.zeros(2)},
        {"a": np.zeros((3, 2))},
        {"bad\nname": np.zeros(3)},
    ],
)
def test_bad_columns_raise_before_anything_is_written(tmp_path, cols):
    with pytest.raises(ValueError):
        logs.write_table(tmp_path / "run.parquet", cols)
    assert list(tmp_path.iterdir()) == []


_HOOKS = {".parquet": "_encode_arrow", ".csv": "_csv_strings", ".mcap": "_encode_cdr"}
_HOOK_MODULES = {".parquet": logs, ".csv": logs, ".mcap": mcap_io}


@pytest.mark.parametrize("ext", FORMATS)
def test_write_is_atomic_when_a_column_fails_to_encode_midway(tmp_path, ext, monkeypatch):
    p = tmp_path / f"run{ext}"
    good = _random_table(100, seed=5)
    logs.write_table(p, good)
    before = p.read_bytes()
    real = getattr(_HOOK_MODULES[ext], _HOOKS[ext])
    seen: list[str] = []

    def failing(name, a):
        seen.append(name)
        if len(seen) == 40:
            raise RuntimeError(f"cannot encode {name}")
        return real(name, a)

    monkeypatch.setattr(_HOOK_MODULES[ext], _HOOKS[ext], failing)
    with pytest.raises(RuntimeError, match="cannot encode"):
        logs.write_table(p, _random_table(100, seed=6))
    assert len(seen) == 40  # it failed in the middle of the table
    assert p.read_bytes() == before  # the old file is untouched
    assert [q.name for q in tmp_path.iterdir()] == [p.name]  # no temporary file left
    (tmp_path / "new").mkdir()
    seen.clear()
    with pytest.raises(RuntimeError):
        logs.write_table(tmp_path / "new" / f"x{ext}", good)
    assert list((tmp_path / "new").iterdir()) == []
    monkeypatch.undo()
    assert _same(logs.read_table(p).columns, good)


def test_mcap_is_ros2_cdr_that_a_standard_decoder_reads_with_log_time_from_time_column(tmp_path):
    """Foxglove and PlotJuggler decode ``ros2msg``/``cdr`` channels; so does mcap_ros2's decoder, an
    implementation independent of trctl's numpy encoder."""
    from mcap.reader import make_reader

    decoder = pytest.importorskip("mcap_ros2.decoder")
    cols = {
        "time": np.array([0.0, 0.125, np.nan, 0.375]),
        "x": np.array([np.nan, np.inf, -np.inf, -0.0]),
        "k": np.array([1, 2, -(2**63), 2**63 - 1]),
        "f": np.array([True, False, True, True]),
        "Bad Name,1": np.array([1.5, 2.5, 3.5, 4.5]),
    }
    p = logs.write_table(tmp_path / "run.mcap", cols, metadata={"rover": "osr"})
    with p.open("rb") as fh:
        r = make_reader(fh, decoder_factories=[decoder.DecoderFactory()])
        msgs = list(r.iter_decoded_messages(topics=["telemetry"]))
        schema, channel, _, _ = msgs[0]
        assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
        assert schema.name == "trctl_msgs/msg/Row"
        text = schema.data.decode()
        assert "float64 time" in text and "int64 k" in text and "bool f" in text and "bad_name_1" in text
        assert [m.log_time for _, _, m, _ in msgs] == [0, 125_000_000, 125_000_000, 375_000_000]
        d = [m for *_, m in msgs]
        assert np.isnan(d[0].x) and d[1].x == np.inf and d[2].x == -np.inf and np.signbit(d[3].x)
        assert [m.k for m in d] == cols["k"].tolist() and [m.f for m in d] == cols["f"].tolist()
        assert d[3].time == 0.375 and d[2].bad_name_1 == 3.5
        md = {m.name: m.metadata for m in r.iter_metadata()}
        assert md["trctl"] == {"rover": "osr"}
        assert json.loads(md["trctl.format"]["names"]) == list(cols)
    assert _same(cols, logs.read_table(p).columns)


def test_mcap_files_of_earlier_versions_json_rows_still_read(tmp_path):
    from mcap.writer import Writer

    p = tmp_path / "old.mcap"
    with p.open("wb") as f:
        w = Writer(f)
        w.start()
        schema = {"type": "object", "properties": {"t": {}, "x": {}, "k": {}, "f": {}},
                  "x-trctl-dtypes": ["float64", "float64", "int64", "bool"]}  # fmt: skip
        sid = w.register_schema("trctl.telemetry", "jsonschema", json.dumps(schema).encode())
        cid = w.register_channel("telemetry", "json", sid)
        w.add_metadata("trctl", {"rover": "curiosity"})
        for i, x in enumerate([1.5, "NaN", "-Infinity"]):
            row = {"t": i / 8, "x": x, "k": i, "f": i == 1}
            w.add_message(cid, log_time=i, data=json.dumps(row).encode(), publish_time=i)
        w.finish()
    t = logs.read_table(p)
    assert t.metadata == {"rover": "curiosity"} and t.columns["k"].tolist() == [0, 1, 2]
    assert t.columns["x"][0] == 1.5 and np.isnan(t.columns["x"][1]) and t.columns["x"][2] == -np.inf
    assert t.columns["f"].tolist() == [False, True, False]


def test_csv_is_readable_by_plain_csv_tools(tmp_path):
    cols = {"time": np.array([0.0, 0.125]), "k": np.array([3, -4]), "f": np.array([True, False])}
    p = logs.write_table(tmp_path / "run.csv", cols)
    a = np.loadtxt(p, delimiter=",", comments="#", skiprows=6)
    assert np.array_equal(a, [[0.0, 3, 1], [0.125, -4, 0]])
    assert p.read_text().splitlines()[5] == "time,k,f"


def test_compressed_size_grows_with_rows_and_shrinks_for_repetitive_data():
    rnd = _random_table(2000)
    small = tl.empty_columns(2000)
    assert logs.compressed_size(rnd) > 10 * logs.compressed_size(small)
    assert logs.compressed_size(_random_table(4000)) > 1.5 * logs.compressed_size(rnd)


# ---------------------------------------------------------------------------------------- summary
def _synthetic_run() -> dict[str, np.ndarray]:
    """400 samples at 8 Hz, 1 cm per sample; wheelies: LM [10, 30) and [100, 104); LR [0, 16) (on from
    the start); RR [392, 400) (still on at the end); RM none."""
    n = 400
    cols = tl.empty_columns(n)
    cols["time"] = 100.0 + np.arange(n) / 8.0
    cols["odometry"] = 5.0 + 0.01 * np.arange(n)
    cols["f_trctl_active"][:] = True
    cols["f_trctl_algorithm"][:] = tl.ALGORITHM_ADAPTIVE
    cols["f_trctl_algorithm"][300:] = tl.ALGORITHM_PLANAR
    for k in tl.wheel_fields("f_wheel_rate_ack"):
        cols[k][:] = 5.0
    for k in tl.wheel_fields("f_wheel_rate_cmd"):
        cols[k][:] = 4.0
    cols["f_wheelie_lm"][10:30] = True
    cols["f_wheelie_lm"][100:104] = True
    cols["f_wheelie_lr"][0:16] = True
    cols["f_wheelie_rr"][392:] = True
    cols["f_contact_fail_rm"][50:57] = True
    cols["f_rate_fail_lf"][3] = True
    cols["f_input_fault"][200:202] = True
    return cols


def test_wheelie_events_find_rising_edges_and_durations():
    t = np.arange(10) / 8.0
    starts, dur = wheelie_events(np.array([1, 1, 0, 0, 1, 0, 1, 1, 1, 1], dtype=bool), t)
    assert starts.tolist() == [0, 4, 6]
    assert dur.tolist() == [0.25, 0.125, 0.5]
    s0, d0 = wheelie_events(np.zeros(0, dtype=bool), t[:0])
    assert s0.size == d0.size == 0


def test_summary_of_synthetic_run_gives_known_counts_durations_and_distances():
    s = summarize(_synthetic_run())
    dist = 0.01 * 399
    assert s["samples"] == 400 and s["duration_s"] == pytest.approx(399 / 8)
    assert s["distance_m"] == pytest.approx(dist)
    assert s["mean_speed_ratio"] == pytest.approx(0.8) and s["speed_ratio_samples"] == 400
    assert s["mean_speed_ratio_clipped"] == pytest.approx(0.8)
    assert s["algorithm_samples"] == {"ADAPTIVE": 300, "PLANAR": 100}
    assert s["contact_fail_samples"] == {"LF": 0, "RF": 0, "LM": 0, "RM": 7, "LR": 0, "RR": 0}
    assert s["rate_fail_samples"]["LF"] == 1 and sum(s["rate_fail_samples"].values()) == 1
    assert s["fault_samples"] == {"timeout": 0, "input": 2}
    w = s["wheelies"]
    assert w["LM"]["detections"] == 2 and w["LM"]["mean_duration_s"] == pytest.approx((2.5 + 0.5) / 2)
    assert w["LM"]["mean_distance_m"] == pytest.approx(dist / 2)
    assert w["LR"] == {"detections": 1, "mean_duration_s": 2.0, "mean_distance_m": pytest.approx(dist)}
    assert w["RR"]["detections"] == 1 and w["RR"]["mean_duration_s"] == pytest.approx(1.0)
    assert w["RM"] == {"detections": 0, "mean_duration_s": None, "mean_distance_m": None}
    assert w["all"]["detections"] == 4
    assert w["all"]["mean_duration_s"] == pytest.approx((2.5 + 0.5 + 2.0 + 1.0) / 4)
    assert w["all"]["mean_distance_m"] == pytest.approx(dist / 4)
    assert s["mbit_per_m"] == pytest.approx(logs.compressed_size(_synthetic_run()) * 8e-6 / dist)


def test_summary_counts_algorithm_only_over_active_samples_and_says_so():
    cols = _synthetic_run()
    cols["f_trctl_active"][:50] = False  # idle: the record still carries the configured ADAPTIVE
    cols["f_trctl_active"][390:] = False
    s = summarize(cols)
    assert s["algorithm_samples"] == {"ADAPTIVE": 250, "PLANAR": 90}
    assert sum(s["algorithm_samples"].values()) == s["trctl_active_samples"] == 340
    assert s["algorithm_samples_over"] == "f_trctl_active samples"
    del cols["f_trctl_active"]
    s = summarize(cols)
    assert s["algorithm_samples"] == {"ADAPTIVE": 300, "PLANAR": 100}
    assert s["algorithm_samples_over"].startswith("all samples")


def test_summary_of_a_controller_run_with_idle_cycles_counts_no_idle_sample_as_adaptive():
    from trctl import RoverGeometry
    from trctl.control.controller import Controller, ControllerSample, DriveStep

    g = RoverGeometry.preset("curiosity")
    c = Controller(g)
    step = DriveStep.arc(0.2, 0.0, step_id=1)
    plan = [None] * 20 + [step] * 70 + [None] * 20  # idle, 0.2 m at 4 cm/s (41 cycles), done, idle
    recs = [c.step(ControllerSample(time=k * 0.125, step=st_)).telemetry for k, st_ in enumerate(plan)]
    cols = tl.records_to_columns(recs)
    active = int(cols["f_trctl_active"].sum())
    assert 0 < active < 70 and (cols["f_trctl_algorithm"] == tl.ALGORITHM_ADAPTIVE).sum() == len(plan)
    s = summarize(cols)
    assert s["trctl_active_samples"] == active
    assert s["algorithm_samples"] == {"ADAPTIVE": active, "PLANAR": 0}


def test_summary_of_a_partial_table_reports_missing_figures_as_none():
    s = summarize({"time": np.arange(5) / 8.0})
    assert s["distance_m"] is None and s["mean_speed_ratio"] is None and s["wheelies"] is None
    assert s["mbit_per_m"] is None and s["contact_fail_samples"]["LF"] is None
    assert s["duration_s"] == pytest.approx(0.5)
    assert summarize({})["samples"] == 0


def test_info_prints_summary_table_and_json(tmp_path):
    p = logs.write_table(tmp_path / "run.mcap", _synthetic_run(), metadata={"rover": "curiosity"})
    r = CliRunner().invoke(main, ["info", str(p)])
    assert r.exit_code == 0, r.output
    assert "wheelies LM" in r.output and "2 detections" in r.output and "curiosity" in r.output
    r = CliRunner().invoke(main, ["info", str(p), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["metadata"] == {"rover": "curiosity"} and d["samples"] == 400
    assert d["wheelies"]["LM"]["detections"] == 2 and d["wheelies"]["RM"]["mean_duration_s"] is None


@pytest.mark.parametrize("ext", FORMATS)
def test_info_on_a_damaged_file_fails_with_one_error_line(tmp_path, ext):
    p = logs.write_table(tmp_path / f"run{ext}", _synthetic_run())
    p.write_bytes(p.read_bytes()[:1000])
    r = CliRunner().invoke(main, ["info", str(p)])
    assert r.exit_code != 0 and not isinstance(r.exception, logs.LogError | ValueError)
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("Error:") and str(p) in err[0]
    assert r.stdout == ""  # nothing half-printed
    assert os.path.exists(p)


def test_foreign_parquet_types_convert_safely_or_raise(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = tmp_path / "foreign.parquet"
    pq.write_table(
        pa.table({"f": pa.array([1.5, None], pa.float32()), "i": pa.array([1, -2], pa.int16())}), p
    )
    t = logs.read_table(p)
    assert t.columns["i"].dtype == np.int64 and t.columns["i"].tolist() == [1, -2]
    assert t.columns["f"].dtype == np.float64 and t.columns["f"][0] == 1.5 and np.isnan(t.columns["f"][1])
    pq.write_table(pa.table({"u": pa.array([1, 2**64 - 1], pa.uint64())}), p)
    with pytest.raises(logs.LogError, match="column u"):
        logs.read_table(p)
    pq.write_table(pa.table({"s": pa.array(["a", "b"])}), p)
    with pytest.raises(logs.LogError, match="column s"):
        logs.read_table(p)


def test_summary_duration_and_distance_are_spans_even_out_of_order():
    cols = {"time": np.array([3.0, 1.0, np.nan, 2.0]), "odometry": np.array([0.2, np.nan, 0.5, 0.1])}
    s = summarize(cols)
    assert s["duration_s"] == 2.0 and s["distance_m"] == pytest.approx(0.4)


# ---------------------------------------------------------------------------------------- hostile files
def _one_line_logerror(p: Path) -> str:
    with pytest.raises(logs.LogError) as e:
        logs.read_table(p)
    msg = str(e.value)
    assert msg.startswith(str(p)) and "\n" not in msg
    return msg


def test_non_object_json_metadata_is_a_one_line_error_in_read_and_info(tmp_path):
    """Issue 9 #3: ``trctl.metadata = [1, 2]`` in Parquet or ``# metadata: 5`` in a CSV raised TypeError."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = tmp_path / "m.parquet"
    pq.write_table(pa.table({"a": [1.0]}).replace_schema_metadata({"trctl.metadata": "[1, 2]"}), p)
    assert "metadata" in _one_line_logerror(p)
    c = tmp_path / "m.csv"
    logs.write_table(c, {"a": np.array([1.0])}, metadata={"k": "v"})
    c.write_text(c.read_text().replace('# metadata: {"k": "v"}', "# metadata: 5"))
    assert "metadata" in _one_line_logerror(c)
    c2 = tmp_path / "deep.csv"
    c2.write_text(c.read_text().replace("# metadata: 5", "# metadata: " + "[" * 100_000))
    _one_line_logerror(c2)
    for f in (p, c):
        r = CliRunner().invoke(main, ["info", str(f)])
        assert r.exit_code == 1 and r.exception is None or isinstance(r.exception, SystemExit)
        assert len(r.output.strip().splitlines()) == 1 and r.output.startswith("Error:")


def test_csv_fields_over_the_csv_module_limit_are_read(tmp_path):
    """Issue 9 #4: ``_csv.Error: field larger than field limit (131072)``."""
    import csv

    limit = csv.field_size_limit()
    long_name = "x" * 200_000
    p = tmp_path / "plain.csv"
    p.write_text(f"time,{long_name}\n0.0,1.5\n")
    t = logs.read_table(p)
    assert list(t.columns) == ["time", long_name] and t.columns[long_name][0] == 1.5
    p.write_text('time,note\n0.0,"' + "1" * 200_000 + '"\n')
    assert logs.read_table(p).columns["note"][0] == float("1" * 200_000)
    q = logs.write_table(tmp_path / "trctl.csv", {long_name: np.array([2.5])})
    assert list(logs.read_table(q).columns) == [long_name]
    assert csv.field_size_limit() == limit  # the process-wide limit is restored


def test_non_utf8_parquet_column_name_is_a_one_line_error(tmp_path):
    """Issue 9 #5: ``UnicodeDecodeError`` in ``trctl info``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = tmp_path / "u.parquet"
    pq.write_table(pa.table({"qqqzz": np.zeros(3)}), p, store_schema=False)
    p.write_bytes(p.read_bytes().replace(b"qqqzz", b"\xff\xfeqzz"))
    assert "UTF-8" in _one_line_logerror(p)
    r = CliRunner().invoke(main, ["info", str(p)])
    assert r.exit_code == 1 and len(r.output.strip().splitlines()) == 1 and "UTF-8" in r.output


def test_duplicate_parquet_column_names_are_an_error_not_a_lost_column(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = tmp_path / "d.parquet"
    pq.write_table(pa.Table.from_arrays([pa.array([1.0]), pa.array([2.0])], names=["a", "a"]), p)
    assert "duplicate" in _one_line_logerror(p)


def test_info_json_is_strict_for_huge_odometry(tmp_path):
    """Issue 9 #10: odometry +-1e308 gave ``"distance_m": Infinity``."""
    cols = _synthetic_run()
    cols["odometry"][:200] = -1e308
    cols["odometry"][200:] = 1e308
    p = logs.write_table(tmp_path / "big.parquet", cols)
    r = CliRunner().invoke(main, ["info", str(p), "--json"])
    assert r.exit_code == 0, r.output

    def no_constants(c):
        raise AssertionError(f"non-JSON constant {c}")

    d = json.loads(r.output, parse_constant=no_constants)
    assert d["distance_m"] is None


def test_write_json_is_strict_and_atomic(tmp_path):
    from trctl.io.files import write_json

    p = write_json(tmp_path / "s.json", {"a": np.float64("nan"), "b": [np.inf, 1.5], "c": np.arange(2)})
    assert json.loads(p.read_text(), parse_constant=lambda c: pytest.fail(c)) == {"a": None, "b": [None, 1.5],
                                                                               "c": [0, 1]}  # fmt: skip
    with pytest.raises(TypeError):
        write_json(p, {"x": object()})
    assert json.loads(p.read_text())["c"] == [0, 1] and [q.name for q in tmp_path.iterdir()] == ["s.json"]


@pytest.mark.parametrize("variant", ["crlf", "bom", "bom+crlf"])
def test_trctl_csv_with_crlf_or_bom_reads_as_trctl_csv(tmp_path, variant):
    """Issue 9 #11: such files were read as plain CSV with a misleading message."""
    cols = _random_table(30, seed=3)
    p = logs.write_table(tmp_path / "run.csv", cols, metadata={"rover": "osr"}, topic="t")
    raw = p.read_bytes()
    if "crlf" in variant:
        raw = raw.replace(b"\n", b"\r\n")
    if "bom" in variant:
        raw = b"\xef\xbb\xbf" + raw
    p.write_bytes(raw)
    t = logs.read_table(p)
    assert _same(cols, t.columns) and t.metadata == {"rover": "osr"} and t.topic == "t"
    p.write_bytes(raw.replace(b"trctl-csv 1", b"trctl-csv 9"))
    assert "version" in _one_line_logerror(p)


def test_plain_csv_with_bom_keeps_the_first_column_name(tmp_path):
    p = tmp_path / "s.csv"
    p.write_bytes(b"\xef\xbb\xbftime,beta\r\n0.0,0.1\r\n")
    assert list(logs.read_table(p).columns) == ["time", "beta"]


_SLOW_WRITER = """
import sys, time
import numpy as np
from trctl.io import logs
real = logs._encode_arrow
def slow(name, a):
    print("writing", flush=True)
    time.sleep(60)
    return real(name, a)
logs._encode_arrow = slow
logs.write_table(sys.argv[1], {"a": np.zeros(3)})
"""


def _src_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).parents[1] / "src") + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_a_killed_write_leaves_a_hidden_temp_file_that_the_next_write_removes(tmp_path):
    """Issue 9 #11: killed writes left ``.tmp`` files behind for good."""
    import signal
    import subprocess
    import sys

    p = tmp_path / "run.parquet"
    proc = subprocess.Popen([sys.executable, "-c", _SLOW_WRITER, str(p)], stdout=subprocess.PIPE,
                            env=_src_env())  # fmt: skip
    assert proc.stdout is not None and proc.stdout.readline().strip() == b"writing"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    left = [q.name for q in tmp_path.iterdir()]
    assert len(left) == 1 and left[0].startswith(".run.parquet.trctl-") and left[0].endswith(".tmp")
    assert not p.exists()
    other_host = ".run.parquet.trctl-otherhost_999999-abc.tmp"  # another host's writer may be alive
    (tmp_path / other_host).write_text("")
    logs.write_table(p, {"a": np.ones(2)})
    assert sorted(q.name for q in tmp_path.iterdir()) == [other_host, "run.parquet"]


# ---------------------------------------------------------------------------------------- streaming
def test_telemetry_writer_streams_records_and_blocks_to_every_format(tmp_path):
    cols = _random_table(500, seed=9)
    for ext in FORMATS:
        p = tmp_path / f"s{ext}"
        with logs.TelemetryWriter(p, metadata={"rover": "osr"}, topic="tlm", sync_interval=1e-3) as w:
            for i in range(200):
                w.write({k: a[i].item() for k, a in cols.items()})
            w.write({k: a[200:] for k, a in cols.items()})
            assert logs.journal_path(p).exists() and not p.exists()
        assert not logs.journal_path(p).exists() and w.rows == 500
        t = logs.read_table(p)
        assert _same(cols, t.columns) and t.metadata == {"rover": "osr"} and t.topic == "tlm", ext


def test_telemetry_writer_of_controller_records_beyond_one_block_keeps_every_row_in_order(tmp_path):
    from trctl import RoverGeometry
    from trctl.control.controller import Controller, ControllerSample, DriveStep

    c = Controller(RoverGeometry.preset("curiosity"))
    step = DriveStep.arc(5.0, 0.0, step_id=1)
    recs = [c.step(ControllerSample(time=k * 0.125, step=step)).telemetry for k in range(700)]
    want = tl.records_to_columns(recs)
    for ext in (".parquet", ".mcap"):
        p = tmp_path / f"c{ext}"
        with logs.TelemetryWriter(p) as w:
            for r in recs[:600]:  # two blocks of records and a remainder ...
                w.write(r)
            w.write(tl.records_to_columns(recs[600:]))  # ... then a block of columns
        assert w.rows == 700 and _same(want, logs.read_table(p).columns), ext


def test_telemetry_writer_counts_its_sync_interval_from_the_journal_s_birth(tmp_path):
    import time

    p = tmp_path / "late.parquet"
    with logs.TelemetryWriter(p, sync_interval=0.5) as w:
        time.sleep(0.6)  # a long set-up between the writer and the first row (a model build)
        w.write({"time": 0.0, "x": 1.0})
        w.write({"time": 0.125, "x": 2.0})
        assert w.rows == 0  # not synced at once: the journal was born with the first row
        time.sleep(0.6)
        w.write({"time": 0.25, "x": 3.0})
        assert w.rows == 3
    assert logs.read_table(p).columns["x"].tolist() == [1.0, 2.0, 3.0]


def test_telemetry_writer_keeps_a_readable_journal_on_error_and_refuses_to_overwrite_it(tmp_path):
    p = tmp_path / "run.parquet"
    with pytest.raises(RuntimeError), logs.TelemetryWriter(p) as w:
        for i in range(50):
            w.write({"time": i / 8, "x": float(i), "ok": i % 2 == 0})
        raise RuntimeError("the simulation failed")
    assert not p.exists()
    t = logs.read_table(logs.journal_path(p))
    assert t.columns["x"].tolist() == list(range(50)) and t.columns["ok"].dtype == np.bool_
    with pytest.raises(ValueError, match="journal of an interrupted run"):
        logs.TelemetryWriter(p)
    r = CliRunner().invoke(main, ["info", str(p)])
    assert r.exit_code == 1 and "partial.mcap" in r.output
    with pytest.raises(ValueError, match="columns differ"), logs.TelemetryWriter(tmp_path / "b.mcap") as w:
        w.write({"a": 1.0})
        w.write({"b": 1.0})


def test_truncated_mcap_is_an_error_unless_recovering(tmp_path):
    cols = _random_table(3000, seed=2)
    p = tmp_path / "run.mcap"
    with logs.TelemetryWriter(p, sync_interval=1e-9) as w:  # a chunk per write
        for s in range(0, 3000, 500):
            w.write({k: a[s : s + 500] for k, a in cols.items()})
    raw = p.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: len(raw) * 2 // 3])
    assert "--recover" in _one_line_logerror(cut)
    t = logs.read_table(cut, recover=True)
    n = t.n_rows
    assert 500 <= n < 3000 and n % 500 == 0 and "recovered" in t.note
    assert _same({k: a[:n] for k, a in cols.items()}, t.columns)
    r = CliRunner().invoke(main, ["info", str(cut), "--recover", "--json"])
    assert r.exit_code == 0 and json.loads(r.output)["samples"] == n


_STREAMER = """
import sys, time
from trctl.io.logs import TelemetryWriter
with TelemetryWriter(sys.argv[1]) as w:
    i = 0
    print("started", flush=True)
    while True:
        w.write({"i": i, "wall": time.time(), "x": i * 0.5, "flag": i % 3 == 0})
        i += 1
        time.sleep(0.0005)
"""


def test_sigkill_at_random_moments_loses_at_most_the_last_second(tmp_path):
    """Deliver 2: a real SIGKILL at a random moment; the journal reads back as an exact prefix of what
    was written, ending at most about a second (the sync interval) before the kill."""
    import signal
    import subprocess
    import sys
    import time

    rng = np.random.default_rng(7)
    for trial in range(4):
        p = tmp_path / f"k{trial}.parquet"
        proc = subprocess.Popen([sys.executable, "-c", _STREAMER, str(p)], stdout=subprocess.PIPE,
                                env=_src_env())  # fmt: skip
        assert proc.stdout is not None and proc.stdout.readline().strip() == b"started"
        started_at = time.time()
        time.sleep(rng.uniform(0.3, 3.0))
        killed_at = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        j = logs.journal_path(p)
        assert j.exists() and not p.exists()
        t = logs.read_table(j)
        c = t.columns
        n = t.n_rows
        assert c["i"].tolist() == list(range(n)) and (c["x"] == 0.5 * c["i"]).all()
        assert (c["flag"] == (c["i"] % 3 == 0)).all()
        if n:
            assert killed_at - c["wall"][-1] < 1.0 + 0.5, (trial, killed_at - c["wall"][-1])
        else:  # nothing synced yet: only possible within the first second
            assert killed_at - started_at < 1.5 and list(c) == ["i", "wall", "x", "flag"]
        r = CliRunner().invoke(main, ["info", str(j)])
        assert r.exit_code == 0 and "recovered" in r.output


# ---------------------------------------------------------------------------------------- verb outputs
def _no_run(*a, **k):
    raise AssertionError("the simulation ran before its destination was checked")


@pytest.mark.parametrize(
    "case", ["missing-folder", "unknown-ext", "unrelated-summary", "plot-is-out", "folder"]
)
def test_simulate_checks_every_destination_before_the_work(tmp_path, monkeypatch, case):
    """Issue 9 #9: ``--out /nonexistent/x.parquet`` failed with a traceback after the whole simulation;
    the ``.json`` summary overwrote any file of that name."""
    import trctl.sim.scenarios as scenarios

    monkeypatch.setattr(scenarios, "run_scenario", _no_run)
    out = tmp_path / "x.parquet"
    args = ["simulate", "--scenario", "dome-straight", "--out", str(out)]
    if case == "missing-folder":
        args[-1] = str(tmp_path / "nonexistent" / "x.parquet")
    elif case == "unknown-ext":
        args[-1] = str(tmp_path / "x.txt")
    elif case == "unrelated-summary":
        (tmp_path / "x.json").write_text('{"mine": 1}')
    elif case == "plot-is-out":
        args += ["--plot", str(out)]
    else:
        (tmp_path / "d.parquet").mkdir()
        args[-1] = str(tmp_path / "d.parquet")
    r = CliRunner().invoke(main, args)
    assert r.exit_code in (1, 2) and isinstance(r.exception, SystemExit), r.output
    assert len([ln for ln in r.output.splitlines() if ln.startswith("Error")]) == 1, r.output
    if case == "unrelated-summary":
        assert (tmp_path / "x.json").read_text() == '{"mine": 1}' and not out.exists()


def test_simulate_writes_atomically_a_summary_that_overwrites_no_unrelated_file(tmp_path):
    out = tmp_path / "x.npz"
    args = ["simulate", "--scenario", "dome-straight", "--length-scale", "0.05", "--out", str(out)]
    for _ in range(2):  # the second run replaces its own summary, as it may
        r = CliRunner().invoke(main, args)
        assert r.exit_code == 0, r.output
    side = tmp_path / "x.json"
    d = json.loads(side.read_text(), parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert d["summary_of"] == "x.npz" and d["scenario"] == "dome-straight" and d["steps"]
    with np.load(out, allow_pickle=False) as z:
        assert len(z.files) > 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.json", "x.npz", "x.sensors.parquet"]
    before = side.read_text()  # another output of the same stem would overwrite x.npz's summary
    r = CliRunner().invoke(main, [*args[:-1], str(tmp_path / "x.parquet")])
    assert r.exit_code == 1 and "not the trctl simulate summary of x.parquet" in r.output
    assert side.read_text() == before and not (tmp_path / "x.parquet").exists()


def test_simulate_killed_leaves_no_partial_output(tmp_path):
    """Issue 9 #9: a killed ``simulate --out x.npz`` left a 0-byte file."""
    import signal
    import subprocess
    import sys
    import time

    rng = np.random.default_rng(11)
    out = tmp_path / "x.npz"
    cmd = [sys.executable, "-c", "from trctl.cli import main; main()", "simulate", "--scenario",
           "dome-straight", "--length-scale", "0.05", "--out", str(out)]  # fmt: skip
    for _ in range(2):
        proc = subprocess.Popen(cmd, env=_src_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.5, 4.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        visible = [p for p in tmp_path.iterdir() if not p.name.startswith(".")]
        if out.exists():  # the kill came after the telemetry was complete
            with np.load(out, allow_pickle=False) as z:
                assert len(z.files) > 3
        else:
            assert visible == []
    r = CliRunner().invoke(main, cmd[3:])
    assert r.exit_code == 0, r.output
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # stale temporaries removed


def test_simulate_streams_its_telemetry_so_a_kill_leaves_a_readable_journal(tmp_path):
    """Deliver 2 for ``simulate``: the controller's records stream to ``OUT.partial.mcap`` (synced each
    second); a SIGKILL leaves it readable by ``trctl info``, a later run does not overwrite it, and a
    finished run leaves only its outputs."""
    import signal
    import subprocess
    import sys
    import time

    pytest.importorskip("mujoco")
    out = tmp_path / "x.parquet"
    j = logs.journal_path(out)
    cmd = [sys.executable, "-c", "from trctl.cli import main; main()", "simulate", "--scenario",
           "complex-terrain", "--length-scale", "1.0", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, env=_src_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    first = -1
    while time.monotonic() - t0 < 120 and proc.poll() is None:  # until a second sync has grown it
        try:
            size = j.stat().st_size
        except FileNotFoundError:
            size = -1
        if first < 0 < size:
            first = size
        elif 0 < first < size:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    if proc.returncode != -signal.SIGKILL or out.exists():
        pytest.skip("the run finished before the kill (a slow machine)")
    assert j.exists()
    t = logs.read_table(j).columns["time"]
    assert len(t) > 8 and np.all(np.diff(t) > 0)
    r = CliRunner().invoke(main, ["info", str(j)])
    assert r.exit_code == 0, r.output
    again = CliRunner().invoke(main, cmd[3:])
    assert again.exit_code == 1 and "journal" in again.output and j.exists()
    j.unlink()
    done = CliRunner().invoke(main, [*cmd[3:7], "0.1", *cmd[8:]])
    assert done.exit_code == 0, done.output
    assert out.exists() and not j.exists()
