"""The benchmark's scenario matrix (paper VII.E): failures x transients x intensities x seeds.

A :class:`Cell` is one scenario (``L3/quick/max``, or ``nominal``); a :class:`Job` is one
simulated test of a cell with one seed. Seeds of the scored tests are ``0..N-1``; the nominal
runs used for calibration use seeds from :data:`CALIBRATION_SEED0` up, so they are disjoint.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from workbench.errors import WorkbenchError
from workbench.evaluate.metrics import WINDOW_S, Windows, paper_windows
from workbench.record import Fault, OperatingPoint
from workbench.vocabulary import INTENSITIES, TRANSIENTS

__all__ = [
    "FAILURES",
    "TRANSIENTS",
    "INTENSITIES",
    "NOMINAL",
    "CALIBRATION_SEED0",
    "Cell",
    "BenchConfig",
    "Job",
    "full_matrix",
    "parse_cells",
    "sensor_matrix",
    "SENSOR",
    "SENSOR_FAULTS",
    "SENSOR_QUANTITIES",
    "make_jobs",
    "calibration_jobs",
]

#: Failure id -> the section it acts on.
FAILURES: dict[str, str] = {"L1": "GH2", "L2": "V2", "L3": "V2"}
#: Name of the failure-free cell.
NOMINAL = "nominal"
#: Failure name of the sensor-fault cells: ``sensor/<fault>/<quantity>`` (``sensor/stuck/flow``).
SENSOR = "sensor"
#: Sensor fault -> its size as a function of the channel's noise sigma and nominal value [SI]
#: (bias: 3 sigma; drift per second: 0.01 bar/s, 0.02 K/s, 0.1 %/s of the nominal flow;
#: stuck: held from the onset; dropout: share of the samples lost).
SENSOR_FAULTS: tuple[str, ...] = ("bias", "drift", "stuck", "dropout")
#: Measured quantity -> the V2 channel faulted, its noise sigma in the ideal profile and its
#: drift per second [SI].
SENSOR_QUANTITIES: dict[str, tuple[str, float, float]] = {
    "pressure": ("V2.P2", 0.05e5, 0.01e5),
    "flow": ("V2.Q", 0.005 * 1.2, 0.001 * 1.2),
    "temperature": ("V2.T_out", 0.3, 0.02),
}
#: Share of the samples a dropout cell loses.
DROPOUT_SHARE = 0.3
#: First seed of the calibration runs (scored seeds are 0..N-1, N < this).
CALIBRATION_SEED0 = 100_000
#: The benchmark's operating point (the simulator's reference point).
NOMINAL_POINT = OperatingPoint(pc_bar=30.0, mr=4.5)
#: Ranges [min, max] of the operating points drawn when they are spread (as in campaign_2014).
PC_RANGE_BAR: tuple[float, float] = (25.0, 35.0)
MR_RANGE: tuple[float, float] = (4.0, 5.5)


@dataclass(frozen=True, order=True)
class Cell:
    """One scenario. ``failure == "nominal"`` has no transient and no intensity (empty strings)."""

    failure: str
    transient: str = ""
    intensity: str = ""

    @property
    def name(self) -> str:
        return (
            NOMINAL
            if self.failure == NOMINAL
            else (f"{self.failure}/{self.transient}/{self.intensity}")
        )

    @property
    def is_nominal(self) -> bool:
        return self.failure == NOMINAL

    @property
    def is_sensor(self) -> bool:
        return self.failure == SENSOR

    def fault(self, onset_s: float) -> Fault | None:
        """The ground-truth fault of this cell starting at ``onset_s`` (test time), or None."""
        if self.is_nominal:
            return None
        if self.is_sensor:
            channel, sigma, drift = SENSOR_QUANTITIES[self.intensity]
            size = {"bias": 3.0 * sigma, "drift": drift, "stuck": 0.0,
                    "dropout": DROPOUT_SHARE}[self.transient]  # fmt: skip
            return Fault(self.transient, channel.split(".")[0], onset_s, 0.01, size,
                         channel=channel)  # fmt: skip
        return Fault(
            kind=self.failure,
            section=FAILURES[self.failure],
            onset_s=onset_s,
            transient_s=TRANSIENTS[self.transient],
            intensity=INTENSITIES[self.intensity],
        )


def full_matrix(*, with_nominal: bool = True) -> tuple[Cell, ...]:
    """L1, L2, L3 x quick, slow x low, mid, max (18 cells), then the nominal cell."""
    cells = [Cell(f, tr, i) for f in FAILURES for tr in TRANSIENTS for i in ("max", "mid", "low")]
    return tuple(cells) + ((Cell(NOMINAL),) if with_nominal else ())


def sensor_matrix() -> tuple[Cell, ...]:
    """Sensor faults x quantities (12 cells): ``sensor/bias/pressure`` ... on branch V2."""
    return tuple(Cell(SENSOR, f, q) for f in SENSOR_FAULTS for q in SENSOR_QUANTITIES)


def parse_cells(specs: Iterable[str]) -> tuple[Cell, ...]:
    """Cells from ``L3/quick/max``-style names; a part may be ``*`` (all), e.g. ``L3/*/max``.

    ``nominal`` names the failure-free cell; ``sensor/FAULT/QUANTITY`` a sensor-fault cell
    (``sensor/stuck/*``, ``sensor/*/*``). Unknown names raise :class:`WorkbenchError`.
    """
    out: list[Cell] = []
    for spec in specs:
        for one in spec.split(","):
            one = one.strip()
            if not one:
                continue
            if one == NOMINAL:
                out.append(Cell(NOMINAL))
                continue
            parts = one.split("/")
            if len(parts) != 3:
                raise WorkbenchError(
                    None, f"--cells: {one!r} is not FAILURE/TRANSIENT/INTENSITY or 'nominal'"
                )
            choices: tuple[Mapping[str, object], ...] = (FAILURES, TRANSIENTS, INTENSITIES)
            names = ("failure", "transient", "intensity")
            if parts[0] == SENSOR:
                choices = ({SENSOR: SENSOR}, dict.fromkeys(SENSOR_FAULTS), SENSOR_QUANTITIES)
                names = ("failure", "sensor fault", "quantity")
            picked: list[list[str]] = []
            for part, known, what in zip(parts, choices, names, strict=True):
                if part == "*":
                    picked.append(list(known))
                elif part in known:
                    picked.append([part])
                else:
                    raise WorkbenchError(
                        None,
                        f"--cells: unknown {what} {part!r} in {one!r} "
                        f"(known: {', '.join(known)}, or *)",
                    )
            out.extend(Cell(f, tr, i) for f in picked[0] for tr in picked[1] for i in picked[2])
    seen: set[Cell] = set()
    unique = [c for c in out if not (c in seen or seen.add(c))]  # type: ignore[func-returns-value]
    if not unique:
        raise WorkbenchError(None, "--cells: no cell selected")
    return tuple(unique)


@dataclass(frozen=True)
class BenchConfig:
    """Timing of the benchmark's simulated tests.

    ``duration_s`` is the test time after ignition [s] (as in :class:`workbench.sim.SimSpec`):
    the file runs from 0 to ``ignition_s + duration_s``, test time from ``-ignition_s`` to
    ``duration_s``. The failure starts at ``onset_s`` (test time); the windows are
    ``window_s`` long either side of it. The default onset leaves the nominal window inside the
    steady state (from ``steady_from_s``, test time) and the failure window clear of the
    shutdown (the last ``shutdown_margin_s`` of the test). With ``spread_operating_point``
    every test runs at its own operating point (:data:`PC_RANGE_BAR`, :data:`MR_RANGE`), as
    tests do in a real campaign; otherwise all run at :data:`NOMINAL_POINT`. ``profile`` is the
    simulator's profile (:data:`workbench.sim.profile.PROFILES`); a realistic profile always
    spreads the operating points over its own ranges (Pc 25-36 bar, MR 4.0-4.8).
    """

    duration_s: float = 30.0
    rate_hz: float = 1000.0
    ignition_s: float = 2.0
    window_s: float = WINDOW_S
    steady_from_s: float = 4.0
    shutdown_margin_s: float = 2.0
    onset_s: float | None = None
    spread_operating_point: bool = False
    profile: str = "ideal"

    @property
    def onset(self) -> float:
        """The failure onset [s, test time]."""
        return self.steady_from_s + self.window_s if self.onset_s is None else self.onset_s

    @property
    def windows(self) -> Windows:
        return paper_windows(self.onset, self.window_s)

    def validate(self) -> BenchConfig:
        """Check that the windows fit in the test; a :class:`WorkbenchError` says how long it
        must be otherwise."""
        end_s = self.duration_s - self.shutdown_margin_s
        w = self.windows
        if w.nominal[0] < self.steady_from_s or w.failure is None or w.failure[1] > end_s:
            need_s = self.onset + self.window_s + self.shutdown_margin_s
            raise WorkbenchError(
                None,
                f"--duration {self.duration_s:g} s is too short for {self.window_s:g} s windows "
                f"around an onset at {self.onset:g} s (test time): need at least {need_s:g} s",
            )
        if self.rate_hz <= 0:
            raise WorkbenchError(None, f"rate must be > 0 Hz, got {self.rate_hz:g}")
        return self


@dataclass(frozen=True)
class Job:
    """One simulated test: a cell, a seed and the timing."""

    cell: Cell
    seed: int
    config: BenchConfig

    @property
    def test_id(self) -> str:
        return f"{self.cell.name.replace('/', '_')}_s{self.seed:03d}"

    @property
    def fault(self) -> Fault | None:
        return self.cell.fault(self.config.onset)

    @property
    def sim_seed(self) -> int:
        """The simulator's seed: a stable mix of the cell name and the seed, so each cell gets
        its own noise realisation (the same on every run and machine)."""
        mixed = np.random.SeedSequence([self.seed, zlib.crc32(self.cell.name.encode())])
        return int(mixed.generate_state(1)[0])

    @property
    def operating_point(self) -> OperatingPoint:
        """:data:`NOMINAL_POINT`, or a point drawn from the job's seed when spread."""
        if self.config.profile != "ideal":
            from workbench.sim.profile import draw_operating_point

            return draw_operating_point(self.sim_seed)
        if not self.config.spread_operating_point:
            return NOMINAL_POINT
        rng = np.random.default_rng([self.sim_seed, 1])
        pc_bar = round(float(rng.uniform(*PC_RANGE_BAR)), 2)
        return OperatingPoint(pc_bar=pc_bar, mr=round(float(rng.uniform(*MR_RANGE)), 3))


def make_jobs(cells: Sequence[Cell], seeds: int, config: BenchConfig) -> tuple[Job, ...]:
    """Every cell x seeds ``0..seeds-1``, cell-major."""
    if not 0 < seeds < CALIBRATION_SEED0:
        raise WorkbenchError(None, f"--seeds must be in 1..{CALIBRATION_SEED0 - 1}, got {seeds}")
    return tuple(Job(c, s, config) for c in cells for s in range(seeds))


def calibration_jobs(n: int, config: BenchConfig) -> tuple[Job, ...]:
    """``n`` nominal runs for calibration, seeds disjoint from the scored ones."""
    return tuple(Job(Cell(NOMINAL), CALIBRATION_SEED0 + k, config) for k in range(n))
