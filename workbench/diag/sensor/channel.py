"""Base of the per-channel checks (stuck, spikes, range, dropouts): one flag row per branch
signal, the branch flag raised while any of its channels is flagged."""

from __future__ import annotations

from workbench.channels import BRANCH_SIGNALS, branch_channel
from workbench.diag.sensor import base as b
from workbench.diag.sensor.settings import SensorSettings
from workbench.record import TestRecord

__all__ = ["ChannelCheck"]


class ChannelCheck(b.SensorCheck):
    signals = tuple(BRANCH_SIGNALS)
    settings: SensorSettings

    def _channels(self) -> tuple[str, ...]:
        return tuple(branch_channel(self.section, s) for s in self.signals)

    def available(self, record: TestRecord) -> bool:
        return any(c in record for c in self.channels)
