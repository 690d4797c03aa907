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
    text = triax._toml_text(TINY)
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


def test_check_gives_what_the_run_derives(tmp_path):
    d = triax.check(TINY)
    r = triax.run(TINY, out=tmp_path / "t", threads=1)
    run = r.summary["derived"]
    # Known before any work from the gradation and the mould; the run takes
    # the step from the generated grains (their smallest radius, 0.1% here)
    # and the speed from the specimen's height when shear starts (1.2%).
    for key, tol in [("time_step_s", 0.005), ("critical_time_step_s", 0.005),
                     ("platen_speed_mm_s", 0.02)]:
        assert abs(d[key] / run[key] - 1) < tol, (key, d[key], run[key])
    assert d["n_membrane_balls"] == run["n_membrane_balls"] == 0  # a rigid cylinder
    assert d["n_grains_from"] == "expected from the gradation"
    # The expected grains against those generated, within a tenth.
    assert abs(d["n_grains"] / r.summary["n_particles"] - 1) < 0.1, (d, r.summary["n_particles"])
    assert d["shear_steps_estimate"] > 0 and d["memory_bytes_estimate"] > 0
    assert isinstance(d["warnings"], list)
    with_membrane = triax.check(dict(TINY, test=dict(TINY["test"], boundary="membrane")))
    assert with_membrane["n_membrane_balls"] == \
        with_membrane["membrane_rings"] * with_membrane["membrane_balls_per_ring"] > 0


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


# A two-test study of the tiny test, as a dict of the study file's tables.
STUDY = {
    "study": {"name": "tinymu"},
    "base": TINY,
    "vary": [{"group": "mu", "contact.friction": [0.3, 0.6]}],
}
JOBS = min(2, os.cpu_count() or 1)


def study_file(tmp_path, study):
    path = tmp_path / "study.toml"
    path.write_text(triax._toml_text(study))
    return path


def without_clock_columns(path):
    rows = read_csv(path)
    keep = [k for k, c in enumerate(rows[0]) if c not in ("wall_time_s", "threads")]
    return [[r[k] for k in keep] for r in rows]


def test_a_study_from_python_is_the_command_lines(tmp_path):
    s = triax.study(STUDY, out=tmp_path / "py", jobs=JOBS)
    assert s.out == tmp_path / "py"
    assert [t["test"] for t in s.status] == ["mu-01-0.3", "mu-02-0.6"]
    assert all(t["status"] == "finished" for t in s.status)
    res = s.results
    assert res["test"] == ["mu-01-0.3", "mu-02-0.6"]
    np.testing.assert_array_equal(res["contact.friction"], [0.3, 0.6])
    tests = s.tests
    assert list(tests) == res["test"]
    for k, (name, r) in enumerate(tests.items()):
        assert r.summary["q_peak_kpa"] == res["q_peak_kpa"][k], name
    assert s.report.is_file()
    binary = os.environ.get("TRIAX_BIN")
    if not binary:
        pytest.skip("TRIAX_BIN (the triax binary to compare with) is not set")
    subprocess.run([binary, "study", str(study_file(tmp_path, STUDY)), "--out",
                    str(tmp_path / "cli"), "--jobs", "1"], check=True, capture_output=True)
    for name in tests:
        for f in ["timeseries.csv", "config.toml", "packing.csv"]:
            assert (tmp_path / "py" / name / f).read_bytes() == \
                (tmp_path / "cli" / name / f).read_bytes(), (name, f)
    assert without_clock_columns(tmp_path / "py" / "results.csv") == \
        without_clock_columns(tmp_path / "cli" / "results.csv")
    # Called again, the study keeps its finished tests.
    again = triax.study(STUDY, out=tmp_path / "py", jobs=JOBS)
    assert without_clock_columns(again.out / "results.csv") == \
        without_clock_columns(tmp_path / "cli" / "results.csv")


