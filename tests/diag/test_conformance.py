"""One suite over every class of the contract (the diagnosers and the sensor checks, from the
registries): streaming equals batch on every per-sample output (extras included), reset
restores, inputs are left alone and only the declared channels are read, missing and
non-physical samples are handled inside update."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.diag import REGISTRY, Status, Trace, build, calibrate, default_settings
from workbench.diag.base import SAMPLE_FIELDS, Diagnoser
from workbench.diag.registry import SENSOR_REGISTRY, contract_classes, cusum_names
from workbench.diag.sensor import build_sensor_check, calibrate_sensors
from workbench.diag.settings import Settings
from workbench.record import TestRecord

FIELDS = SAMPLE_FIELDS
#: CUSUM diagnosers that read the orifice law's P1 and P2 (P1 <= P2 has no real root).
ORIFICE = [n for n in cusum_names() if {"P1", "P2"} <= set(REGISTRY[n].signals)]
#: Every class of the contract: the diagnosers, then the sensor checks.
EVERY = list(contract_classes())


@pytest.fixture(scope="module")
def settings(make_synth):
    """Calibrated for every registered diagnoser (opt-in ones included)."""
    s = calibrate([make_synth(seed=11)], base=default_settings(diagnosers=REGISTRY))
    return s.with_general(start_s=3.0)


@pytest.fixture(scope="module")
def make(settings, make_synth):
    """``make(name, section)``: a fresh diagnoser or sensor check, with the settings above and
    the sensor settings calibrated on the same nominal record."""
    sensor = calibrate_sensors([make_synth(seed=11)], settings)

    def build_any(name: str, section: str, s: Settings = settings) -> Diagnoser:
        if name in SENSOR_REGISTRY:
            return build_sensor_check(name, section, s, sensor)
        return build(name, section, s)

    return build_any


def _streamed(d, record: TestRecord) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Every per-sample output of ``update`` over the record: the fields and the extras."""
    out: dict[str, list] = {f: [] for f in FIELDS}
    extra: dict[str, list] = {}
    for i, t in enumerate(record.t):
        step = d.update(t, {c: record.data[j, i] for j, c in enumerate(record.channels)})
        for f in FIELDS:
            out[f].append(getattr(step, f))
        for k, v in step.extra.items():
            extra.setdefault(k, []).append(v)
    return {f: np.array(v) for f, v in out.items()}, {k: np.array(v) for k, v in extra.items()}


def _same(a: Trace, b: Trace) -> None:
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    for k in a.extra:
        np.testing.assert_array_equal(a.extra[k], b.extra[k], err_msg=k)


def _with_holes(record: TestRecord) -> TestRecord:
    """A copy with dropouts on every channel and a few P1 <= P2 samples on V2."""
    data = record.data.copy()
    rng = np.random.default_rng(5)
    n = record.n_samples
    for j in range(len(record.channels)):
        data[j, rng.choice(n, 20, replace=False)] = np.nan
    p1, p2 = record.channels.index("V2.P1"), record.channels.index("V2.P2")
    bad = np.arange(9000, 9005)
    data[p1, bad] = data[p2, bad] - 1e4
    return TestRecord(record.t, data, record.channels, record.meta)


@pytest.mark.parametrize("name", EVERY)
def test_streaming_equals_batch(name, synth, make):
    rec = _with_holes(synth).slice_time(-2.0, 9.0)
    batch = make(name, "V2").run(rec)
    streamed, extra = _streamed(make(name, "V2"), rec)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(batch, f), streamed[f], err_msg=f)
    # the streaming path carries every per-sample series the batch trace carries
    assert sorted(extra) == sorted(batch.extra) and batch.extra
    for k in batch.extra:
        np.testing.assert_array_equal(np.asarray(batch.extra[k], float), extra[k], err_msg=k)
    # and a trace's step(i) is the streamed step i
    for i in (0, rec.n_samples // 2, rec.n_samples - 1):
        step = batch.step(i)
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(step, f), streamed[f][i], err_msg=f)
        for k in batch.extra:
            np.testing.assert_array_equal(step.extra[k], extra[k][i], err_msg=k)


