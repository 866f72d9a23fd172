"""Threshold check against an archive: would NEW settings have stopped a good test or missed a
known anomaly? (``workbench check``)

Every archived test is re-run under NEW and CURRENT settings (one Dask job per test). Per test
and settings: the alarms (every diagnoser/branch with a raised flag: its first alarm, its alarm
events = rising edges), the alarms gained and lost from CURRENT to NEW, and for an annotated
anomaly its detection (the earliest flag at or after the annotated onset, any diagnoser, any
branch) and delay.

Verdict on NEW: it **fails** if it raises any alarm on a test marked nominal, or misses an
annotated anomaly (a test with a fault annotation, or marked ``nominal = false`` without one:
then any alarm counts as its detection). Tests whose state is unknown are reported, not judged.
A ``dropout`` annotation (missing samples) is reported but not judged: by design a missing
sample neither raises nor clears a flag, so no setting can "detect" it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from workbench.bench.cluster import run_jobs
from workbench.bench.metrics import alarm_events, detection_delay
from workbench.bench.settings_source import LabelledSettings
from workbench.campaign import Campaign, open_campaign
from workbench.errors import WorkbenchError
from workbench.record import Fault

#: Annotated fault kinds reported but not judged (see the module docstring).
NOT_JUDGED: frozenset[str] = frozenset({"dropout"})

__all__ = [
    "TraceOutcome",
    "RunOutcome",
    "TestCheck",
    "CheckReport",
    "check_campaign",
    "format_report",
]


@dataclass(frozen=True)
class TraceOutcome:
    """One diagnoser on one branch under one setting."""

    key: str
    first_alarm_s: float | None
    events: int
    flagged_share: float
    delays_s: tuple[float, ...]  # per annotated fault: delay [s] or NaN
    standing: tuple[bool, ...] = ()  # per fault: the flag was already up just before the onset


@dataclass(frozen=True)
class RunOutcome:
    """One test under one setting: the traces that alarmed (others are silent)."""

    alarms: tuple[TraceOutcome, ...]

    @property
    def keys(self) -> set[str]:
        return {a.key for a in self.alarms}

    def detection(self, k: int) -> tuple[float, str] | None:
        """(delay [s], key) of the earliest detection of fault ``k``, or None."""
        hits = [(a.delays_s[k], a.key) for a in self.alarms if not math.isnan(a.delays_s[k])]
        return min(hits) if hits else None


@dataclass
class TestCheck:
    __test__ = False

    test_id: str
    nominal: bool | None
    faults: tuple[Fault, ...]
    runs: dict[str, RunOutcome] = field(default_factory=dict)

    @property
    def is_anomaly(self) -> bool:
        """A judged anomaly: a fault annotation (other than a dropout), or ``nominal = false``."""
        if self.faults:
            return any(f.kind not in NOT_JUDGED for f in self.faults)
        return self.nominal is False

    def false_alarm(self, label: str) -> bool:
        return self.nominal is True and bool(self.runs[label].alarms)

    def missed(self, label: str) -> list[Fault | None]:
        """Annotated anomalies not detected under ``label`` (None: an unannotated anomaly)."""
        run = self.runs[label]
        if self.faults:
            return [f for k, f in enumerate(self.faults)
                    if f.kind not in NOT_JUDGED and run.detection(k) is None]  # fmt: skip
        if self.nominal is False and not run.alarms:
            return [None]
        return []

    def gained(self, new: str, current: str) -> list[str]:
        return sorted(self.runs[new].keys - self.runs[current].keys)

    def lost(self, new: str, current: str) -> list[str]:
        return sorted(self.runs[current].keys - self.runs[new].keys)


@dataclass
class CheckReport:
    campaign: str
    new: LabelledSettings
    current: LabelledSettings
    tests: list[TestCheck]

    def false_alarms(self, label: str) -> list[str]:
        return [t.test_id for t in self.tests if t.false_alarm(label)]

    def misses(self, label: str) -> list[str]:
        return [t.test_id for t in self.tests if t.missed(label)]

    @property
    def passed(self) -> bool:
        """NEW raises no alarm on a nominal test and misses no annotated anomaly."""
        return not self.false_alarms(self.new.label) and not self.misses(self.new.label)


def _outcome(traces: Sequence, faults: Sequence[Fault]) -> RunOutcome:
    alarms = []
    for tr in traces:
        flags = np.asarray(tr.flag, dtype=bool)
        if not flags.any():
            continue
        whole = (float(tr.t[0]), math.inf)
        delays = tuple(detection_delay(flags, tr.t, f.onset_s) for f in faults)
        before = [int(np.searchsorted(tr.t, f.onset_s, side="left")) - 1 for f in faults]
        standing = tuple(bool(i >= 0 and flags[i]) for i in before)
        alarms.append(TraceOutcome(tr.key, tr.first_alarm_s, alarm_events(flags, tr.t, whole),
                                   tr.flagged_share, delays, standing))  # fmt: skip
    return RunOutcome(tuple(alarms))


def _check_job(job: tuple[str, str, tuple[LabelledSettings, ...]]) -> dict[str, RunOutcome]:
    """One test under every setting (runs on a worker: loads the file itself)."""
    from workbench import diag

    root, test_id, runs = job
    record = open_campaign(root).load(test_id)
    faults = record.meta.faults
    return {r.label: _outcome(diag.run_diagnosers(record, r.settings), faults) for r in runs}


def check_campaign(
    campaign: Campaign,
    new: LabelledSettings,
    current: LabelledSettings,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
) -> CheckReport:
    """Re-run every test of ``campaign`` under ``new`` and ``current``."""
    root = str(campaign.root.resolve())
    jobs = [(root, e.id, (new, current)) for e in campaign.entries]
    outcomes = run_jobs(_check_job, jobs, workers=workers, scheduler=scheduler)
    tests = []
    for e, runs in zip(campaign.entries, outcomes, strict=True):
        meta = e.meta(campaign.name)
        tests.append(TestCheck(e.id, e.nominal, meta.faults, dict(runs)))
    return CheckReport(campaign.name, new, current, tests)


# --- text report -----------------------------------------------------------------------------


def _truth(t: TestCheck) -> str:
    if t.faults:
        return "anomaly " + ", ".join(
            f"{f.kind} {f.section} at {f.onset_s:.3f} s" for f in t.faults
        )
    return {True: "nominal", False: "anomaly (not annotated)", None: "unknown"}[t.nominal]


def _alarms_text(run: RunOutcome) -> str:
    if not run.alarms:
        return "no alarm"
    parts = []
    for a in sorted(run.alarms, key=lambda a: (a.first_alarm_s or 0.0, a.key)):
        first = "-" if a.first_alarm_s is None else f"{a.first_alarm_s:.3f} s"
        parts.append(f"{a.key} (first {first}, {a.events} event{'s' * (a.events != 1)})")
    return "; ".join(parts)


def _verdict(t: TestCheck, label: str) -> str:
    run = t.runs[label]
    if t.nominal is True:
        return "FALSE ALARM" if run.alarms else "ok"
    if t.faults:
        words = []
        for k, f in enumerate(t.faults):
            hit = run.detection(k)
            if hit is None:
                words.append(f"{f.kind} {'missed' if f.kind not in NOT_JUDGED else 'not seen'}"
                             + (" (not judged)" if f.kind in NOT_JUDGED else ""))  # fmt: skip
                continue
            text = f"{f.kind} detected after {hit[0]:.3f} s by {hit[1]}"
            by = next(a for a in run.alarms if a.key == hit[1])
            if by.standing and by.standing[k]:
                text += " (alarm already raised before the onset)"
            words.append(text)
        return "; ".join(words)
    if t.nominal is False:
        return "detected" if run.alarms else "MISSED"
    return "not judged"


def format_report(report: CheckReport) -> str:
    """The report printed by ``workbench check``."""
    n, c = report.new, report.current
    lines = [
        f"campaign {report.campaign}: {len(report.tests)} tests",
        f"  NEW     = {n.source} [{n.digest}]",
        f"  CURRENT = {c.source} [{c.digest}]",
        "",
    ]
    for t in report.tests:
        lines.append(f"{t.test_id}: {_truth(t)}")
        for tag, s in (("NEW    ", n), ("CURRENT", c)):
            lines.append(f"  {tag} {_verdict(t, s.label)} | {_alarms_text(t.runs[s.label])}")
        gained, lost = t.gained(n.label, c.label), t.lost(n.label, c.label)
        lines.append(f"  gained: {', '.join(gained) or '-'}   lost: {', '.join(lost) or '-'}")
    nominal = sum(1 for t in report.tests if t.nominal is True)
    anomalies = sum(1 for t in report.tests if t.is_anomaly)
    lines.append("")
    for tag, s in (("NEW    ", n), ("CURRENT", c)):
        fa, miss = report.false_alarms(s.label), report.misses(s.label)
        lines.append(
            f"{tag} false alarms on {len(fa)}/{nominal} nominal tests"
            + (f" ({', '.join(fa)})" if fa else "")
            + f"; missed {len(miss)}/{anomalies} annotated anomalies"
            + (f" ({', '.join(miss)})" if miss else "")
        )
    lines.append("PASS: NEW raises no alarm on a nominal test and misses no annotated anomaly"
                 if report.passed else "FAIL: NEW " + _fail_reason(report))  # fmt: skip
    return "\n".join(lines)


def _fail_reason(report: CheckReport) -> str:
    why = []
    if report.false_alarms(report.new.label):
        why.append("raises alarms on nominal tests")
    if report.misses(report.new.label):
        why.append("misses annotated anomalies")
    return " and ".join(why)


def check(
    campaign_dir: str | Path,
    new_settings: str | Path,
    against: str | Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
) -> CheckReport:
    """The library side of ``workbench check``: open, resolve both settings, run."""
    from workbench.bench.settings_source import settings_for_campaign, settings_from_file

    campaign = open_campaign(campaign_dir)
    if not campaign.entries:
        raise WorkbenchError(campaign.root / "campaign.toml", "no [[test]] to check")
    new = settings_from_file("NEW", new_settings)
    current = (settings_from_file("CURRENT", against) if against is not None
               else settings_for_campaign("CURRENT", campaign))  # fmt: skip
    return check_campaign(campaign, new, current, workers=workers, scheduler=scheduler)


def write_check_rrd(campaign_dir: str | Path, report: CheckReport, output: Path) -> Path:
    """Both settings side by side in one recording (NEW as ``A``, CURRENT as ``B``), written
    by the replay engine (:func:`workbench.replay.run.write_replay`)."""
    from workbench.replay import settings as replay_settings
    from workbench.replay.run import SettingsRun, open_source, write_replay

    runs = [
        SettingsRun(label, f"{s.label}: {s.source}", s.settings, s.digest,
                    replay_settings.settings_text(s.settings))
        for label, s in (("A", report.new), ("B", report.current))
    ]  # fmt: skip
    write_replay(output, open_source(campaign_dir), runs, replay_settings.diagnose)
    return output