def test_bad_study_input_raises_config_error_before_anything_is_written(tmp_path):
    out = tmp_path / "never"
    bad = dict(STUDY, vary=[{"group": "mu", "contact.friction": [0.3, -0.6]}])
    with pytest.raises(triax.ConfigError, match=r"contact.friction = -0.6"):
        triax.study(bad, out=out)
    with pytest.raises(triax.ConfigError, match="jobs = 0"):
        triax.study(STUDY, out=out, jobs=0)
    with pytest.raises(triax.ConfigError, match="no-such-preset"):
        triax.study("no-such-preset", out=out)
    assert not out.exists()


def test_ctrl_c_stops_a_study_with_checkpoints_and_the_next_call_finishes_it(tmp_path):
    import signal
    import threading

    longer = dict(STUDY, base=dict(TINY, test=dict(TINY["test"], final_axial_strain=0.03),
                                   run=dict(TINY["run"], max_steps_per_stage=20000)))
    whole = triax.study(longer, out=tmp_path / "whole", jobs=JOBS)
    # Python's own Ctrl-C handler, whatever this process inherited (a job
    # started in the background of a shell has SIGINT ignored).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    done = threading.Event()

    def ctrl_c_in_shear():
        # Ctrl-C once a test's timeseries has a shear row: the tests are
        # stepping then (a fixed delay could land after the last step on a
        # quiet machine, in the end-of-test outputs).
        while not done.wait(0.02):
            if any(",shear," in p.read_text()
                   for p in (tmp_path / "cut").glob("*/timeseries.csv")):
                os.kill(os.getpid(), signal.SIGINT)
                return

    watcher = threading.Thread(target=ctrl_c_in_shear)
    watcher.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            triax.study(longer, out=tmp_path / "cut", jobs=JOBS)
    finally:
        done.set()
        watcher.join()
        signal.signal(signal.SIGINT, previous)
    markers = [json.loads(p.read_text())["status"]
               for p in (tmp_path / "cut").glob("*/triax-run.json")]
    assert "interrupted" in markers, markers
    done = triax.study(longer, out=tmp_path / "cut", jobs=JOBS)
    for name in whole.tests:
        assert (done.out / name / "timeseries.csv").read_bytes() == \
            (whole.out / name / "timeseries.csv").read_bytes(), name
    assert without_clock_columns(done.out / "results.csv") == \
        without_clock_columns(whole.out / "results.csv")


def test_a_calibration_from_python_is_the_command_lines_and_continues(tmp_path):
    targets = dict(target_q_peak_kpa=45.0, tolerance=0.01, max_evaluations=3)
    c = triax.calibrate(TINY, out=tmp_path / "py", threads=1, **targets)
    assert 1 <= len(c.evaluations) <= 3
    assert c.evaluations[-1]["friction"] > 0
    assert c.kn_n_per_m > 0 and 0.01 <= c.friction <= 10.0
    assert f"friction = {c.friction}" in c.config.read_text()
    with pytest.raises(triax.ConfigError) as e:
        triax.calibrate(TINY, out=tmp_path / "never", target_q_peak_kpa=-3.0,
                        max_evaluations=0)
    assert "target_q_peak_kpa = -3" in str(e.value) and "max_evaluations = 0" in str(e.value)
    assert not (tmp_path / "never").exists()
    # Called again in its folder, it reads its evaluations back.
    log = (c.out / "calibration.json").read_text()
    again = triax.calibrate(TINY, out=tmp_path / "py", threads=1, **targets)
    assert (again.out / "calibration.json").read_text() == log
    binary = os.environ.get("TRIAX_BIN")
    if not binary:
        pytest.skip("TRIAX_BIN (the triax binary to compare with) is not set")
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(triax._toml_text(TINY))
    subprocess.run([binary, "calibrate", str(cfg), "--out", str(tmp_path / "cli"),
                    "--threads", "1", "--target-q-peak-kpa", "45", "--tolerance", "0.01",
                    "--max-evaluations", "3"], check=True, capture_output=True)
    assert (tmp_path / "cli" / "calibration.json").read_text() == log
    assert (tmp_path / "cli" / "calibrated.toml").read_text() == c.config.read_text()
