"""Natively multi-rate test files: each channel on its own acquisition time base (TDMS groups).

A record whose slow channels are held (profile ``realistic-held``) is written as a LabVIEW TDMS
file with one group per acquisition rate: group ``workbench`` holds the time channel ``t`` at
the record's rate and the fast channels, group ``rate_<R>Hz`` a time channel at rate ``R`` and
the channels acquired at that rate, fresh samples only. The test metadata is in the root
properties, as :mod:`workbench.io.tdms_format` writes it. Read back, the loader aligns the
groups onto the fastest time base by zero-order hold (:func:`workbench.align.align_streams`),
which gives the held record again, bit for bit (values are written as float64).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.io.atomic import atomic_output
from workbench.io.metadata import meta_to_fields, si_units_of
from workbench.rates import channel_rates
from workbench.record import TestRecord

__all__ = ["write_multirate_tdms"]

_PREFIX = "workbench."


def write_multirate_tdms(record: TestRecord, path: str | Path) -> Path:
    """Write ``record`` to ``path`` (``.tdms``) with every held channel in a group at its own
    rate (rates from :func:`workbench.rates.channel_rates`); atomic."""
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    path = Path(path)
    units = si_units_of(record.channels)
    t_file = record.file_time
    groups: dict[str, list[tuple[str, np.ndarray]]] = {}
    times: dict[str, np.ndarray] = {"workbench": t_file}
    for k, (name, rate) in enumerate(channel_rates(record).items()):
        if not rate.held:
            groups.setdefault("workbench", []).append((name, record.data[k]))
            continue
        group = f"rate_{rate.rate_hz:g}Hz"
        fresh = np.flatnonzero(rate.fresh)
        times.setdefault(group, t_file[fresh])
        if times[group].size != fresh.size or not np.array_equal(times[group], t_file[fresh]):
            group = f"{group}_{name}"  # same rate, another phase: a group of its own
            times[group] = t_file[fresh]
        groups.setdefault(group, []).append((name, record.data[k, fresh]))
    root = {_PREFIX + k: v for k, v in meta_to_fields(record.meta, units).items()}
    objects: list[object] = [RootObject(properties=root)]
    for group, channels in groups.items():
        t = times[group]
        objects += [
            GroupObject(group),
            ChannelObject(group, "t", t, properties={"unit_string": "s"}),
        ]
        for name, values in channels:
            props = {"unit_string": units[name]} if name in units else {}
            objects.append(
                ChannelObject(group, name, np.asarray(values, np.float64), properties=props)
            )
    with atomic_output(path) as tmp, TdmsWriter(str(tmp)) as writer:
        writer.write_segment(objects)
    return path
