"""The Python package against what must hold: a run from Python writes the
same files, byte for byte, as ``triax run`` with the same configuration;
its Result is those files read back; on_record sees every row of
timeseries.csv; bad input raises ConfigError before anything is written;
an exception in on_record stops the test with a checkpoint and resume
finishes it with the uninterrupted run's results.

TRIAX_BIN names the command-line binary to compare with (CI sets it; the
comparison is skipped with a message only where it is not set).
"""

import csv
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import triax

# A tiny test: a rigid cylinder, 6 mm grains, 0.3% of axial strain.
TINY = {
    "specimen": {"diameter_mm": 30.0, "height_mm": 60.0,
                 "gradation": {"diameter_mm": 6.0}},
    "test": {"final_axial_strain": 0.003, "inertial_number": 2e-3,
             "boundary": "rigid-cylinder"},
    "run": {"max_steps_per_stage": 2000, "snapshots": 0,
            "record_every_axial_strain": 0.0005},
}

# summary.json keys that hold wall-clock times or the thread count.
CLOCK_KEYS = {"wall_time_s", "threads", "step_timers", "stage_wall_s"}


def without_clock(v):
    if isinstance(v, dict):
        return {k: without_clock(x) for k, x in v.items()
                if k not in CLOCK_KEYS and "wall" not in k}
    if isinstance(v, list):
        return [without_clock(x) for x in v]
    return v


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_a_dict_config_runs_and_its_result_reads_the_folder(tmp_path):
    rows = []
    r = triax.run(TINY, set={"test.confining_pressure_kpa": 120.0},
                  out=tmp_path / "t", threads=1, on_record=rows.append)
    assert r.out == tmp_path / "t"
    summary = json.loads((r.out / "summary.json").read_text())
    assert r.summary == summary
    assert summary["status"] == "finished"
    assert abs(summary["confining_pressure_kpa"] - 120.0) < 1e-9
    # The timeseries: every column of the file, as arrays.
    table = read_csv(r.out / "timeseries.csv")
    header, body = table[0], table[1:]
    assert header == triax.columns()
    ts = r.timeseries
    assert list(ts) == header
    assert len(body) > 3 and all(len(ts[c]) == len(body) for c in header)
    assert ts["stage"].tolist() == [row[2] for row in body]
    assert ts["step"].dtype == np.int64
    np.testing.assert_array_equal(ts["q_kpa"], [float(row[7]) for row in body])
    # on_record saw each row, with the values the file holds.
    assert len(rows) == len(body)
    for seen, row in zip(rows, body):
        assert list(seen) == header
        for k, name in enumerate(header):
            if name == "stage":
                assert seen[name] == row[k]
            else:
                assert seen[name] == float(row[k]), name
    # The config in the folder is the dict's.
    cfg = (r.out / "config.toml").read_text()
    assert "rigid-cylinder" in cfg


def test_a_run_from_python_is_the_command_lines_byte_for_byte(tmp_path):
    binary = os.environ.get("TRIAX_BIN")
    if not binary:
        pytest.skip("TRIAX_BIN (the triax binary to compare with) is not set")
    text = "".join(f"{k} = {triax._toml_value(v, k)}\n" for k, v in triax._flatten(TINY))
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(text)
    py = triax.run(cfg, out=tmp_path / "py", threads=2)
    subprocess.run([binary, "run", str(cfg), "--out", str(tmp_path / "cli"),
                    "--threads", "1"], check=True, capture_output=True)
    cli = tmp_path / "cli"
    for name in ["timeseries.csv", "config.toml", "packing.csv", "grading.csv"]:
        assert (py.out / name).read_bytes() == (cli / name).read_bytes(), name
    for name in ["summary.json", "specimen.json"]:
        a = without_clock(json.loads((py.out / name).read_text()))
        b = without_clock(json.loads((cli / name).read_text()))
        assert a == b, name
    # The same configuration as a TOML text.
    again = triax.run(text, out=tmp_path / "text", threads=1)
    assert (again.out / "timeseries.csv").read_bytes() == \
        (cli / "timeseries.csv").read_bytes()


