"""The blueprint sent with a replay recording (see ``docs/replay.md``).

Tabs: a campaign overview (every test aligned on ignition: chamber pressure, one truth lane and
one alarm lane per test and settings run, alarm events), then one tab per test holding one tab
per branch and a combustion tab. A branch tab shows, per diagnoser, the measured-vs-estimated
plot, the residual and the CUSUM with its threshold, one column per settings run (A | B side by
side under one time cursor), above the branch's flag, trips and fault lanes. Every time axis has
an explicit ``view_range`` over the whole test (without one the viewer shows only about 60 s
around the cursor).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import rerun as rr
import rerun.blueprint as rrb

from workbench.errors import WorkbenchError
from workbench.replay import layout

__all__ = ["DiagView", "BranchView", "TestView", "COMBUSTION_TAB", "full_axis", "build_blueprint"]

#: Line colours of the tests in the overview (RGB).
_PALETTE = [
    [30, 136, 229],
    [239, 83, 80],
    [67, 160, 71],
    [255, 179, 0],
    [142, 36, 170],
    [0, 172, 193],
    [216, 27, 96],
    [124, 179, 66],
    [94, 53, 177],
    [255, 112, 67],
]


@dataclass(frozen=True)
class DiagView:
    """What one diagnoser logged on one branch (the same for every settings run)."""

    diagnoser: str
    measured_channel: str | None = None
    estimate_name: str = ""
    unit: str = ""
    estimate: bool = False
    residual: bool = False
    cusum: bool = False
    trips: bool = False

    @property
    def has_plots(self) -> bool:
        return self.estimate or self.residual or self.cusum


@dataclass(frozen=True)
class BranchView:
    """One branch: its diagnosers and the series of its diagnoser entity (in logged order)."""

    section: str
    diagnosers: tuple[DiagView, ...] = ()
    estimates: tuple[str, ...] = ()
    scalars: tuple[str, ...] = ()


@dataclass(frozen=True)
class TestView:
    """One logged test: its id, time span [s, test time] and branches."""

    __test__ = False

    test_id: str
    start_s: float
    stop_s: float
    branches: tuple[BranchView, ...] = ()
    channels: tuple[str, ...] = ()
    overview_channel: str | None = None
    extra: dict[str, str] = field(default_factory=dict)  # fault_section: the tab to open


def full_axis(start_s: float, stop_s: float) -> rrb.TimeAxis:
    """A time axis showing ``start_s`` .. ``stop_s`` (test time [s])."""
    return rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=start_s),
            end=rrb.TimeRangeBoundary.absolute(seconds=stop_s),
        )
    )


def _only(test: TestView, channel: str, **style: Any) -> tuple[str, rr.blueprint.Visualizer]:
    """The measurement entity of ``channel`` and a visualizer showing only that series."""
    members = layout.meas_groups(test.channels)[layout.channel_parts(channel)[0]]
    visible = [c == channel for c in members]
    path = layout.meas_path(test.test_id, channel)
    return path, rr.SeriesLines(visible_series=visible, **style).visualizer()


def _scalars(branch: BranchView, *shown: str) -> rr.blueprint.Visualizer:
    """The section entity's series lines, only ``shown`` (e.g. ``"KF-P residual"``)."""
    return rr.SeriesLines(visible_series=[n in shown for n in branch.scalars]).visualizer()


def _estimate(branch: BranchView, diagnoser: str) -> rr.blueprint.Visualizer:
    """The section entity's estimate bands, only ``diagnoser``'s."""
    visible = [n == diagnoser for n in branch.estimates]
    return rr.Measurements.from_fields(visible_series=visible).visualizer()


def _plot(
    name: str, contents: list[str], axis: rrb.TimeAxis, overrides: dict[Any, Any]
) -> rrb.TimeSeriesView:
    """A time-series view without a legend (hidden series would crowd it: the view's name says
    what each colour is)."""
    return rrb.TimeSeriesView(
        name=name,
        origin="/",
        contents=contents,
        axis_x=axis,
        overrides=overrides,
        plot_legend=rrb.PlotLegend(visible=False),
    )


