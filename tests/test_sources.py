"""The one source/settings layer: what a path names and where the settings come from."""

from __future__ import annotations

import shutil
from dataclasses import replace

import pytest

from workbench.campaign import read_campaign_toml, write_campaign_toml
from workbench.diag.settings import default_settings, save_settings, settings_hash
from workbench.errors import WorkbenchError
from workbench.sources import (
    DEFAULTS_LABEL,
    calibrated_label,
    open_source,
    settings_runs,
)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    from workbench.sim import SimSpec, simulate_campaign

    folder = tmp_path_factory.mktemp("camp")
    specs = [
        SimSpec(test_id="N1", duration_s=12.0, seed=1),
        SimSpec(test_id="N2", duration_s=12.0, seed=2),
    ]
    simulate_campaign(folder, "c", specs)
    return folder


def test_a_campaign_folder_is_every_test_loaded_on_demand(campaign):
    src = open_source(campaign)
    assert src.folder and src.campaign is not None and src.name == "c"
    assert [t.id for t in src.tests] == ["N1", "N2"]
    assert src.single_test is None
    assert [t.file for t in src.tests] == [campaign / t.listed for t in src.tests]
    record = src.tests[1].load()
    assert record.meta.test_id == "N2" and record.meta.campaign == "c"


def test_a_file_of_a_campaign_is_that_test_with_its_campaign(campaign):
    src = open_source(campaign / open_source(campaign).tests[0].listed)
    assert not src.folder and src.campaign is not None and src.name == "c"
    assert [t.id for t in src.tests] == ["N1"] and src.single_test == "N1"
    assert src.tests[0].load().meta.nominal is True


def test_a_lone_file_has_no_campaign(campaign, tmp_path):
    file = open_source(campaign).tests[0].file
    lone = tmp_path / f"lone{file.suffix}"
    shutil.copy(file, lone)
    src = open_source(lone)
    assert src.campaign is None and not src.folder
    assert src.name == "lone" and [t.id for t in src.tests] == ["lone"]
    with pytest.raises(WorkbenchError, match="no such channel|missing|required"):
        src.tests[0].load(required=["no.such_channel"])


def test_a_missing_path_is_one_error(tmp_path):
    with pytest.raises(WorkbenchError, match="no such file or folder"):
        open_source(tmp_path / "nothing")


def test_settings_labels(campaign, tmp_path):
    a, b = tmp_path / "strict.toml", tmp_path / "loose.toml"
    save_settings(default_settings(), a)
    save_settings(default_settings().with_cusum(lambda_=50.0), b)
    src = open_source(campaign)
    runs = settings_runs(src.campaign, [a, b])
    assert [(r.label, r.source) for r in runs] == [("A", "strict.toml"), ("B", "loose.toml")]
    assert runs[1].digest == settings_hash(runs[1].settings) != runs[0].digest
    assert "[" in runs[0].text  # the TOML document
    (cal,) = settings_runs(src.campaign, labels=("CURRENT",))
    assert (cal.label, cal.source) == ("CURRENT", "calibrated on 2 nominal tests: N1, N2")
    (lone,) = settings_runs(None)
    assert lone.source == DEFAULTS_LABEL == "defaults (no nominal test)"
    assert lone.digest == settings_hash(default_settings())
    with pytest.raises(WorkbenchError, match="at most 2 settings files"):
        settings_runs(src.campaign, [a, b, a])


def test_a_campaign_without_nominal_test_runs_the_defaults(campaign, tmp_path):
    folder = tmp_path / "nonom"
    shutil.copytree(campaign, folder)
    info = read_campaign_toml(folder / "campaign.toml")
    tests = tuple(replace(e, nominal=None) for e in info.tests)
    write_campaign_toml(replace(info, tests=tests), folder / "campaign.toml")
    (run,) = settings_runs(open_source(folder).campaign)
    assert run.source == DEFAULTS_LABEL


def test_calibrated_label_counts_and_lists():
    assert calibrated_label(["T01", "T02"]) == "calibrated on 2 nominal tests: T01, T02"
    assert calibrated_label(["T07"]) == "calibrated on 1 nominal test: T07"
