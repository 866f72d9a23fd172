"""workbench: health-monitoring analysis and replay for the MASCOTTE water cooling circuit.

The public API is listed in ``__all__``; everything else is internal.
"""

from workbench.campaign import Campaign, CampaignInfo, TestEntry, load_test, open_campaign
from workbench.channels import ALL_CHANNELS, SECTIONS
from workbench.errors import WorkbenchError
from workbench.io import read_test_file, write_test_file
from workbench.record import Fault, OperatingPoint, TestMeta, TestRecord

__version__ = "0.1.0"

__all__ = [
    "ALL_CHANNELS",
    "SECTIONS",
    "Campaign",
    "CampaignInfo",
    "Fault",
    "OperatingPoint",
    "TestEntry",
    "TestMeta",
    "TestRecord",
    "WorkbenchError",
    "load_test",
    "open_campaign",
    "read_test_file",
    "write_test_file",
    "__version__",
]
