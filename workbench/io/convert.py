"""Conversion between formats: one test file, or a whole campaign folder.

A converted file holds the record as loaded (channel names after the tag mapping, SI units, the
file's own time base), so a converted campaign's ``campaign.toml`` has no ``[tags]`` and no
``[units]``; everything else (tests, ground truth, references) is kept. Outputs are atomic and
never replace an existing file unless ``force`` is set.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

from workbench.campaign import CAMPAIGN_FILE, load_test, open_campaign, write_campaign_toml
from workbench.errors import WorkbenchError
from workbench.io import FORMATS, adapter_for, write_test_file
from workbench.io.atomic import _umask, refuse_overwrite
from workbench.io.options import ReadOptions

__all__ = ["convert_file", "convert_campaign", "writable_formats"]


def writable_formats() -> tuple[str, ...]:
    """Names of the formats the library writes."""
    return tuple(name for name in FORMATS if adapter_for(f"x.{name}").writable)


def convert_file(
    src: str | Path, dst: str | Path, *, force: bool = False, layout: str | None = None
) -> Path:
    """Convert one test file (its campaign's mapping, units and metadata apply); ``layout``
    is the output format's layout (MCAP: ``"blocks"`` or ``"samples"``)."""
    src, dst = Path(src), Path(dst)
    adapter_for(dst)  # an unknown output extension fails before any reading
    refuse_overwrite(dst, force)
    if dst.exists() and src.resolve() == dst.resolve():
        raise WorkbenchError(dst, "input and output are the same file")
    record = load_test(src)
    return write_test_file(record, dst, layout=layout)


def convert_campaign(
    src: str | Path,
    dst: str | Path,
    *,
    fmt: str = "mcap",
    force: bool = False,
    layout: str | None = None,
) -> Path:
    """Convert every test of campaign folder ``src`` into folder ``dst`` as ``<id>.<fmt>``.

    The new folder is built beside ``dst`` and renamed into place, so a failure leaves nothing.
    With ``force`` an existing ``dst`` is replaced.
    """
    src, dst = Path(src), Path(dst)
    if fmt not in writable_formats():
        raise WorkbenchError(
            None, f"unknown output format {fmt!r} (known: {', '.join(writable_formats())})"
        )
    campaign = open_campaign(src)
    if dst.exists():
        if not force:
            raise WorkbenchError(dst, "already exists; pass --force to replace it")
        if not (dst / CAMPAIGN_FILE).is_file():
            raise WorkbenchError(dst, "exists and is not a campaign folder; not replacing it")
        if dst.resolve() == src.resolve():
            raise WorkbenchError(dst, "input and output are the same folder")
    parent = dst.parent if str(dst.parent) else Path(".")
    if not parent.is_dir():
        raise WorkbenchError(dst, f"output folder {str(parent)!r} does not exist")
    build = Path(tempfile.mkdtemp(prefix=f".{dst.name}.", suffix=".tmp", dir=parent))
    os.chmod(build, 0o777 & ~_umask())  # mkdtemp makes 0700; give the usual folder mode
    try:
        entries = []
        for e in campaign.entries:
            file = f"{e.id}.{fmt}"
            write_test_file(campaign.load(e.id), build / file, layout=layout)
            entries.append(replace(e, file=file))
        # converted files hold SI units in the workbench's own layout: no mapping, no options
        info = replace(
            campaign.info, tags={}, units={}, tests=tuple(entries), options=ReadOptions()
        )
        write_campaign_toml(info, build / CAMPAIGN_FILE)
        if dst.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{dst.name}.", suffix=".old", dir=parent))
            os.replace(dst, old / dst.name)
            os.replace(build, dst)
            shutil.rmtree(old)
        else:
            os.replace(build, dst)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            shutil.rmtree(build)
        raise
    return dst