def _diag_row(
    test: TestView, branch: BranchView, label: str, title: str, d: DiagView
) -> rrb.Horizontal:
    axis = full_axis(test.start_s, test.stop_s)
    root = layout.section_diag_path(test.test_id, label, branch.section)
    unit = f" [{d.unit}]" if d.unit else ""
    views = []
    if d.estimate:
        contents = [root]
        overrides: dict[Any, Any] = {root: _estimate(branch, d.diagnoser)}
        what = f"{d.estimate_name or 'estimate'} estimate ±σ (blue){unit}"
        if d.measured_channel:
            path, visualizer = _only(test, d.measured_channel)
            contents.insert(0, path)
            overrides[path] = visualizer
            what = f"{d.measured_channel} measured (grey) vs {what}"
        views.append(_plot(f"{title}{d.diagnoser}: {what}", contents, axis, overrides))
    if d.residual:
        views.append(
            _plot(
                f"{title}{d.diagnoser}: residual{unit}",
                [root],
                axis,
                {root: _scalars(branch, f"{d.diagnoser} residual")},
            )
        )
    if d.cusum:
        threshold = layout.threshold_path(test.test_id, label, branch.section, d.diagnoser)
        views.append(
            _plot(
                f"{title}{d.diagnoser}: CUSUM S1 (violet), S2 (cyan), threshold λδ (red)",
                [root, threshold],
                axis,
                {root: _scalars(branch, f"{d.diagnoser} S1", f"{d.diagnoser} S2")},
            )
        )
    return rrb.Horizontal(*views, name=f"{label} {d.diagnoser}")


def _prefix(row: int, label: str, title: str, n_labels: int) -> str:
    """View-name prefix: the full settings title on the first row, then the label (A/B)."""
    if row == 0:
        return f"{title} · "
    return f"{label} · " if n_labels > 1 else ""


def _branch_tab(
    test: TestView, branch: BranchView, labels: Sequence[str], titles: Sequence[str]
) -> rrb.Vertical:
    axis = full_axis(test.start_s, test.stop_s)
    plotted = [d for d in branch.diagnosers if d.has_plots]
    columns = [
        rrb.Vertical(
            *[
                _diag_row(test, branch, label, _prefix(k, label, title, len(labels)), d)
                for k, d in enumerate(plotted)
            ],
            name=title,
        )
        for label, title in zip(labels, titles, strict=True)
    ]
    lanes = [layout.truth_path(test.test_id, branch.section)]
    for label in labels:
        for d in branch.diagnosers:
            lanes.append(layout.flag_path(test.test_id, label, branch.section, d.diagnoser))
            if d.trips:
                lanes.append(layout.trips_path(test.test_id, label, branch.section, d.diagnoser))
    parts: list[rrb.Container | rrb.View] = []
    if plotted:
        parts.append(rrb.Horizontal(*columns) if len(columns) > 1 else columns[0])
    parts.append(
        rrb.StateTimelineView(
            name=f"{test.test_id} {branch.section}: truth and flags",
            origin="/",
            contents=lanes,
            time_view=axis,
        )
    )
    shares = [max(len(plotted), 1) * 3.0, 1.0 + 0.6 * len(lanes)] if plotted else [1.0]
    return rrb.Vertical(*parts, row_shares=shares, name=branch.section)


#: Name of the per-test tab of the combustion-side channels (everything not on a water branch).
COMBUSTION_TAB = "combustion"


def _combustion_tab(test: TestView, labels: Sequence[str]) -> rrb.Vertical | None:
    """The chamber and feed-line channels, one plot each, over the test's truth and alarm lanes
    (failure L1 shows here: the mixture ratio rises)."""
    branches = {b.section for b in test.branches}
    channels = [
        c
        for group, members in layout.meas_groups(test.channels).items()
        if group not in branches
        for c in members
    ]
    if not channels:
        return None
    axis = full_axis(test.start_s, test.stop_s)
    plots = []
    for channel in channels:
        path, visualizer = _only(test, channel)
        plots.append(_plot(f"{channel} measured", [path], axis, {path: visualizer}))
    lanes = [layout.truth_summary_path(test.test_id)]
    lanes += [layout.alarms_path(test.test_id, label) for label in labels]
    return rrb.Vertical(
        rrb.Grid(*plots, grid_columns=2),
        rrb.StateTimelineView(
            name=f"{test.test_id}: truth and alarms",
            origin="/",
            contents=lanes,
            time_view=axis,
        ),
        row_shares=[4.0, 1.0],
        name=COMBUSTION_TAB,
    )


