"""The template of docs/new_diagnoser.md, written to a module, registered and put through the
conformance checks: a new diagnoser needs nothing but its module and its registry line."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from workbench.diag import (
    Status,
    build,
    calibrate,
    default_names,
    default_settings,
    load_settings,
    register,
    run_diagnosers,
    save_settings,
)
from workbench.diag.base import SAMPLE_FIELDS
from workbench.diag.registry import REGISTRY
from workbench.diag.settings import rounded
from workbench.record import TestRecord

DOC = Path(__file__).resolve().parents[2] / "docs" / "new_diagnoser.md"


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    (code,) = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    path = tmp_path_factory.mktemp("template") / "wb_template_dt.py"
    path.write_text(code)
    spec = importlib.util.spec_from_file_location("wb_template_dt", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    register(module.DT)
    yield module.DT
    REGISTRY.pop("DT")
    sys.modules.pop(spec.name)


def test_template_goes_through_calibration_and_settings(template, make_synth, tmp_path):
    nominal = make_synth(seed=31)
    s = calibrate([nominal], base=default_settings(diagnosers=[*default_names(), "DT"]))
    assert s.diagnosers[-1] == "DT"
    # the synthetic branches heat the water by 48.7 K (conftest's heat balance)
    assert s.get("DT", "V2").heating_ref == pytest.approx(48.67, abs=0.05)
    assert 2.0 <= s.get("DT", "V2").lambda_ < 50.0  # designed with the other residuals
    back = load_settings(save_settings(s, tmp_path / "s.toml"))
    assert back == rounded(s)
    traces = run_diagnosers(make_synth(seed=32), s)
    dt = [tr for tr in traces if tr.diagnoser == "DT"]
    assert len(dt) == 5 and not any(tr.flag.any() for tr in dt)


def test_template_streaming_equals_batch(template, make_synth):
    s = calibrate([make_synth(seed=31)], base=default_settings(diagnosers=["DT"]))
    rec = make_synth(n=12_000, seed=33)  # -2 s .. 10 s, armed from 3 s to 8.5 s
    data = rec.data.copy()
    data[rec.channels.index("V1.T_out"), 6000:6010] = np.nan
    data[rec.channels.index("V1.T_out"), 9000:] += 5.0  # a fault at 7 s: the flag must rise
    rec = TestRecord(rec.t, data, rec.channels, rec.meta)
    batch = build("DT", "V1", s, rec).run(rec)
    d = build("DT", "V1", s, rec)
    for i in range(rec.n_samples):
        step = d.update(rec.t[i], {c: rec.data[j, i] for j, c in enumerate(rec.channels)})
        for f in SAMPLE_FIELDS:
            np.testing.assert_array_equal(getattr(step, f), getattr(batch, f)[i], err_msg=f)
        for key, v in step.extra.items():
            np.testing.assert_array_equal(v, batch.extra[key][i], err_msg=key)
    assert np.all(batch.status[6000:6010] == Status.MISSING)
    assert batch.flag[9000:].any() and not batch.flag[:9000].any()
    d.reset()
    again = d.run(rec)
    np.testing.assert_array_equal(again.s1, batch.s1)