@pytest.mark.parametrize("name", EVERY)
def test_reset_restores_initial_behaviour(name, synth, make):
    d = make(name, "V1")
    first = d.run(synth)
    d.reset()
    _same(first, d.run(synth))
    # without reset the state carries over (time goes backwards: a different result)
    d.run(synth.slice_time(5.0, 6.0))
    d.reset()
    _same(first, d.run(synth))


@pytest.mark.parametrize("name", EVERY)
def test_run_leaves_the_record_alone_and_reads_only_its_channels(name, synth, make):
    """``run`` never writes into the record it is given, and a diagnoser or check of branch M
    reads only the channels it declares (a diagnoser: M's own; a cross-branch relation: the
    other branches' too): scrambling every other channel changes nothing in its trace."""
    rec = _with_holes(synth)
    before = rec.data.copy()
    d = make(name, "M")
    if name in REGISTRY:
        assert all(c.startswith("M.") for c in d.channels if c in rec)
    a = d.run(rec)
    np.testing.assert_array_equal(rec.data, before)
    data = rec.data.copy()
    others = [j for j, c in enumerate(rec.channels) if c not in d.channels]
    data[others] = np.random.default_rng(1).permutation(data[others], axis=1)
    b = make(name, "M").run(TestRecord(rec.t, data, rec.channels, rec.meta))
    _same(a, b)
    # while its own channels do matter (their values, and whether they are there)
    own = [j for j, c in enumerate(rec.channels) if c in d.channels]
    data[own] *= 1.05
    data[own, 12_000:12_500] = np.nan
    c = make(name, "M").run(TestRecord(rec.t, data, rec.channels, rec.meta))
    assert not all(np.array_equal(getattr(a, f), getattr(c, f), equal_nan=True) for f in FIELDS)


@pytest.mark.parametrize("name", list(REGISTRY))
def test_missing_sample_neither_raises_nor_flags(name, synth, settings):
    holes = _with_holes(synth)
    tr = build(name, "V2", settings).run(holes)
    nan_any = np.zeros(synth.n_samples, bool)
    for c in build(name, "V2", settings).channels:
        if c in holes:  # optional channels (KF-T's chamber.Pc) may be absent
            nan_any |= np.isnan(holes[c])
    armed = synth.t >= float(tr.info.get("armed_at_s", settings.general.start_s))
    idx = np.flatnonzero(nan_any & armed)
    assert idx.size > 10
    assert np.all(tr.status[idx] == Status.MISSING)
    # the flag is held through a missing sample: it never rises there
    assert not np.any(tr.flag[idx] & ~tr.flag[idx - 1])
    assert not tr.flag.any()  # nominal data with calibrated settings
    if name != "redline":
        assert np.all(np.isfinite(tr.estimate))


@pytest.mark.parametrize("name", ORIFICE)
def test_p1_below_p2_is_reported_not_propagated(name, synth, settings):
    holes = _with_holes(synth)
    tr = build(name, "V2", settings).run(holes)
    bad = np.arange(9000, 9005)
    ok = ~np.isnan(holes["V2.Q"][bad]) & ~np.isnan(holes["V2.P2"][bad])
    assert np.all(tr.status[bad[ok]] == Status.NO_ROOT)
    assert np.all(np.isfinite(tr.estimate)) and np.all(np.isfinite(tr.s1))
    assert tr.info["n_no_root"] >= ok.sum()


@pytest.mark.parametrize("name", cusum_names())
def test_warmup_before_arming(name, synth, settings):
    """WARMUP before start_s and while the branch settles and the reference is identified;
    every sample is used from the arming time on (a steady branch settles before the
    bound)."""
    tr = build(name, "T", settings).run(synth)
    before = synth.t < settings.general.start_s
    if "armed_by" in tr.info:  # the diagnosers that identify the test's own reference
        armed_at = float(tr.info["armed_at_s"])
        assert tr.info["armed_by"] == "settled"
        assert settings.general.start_s < armed_at < settings.general.start_s + 6.0
        before = synth.t <= armed_at
    assert np.all(tr.status[before] == Status.WARMUP)
    assert not tr.flag[before].any() and np.all(tr.s1[before] == 0.0)
    assert np.all(tr.status[~before] == Status.OK)


