"""Settings: TOML round trip, hash, strict keys, CUSUM overrides."""

from __future__ import annotations

import math

import pytest

from workbench.diag import default_settings, load_settings, save_settings, settings_hash
from workbench.diag.settings import rounded
from workbench.errors import WorkbenchError


def test_round_trip_and_hash(tmp_path, make_synth):
    from workbench.diag import calibrate

    s = calibrate([make_synth(n=8000, seed=1)])
    path = save_settings(s, tmp_path / "settings.toml")
    back = load_settings(path)
    assert back == rounded(s)  # the file stores DIGITS significant digits
    assert settings_hash(back) == settings_hash(s)
    assert len(settings_hash(s)) == 12
    changed = s.with_section("KF-P", "V2", qd_rel=2e-5)
    assert settings_hash(changed) != settings_hash(s)
    assert math.isinf(back.general.stop_s)  # inf survives TOML


def test_keys_left_out_take_defaults(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[general]\nstart_s = 4\n\n[KF-P.V2]\n"lambda" = 9.5\n')
    s = load_settings(path)
    d = default_settings()
    assert s.general.start_s == 4.0
    assert s.get("KF-P", "V2").lambda_ == 9.5
    assert s.get("KF-P", "V1") == d.get("KF-P", "V1")
    assert s.get("PI", "V2") == d.get("PI", "V2")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[KF-P.V2]\nqd_rell = 1.0\n", "KF-P.V2: unknown key 'qd_rell' (did you mean 'qd_rel'?)"),
        ('[PI.V2]\nc0 = "big"\n', "PI.V2.c0: expected a number, got str"),
        ("[PI.V2]\nc0 = true\n", "PI.V2.c0: expected a number, got a boolean"),
        ("[PI.X9]\nc0 = 1.0\n", "PI.X9: unknown section 'X9'"),
        ("[KFP.V2]\nb = 1.0\n", "top level: unknown table 'KFP'"),
        ("[general]\nstart_s = nan\n", "general.start_s: nan is not allowed"),
        ("[general\n", "not valid TOML"),
    ],
)
def test_bad_settings_name_file_and_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(WorkbenchError) as e:
        load_settings(path)
    assert str(e.value).startswith(f"{path}: ")
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_missing_file(tmp_path):
    with pytest.raises(WorkbenchError, match="no such file"):
        load_settings(tmp_path / "absent.toml")


def test_with_cusum_paper_setting():
    s = default_settings()
    paper = s.with_cusum(lambda_=2.0, delta_sigma=1.0)
    for name in ("PI", "KF-P", "KF-T"):
        for sec, p in paper.table(name).items():
            assert p.lambda_ == 2.0
            assert p.delta == s.get(name, sec).sigma
    # the paper's setting gives many false alarms per firing at 1 kHz, the default design few
    assert min(paper.expected_false_alarms().values()) > 10
    # the design target is bench-wide: the residuals' expected false alarms add up to it
    assert sum(s.expected_false_alarms().values()) <= s.general.target_false_alarms * 1.0001
    assert s.with_cusum(persist_s=0.2).get("PI", "M").persist_s == 0.2
