"""Settings values are checked when a file is read (one line naming the file and the key),
and calibration never produces settings the loader would refuse."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from workbench.cli.main import app
from workbench.diag import calibrate, load_settings
from workbench.errors import WorkbenchError
from workbench.record import TestMeta, TestRecord


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[PI.V2]\nmemory_s = 0\n", "PI.V2.memory_s"),
        ("[PI.V2]\nsigma_y = 0\n", "PI.V2.sigma_y"),
        ("[KF-P.V1]\nsigma = 0\n", "KF-P.V1.sigma"),
        ("[KF-T.M]\nrho_v2_kg = 0\n", "KF-T.M.rho_v2_kg"),
        ('[KF-T.M]\n"lambda" = -2\n', "KF-T.M.lambda"),
        ("[KF-P.T]\ndelta = inf\n", "KF-P.T.delta"),
        ("[KF-P.T]\nsigma_p2 = nan\n", "KF-P.T.sigma_p2"),
        ("[general]\nstart_s = 50\nstop_s = 10\n", "general.start_s"),
        ("[general]\nrate_hz = -1\n", "general.rate_hz"),
        ("[general]\ntarget_false_alarms = 0\n", "general.target_false_alarms"),
        ("[redline.V2]\np1_min = 5e6\np1_max = 4e6\n", "redline.V2.p1_min"),
        ("[redline.V2]\nmin_time_s = -0.1\n", "redline.V2.min_time_s"),
    ],
)
def test_bad_values_are_refused_naming_file_and_key(tmp_path, text, key):
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(WorkbenchError) as e:
        load_settings(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: {key}:") and "\n" not in msg


def test_infinite_values_where_they_mean_something(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        "[general]\nstop_s = inf\n[PI.V2]\nmemory_s = inf\n[redline.V2]\np1_max = inf\n"
    )
    s = load_settings(path)
    assert np.isinf(s.get("PI", "V2").memory_s)


def test_cli_refuses_a_bad_settings_file_in_one_line(tmp_path, make_synth):
    from workbench.io import write_test_file

    test = write_test_file(make_synth(n=3000), tmp_path / "T1.parquet")
    bad = tmp_path / "bad.toml"
    bad.write_text("[KF-P.V2]\nsigma = 0\n")
    r = CliRunner().invoke(app, ["diagnose", str(test), "--settings", str(bad)])
    assert r.exit_code == 2
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and "bad.toml" in lines[0] and "KF-P.V2.sigma" in lines[0]


def _with_channel(rec: TestRecord, channel: str, values: np.ndarray, test_id: str) -> TestRecord:
    data = rec.data.copy()
    data[rec.channels.index(channel)] = values
    return TestRecord(rec.t, data, rec.channels, TestMeta(test_id=test_id))


@pytest.mark.parametrize(
    ("fill", "words"),
    [(np.nan, "no valid samples"), (1.2, "zero noise estimate")],
    ids=["all-nan", "constant"],
)
def test_calibration_names_the_unusable_channel_and_test(make_synth, fill, words):
    rec = make_synth(n=8000, seed=2)
    bad = _with_channel(rec, "V2.Q", np.full(rec.n_samples, fill), "N7")
    with pytest.raises(WorkbenchError) as e:
        calibrate([bad])
    msg = str(e.value)
    assert msg.startswith("V2.Q:") and words in msg and "N7" in msg


def test_calibration_refuses_a_nan_target(make_synth):
    from workbench.diag import default_settings

    base = default_settings().with_general(target_false_alarms=float("nan"))
    with pytest.raises(WorkbenchError, match="general.target_false_alarms: nan"):
        calibrate([make_synth(n=8000, seed=2)], base=base)


def test_calibration_refuses_a_zero_reference_volume(make_synth):
    with pytest.raises(WorkbenchError, match=r"\[reference.V2\] volume2_m3: 0 is out of range"):
        calibrate([make_synth(n=8000, seed=2)], reference={"V2": {"volume2_m3": 0.0}})