def test_redline_trips_after_min_time(synth, settings):
    s = settings.with_section(
        "redline", "V2", p2_max=float(np.mean(synth["V2.P2"])) + 1e5, min_time_s=0.05
    )
    j = synth.channels.index("V2.P2")
    short = synth.data.copy()
    short[j, 12_000:12_030] += 5e5  # 0.03 s: shorter than the minimum time
    tr = build("redline", "V2", s).run(TestRecord(synth.t, short, synth.channels))
    assert not tr.flag.any()
    data = synth.data.copy()
    data[j, 10_000:10_200] += 5e5  # 0.2 s above the band
    tr = build("redline", "V2", s).run(TestRecord(synth.t, data, synth.channels))
    trip = tr.extra["trip.P2"]
    assert not trip[:10_050].any()
    # latched once tripped (the bench would have shut down), until the arming window ends
    armed = tr.status != Status.WARMUP
    assert trip[10_050:][armed[10_050:]].all() and not trip[~armed].any()
    assert np.array_equal(trip, tr.flag)


def test_branches_without_channels_are_skipped(synth, settings):
    from workbench.diag import run_diagnosers

    names = ["PI", "KF-P", "KF-T", "redline"]
    only_v2 = synth.select([c for c in synth.channels if c.startswith("V2.")])
    keys = [tr.key for tr in run_diagnosers(only_v2, settings, diagnosers=names)]
    assert keys == ["PI/V2", "KF-P/V2", "KF-T/V2", "redline/V2"]
    no_temps = synth.select([c for c in synth.channels if not c.endswith(("T_in", "T_out"))])
    keys = [tr.key for tr in run_diagnosers(no_temps, settings, sections=["M"], diagnosers=names)]
    assert keys == ["PI/M", "KF-P/M", "redline/M"]  # KF-T needs T_in and T_out


def test_threads_give_the_same_traces(synth, settings):
    from workbench.diag import run_diagnosers

    a = run_diagnosers(synth, settings, workers=1)
    b = run_diagnosers(synth, settings, workers=2)
    assert [t.key for t in a] == [t.key for t in b]
    for x, y in zip(a, b, strict=True):
        _same(x, y)


@pytest.mark.parametrize("name", EVERY)
def test_update_with_absent_channels(name, synth, make):
    """A sample without the diagnoser's channels (a dropped message) is MISSING, never an
    exception, and raises no flag (but the dropout check's, which flags exactly that); the
    next full samples carry on."""
    d = make(name, "V3")
    own = [c for c in d.channels if c in synth]
    i = 0
    while True:  # stream until armed (past start_s, settled, reference identified)
        step = d.update(synth.t[i], {c: synth[c][i] for c in own})
        i += 1
        if step.status == Status.OK:
            break
    step = d.update(synth.t[i], {})
    assert step.status == Status.MISSING and step.flag == (name == "dropout")
    assert d.update(synth.t[i + 1], {c: synth[c][i + 1] for c in own}).status == Status.OK


@pytest.mark.parametrize("name", list(SENSOR_REGISTRY))
def test_a_missing_sample_never_raises_a_sensor_flag(name, synth, make):
    """Through dropouts (and P1 <= P2 samples) on nominal data with calibrated settings, no
    sensor check flags, but the dropout check, whose flag is exactly the lost samples of the
    channels the record carries; a relation reports a lost sample of its own branch MISSING
    (or NO_ROOT); a cross-branch one goes on through another branch's (the median of the
    others)."""
    holes = _with_holes(synth)
    check = make(name, "V2")
    tr = check.run(holes)
    lost = np.zeros(synth.n_samples, bool)
    for c in check.channels:
        lost |= np.isnan(holes[c])
    assert lost.sum() > 10
    if name == "dropout":
        np.testing.assert_array_equal(tr.flag, lost)
        assert np.all(tr.status[lost] == Status.MISSING)
        return
    assert not tr.flag.any()
    if check.has_cusum:
        own = np.any([np.isnan(holes[c]) for c in check.channels if c.startswith("V2.")], axis=0)
        armed = tr.status != Status.WARMUP
        assert np.all(np.isin(tr.status[own & armed], (Status.MISSING, Status.NO_ROOT)))