def _overview(tests: Sequence[TestView], labels: Sequence[str]) -> rrb.Vertical:
    start = min(t.start_s for t in tests)
    stop = max(t.stop_s for t in tests)
    axis = full_axis(start, stop)
    parts: list[rrb.View] = []
    overrides: dict[Any, Any] = {}
    for k, t in enumerate(t for t in tests if t.overview_channel):
        assert t.overview_channel is not None
        n = len(layout.meas_groups(t.channels)[layout.channel_parts(t.overview_channel)[0]])
        path, visualizer = _only(
            t,
            t.overview_channel,
            names=[f"{t.test_id} {t.overview_channel}"] * n,
            colors=[_PALETTE[k % len(_PALETTE)]] * n,
        )
        overrides[path] = visualizer
    if overrides:
        channel = next(t.overview_channel for t in tests if t.overview_channel)
        parts.append(
            rrb.TimeSeriesView(
                name=f"{channel}, all tests aligned on ignition",
                origin="/",
                contents=list(overrides),
                axis_x=axis,
                overrides=overrides,
            )
        )
    lanes = []
    for t in tests:
        lanes.append(layout.truth_summary_path(t.test_id))
        lanes += [layout.alarms_path(t.test_id, label) for label in labels]
    parts.append(
        rrb.StateTimelineView(
            name="truth and alarms per test", origin="/", contents=lanes, time_view=axis
        )
    )
    parts.append(
        rrb.TextLogView(
            name="alarms",
            origin="/",
            contents=[layout.events_path(t.test_id, label) for t in tests for label in labels],
        )
    )
    shares = [2.0, 3.0, 1.5] if overrides else [3.0, 1.5]
    return rrb.Vertical(*parts, row_shares=shares, name="overview")


def build_blueprint(
    tests: Sequence[TestView],
    labels: Sequence[str],
    titles: Sequence[str] | None = None,
    *,
    active: str | None = None,
) -> rrb.Blueprint:
    """The replay blueprint. ``labels`` are the settings labels (``A``, ``B``), ``titles`` the
    column titles shown (``A (strict.toml)``); ``active`` the tab opened first (test id and
    branch, e.g. ``"T03/V2"``; default: the overview for several tests, else the first branch
    with a fault or the first branch)."""
    titles = list(titles) if titles is not None else list(labels)
    test_tabs = []
    active_test = 0  # tab index: 0 is the overview, k is tests[k - 1]
    for k, test in enumerate(tests, start=1):
        branch_tabs: list[rrb.Container] = [
            _branch_tab(test, b, labels, titles) for b in test.branches
        ]
        names = [b.section for b in test.branches]
        combustion = _combustion_tab(test, labels)
        if combustion is not None:
            branch_tabs.append(combustion)
            names.append(COMBUSTION_TAB)
        chosen = None
        if active == test.test_id:
            active_test = k
        if active and active.startswith(f"{test.test_id}/"):
            chosen = active.split("/", 1)[1]
            active_test = k
        if chosen is not None and chosen not in names:
            raise WorkbenchError(
                None,
                f"--open {active}: test {test.test_id} has no tab {chosen!r} "
                f"(has: {', '.join(names)})",
            )
        if chosen is None and test.extra.get("fault_section"):
            chosen = test.extra["fault_section"]
            if chosen not in names and combustion is not None:
                chosen = COMBUSTION_TAB  # L1 is a feed-line fault
        test_tabs.append(
            rrb.Tabs(
                *branch_tabs,
                name=test.test_id,
                active_tab=names.index(chosen) if chosen in names else 0,
            )
        )
    known = {"overview"} | {t.test_id for t in tests}
    if active is not None and active_test == 0 and active not in known:
        raise WorkbenchError(
            None,
            f"--open {active}: no such tab (overview, a test id, or "
            f"<test>/<branch>; tests: {', '.join(t.test_id for t in tests)})",
        )
    if len(tests) == 1 and active is None:
        active_test = 1
    root = rrb.Tabs(_overview(tests, labels), *test_tabs, active_tab=active_test)
    return rrb.Blueprint(
        root,
        rrb.TimePanel(timeline="test_time", expanded=False),
        rrb.BlueprintPanel(expanded=False),
        rrb.SelectionPanel(expanded=False),
        collapse_panels=False,
    )
