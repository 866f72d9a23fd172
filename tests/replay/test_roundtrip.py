"""Write a replay with hand-made traces, read the .rrd back, compare with what was logged."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from replay_helpers import fake_analyse, fake_diagnose, write_campaign

from workbench.replay import layout, logger, readback
from workbench.replay.run import SettingsRun, open_source, write_replay


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory):
    root = tmp_path_factory.mktemp("rt")
    camp = write_campaign(root / "camp", n_tests=2)
    source = open_source(camp)
    runs = [
        SettingsRun("A", "a.toml", 1.0, "hashA", "k = 1"),
        SettingsRun("B", "b.toml", 3.0, "hashB", "k = 3"),
    ]
    out = root / "camp.rrd"
    result = write_replay(out, source, runs, fake_analyse, units="si")
    records = {tid: load() for tid, load, _ in source.tests}
    return out, result, records, readback.read_rrd(out)


def test_every_measured_channel_is_there_bit_identical(written) -> None:
    out, _, records, data = written
    for tid, rec in records.items():
        t_ns = logger.test_time_ns(rec.t)
        groups = layout.meas_groups(rec.channels)
        assert set(groups) == {"V1", "V2", "chamber"}
        for members in groups.values():
            ent = data[layout.meas_path(tid, members[0])]
            assert ent.rows == rec.n_samples
            np.testing.assert_array_equal(ent.timelines["test_time"], t_ns)
            np.testing.assert_array_equal(ent.timelines["sample"], np.arange(rec.n_samples))
            values = ent.values("Scalars:scalars").reshape(rec.n_samples, len(members))
            for k, ch in enumerate(members):
                np.testing.assert_array_equal(values[:, k], rec[ch])


def test_diagnoser_outputs_identical_at_logging_precision(written) -> None:
    _, _, records, data = written
    f32 = logger.logged_values
    for tid, rec in records.items():
        for label, scale in (("A", 1.0), ("B", 3.0)):
            traces = fake_diagnose(rec, scale)
            for section in ("V1", "V2"):
                mine = [tr for tr in traces if tr.section == section]
                estimates, scalars = logger.section_series(mine)
                # the redline has neither an estimate nor a residual: only its flag lane
                assert estimates == ("KF-P",)
                assert scalars == ("KF-P residual", "KF-P S1", "KF-P S2")
                ent = data[layout.section_diag_path(tid, label, section)]
                t_ns = logger.test_time_ns(rec.t)
                assert ent.rows == rec.n_samples
                np.testing.assert_array_equal(ent.timelines["test_time"], t_ns)
                np.testing.assert_array_equal(ent.timelines["sample"], np.arange(rec.n_samples))
                kfp = mine[0]
                np.testing.assert_array_equal(
                    ent.values("Measurements:values"), f32(kfp.estimate, "float32")
                )
                np.testing.assert_array_equal(
                    ent.values("Measurements:variances"), f32(kfp.variance, "float32")
                )
                series = ent.values("Scalars:scalars")
                assert series.shape == (rec.n_samples, 3)
                # the sums are logged over their threshold: the threshold line is at 1
                ratios = (kfp.s1 / kfp.threshold, kfp.s2 / kfp.threshold)
                for k, x in enumerate((kfp.residual, *ratios)):
                    np.testing.assert_array_equal(series[:, k], f32(x, "float32"))
                    np.testing.assert_allclose(series[:, k], x, rtol=6e-8, atol=1e-300)
                if (tid, section) == ("T02", "V2"):  # the leak's runaway sum goes over 1
                    assert series[:, 1].max() > 1.0
                thr = data[layout.threshold_path(tid, label, section, "KF-P")]
                np.testing.assert_array_equal(thr.values("Scalars:scalars"), [1.0, 1.0])
                np.testing.assert_array_equal(thr.timelines["test_time"], t_ns[[0, -1]])
                assert layout.threshold_path(tid, label, section, "redlines") not in data
                for tr in mine:  # the flag lane, expanded back to samples, equals the flag
                    lane = data[layout.flag_path(tid, label, section, tr.diagnoser)]
                    idx = lane.timelines["sample"]
                    states = np.asarray(lane.strings("StateChange:state"))
                    at = np.searchsorted(idx, np.arange(rec.n_samples), "right") - 1
                    np.testing.assert_array_equal(states[at] == "ALARM", tr.flag)
                    np.testing.assert_array_equal(
                        states[at] == "warm-up", ~tr.flag & (tr.status == 3)
                    )
                    np.testing.assert_array_equal(lane.timelines["test_time"], t_ns[idx])


def test_alarm_events_and_truth_lanes(written) -> None:
    _, result, records, data = written
    rec = records["T02"]
    traces = fake_diagnose(rec, 1.0)
    events = data[layout.events_path("T02", "A")].strings("TextLog:text")
    expected = sorted(
        (tr.t[i], text) for tr in traces for i, text, _ in logger.alarm_transitions(tr, "T02")
    )
    assert events == [text for _, text in expected]
    pattern = re.compile(r"^T02 · (KF-P|redlines) V[12] (alarm|cleared) at [+-]\d+\.\d{3} s$")
    assert all(pattern.match(e) for e in events), events[:5]
    assert any(e.startswith("T02 · KF-P V2 alarm at +") for e in events)
    truth = data[layout.truth_path("T02", "V2")]
    assert truth.strings("StateChange:state") == ["nominal", "L3 50 % quick"]
    np.testing.assert_array_equal(
        truth.timelines["test_time"], logger.test_time_ns(np.array([rec.t[0], 1.5]))
    )
    assert data[layout.truth_path("T01", "V2")].strings("StateChange:state") == ["nominal"]
    summary = {s.test_id: s for s in result.tests}
    assert summary["T02"].truth == "L3 V2 at +1.500 s"
    n_raises = sum(1 for tr in traces for _, _, lv in logger.alarm_transitions(tr) if lv == "WARN")
    assert summary["T02"].alarm_count("A") == n_raises
    # a higher threshold (B) raises no more alarms than A
    assert summary["T02"].alarm_count("B") <= summary["T02"].alarm_count("A")


def test_every_logged_entity_reads_back_with_its_rows(written) -> None:
    _, result, _, data = written
    for ent in result.entities:
        if ent.rows == 0:
            assert ent.path not in data
            continue
        assert data[ent.path].rows == ent.rows, ent.path


def test_properties_blueprint_and_verify(written) -> None:
    out, _, _, _ = written
    props = readback.read_properties(out)
    assert props["campaign"]["name"] == "camp"
    assert props["settings_A"] == {"source": "a.toml", "hash": "hashA"}
    assert props["settings_B"]["hash"] == "hashB"
    prov = props["provenance"]
    assert prov["settings_hash_B"] == "hashB"
    import rerun

    assert prov["rerun_version"] == rerun.__version__
    assert prov["git_revision"]
    assert props["test_T02"]["faults"].startswith("L3 V2 at +1.500 s")
    assert props["test_T02"]["pc_bar"] == 30.0
    assert readback.has_blueprint(out)
    assert readback.recording_ids(out) == ["camp"]
    rerun_cli = Path(sys.executable).parent / "rerun"
    cmd = [str(rerun_cli)] if rerun_cli.exists() else ["rerun"]
    done = subprocess.run(cmd + ["rrd", "verify", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_test_level_lanes(written) -> None:
    _, _, records, data = written
    rec = records["T02"]
    traces = fake_diagnose(rec, 1.0)
    lane = data[layout.alarms_path("T02", "A")]
    idx = lane.timelines["sample"]
    states = np.asarray(lane.strings("StateChange:state"))
    per_sample = states[np.searchsorted(idx, np.arange(rec.n_samples), "right") - 1]
    any_flag = np.any([tr.flag for tr in traces], axis=0)
    np.testing.assert_array_equal(per_sample != "ok", any_flag)
    first = int(np.flatnonzero(any_flag)[0])
    expected = ", ".join(f"{tr.diagnoser} {tr.section}" for tr in traces if tr.flag[first])
    assert per_sample[first] == expected
    truth = data[layout.truth_summary_path("T02")]
    assert truth.strings("StateChange:state") == ["nominal", "V2 L3 50 % quick"]
    assert data[layout.truth_summary_path("T01")].strings("StateChange:state") == ["nominal"]


def test_open_tab_choices(tmp_path: Path) -> None:
    from workbench.errors import WorkbenchError

    camp = write_campaign(tmp_path / "camp", n_tests=2, n=1500)
    source = open_source(camp)
    runs = [SettingsRun("A", "a.toml", 1.0)]
    for tab in ("overview", "T01", "T02/V1", "T02/combustion"):
        out = tmp_path / f"{tab.replace('/', '_')}.rrd"
        write_replay(out, source, runs, fake_analyse, active=tab)
        assert readback.has_blueprint(out)
    with pytest.raises(WorkbenchError, match="no tab 'V9'"):
        write_replay(tmp_path / "bad.rrd", source, runs, fake_analyse, active="T02/V9")
    assert not (tmp_path / "bad.rrd").exists()


def test_a_failure_midway_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    camp = write_campaign(tmp_path / "camp", n_tests=2, n=1500)
    out = tmp_path / "keep.rrd"
    out.write_bytes(b"previous recording")

    def broken(record, run):  # type: ignore[no-untyped-def]
        if record.meta.test_id == "T02":
            raise RuntimeError("diagnoser crashed")
        return fake_analyse(record, run)

    with pytest.raises(RuntimeError, match="crashed"):
        write_replay(out, open_source(camp), [SettingsRun("A", "a", 1.0)], broken)
    assert out.read_bytes() == b"previous recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["camp", "keep.rrd"]
