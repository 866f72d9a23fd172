"""Path safety: test ids are simple names, test files stay in the campaign folder, convert never
writes into, over or around its input."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from inputs_helpers import assert_refused, edit_toml, make_campaign, snapshot  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from workbench.cli.main import app  # noqa: E402


@pytest.mark.parametrize(
    "bad_id", ["../../x/T01", "/abs/path/to/campaign/T02", "..", "a/b", "", ".hidden", "x" * 65]
)
def test_a_test_id_that_is_not_a_simple_name_is_refused(tmp_path: Path, bad_id: str) -> None:
    camp = make_campaign(tmp_path / "camp")
    edit_toml(camp / "campaign.toml", 'id = "T01"', f'id = "{bad_id}"')
    out = tmp_path / "out"
    line = assert_refused(tmp_path, ["convert", camp, out, "--force"], "test[0].id", "simple name")
    assert not out.exists() and not (tmp_path / "x").exists()
    assert len(line) < 400


def test_a_test_file_outside_the_campaign_is_refused_unless_allowed(tmp_path: Path) -> None:
    other = make_campaign(tmp_path / "other")
    camp = make_campaign(tmp_path / "camp")
    edit_toml(camp / "campaign.toml", 'file = "T01.mcap"', 'file = "../other/T01.mcap"')
    assert_refused(tmp_path, ["info", camp], "test[0].file", "outside the campaign folder")
    # a symlink inside the folder pointing outside is outside too
    (camp / "T01.mcap").unlink()
    (camp / "T01.mcap").symlink_to(other / "T02.mcap")
    edit_toml(camp / "campaign.toml", 'file = "../other/T01.mcap"', 'file = "T01.mcap"')
    assert_refused(tmp_path, ["info", camp], "test[0].file", "allow_external_files")
    # declared: it is read, and convert writes only inside OUT
    edit_toml(camp / "campaign.toml", 'name = "demo"', 'name = "demo"\nallow_external_files = true')
    before = snapshot(tmp_path)
    result = CliRunner().invoke(app, ["convert", str(camp), str(tmp_path / "out"), "--to", "csv"])
    assert result.exit_code == 0, result.output
    after = snapshot(tmp_path)
    new = sorted(k for k in after if k not in before)
    assert new == ["out/T01.csv", "out/T02.csv", "out/campaign.toml"]
    assert all(after[k] == v for k, v in before.items())
    assert "allow_external_files" not in (tmp_path / "out" / "campaign.toml").read_text()


@pytest.mark.parametrize("where", ["inside", "parent", "same", "symlink"])
def test_convert_refuses_an_output_that_is_holds_or_lies_inside_the_input(
    tmp_path: Path, where: str
) -> None:
    camp = make_campaign(tmp_path / "camp")
    out = {
        "inside": camp / "converted",
        "parent": tmp_path,
        "same": camp,
        "symlink": tmp_path / "link",
    }[where]
    if where == "symlink":
        out.symlink_to(camp)
    assert_refused(tmp_path, ["convert", camp, out, "--force"], "input")
    assert (camp / "campaign.toml").is_file()


def test_convert_of_a_file_onto_itself_through_a_symlink_is_refused(tmp_path: Path) -> None:
    camp = make_campaign(tmp_path / "camp")
    (tmp_path / "alias.mcap").symlink_to(camp / "T01.mcap")
    assert_refused(tmp_path, ["convert", camp / "T01.mcap", tmp_path / "alias.mcap", "--force"],
                   "input")  # fmt: skip
    assert_refused(tmp_path, ["convert", camp / "T01.mcap", camp, "--force"], "extension")


def test_an_error_quotes_at_most_a_short_sanitised_excerpt(tmp_path: Path) -> None:
    camp = make_campaign(tmp_path / "camp")
    secret = "SECRET-TOKEN-" + "x" * 80
    edit_toml(camp / "campaign.toml", 'id = "T01"', f'id = "{secret}\\u001b[31m"')
    line = assert_refused(tmp_path, ["info", camp], "test[0].id")
    assert secret not in line and "\x1b" not in line
    quoted = line.split("test id ")[1].split(" is not")[0]
    assert len(quoted) <= 40 + 5  # quotes and the "..." mark