def test_bad_input_raises_config_error_before_anything_is_written(tmp_path):
    out = tmp_path / "never"
    with pytest.raises(triax.ConfigError) as e:
        triax.run(TINY, set={"contact.friction": -1.0, "specimen.porosity": 2.0},
                  out=out)
    message = str(e.value)
    assert "contact.friction" in message and "-1.0" in message
    assert "specimen.porosity" in message
    assert not out.exists()
    with pytest.raises(triax.ConfigError, match="contact.kn_n_per_m"):
        triax.check({"contact": {"kn_n_per_m": 0.0}})
    with pytest.raises(triax.ConfigError, match="contact.frction"):
        triax.check(TINY, set={"contact.frction": 0.3})
    triax.check(TINY)


class Stop(Exception):
    pass


def test_an_exception_in_on_record_stops_with_a_checkpoint_and_resume_finishes(tmp_path):
    whole = triax.run(TINY, out=tmp_path / "whole", threads=1)

    seen = []

    def stop_in_shear(row):
        seen.append(row)
        if row["stage"] == "shear":
            raise Stop("enough")

    with pytest.raises(Stop):
        triax.run(TINY, out=tmp_path / "cut", threads=1, on_record=stop_in_shear)
    marker = json.loads((tmp_path / "cut" / "triax-run.json").read_text())
    assert marker["status"] == "interrupted"
    assert seen[-1]["stage"] == "shear"
    rest = []
    done = triax.resume(tmp_path / "cut", threads=2, on_record=rest.append)
    assert done.summary["status"] == "finished"
    assert (done.out / "timeseries.csv").read_bytes() == \
        (whole.out / "timeseries.csv").read_bytes()
    assert without_clock(done.summary) == without_clock(whole.summary)
    # The resumed run reported the rows written after its checkpoint.
    steps = [r["step"] for r in rest]
    assert steps and steps == sorted(steps)
    assert steps[-1] == int(whole.timeseries["step"][-1])


def test_a_stepped_test_finishes_as_the_run_does(tmp_path):
    whole = triax.run(TINY, out=tmp_path / "whole", threads=1)
    t = triax.Test(TINY, out=tmp_path / "stepped", threads=2)
    assert t.stage == "settle" and t.step == 0
    # The folder is locked while the Test lives.
    with pytest.raises(triax.RunError, match="lock|in use|PID"):
        triax.resume(tmp_path / "stepped")
    g = t.grains()
    n = len(g["id"])
    assert n > 10 and g["position"].shape == (n, 3) and g["radius"].shape == (n,)
    assert (np.diff(g["id"]) > 0).all()
    # Every grain lies in the 30 mm x 60 mm mould, centred on the axis
    # (to the generation's overlap with the mould, here a few per cent).
    x, y, z = g["position"].T
    assert (np.hypot(x, y) + g["radius"] <= 0.015 * 1.05).all()
    assert (z - g["radius"] >= -0.003).all() and (z + g["radius"] <= 0.063).all()
    assert len(t.membrane()["id"]) == 0  # a rigid cylinder
    assert t.advance(7) is False and t.step == 7
    assert t.run_until("shear") is False and t.stage == "shear"
    with pytest.raises(triax.RunError, match="stage"):
        t.run_until("sheer")
    t.checkpoint()
    rows = []
    r = t.finish(on_record=rows.append)
    assert rows and rows[-1]["stage"] == "shear"
    assert (r.out / "timeseries.csv").read_bytes() == \
        (whole.out / "timeseries.csv").read_bytes()
    assert without_clock(r.summary) == without_clock(whole.summary)


def test_a_test_left_unfinished_is_resumable(tmp_path):
    whole = triax.run(TINY, out=tmp_path / "whole", threads=1)
    with triax.Test(TINY, out=tmp_path / "left", threads=1) as t:
        t.run_until("consolidate")
        t.advance(50)
    marker = json.loads((tmp_path / "left" / "triax-run.json").read_text())
    assert marker["status"] == "interrupted"
    t2 = triax.Test.resume(tmp_path / "left", threads=2)
    assert t2.stage in ("consolidate", "shear")
    r = t2.finish()
    assert (r.out / "timeseries.csv").read_bytes() == \
        (whole.out / "timeseries.csv").read_bytes()
